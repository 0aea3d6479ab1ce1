set -x
cd /work/main
C="--width-scale 0.25 --points 512 --no-progress"
python scripts/train.py --pretrain --pretrain-data tasks --pretrain-views 32 --steps 300 $C --lr-halve-every 75 --out /tmp/exp6/pre_tasks > /tmp/exp6/pre_tasks.log 2>&1
python scripts/train.py --pretrain --steps 300 $C --lr-halve-every 75 --out /tmp/exp6/pre_prim > /tmp/exp6/pre_prim.log 2>&1
for arm in scratch prim tasks; do
  P=""; [ $arm = prim ] && P="--pretrained /tmp/exp6/pre_prim/classification"; [ $arm = tasks ] && P="--pretrained /tmp/exp6/pre_tasks/classification"
  python scripts/train.py --synthetic bottle --nets regression --loss geometric --steps 600 --lr-halve-every 200 --seed 0 $C $P --out /tmp/exp6/$arm > /tmp/exp6/$arm.log 2>&1
  python scripts/evaluate.py --checkpoint /tmp/exp6/$arm --synthetic bottle --poses 10 --seed 1 --out /tmp/exp6/$arm/eval.json >> /tmp/exp6/$arm.log 2>&1
done
echo ALLDONE
