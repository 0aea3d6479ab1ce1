cd /work/main
C="--width-scale 0.5 --points 1024 --lr-halve-every 250 --no-progress"
date
python scripts/train.py --pretrain --pretrain-data primitives --steps 1000 $C --out /tmp/mid8/pre_prim > /tmp/mid8/pre_prim.log 2>&1
date
for s in 0 1 2 3; do
  python scripts/train.py --task open_bottle --steps 1000 $C --nets regression --seed $s --pretrained /tmp/mid8/pre_prim/classification --out /tmp/mid8/prim_$s > /tmp/mid8/prim_$s.log 2>&1
  python scripts/evaluate.py --checkpoint /tmp/mid8/prim_$s --task open_bottle --poses 10 --seed 1 --tta 8 --out /tmp/mid8/prim_$s/eval.json >> /tmp/mid8/prim_$s.log 2>&1
  date
done
echo ALLDONE
