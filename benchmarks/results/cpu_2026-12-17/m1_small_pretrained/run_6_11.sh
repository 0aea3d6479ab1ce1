# Session 17 (2-core CPU): run.sh's comparison for seeds 6-11 (same commands, same classifier
# /tmp/sip/pre_prim/classification from self_improve_pretrained/run.sh), so that the CPU size
# has twelve paired seeds. The runs were then moved here: m1_S to scratch/, prim_S to pre/.
cd /work/main
O=/tmp/smallpre2
C="--task open_bottle --steps 300 --width-scale 0.25 --points 512 --lr-halve-every 100 --nets regression --no-progress"
for s in 6 7 8 9 10 11; do for arm in m1 prim; do
  P=""; [ $arm = prim ] && P="--pretrained /tmp/sip/pre_prim/classification"
  python scripts/train.py $C --seed $s $P --out $O/${arm}_$s > $O/${arm}_$s.log 2>&1
  python scripts/evaluate.py --checkpoint $O/${arm}_$s --task open_bottle --poses 10 --seed 1 --tta 8 --out $O/${arm}_$s/eval.json >> $O/${arm}_$s.log 2>&1
  date
done; done
echo ALLDONE
