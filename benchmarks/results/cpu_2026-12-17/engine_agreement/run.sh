# Session 19, the project's 2-core CPU (jaxlib 0.10.2; MJX batches chunked by engines.cpu_chunk):
python benchmarks/engine_agreement.py --tasks all --precisions default \
  --out benchmarks/results/cpu_2026-12-17/engine_agreement/engine_agreement.json
