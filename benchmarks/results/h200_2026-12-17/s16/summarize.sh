# Paper-size M1 with 8-turn TTA on open_bottle's seven bottles, scratch vs primitives-pretrained,
# seeds 0-5: seeds 0-3 / 0-1 on one H100 (s12a, ../../h100_2026-12-17/s12a), the rest on one H200
# (s16, here). From the repository root: bash benchmarks/results/h200_2026-12-17/s16/summarize.sh
S=benchmarks/results/h100_2026-12-17/s12a H=benchmarks/results/h200_2026-12-17/s16
python benchmarks/tta_table.py $S/scratch $H/scratch
python benchmarks/tta_table.py $S/pre $H/pre
python benchmarks/tta_table.py $S/scratch $H/scratch --paired $S/pre $H/pre
