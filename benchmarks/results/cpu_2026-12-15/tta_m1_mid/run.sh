cd /work/main
for s in 0 1; do
  python scripts/train.py --task open_bottle --steps 1000 --width-scale 0.5 --points 1024 --lr-halve-every 250 --nets regression --seed $s --no-progress --out /tmp/mid/m1_$s > /tmp/mid/m1_$s.log 2>&1
  python scripts/evaluate.py --checkpoint /tmp/mid/m1_$s --task open_bottle --poses 10 --seed 1 --tta 8 --out /tmp/mid/m1_$s/eval.json >> /tmp/mid/m1_$s.log 2>&1
done
echo ALLDONE
