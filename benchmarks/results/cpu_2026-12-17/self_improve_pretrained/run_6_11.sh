# Session 17 (2-core CPU): run.sh's loops for seeds 6-11 (same commands, same classifier
# /tmp/sip/pre_prim/classification), so that Table II at the CPU size has twelve paired seeds.
cd /work/main
O=/tmp/sip
for seed in 6 7 8 9 10 11; do for task in open_bottle insert_roll; do for arm in scratch prim; do
  P=""; [ $arm = prim ] && P="--pretrained $O/pre_prim/classification"
  python scripts/self_improve.py --task $task --seed $seed $P --out $O/${task}_s${seed}_$arm > $O/${task}_s${seed}_$arm.log 2>&1
  date
done; done; done
echo ALLDONE
