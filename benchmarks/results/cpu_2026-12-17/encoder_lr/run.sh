# Session 13 (2-core CPU): the primitives-pretrained encoder fine-tuned at a tenth of the
# learning rate (--encoder-lr-scale 0.1), then frozen (0), against session 12's scratch and
# full-rate pretrained arms (benchmarks/results/cpu_2026-12-16/shape_unseen/: same size, clean
# labels, seeds, evaluation, and the same pretraining checkpoint, kept in /tmp/shape/pre_prim).
# Stopped by hand during the frozen arm's seed 4 (session time): the frozen arm has seeds 0-3.
# Checkpoints stay in /tmp; eval.json, summary.json and the logs were copied here.
cd /work/main
C="--width-scale 0.5 --points 1024 --lr-halve-every 250 --no-progress"
O=/tmp/enclr
mkdir -p $O
date
for scale in 0.1 0; do
  for s in 0 1 2 3 4 5; do
    n=enc${scale/./}_$s
    python scripts/train.py --task open_bottle --steps 1000 $C --demo-noise-level 0 --nets regression --seed $s \
      --pretrained /tmp/shape/pre_prim/classification --encoder-lr-scale $scale --out $O/$n > $O/$n.log 2>&1
    python scripts/evaluate.py --checkpoint $O/$n --task open_bottle --poses 10 --seed 1 --tta 8 --out $O/$n/eval.json >> $O/$n.log 2>&1
    date
  done
done
echo ALLDONE
