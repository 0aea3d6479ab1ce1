#!/usr/bin/env bash
# The GPU benchmarks, as run through the device tool (see ../shared/docs/DEVICE.md).
# Usage on the device machine, from the repository root, with .whl carried:
#   bash benchmarks/device_session.sh PHASE      (PHASE: cem_bottle | tasks | sweep)
# Results go to $OUT (or runs/device when OUT is unset). Each step has its own time limit
# so that a slow compile costs one step, not the whole call; bench_cem writes its JSON after
# every row.
set -u
OUT=${OUT:-runs/device}
mkdir -p "$OUT"
python3 -m pip install -q --no-index --no-deps --no-compile --no-cache-dir --upgrade \
  --target .site .whl/*.whl || exit 1
export PYTHONPATH=$PWD/.site:$PWD PYTHONUNBUFFERED=1 TF_CPP_MIN_LOG_LEVEL=2
nvidia-smi --query-gpu=name,memory.total,driver_version --format=csv
nproc
python3 -c "import jax, mujoco; print(jax.__version__, mujoco.__version__, jax.devices())"
log() { echo "== $(date +%T) $*"; }
case "${1:-cem_bottle}" in
  cem_bottle)
    log bench_cem open_bottle
    timeout 330 python3 benchmarks/bench_cem.py --tasks open_bottle --populations 64,512,4096 \
      --out "$OUT/bench_cem_bottle.json"
    log bench_pointnet
    timeout 150 python3 benchmarks/bench_pointnet.py --out "$OUT/bench_pointnet.json"
    log bench_cem close_laptop
    timeout 90 python3 benchmarks/bench_cem.py --tasks close_laptop --populations 512 \
      --out "$OUT/bench_cem_laptop.json"
    ;;
  tasks)
    for t in insert_roll close_zipper stir cut close_laptop; do
      log bench_cem $t
      timeout 110 python3 benchmarks/bench_cem.py --tasks $t --populations 512 \
        --out "$OUT/bench_cem_$t.json"
    done
    ;;
  sweep)
    log sweep open_bottle on one GPU
    timeout 300 python3 scripts/sweep.py --tasks open_bottle --noise-levels 1 3 5 --seeds 0 1 2 \
      --populations 512 --epochs 5 --backend mjx --no-progress --out "$OUT/sweep"
    ;;
esac
log done
