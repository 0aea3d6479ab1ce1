# Session 14 (2-core CPU): session 12's mid-size nets (scratch m1_*, primitives-pretrained
# prim_*, seeds 0-5, clean labels, trained on exact clouds; checkpoints kept in /tmp/shape)
# evaluated on clouds with depth noise: 1 mm (what probe.py measures on the paper's Astra S at
# 0.5-1.2 m) and 3 mm (three times that). Same poses, seeds and TTA as their session-12
# evaluation; first a check that --depth-noise 0 reproduces that evaluation exactly.
cd /work/main
O=/tmp/noise
mkdir -p $O
date
python scripts/evaluate.py --checkpoint /tmp/shape/m1_0 --task open_bottle --poses 10 --seed 1 --tta 8 \
  --depth-noise 0 --out $O/m1_0_n0.json > $O/m1_0_n0.log 2>&1
date
for n in 0.001 0.003; do
  for s in 0 1 2 3 4 5; do
    for arm in m1 prim; do
      python scripts/evaluate.py --checkpoint /tmp/shape/${arm}_$s --task open_bottle --poses 10 --seed 1 --tta 8 \
        --depth-noise $n --out $O/${arm}_${s}_n$n.json > $O/${arm}_${s}_n$n.log 2>&1
    done
    date
  done
done
echo ALLDONE
