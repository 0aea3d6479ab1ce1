cd /work/main
C="--width-scale 0.25 --points 512 --no-progress"
for seed in 1 2 3; do for arm in scratch prim tasks; do
  P=""; [ $arm = prim ] && P="--pretrained /tmp/exp6/pre_prim/classification"; [ $arm = tasks ] && P="--pretrained /tmp/exp6/pre_tasks/classification"
  python scripts/train.py --synthetic bottle --nets regression --loss geometric --steps 600 --lr-halve-every 200 --seed $seed $C $P --out /tmp/exp6/${arm}_s$seed > /tmp/exp6/${arm}_s$seed.log 2>&1
  python scripts/evaluate.py --checkpoint /tmp/exp6/${arm}_s$seed --synthetic bottle --poses 10 --seed 1 --out /tmp/exp6/${arm}_s$seed/eval.json >> /tmp/exp6/${arm}_s$seed.log 2>&1
done; done
echo ALLDONE2
