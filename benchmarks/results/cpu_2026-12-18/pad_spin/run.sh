# Session 23 (2-core CPU, C engine): benchmarks/success_region.py with the pads' torsional
# (spin) friction at the tasks' 0.02 m, MuJoCo's default 0.005 m and 0.001 m; a what-if, not a
# setting. Angles 0-9 deg, offsets 0 and 1 cm, 12 directions, seed 0, ~20 s each.
# From the repository root; output_spin*.txt here are the logs' table lines.
mkdir -p /tmp/spin
for s in 0.02 0.005 0.001; do
  python benchmarks/results/cpu_2026-12-18/pad_spin/probe.py $s --tasks all --angles-deg 0,2,4,6,9 \
    --offsets-cm 0,1 --out /tmp/spin/s$s > /tmp/spin/s$s.log 2>&1
done
