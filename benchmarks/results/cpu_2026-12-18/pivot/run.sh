# Session 28 (2026-12-18), the project's 2-core CPU, C engine. Where perturb_axis pivots its tilt:
# the success-region grid tilted about the task's stored q (the default) and about the right
# grasp's foot; where the level-3 demos' fitted q lies along the axis; and the 180 paper-budget
# trials with CEM's initial q moved to the grasp's foot (output.txt).
cd "$(dirname "$0")/../../../.."
python benchmarks/success_region.py --tasks all --out runs/pivot_axis
python benchmarks/success_region.py --tasks all --pivot grasp --out runs/pivot_grasp
python benchmarks/results/cpu_2026-12-18/pivot/demo_q.py
python benchmarks/results/cpu_2026-12-18/pivot/probe_anchor.py
