# Session 17 (2-core CPU): run.sh's comparison for seeds 6-11 (same commands, same classifier
# /tmp/sip/pre_prim/classification from self_improve_pretrained/run.sh), so that the CPU size
# has twelve paired seeds. The runs were then moved here: m1_S to scratch/, prim_S to pre/.
SEEDS="6 7 8 9 10 11" O=/tmp/smallpre2 bash "$(dirname "$0")/run.sh"
