cd /work/main
C="--width-scale 0.5 --points 1024 --lr-halve-every 250 --no-progress"
date
python scripts/train.py --pretrain --pretrain-data tasks --pretrain-views 32 --steps 1000 $C --out /tmp/mid8/pre_tasks > /tmp/mid8/pre_tasks.log 2>&1
date
for s in 0 1 2 3; do
  python scripts/train.py --task open_bottle --steps 1000 $C --nets regression --seed $s --pretrained /tmp/mid8/pre_tasks/classification --out /tmp/mid8/pre_$s > /tmp/mid8/pre_$s.log 2>&1
  python scripts/evaluate.py --checkpoint /tmp/mid8/pre_$s --task open_bottle --poses 10 --seed 1 --tta 8 --out /tmp/mid8/pre_$s/eval.json >> /tmp/mid8/pre_$s.log 2>&1
  date
  if [ $s -ge 2 ]; then
    python scripts/train.py --task open_bottle --steps 1000 $C --nets regression --seed $s --out /tmp/mid8/m1_$s > /tmp/mid8/m1_$s.log 2>&1
    python scripts/evaluate.py --checkpoint /tmp/mid8/m1_$s --task open_bottle --poses 10 --seed 1 --tta 8 --out /tmp/mid8/m1_$s/eval.json >> /tmp/mid8/m1_$s.log 2>&1
    date
  fi
done
echo ALLDONE
