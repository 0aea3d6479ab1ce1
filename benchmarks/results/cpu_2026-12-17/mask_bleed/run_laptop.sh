# Session 15 (2-core CPU): is the bleeding demo's gain on the bottle the table plane giving the
# vertical axis away? The same with close_laptop (a horizontal hinge): scratch nets, session 12's
# mid-size command, seeds 0-1, trained and tested on exact masks and on masks bled 2 pixels.
cd /work/main
O=/tmp/bleed_laptop
mkdir -p $O
C="--width-scale 0.5 --points 1024 --lr-halve-every 250 --no-progress"
date
for s in 0 1; do
  for b in 0 2; do
    python scripts/train.py --task close_laptop --steps 1000 $C --demo-noise-level 0 --nets regression --seed $s \
      --mask-bleed $b --out $O/m1_${s}_b$b > $O/m1_${s}_b$b.log 2>&1
    python scripts/evaluate.py --checkpoint $O/m1_${s}_b$b --task close_laptop --poses 10 --seed 1 --tta 8 \
      --mask-bleed $b --out $O/m1_${s}_b$b/eval.json >> $O/m1_${s}_b$b.log 2>&1
    date
  done
done
echo ALLDONE
