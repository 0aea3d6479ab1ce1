# Session 17 (2-core CPU, MuJoCo C): how many Newton / line-search iterations the tasks use per
# step, and which lower caps keep success_region.py's grid (seed 0, every task) unchanged.
cd /work/main
R=benchmarks/results/cpu_2026-12-17/solver_caps
python benchmarks/solver_iterations.py --out $R/solver_iterations.json
python benchmarks/success_region.py --tasks all --out $R/success_region_none > $R/success_region_none/run.log
for s in 4,4 4,3 4,2 3,8 3,4 2,4 1,4 1,2; do
  python benchmarks/success_region.py --tasks all --solver $s --out $R/success_region_${s/,/_} > $R/success_region_${s/,/_}/run.log
done
python $R/compare.py > $R/summary.txt
python benchmarks/ranking_bound.py --rankings sensed --trials 10 --seeds 7,11,23 --solver 4,4 --out $R/table1_4_4 > $R/table1_4_4/run.log
python benchmarks/ranking_bound.py --rankings sensed --trials 3 --seeds 0 --solver 4,4 --out $R/table1_4_4_issue
python $R/mjx_vs_c.py open_bottle > $R/mjx_vs_c_open_bottle.txt
