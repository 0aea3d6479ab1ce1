# Session 11 (2-core CPU): scratch vs primitives-pretrained at mid size, as tta_pretraining_mid8
# and mid12, but trained on a noise-free demo (--demo-noise-level 0), so that the demo label's
# own error (2.5-4.6 deg for half the level-3 seeds) no longer hides how well the nets
# generalise to the unseen bottles. Same primitives checkpoint as mid8/mid12.
cd /work/main
C="--width-scale 0.5 --points 1024 --lr-halve-every 250 --no-progress --demo-noise-level 0"
date
for s in 4 5 6 7; do
  for arm in m1 prim; do
    P=""; [ $arm = prim ] && P="--pretrained /tmp/mid8/pre_prim/classification"
    python scripts/train.py --task open_bottle --steps 1000 $C --nets regression --seed $s $P --out /tmp/clean/${arm}_$s > /tmp/clean/${arm}_$s.log 2>&1
    python scripts/evaluate.py --checkpoint /tmp/clean/${arm}_$s --task open_bottle --poses 10 --seed 1 --tta 8 --out /tmp/clean/${arm}_$s/eval.json >> /tmp/clean/${arm}_$s.log 2>&1
    date
  done
done
echo ALLDONE
