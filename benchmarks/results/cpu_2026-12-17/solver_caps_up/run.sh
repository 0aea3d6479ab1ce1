# Session 21 (2-core CPU, MuJoCo C): are the success regions the physics' or the Newton solver's
# caps'? success_region.py's grid (seed 0, every task) with each task's own caps (4,8; the laptop
# 6,12), and with both raised for every task to 10,20 and 50,50 (converged at every step).
cd /work/main
R=benchmarks/results/cpu_2026-12-17/solver_caps_up
mkdir -p $R/success_region_none $R/success_region_10_20 $R/success_region_50_50
python benchmarks/success_region.py --tasks all --out $R/success_region_none > $R/success_region_none/run.log
for s in 10,20 50,50; do
  python benchmarks/success_region.py --tasks all --solver $s --out $R/success_region_${s/,/_} > $R/success_region_${s/,/_}/run.log
done
python benchmarks/results/cpu_2026-12-17/solver_caps/compare.py $R > $R/summary.txt
