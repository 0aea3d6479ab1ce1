# Session 15, after run.sh (2-core CPU): (C) the nets trained on a bled demo (run.sh's B) evaluated
# on exact masks, the other mismatch; same poses, seeds and TTA.
cd /work/main
O=/tmp/bleed
for s in 0 1 2; do
  for arm in m1 prim; do
    python scripts/evaluate.py --checkpoint $O/${arm}_${s}_b2 --task open_bottle --poses 10 --seed 1 --tta 8 \
      --out $O/${arm}_${s}_b2/eval_exact.json > $O/${arm}_${s}_b2/eval_exact.log 2>&1
  done
  date
done
echo C_DONE
