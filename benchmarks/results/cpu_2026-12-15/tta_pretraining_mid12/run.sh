cd /work/main
C="--width-scale 0.5 --points 1024 --lr-halve-every 250 --no-progress"
date
for s in 8 9 10 11; do
  for arm in prim m1; do
    P=""; [ $arm = prim ] && P="--pretrained /tmp/mid8/pre_prim/classification"
    python scripts/train.py --task open_bottle --steps 1000 $C --nets regression --seed $s $P --out /tmp/mid10/${arm}_$s > /tmp/mid10/${arm}_$s.log 2>&1
    python scripts/evaluate.py --checkpoint /tmp/mid10/${arm}_$s --task open_bottle --poses 10 --seed 1 --tta 8 --out /tmp/mid10/${arm}_$s/eval.json >> /tmp/mid10/${arm}_$s.log 2>&1
    date
  done
done
echo ALLDONE
