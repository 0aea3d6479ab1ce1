# Paper-budget trials (finetune.py --task all --budget paper --init demo --demo-noise-level 3,
# replayed by ranking_bound.py, sensed ranking) with every task's high_force threshold scaled.
R=benchmarks/results/cpu_2026-12-15/high_force_scale
for s in 1.5 2; do
  python benchmarks/ranking_bound.py --rankings sensed --trials 10 --seeds 7,11,23 --high-force-scale $s --out $R/x${s}_180
  python benchmarks/ranking_bound.py --rankings sensed --trials 3 --seeds 0 --high-force-scale $s --out $R/x${s}_issue
done
