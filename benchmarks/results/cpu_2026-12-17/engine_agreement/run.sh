# Session 19, the project's 2-core CPU (jaxlib 0.10.2; MJX batches chunked by engines.cpu_chunk):
python benchmarks/engine_agreement.py --tasks all --precisions default \
  --out benchmarks/results/cpu_2026-12-17/engine_agreement/engine_agreement.json
# (engine_agreement.json's close_laptop row is from the scene's caps 4,8, as the task had then.)

# Session 20, the same CPU: close_laptop with its own caps since session 20 (6,12), and two
# what-ifs of the caps (--solver) for both engines:
python benchmarks/engine_agreement.py --tasks close_laptop --precisions default \
  --out benchmarks/results/cpu_2026-12-17/engine_agreement/close_laptop_caps_6_12.json
python benchmarks/engine_agreement.py --tasks close_laptop --precisions default --solver 6,8 \
  --out benchmarks/results/cpu_2026-12-17/engine_agreement/close_laptop_what_if_6_8.json
python benchmarks/engine_agreement.py --tasks close_laptop --precisions default --solver 10,20 \
  --out benchmarks/results/cpu_2026-12-17/engine_agreement/close_laptop_what_if_10_20.json
# the grasp wrench of three candidates at each pair of caps (laptop_solver.txt):
for c in 4,8 4,20 6,8 10,8 6,12 6,16 10,20 50,50; do
  python benchmarks/results/cpu_2026-12-17/engine_agreement/laptop_solver.py $c
done

# Session 21, the same CPU: insert_roll alone (so at another pose than in the all-task run, whose
# random stream the earlier tasks advance), with its own caps 4,8 and two what-ifs:
python benchmarks/engine_agreement.py --tasks insert_roll --precisions default \
  --out benchmarks/results/cpu_2026-12-17/engine_agreement/insert_roll_alone.json
for c in 6,12 10,20; do
  python benchmarks/engine_agreement.py --tasks insert_roll --precisions default --solver $c \
    --out benchmarks/results/cpu_2026-12-17/engine_agreement/insert_roll_what_if_${c/,/_}.json
done
