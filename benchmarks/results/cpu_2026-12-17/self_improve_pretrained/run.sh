# Session 16 (2-core CPU): Table II (scripts/self_improve.py, CPU defaults: width 0.25, 300
# steps, 512 points, TTA 8, 5 x 5 CEM on the C engine) from scratch and with every model's
# encoder from one procedural-primitives classifier of the same widths (the new --pretrained),
# seeds 0-5 on both Table II tasks. Paired by seed: same demo, poses and CEM keys.
# SEEDS="..." picks other seeds (run_6_11.sh); an existing classifier in $O is reused.
cd /work/main
O=/tmp/sip
date
[ -d $O/pre_prim/classification ] || python scripts/train.py --pretrain --pretrain-data primitives --steps 1000 --width-scale 0.25 --points 512 \
  --lr-halve-every 250 --no-progress --out $O/pre_prim > $O/pre_prim.log 2>&1
date
for seed in ${SEEDS:-0 1 2 3 4 5}; do for task in open_bottle insert_roll; do for arm in scratch prim; do
  P=""; [ $arm = prim ] && P="--pretrained $O/pre_prim/classification"
  python scripts/self_improve.py --task $task --seed $seed $P --out $O/${task}_s${seed}_$arm > $O/${task}_s${seed}_$arm.log 2>&1
  date
done; done; done
echo ALLDONE
