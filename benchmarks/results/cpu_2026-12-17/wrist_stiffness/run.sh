# Session 14 (2-core CPU, C engine): benchmarks/success_region.py with both hands' impedance
# weld stiffness times 1, 0.5, 0.25 (damping times the square root, the same damping ratio);
# a what-if, not a setting. Angles 0-9 deg, offsets 0 and 1 cm, 12 directions, seed 0.
# From the repository root; output_s*.txt here are the logs' table lines.
mkdir -p /tmp/stiff
for s in 1 0.5 0.25; do
  python benchmarks/results/cpu_2026-12-17/wrist_stiffness/probe.py $s --tasks all --angles-deg 0,2,4,6,9 \
    --offsets-cm 0,1 --out /tmp/stiff/s$s > /tmp/stiff/s$s.log 2>&1
done
