cd /work/main
C="--width-scale 0.25 --points 512 --no-progress"
python scripts/train.py --pretrain --pretrain-data tasks --pretrain-views 32 --steps 300 $C --lr-halve-every 75 --out /tmp/exp6/pre_tasks4x > /tmp/exp6/pre_tasks4x.log 2>&1
for seed in 0 1 2 3; do
  python scripts/train.py --synthetic bottle --nets regression --loss geometric --steps 600 --lr-halve-every 200 --seed $seed $C --pretrained /tmp/exp6/pre_tasks4x/classification --out /tmp/exp6/tasks4x_s$seed > /tmp/exp6/tasks4x_s$seed.log 2>&1
  python scripts/evaluate.py --checkpoint /tmp/exp6/tasks4x_s$seed --synthetic bottle --poses 10 --seed 1 --out /tmp/exp6/tasks4x_s$seed/eval.json >> /tmp/exp6/tasks4x_s$seed.log 2>&1
done
echo ALLDONE3
