# Session 16 (2-core CPU): M1 at self_improve.py's CPU size (width 0.25, 300 steps, 512 points,
# lr halved every 100), scratch vs the primitives classifier of self_improve_pretrained/
# (1000 steps, same widths), seeds 0-5, evaluated with TTA 8 on the seven bottles: does the
# smaller pretrained M1 that did better in Table II's first stage also do better at 10 poses?
# SEEDS="..." and O=DIR pick other seeds and folder (run_6_11.sh).
cd /work/main
O=${O:-/tmp/smallpre}  # the runs were then moved here: m1_S to scratch/, prim_S to pre/
C="--task open_bottle --steps 300 --width-scale 0.25 --points 512 --lr-halve-every 100 --nets regression --no-progress"
for s in ${SEEDS:-0 1 2 3 4 5}; do for arm in m1 prim; do
  P=""; [ $arm = prim ] && P="--pretrained /tmp/sip/pre_prim/classification"
  python scripts/train.py $C --seed $s $P --out $O/${arm}_$s > $O/${arm}_$s.log 2>&1
  python scripts/evaluate.py --checkpoint $O/${arm}_$s --task open_bottle --poses 10 --seed 1 --tta 8 --out $O/${arm}_$s/eval.json >> $O/${arm}_$s.log 2>&1
  date
done; done
echo ALLDONE
