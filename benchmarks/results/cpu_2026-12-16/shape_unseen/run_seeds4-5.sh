# What ran second (session 12): this folder's run.sh with seeds 4-5 and without the pretraining
# (same output folder, same primitives checkpoint).
D=benchmarks/results/cpu_2026-12-16/shape_unseen
sed -e 's/^for s in 0 1 2 3; do/for s in 4 5; do/' -e '/^python scripts\/train.py --pretrain /,+1d' $D/run.sh > /tmp/shape/run45.sh
bash /tmp/shape/run45.sh > /tmp/shape/run45.log 2>&1
