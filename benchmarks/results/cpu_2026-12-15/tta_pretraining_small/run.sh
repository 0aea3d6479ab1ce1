cd /work/main
C="--width-scale 0.25 --points 512 --no-progress"
python scripts/train.py --pretrain --pretrain-data tasks --pretrain-views 32 --steps 300 $C --lr-halve-every 75 --out /tmp/exp7/pre_tasks > /tmp/exp7/pre_tasks.log 2>&1
for seed in 0 1 2 3; do
  for arm in scratch tasks; do
    P=""; [ $arm = tasks ] && P="--pretrained /tmp/exp7/pre_tasks/classification"
    python scripts/train.py --synthetic bottle --nets regression --loss geometric --steps 600 --lr-halve-every 200 --seed $seed $C $P --out /tmp/exp7/${arm}_s$seed > /tmp/exp7/${arm}_s$seed.log 2>&1
    python scripts/evaluate.py --checkpoint /tmp/exp7/${arm}_s$seed --synthetic bottle --poses 10 --seed 1 --tta 8 --out /tmp/exp7/${arm}_s$seed/eval.json >> /tmp/exp7/${arm}_s$seed.log 2>&1
  done
done
echo ALLDONE
