# Session 17 (2-core CPU): run.sh's loops for seeds 6-11 (same commands; the classifier
# /tmp/sip/pre_prim/classification of seeds 0-5 is reused, not retrained), so that Table II at
# the CPU size has twelve paired seeds.
SEEDS="6 7 8 9 10 11" bash "$(dirname "$0")/run.sh"
