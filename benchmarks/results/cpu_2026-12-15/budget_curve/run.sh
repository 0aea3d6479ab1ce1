cd /work/main
for PE in "10 3" "20 5" "50 10"; do
  set -- $PE
  for seed in 7 11 23; do
    python scripts/finetune.py --task all --trials 10 --seed $seed --population $1 --epochs 5 --elites $2 --init demo --demo-noise-level 3 --backend c --no-plot --out /tmp/budget/P$1_s$seed > /tmp/budget/P$1_s$seed.log 2>&1
    grep "^all" /tmp/budget/P$1_s$seed.log | head -1 | sed "s/^/P$1 seed $seed /"
  done
done
echo ALLDONE
python scripts/finetune.py --task all --trials 3 --population 10 --epochs 5 --elites 3 --init demo --demo-noise-level 3 --backend c --no-plot --out /tmp/budget/issue_P10
python scripts/finetune.py --task all --trials 3 --population 20 --epochs 5 --elites 5 --init demo --demo-noise-level 3 --backend c --no-plot --out /tmp/budget/issue_P20
