# What ran (session 10): the mid8 folder's run.sh with seeds 8-11 and /tmp/mid10 as the output folder
# (the primitives checkpoint is the one that script names, /tmp/mid8/pre_prim).
mkdir -p /tmp/mid10
sed -e 's/for s in 4 5 6 7/for s in 8 9 10 11/' -e 's#/tmp/mid9#/tmp/mid10#g' \
  benchmarks/results/cpu_2026-12-15/tta_pretraining_mid8/run.sh > /tmp/mid10/run.sh
bash /tmp/mid10/run.sh > /tmp/mid10/run.log 2>&1
