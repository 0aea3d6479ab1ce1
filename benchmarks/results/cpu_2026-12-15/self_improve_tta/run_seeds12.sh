cd /work/main
for seed in 1 2; do for task in open_bottle insert_roll; do for t in 1 8; do
  python scripts/self_improve.py --task $task --seed $seed --tta $t --out /tmp/si7/${task}_s${seed}_tta$t > /tmp/si7/${task}_s${seed}_tta$t.log 2>&1
done; done; done
echo ALLDONE
