# What ran second (session 11): this folder's run.sh with seeds 4-7 (same output folder).
D=benchmarks/results/cpu_2026-12-15/clean_label_pretraining
sed 's/for s in 0 1 2 3; do/for s in 4 5 6 7; do/' $D/run.sh > /tmp/clean/run2.sh
bash /tmp/clean/run2.sh > /tmp/clean/run2.log 2>&1
