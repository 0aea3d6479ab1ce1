#!/usr/bin/env bash
# The GPU benchmarks, as run through the device tool (see ../shared/docs/DEVICE.md).
# Usage on the device machine, from the repository root, with .whl carried:
#   bash benchmarks/device_session.sh PHASE      (PHASE: cem_bottle | tasks | final | sweep)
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
  final)
    # (A) compiles side by side + M1 training (untimed); (B) timed CEM rows one at a time;
    # (C) the one-GPU sweep. One tarball back.
    R=${RES:-/tmp/res}; mkdir -p $R
    pack() { tar czf "$OUT/results.tgz" -C "$R" --exclude='m1/regression' --exclude='m1/segmentation' . ; }
    export SCREWJAX_CACHE=/tmp/jaxcache
    TASKS="open_bottle close_laptop insert_roll close_zipper stir cut"
    pops() { case $1 in open_bottle|close_laptop) echo 64 512 4096;; *) echo 512 4096;; esac; }
    log "A: compiles + M1"
    for t in $TASKS; do for P in $(pops $t); do
      XLA_PYTHON_CLIENT_PREALLOCATE=false timeout 240 python3 benchmarks/bench_cem.py --tasks $t \
        --populations $P --compile-only --out $R/c.json > $R/compile_${t}_$P.log 2>&1 &
    done; done
    (export XLA_PYTHON_CLIENT_PREALLOCATE=false; timeout 200 python3 scripts/train.py --task open_bottle \
       --steps 2000 --seed 0 --no-progress --out $R/m1 > $R/train.log 2>&1; timeout 80 python3 scripts/evaluate.py \
       --checkpoint $R/m1 --task open_bottle --poses 10 --seed 1 --out $R/m1/eval.json > $R/eval.log 2>&1) &
    wait; grep -h mjx_compile_s $R/compile_*.log; tail -3 $R/train.log $R/eval.log; pack
    log "B: timed"
    for t in $TASKS; do
      timeout 75 python3 benchmarks/bench_cem.py --tasks $t --populations $(pops $t | tr ' ' ,) \
        --out $R/bench_cem_$t.json
      pack
    done
    log "C: sweep"
    timeout 110 python3 scripts/sweep.py --tasks open_bottle --noise-levels 1 3 5 --seeds 0 1 2 \
      --populations 512 --epochs 5 --backend mjx --no-progress --out $R/sweep > $R/sweep.log 2>&1
    tail -15 $R/sweep.log; pack
    ;;
  sweep)
    log sweep open_bottle on one GPU
    timeout 300 python3 scripts/sweep.py --tasks open_bottle --noise-levels 1 3 5 --seeds 0 1 2 \
      --populations 512 --epochs 5 --backend mjx --no-progress --out "$OUT/sweep"
    ;;
esac
log done
