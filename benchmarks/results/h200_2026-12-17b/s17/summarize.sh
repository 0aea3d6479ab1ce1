# Paper-size M1 with 8-turn TTA on open_bottle's seven bottles, scratch vs primitives-pretrained,
# seeds 0-21: seeds 0-3 / 0-1 on one H100 (s12a, ../../h100_2026-12-17/s12a), 4-5 / 2-5 on one
# H200 (s16, ../../h200_2026-12-17/s16), seeds 6-21 of both arms on another H200 session (here:
# s17, then s19 three times with SEEDS unset, "14 15 16 17" and "18 19 20 21"; one pretraining,
# s17's). From the repository root: bash benchmarks/results/h200_2026-12-17b/s17/summarize.sh
S=benchmarks/results/h100_2026-12-17/s12a H=benchmarks/results/h200_2026-12-17/s16 N=benchmarks/results/h200_2026-12-17b/s17
echo "## seeds 6-21 (this session)"
python benchmarks/tta_table.py $N/scratch --paired $N/pre
echo "## seeds 0-21"
python benchmarks/tta_table.py $S/scratch $H/scratch $N/scratch
python benchmarks/tta_table.py $S/pre $H/pre $N/pre
python benchmarks/tta_table.py $S/scratch $H/scratch $N/scratch --paired $S/pre $H/pre $N/pre
