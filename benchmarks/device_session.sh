#!/usr/bin/env bash
# The GPU benchmarks, as run through the device tool (see ../shared/docs/DEVICE.md).
# Usage on the device machine, from the repository root, with .whl carried:
#   bash benchmarks/device_session.sh PHASE      (PHASE: cem_bottle | tasks | final | sweep | s3a | s3b | s3c | s3d | s4a | s5 | s6b | s6c | s7 | s7m | s7n | s7b | s9a | s9b | s9c | s9d | s10 | s12a | s12n | s12b | s14 | s16 | s17 | s18 | s18r | s19 | s20 | s21 | s21s | s21t | s21b | s23 | s23t | s24m | s32a | s32b | s36a | s36b | s36c | s37a | s37b | s37c | s37d | s38a | s38b | s38c | s39a | s43a | s44a | s46a | s46b | s47w | s47g | s48m | s49r | s51e)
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
# the task suite's names, from tasks.TASKS (one list, not a copy per phase)
all_tasks() { python3 -c "from tasks import TASKS; print(*TASKS)"; }
# One tarball of the phase's result folder $R back (the device tool returns at most 8 files);
# checkpoints stay behind.
# Written to a temporary name and renamed, so a call stopped at its time limit mid-pack still
# returns the previous complete tarball.
pack() { tar czf "$OUT/.results.tmp" -C "${R:?}" --exclude=regression --exclude=segmentation \
  --exclude=classification . && mv "$OUT/.results.tmp" "$OUT/results.tgz"; }
# Session-4 building blocks (R is the phase's result folder):
# the one-GPU sweep grid of one task (levels 1-5 x seeds 0-2, P = 512, 5 epochs): TASK LIMIT_S
sweep_task() { timeout $2 python3 scripts/sweep.py --tasks $1 --noise-levels 1 2 3 4 5 --seeds 0 1 2 \
  --populations 512 --epochs 5 --backend mjx --no-progress --no-plot --out $R/sweep > $R/sweep_$1.log 2>&1; }
# fill the compilation cache for one timed CEM row: TASK POPULATION LIMIT_S [TAG bench_cem.py flags]
# (TAG names the files of a row with other flags: c_TASK_POPULATION_TAG.json)
compile_row() { local t=$1 n=$2 lim=$3 tag=${4:+_$4}; shift $(( $# > 3 ? 4 : 3 ))
  timeout $lim python3 benchmarks/bench_cem.py --tasks $t --populations $n --compile-only "$@" \
    --out $R/c_${t}_${n}${tag}.json > $R/compile_${t}_${n}${tag}.log 2>&1; }
# paper-size M1 on open_bottle and its evaluation: NAME TRAIN_LIMIT_S EVAL_LIMIT_S [train.py flags]
# (The log gets the clock time before each step: train.py --no-progress logs its steps' times.
# Since session 12 the evaluation covers open_bottle's seven bottles; the eval limits of the
# phases before s12a were set for four.)
train_eval() { local n=$1 tl=$2 el=$3; shift 3
  echo "== $(date +%T) train $n" > $R/$n.log
  timeout $tl python3 scripts/train.py --task open_bottle --steps 2000 --no-progress "$@" --out $R/$n >> $R/$n.log 2>&1
  echo "== $(date +%T) evaluate $n" >> $R/$n.log
  timeout $el python3 scripts/evaluate.py --task open_bottle --poses 10 --seed 1 --checkpoint $R/$n --label $n \
    ${EVAL_FLAGS:-} --out $R/$n/eval.json >> $R/$n.log 2>&1; }
# One paper-size M1 net of an arm (scratch, or pre from $R/pre's classifier):
# ARM SEED TRAIN_LIMIT_S EVAL_LIMIT_S
m1_net() { local arm=$1 s=$2 tl=$3 el=$4
  if [ "$arm" = pre ]; then
    train_eval pre_$s $tl $el --seed $s --nets regression --save-every 2000 --pretrained $R/pre/classification
  else train_eval scratch_$s $tl $el --seed $s --nets regression --save-every 2000; fi; }
pretrain() { echo "== $(date +%T) pretrain" > $R/pre.log
  timeout $1 python3 scripts/train.py --pretrain --steps 4000 --no-progress --out $R/pre >> $R/pre.log 2>&1; }
# the result folder and compilation cache of a pending phase
phase_dirs() { R=runs/dev; mkdir -p $R; export SCREWJAX_CACHE=$PWD/runs/jaxcache; }
# the same for a phase whose jobs share the card (XLA allocates as it goes, not 75 % up front)
gpu_phase() { phase_dirs; export XLA_PYTHON_CLIENT_PREALLOCATE=false; }
# s47w's MJX rows (no C): each task named at POPS (default 32768) candidates under each MJX backend
# of BACKENDS in turn, EPOCHS (default 3) timed after its compile, LIM seconds a row: BACKENDS TASK...
mjx_rows() { local bs=$1 t n b f; shift
  for t in "$@"; do for n in ${POPS:-32768}; do for b in $bs; do log "$t $n $b"
    f=$([ $b = mjx-warp ] && echo warp || echo jax)_${t}_$n  # session 47's names for Warp's files
    timed ${LIM:-150} --tasks $t --populations $n --c-populations none --epochs ${EPOCHS:-3} --mjx-backend $b \
      --out $R/bench_$f.json > $R/$f.log 2>&1
    grep -h '^{"task"' $R/$f.log | cut -c1-420; grep -h -m3 "rror\|overflow" $R/$f.log; done; done; done; }
# the same for a phase with MuJoCo Warp from $WARP_SITE (benchmarks/warp_pieces.sh); XLA takes
# MEMFRAC (default half) of the card and leaves the rest to Warp's own allocations
warp_phase() { phase_dirs; export PYTHONPATH=${WARP_SITE:?}:$PYTHONPATH XLA_PYTHON_CLIENT_MEM_FRACTION=${MEMFRAC:-0.5}; }
# Session 7 building blocks: paper-size M1 scratch seeds 0-3 in the background (TRAIN_LIMIT_S
# EVAL_LIMIT_S), Table II on open_bottle at paper size with 8-turn TTA in the background
# (LIMIT_S), and a packer every 30 s so that a call stopped at its limit returns what finished.
m1_scratch_seeds() { for s in 0 1 2 3; do m1_net scratch $s $1 $2 & done; }
table2_tta() { timeout $1 python3 scripts/self_improve.py --task open_bottle --seed 0 --steps 2000 --lr-halve-every 500 \
  --steps-per-call 200 --width-scale 1 --points 2048 --backend c --tta 8 --out $R/self_improve_tta8 \
  > $R/self_improve_tta8.log 2>&1 & }
start_packer() { (while sleep 30; do pack; done) & packer=$!; }
# Session 9: paper-size M1 regression nets, scratch and primitives-pretrained, seeds 0-3, in the
# background (the caller waits): SCRATCH_TRAIN_S SCRATCH_EVAL_S PRETRAIN_S PRE_TRAIN_S PRE_EVAL_S
m1_arms() { for s in 0 1 2 3; do m1_net scratch $s $1 $2 & done
  pretrain $3
  for s in 0 1 2 3; do m1_net pre $s $4 $5 & done; }
# one timed bench_cem call alone on the GPU, then pack: LIMIT_S bench_cem.py-args...
timed() { local lim=$1; shift; timeout $lim python3 benchmarks/bench_cem.py "$@"; pack; }
# The CEM rows of docs/benchmarks.md never measured (TASK POPULATION).
# (close_zipper 64 was measured by s10 in session 11.)
UNMEASURED_ROWS=("insert_roll 64" "insert_roll 4096" "stir 64")
# each of those rows compiled, then timed alone, a tarball after each: COMPILE_S TIMED_S [POPULATION]
# (with POPULATION, only the rows of that population)
measure_rows() { local cl=$1 tl=$2 only=${3:-} r
  for r in "${UNMEASURED_ROWS[@]}"; do set -- $r; [ -z "$only" ] || [ "$2" = "$only" ] || continue
    compile_row $1 $2 $cl; timed $tl --tasks $1 --populations $2 --out $R/bench_cem_$1_$2.json; done; }
# the unmeasured rows of one population compiled in the background (the caller waits), or timed
# one after the other, a tarball after each: POPULATION LIMIT_S
compile_rows() { local only=$1 cl=$2 r; for r in "${UNMEASURED_ROWS[@]}"; do set -- $r
  [ "$2" = "$only" ] && compile_row $1 $2 $cl & done; }
time_rows() { local only=$1 tl=$2 r; for r in "${UNMEASURED_ROWS[@]}"; do set -- $r
  [ "$2" = "$only" ] && timed $tl --tasks $1 --populations $2 --out $R/bench_cem_$1_$2.json; done; }
# Session 17: open_bottle at 16384 candidates with the Newton solver caps 4,4 (a what-if, both
# engines: the lowest caps that keep every task's true action in success_region.py on the CPU),
# compiled (first argument --compile-only) or timed against C (""): FLAG LIMIT_S
solver_row() { if [ -n "$1" ]; then timeout $2 python3 benchmarks/bench_cem.py --tasks open_bottle --populations 16384 \
    --solver 4,4 --compile-only --out $R/c_big_4_4.json > $R/big_4_4.log 2>&1
  else timed $2 --tasks open_bottle --populations 16384 --solver 4,4 --out $R/bench_cem_big_4_4.json; fi; }
# stop the packer, print each log's clock lines and training steps, pack
m1_report() { kill $packer; grep -h -E "^==|step (500|2000)/" $R/*.log; pack; }
# Session 19 building blocks. One row timed alone against the median of five C batches of
# 16384: TASK POPULATION LIMIT_S [bench_cem.py flags]
timed_c5() { local t=$1 n=$2 lim=$3; shift 3
  timed $lim --tasks $t --populations $n --c-populations 16384 --c-repeats 5 "$@" --out $R/bench_cem_${t}_${n}_c5.json; }
# bench_cem.py run from another checkout (the code before a change, with this tree's wheels):
# DIR LIMIT_S LOG (- for this output) bench_cem.py flags
tree_bench() { local dir=$1 lim=$2 logf=$3 site=$PWD/.site; shift 3
  [ "$logf" = - ] && logf=/dev/stdout
  (cd $dir && PYTHONPATH=$site:$dir timeout $lim python3 benchmarks/bench_cem.py "$@" > $logf 2>&1); }
# One row timed alone, MJX only (no C batches): TASK POPULATION LIMIT_S [TAG bench_cem.py flags]
timed_mjx() { local t=$1 n=$2 lim=$3 tag=${4:+_$4}; shift $(( $# > 3 ? 4 : 3 ))
  timed $lim --tasks $t --populations $n --c-populations none "$@" --out $R/bench_cem_${t}_${n}${tag}.json; }
# engine_agreement.py (default and highest precision) for each task, in the background: LIMIT_S TASK...
agree() { local lim=$1 t; shift
  for t in "$@"; do timeout $lim python3 benchmarks/engine_agreement.py --tasks $t --out $R/agree_$t.json \
    > $R/agree_$t.log 2>&1 & done; }
# what the agreement runs and any compiles said, then a tarball
agree_report() { grep -h "MJX\|candidates\|against" $R/agree_*.log; grep -hs mjx_compile_s $R/compile_*.log; pack; }
# open_bottle 16384 at highest precision: compile (LIMIT_S), or time it alone without C (timed: LIMIT_S)
compile_highest() { timeout $1 python3 benchmarks/bench_cem.py --tasks open_bottle --populations 16384 --compile-only \
  --matmul-precision highest --out $R/c_highest.json > $R/compile_highest.log 2>&1; }
timed_highest() { timed_mjx open_bottle 16384 $1 highest --matmul-precision highest; }
# Session 23: open_bottle 16384 with XLA's Triton GEMM emitter (MuJoCo's MJX tutorial recommends
# it; the flag goes into the JSON's device.xla_flags): compile it (LIMIT_S), or time it alone, MJX
# only, compiling first if the cache has not got it (timed: LIMIT_S)
TRITON="--xla_gpu_triton_gemm_any=True"
compile_triton() { XLA_FLAGS="${XLA_FLAGS:-} $TRITON" timeout $1 python3 benchmarks/bench_cem.py --tasks open_bottle \
  --populations 16384 --compile-only --out $R/c_triton.json > $R/compile_triton.log 2>&1; }
timed_triton() { XLA_FLAGS="${XLA_FLAGS:-} $TRITON" timed_mjx open_bottle 16384 $1 triton; }
# Session 36/37: every task at one population, compiled side by side, then each timed alone
# against C (median of three batches), a tarball after each row: POPULATION COMPILE_S TIMED_S
every_task_at() { local n=$1 t T6; T6=$(all_tasks)
  log "compiles"; for t in $T6; do compile_row $t $n $2 & done; wait
  grep -hs mjx_compile_s $R/compile_*_$n.log | cut -c1-160
  for t in $T6; do log "$t $n"; timed $3 --tasks $t --populations $n --out $R/bench_cem_${t}_$n.json; done; }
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
    export SCREWJAX_CACHE=/tmp/jaxcache
    TASKS=$(all_tasks)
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
  s3a)
    # Session 3, call 1 (about 6 min): the one-GPU sweep (all tasks x levels 1-5 x seeds 0-2,
    # P=512), one process per task side by side (untimed: cells report results, not speed);
    # beside them the paper-size pretraining comparison (scratch vs pretrained encoder, 2
    # seeds, plus the geometric loss) in two chains, and Table II (self_improve) on
    # open_bottle at the paper's network size. Cells left unfinished resume in a later call;
    # the sweep table is made from the cells that came back (sweep.py --summarize-only).
    R=runs/dev; mkdir -p $R
    export SCREWJAX_CACHE=$PWD/runs/jaxcache XLA_PYTHON_CLIENT_PREALLOCATE=false
    SW="--noise-levels 1 2 3 4 5 --seeds 0 1 2 --populations 512 --epochs 5 --backend mjx --no-progress"
    T="timeout 110 python3 scripts/train.py --task open_bottle --steps 2000 --no-progress"
    E="timeout 70 python3 scripts/evaluate.py --task open_bottle --poses 10 --seed 1"
    log "sweeps + pretraining + self_improve, side by side"
    for t in $(all_tasks); do
      timeout 330 python3 scripts/sweep.py --tasks $t $SW --no-plot --out $R/sweep > $R/sweep_$t.log 2>&1 &
    done
    (timeout 100 python3 scripts/train.py --pretrain --steps 4000 --no-progress --out $R/pre > $R/pre.log 2>&1
     for s in 0 1; do
       $T --seed $s --pretrained $R/pre/classification --out $R/pre_$s > $R/pre_$s.log 2>&1
       $E --checkpoint $R/pre_$s --label pre_$s --out $R/pre_$s/eval.json >> $R/pre_$s.log 2>&1
     done) &
    (for v in "scratch_0 --seed 0" "scratch_1 --seed 1" "geo_0 --seed 0 --loss geometric"; do
       set -- $v; n=$1; shift
       $T "$@" --out $R/$n > $R/$n.log 2>&1
       $E --checkpoint $R/$n --label $n --out $R/$n/eval.json >> $R/$n.log 2>&1
     done) &
    timeout 340 python3 scripts/self_improve.py --task open_bottle --seed 0 --steps 2000 --lr-halve-every 500 \
      --steps-per-call 200 --width-scale 1 --points 2048 --backend c --out $R/self_improve_open_bottle \
      > $R/self_improve_open_bottle.log 2>&1 &
    wait; tail -n 3 $R/*.log; ls $R/sweep/cells | wc -l; pack
    ;;
  s3b)
    # Session 3, call 2: (A) compile-only runs side by side + Table II (self_improve) at the
    # paper's network size for insert_roll (untimed); (B) timed CEM rows one at a time
    # (nothing else on the GPU): cut and the populations 256/1024 not measured before, and
    # open_bottle 4096 again next to them.
    R=runs/dev; mkdir -p $R
    export SCREWJAX_CACHE=$PWD/runs/jaxcache
    log "A: compiles + self_improve"
    for tp in "cut 64" "cut 512" "cut 4096" "open_bottle 256" "open_bottle 1024" "open_bottle 4096"; do
      set -- $tp
      XLA_PYTHON_CLIENT_PREALLOCATE=false timeout 170 python3 benchmarks/bench_cem.py --tasks $1 \
        --populations $2 --compile-only --out $R/c_$1_$2.json > $R/compile_$1_$2.log 2>&1 &
    done
    XLA_PYTHON_CLIENT_PREALLOCATE=false timeout 200 python3 scripts/sweep.py --tasks close_laptop \
      --noise-levels 1 2 3 4 5 --seeds 0 1 2 --populations 512 --epochs 5 --backend mjx --no-progress \
      --no-plot --out $R/sweep > $R/sweep_close_laptop.log 2>&1 &
    for t in insert_roll; do
      XLA_PYTHON_CLIENT_PREALLOCATE=false timeout 220 python3 scripts/self_improve.py --task $t --seed 0 \
        --steps 2000 --lr-halve-every 500 --steps-per-call 200 --width-scale 1 --points 2048 --backend c --out $R/self_improve_$t > $R/self_improve_$t.log 2>&1 &
    done
    wait; grep -h mjx_compile_s $R/compile_*.log; tail -n 14 $R/self_improve_*.log; pack
    log "B: timed"
    timeout 90 python3 benchmarks/bench_cem.py --tasks cut --populations 64,512,4096 --out $R/bench_cem_cut.json
    pack
    timeout 90 python3 benchmarks/bench_cem.py --tasks open_bottle --populations 256,1024,4096 \
      --out $R/bench_cem_bottle_mid.json
    pack
    ;;
  s3c)
    # Session 3, the short call that was left (~5 min): the close_laptop sweep cells the
    # first call lost to the TF32 bug, Table II at paper size on insert_roll, compiles for
    # cut; then the cut CEM rows timed alone (MJX vs mujoco.rollout on this machine's cores).
    R=runs/dev; mkdir -p $R
    export SCREWJAX_CACHE=$PWD/runs/jaxcache
    log "A: laptop cells + insert_roll Table II + cut compiles"
    XLA_PYTHON_CLIENT_PREALLOCATE=false timeout 170 python3 scripts/sweep.py --tasks close_laptop \
      --noise-levels 1 2 3 4 5 --seeds 0 1 2 --populations 512 --epochs 5 --backend mjx --no-progress \
      --no-plot --out $R/sweep > $R/sweep_close_laptop.log 2>&1 &
    XLA_PYTHON_CLIENT_PREALLOCATE=false timeout 170 python3 scripts/self_improve.py --task insert_roll --seed 0 \
      --steps 2000 --lr-halve-every 500 --steps-per-call 200 --width-scale 1 --points 2048 --backend c \
      --out $R/self_improve_insert_roll > $R/self_improve_insert_roll.log 2>&1 &
    for P in 512 4096; do
      XLA_PYTHON_CLIENT_PREALLOCATE=false timeout 150 python3 benchmarks/bench_cem.py --tasks cut \
        --populations $P --compile-only --out $R/c_cut_$P.json > $R/compile_cut_$P.log 2>&1 &
    done
    wait; tail -n 4 $R/sweep_*.log; tail -n 6 $R/self_improve_insert_roll.log; pack
    log "B: cut timed"
    timeout 80 python3 benchmarks/bench_cem.py --tasks cut --populations 512,4096 --out $R/bench_cem_cut.json
    pack
    ;;
  s3d)
    # Session 3, last minutes: only the close_laptop sweep cells (after the TF32 fix).
    phase_dirs
    sweep_task close_laptop 140
    tail -n 20 $R/sweep_close_laptop.log; pack
    ;;
  s4a)
    # Session 4, one call (~9 min): (A) side by side, untimed: the close_laptop sweep cells
    # (after the TF32 fix), cut and stir again (one-way revolute3d circle), Table II at paper
    # size on insert_roll, two more seeds each of scratch vs pretrained PointNet at paper
    # size, and compiles for the timed rows; (B) timed CEM rows one at a time, in order of
    # need: cut (never measured), open_bottle at 8192 / 16384 next to 4096 (does MJX's lead
    # over 16-core C keep growing?), close_laptop and close_zipper at 16384 (session 5).
    phase_dirs
    log "A: sweep cells + insert_roll Table II + pretraining seeds + compiles"
    (export XLA_PYTHON_CLIENT_PREALLOCATE=false
     for t in close_laptop cut stir; do sweep_task $t 240 & done
     timeout 240 python3 scripts/self_improve.py --task insert_roll --seed 0 --steps 2000 --lr-halve-every 500 \
       --steps-per-call 200 --width-scale 1 --points 2048 --backend c --out $R/self_improve_insert_roll \
       > $R/self_improve_insert_roll.log 2>&1 &
     for P in 64 512 4096; do compile_row cut $P 220 & done
     for P in 4096 8192 16384; do compile_row open_bottle $P 220 & done
     for t in close_laptop close_zipper; do compile_row $t 16384 220 & done
     for s in 2 3; do train_eval scratch_$s 110 70 --seed $s & done
     pretrain 100
     for s in 2 3; do train_eval pre_$s 110 70 --seed $s --pretrained $R/pre/classification & done
     wait)
    grep -h mjx_compile_s $R/compile_*.log; tail -n 4 $R/sweep_*.log; tail -n 6 $R/self_improve_insert_roll.log
    tail -n 5 $R/scratch_*.log $R/pre_*.log; ls $R/sweep/cells | wc -l; pack
    log "B: timed"
    timed 80 --tasks cut --populations 64,512,4096 --out $R/bench_cem_cut.json
    timed 110 --tasks open_bottle --populations 4096,8192,16384 \
      --c-populations 4096,8192 --out $R/bench_cem_bottle_big.json
    timed 100 --tasks close_laptop,close_zipper --populations 16384 \
      --c-populations 4096 --out $R/bench_cem_big.json
    ;;
  s5)
    # Session 5, the one short call the budget allows (~5.5 min): (A) side by side the
    # close_laptop sweep cells (issue #8), compiles for the timed rows, one more paper-size
    # M1 seed; (B) timed alone: cut (never measured) and open_bottle at 16384 next to C at 4096.
    phase_dirs
    log "A: laptop cells + compiles + scratch seed 2"
    (export XLA_PYTHON_CLIENT_PREALLOCATE=false
     sweep_task close_laptop 170 &
     for P in 512 4096; do compile_row cut $P 150 & done
     for P in 4096 16384; do compile_row open_bottle $P 150 & done
     train_eval scratch_2 100 60 --seed 2 &
     wait)
    tail -n 6 $R/sweep_close_laptop.log; grep -h mjx_compile_s $R/compile_*.log; tail -n 5 $R/scratch_2.log
    ls $R/sweep/cells | wc -l; pack
    log "B: timed"
    timed 60 --tasks cut --populations 512,4096 --out $R/bench_cem_cut.json
    timed 70 --tasks open_bottle --populations 4096,16384 --c-populations 4096 \
      --out $R/bench_cem_bottle_big.json
    ;;
  s6b)
    # Session 6, second call on the still-warm machine after s4a (its two M1 scratch seeds had
    # hit their 110 s limit beside 20 other jobs): the scratch seeds alone, then open_bottle at
    # 16384 (MJX only; s4a's 110 s row limit stopped before it). (The call as run passed
    # --c-populations 0, which then wrote an empty C row; bench_cem.py now rejects 0.)
    phase_dirs; R=runs/dev2; mkdir -p $R
    (export XLA_PYTHON_CLIENT_PREALLOCATE=false
     for s in 2 3; do train_eval scratch_$s 200 80 --seed $s & done
     wait)
    tail -n 6 $R/scratch_*.log; pack
    timed 90 --tasks open_bottle --populations 16384 --c-populations none --out $R/bench_cem_bottle_16k.json
    ;;
  s6c)
    # Session 6, third call: cut at 4096 (s4a's 80 s row limit stopped before it) and the cut
    # sweep cells s4a left (it ran 11 of 15).
    phase_dirs
    timed 55 --tasks cut --populations 4096 --out $R/bench_cem_cut4096.json
    sweep_task cut 85; tail -n 8 $R/sweep_cut.log; ls $R/sweep/cells | wc -l; pack
    ;;
  s7)
    # Prepared in session 7 (~6 min; no machine could be started that session), side by
    # side: paper-size M1 scratch seeds 0-3 again (their checkpoints were not kept) and Table
    # II on open_bottle, both with 8-turn test-time augmentation (eval.json keeps the plain
    # errors as no_tta); the task-suite pretraining (train.py --pretrain-data tasks:
    # depth-camera views of every task's objects but open_bottle's unseen instances) and M1
    # seeds 0-3 from it.
    phase_dirs
    export EVAL_FLAGS="--tta 8"
    log "A: M1 seeds, Table II, task-suite pretraining"
    (export XLA_PYTHON_CLIENT_PREALLOCATE=false
     m1_scratch_seeds 150 60; table2_tta 300
     timeout 180 python3 scripts/train.py --pretrain --pretrain-data tasks --steps 4000 --no-progress \
       --out $R/pre_tasks > $R/pre_tasks.log 2>&1
     for s in 0 1 2 3; do train_eval tasks_$s 110 45 --seed $s --nets regression --save-every 2000 \
       --pretrained $R/pre_tasks/classification & done
     wait)
    tail -n 4 $R/pre_tasks.log; tail -n 6 $R/scratch_*.log $R/tasks_*.log; tail -n 8 $R/self_improve_tta8.log; pack
    ;;
  s7m)
    # s7 without the pretraining arm (~4 min), for when less device time is left.
    phase_dirs
    export EVAL_FLAGS="--tta 8"; start_packer
    (export XLA_PYTHON_CLIENT_PREALLOCATE=false; m1_scratch_seeds 130 50; table2_tta 210; wait)
    kill $packer; tail -n 6 $R/scratch_*.log; tail -n 8 $R/self_improve_tta8.log; pack
    ;;
  s7n)
    # The smallest: paper-size M1 scratch seeds 0-3 with TTA (~3 min).
    phase_dirs
    export EVAL_FLAGS="--tta 8"; start_packer
    (export XLA_PYTHON_CLIENT_PREALLOCATE=false; m1_scratch_seeds 110 40; wait)
    kill $packer; tail -n 6 $R/scratch_*.log; pack
    ;;
  s7b)
    # Session 7, if device time is left: the CEM rows never measured (each compiles first).
    phase_dirs; measure_rows 150 60
    ;;
  s9a)
    # Session 9, call 1 (~8 min), side by side: paper-size M1 from scratch and from the
    # primitives-pretrained encoder (the arm that hinted a gain at mid size, session 8),
    # seeds 0-3 then 4-5, all evaluated with 8-turn TTA (eval.json keeps the plain errors as
    # no_tta); Table II on open_bottle with TTA beside the first wave. The waits run in
    # subshells: the packer is a child of this shell and never ends by itself.
    phase_dirs
    export EVAL_FLAGS="--tta 8" XLA_PYTHON_CLIENT_PREALLOCATE=false; start_packer
    log "A: pretraining, wave 1 (seeds 0-3), Table II"
    (table2_tta 300
     m1_arms 150 60 150 150 60
     wait)
    log "B: wave 2 (seeds 4-5)"
    (for s in 4 5; do
       m1_net scratch $s 110 50 & m1_net pre $s 110 50 &
     done
     wait)
    kill $packer; tail -n 2 $R/pre.log; tail -n 6 $R/scratch_*.log $R/pre_*.log; tail -n 8 $R/self_improve_tta8.log; pack
    ;;
  s9b)
    # Session 9, call 2 on the warm machine: the CEM rows never measured (each compiled alone
    # first), then open_bottle at 32768 beside C at 8192, to see whether MJX keeps
    # scaling past 16384.
    phase_dirs; R=runs/dev9b; mkdir -p $R
    measure_rows 90 45
    timed 150 --tasks open_bottle --populations 32768 --c-populations 8192 --out $R/bench_cem_bottle_32k.json
    ;;
  s9c)
    # s9a and s9b cut to one call (~9 min) for when only one machine start is left: (A) side
    # by side, M1 scratch and primitives-pretrained seeds 0-3 with TTA and the compiles of the
    # CEM rows never measured; (B) those rows timed alone on the card.
    phase_dirs
    export EVAL_FLAGS="--tta 8"; start_packer
    log "A: M1 scratch vs pretrained seeds 0-3, compiles"
    (export XLA_PYTHON_CLIENT_PREALLOCATE=false
     for r in "${UNMEASURED_ROWS[@]}"; do compile_row $r 240 & done
     m1_arms 150 60 150 150 60
     wait)
    kill $packer; grep -h mjx_compile_s $R/compile_*.log; tail -n 6 $R/scratch_*.log $R/pre_*.log; pack
    log "B: timed"
    for r in "${UNMEASURED_ROWS[@]}"; do set -- $r
      timed 45 --tasks $1 --populations $2 --out $R/bench_cem_$1_$2.json; done
    ;;
  s9d)
    # The smallest of session 9: s9c's part A without the compiles (~5.5 min). (Its sibling
    # s9e, the same with limits 120 45 90 110 45, ran once on a freshly started H100 in
    # session 11 and every step hit its limit: the four scratch trainings side by side did not
    # finish 2000 steps in 120 s, nor the pretraining 4000 in 90 s (the pretrained trainings
    # started from its last intermediate checkpoint and were stopped at 110 s); s9e was removed.)
    phase_dirs
    export EVAL_FLAGS="--tta 8"; start_packer
    (export XLA_PYTHON_CLIENT_PREALLOCATE=false
     m1_arms 150 60 120 130 50
     wait)
    kill $packer; tail -n 6 $R/scratch_*.log $R/pre_*.log; pack
    ;;
  s12a)
    # (s12a, s12n, s12b: prepared in session 12, not run yet: no machine could be started.)
    # Session 12, call 1 (<= 9 min): paper-size M1 scratch vs primitives-pretrained with
    # 8-turn TTA, staged because s9e's five trainings side by side on a fresh machine hit every
    # limit: (A) the pretraining beside one scratch net, which fill the compilation cache
    # (camera, demo fit, train and eval steps); (B) three scratch and two pretrained nets side
    # by side from the warm cache. s12b does the rest on the warm machine. The evaluations
    # cover open_bottle's seven bottles (instances 4-6, other shapes, added in session 12).
    phase_dirs
    export EVAL_FLAGS="--tta 8" XLA_PYTHON_CLIENT_PREALLOCATE=false; start_packer
    log "A: pretraining + scratch_0"
    (pretrain 200 & m1_net scratch 0 200 110 & wait)
    log "B: scratch 1-3, pre 0-1"
    (for s in 1 2 3; do m1_net scratch $s 150 80 & done; for s in 0 1; do m1_net pre $s 150 80 & done; wait)
    m1_report
    ;;
  s12n)
    # The smallest of session 12 (<= 5.5 min): paper-size M1 scratch seeds 0-1 side by side
    # with 8-turn TTA on the seven bottles, nothing else on the card.
    phase_dirs
    export EVAL_FLAGS="--tta 8" XLA_PYTHON_CLIENT_PREALLOCATE=false; start_packer
    (for s in 0 1; do m1_net scratch $s 200 110 & done; wait)
    m1_report
    ;;
  s14)
    # Session 14 (<= 7.5 min, one call: machines are scarce and an idle one goes back after
    # 30 s): (A) s12n's paper-size M1 scratch seeds 0-1 with 8-turn TTA on the seven bottles,
    # beside the compiles of the two 64-candidate CEM rows never measured (CPU-bound, they
    # fill the cache); (B) those rows timed alone on the card.
    phase_dirs
    export EVAL_FLAGS="--tta 8" XLA_PYTHON_CLIENT_PREALLOCATE=false; start_packer
    log "A: M1 scratch 0-1, compiles of the 64-candidate rows"
    (for s in 0 1; do m1_net scratch $s 200 110 & done; compile_rows 64 240; wait)
    grep -h mjx_compile_s $R/compile_*.log; m1_report
    log "B: timed"
    time_rows 64 45
    ;;
  s16)
    # Session 16, on a fresh machine after s12a (s12b needs s12a's pretrained net, lost when the
    # machine was taken back; <= 8 min): (A) the pretraining again beside the compiles of the
    # 64-candidate CEM rows never measured (CPU-bound); (B) pre 2-5 and scratch 4-5 side by side
    # with 8-turn TTA; (C) the rows timed alone on the card.
    phase_dirs
    export EVAL_FLAGS="--tta 8" XLA_PYTHON_CLIENT_PREALLOCATE=false; start_packer
    log "A: pretraining, compiles of the 64-candidate rows"
    (pretrain 200 & compile_rows 64 240; wait)
    log "B: pre 2-5, scratch 4-5"
    (for s in 4 5; do m1_net scratch $s 180 80 & done; for s in 2 3 4 5; do m1_net pre $s 180 80 & done; wait)
    grep -h mjx_compile_s $R/compile_*.log; m1_report
    log "C: timed"
    time_rows 64 45
    ;;
  s17)
    # Prepared in sessions 16-17, run in session 18 on one H200 (338 s; <= 9 min): four
    # more seeds (6-9) of both paper-size arms with 8-turn TTA, after the
    # pretraining (each session's own, same command), eight nets side by side; beside them
    # (CPU-bound) the compiles of open_bottle's CEM epoch at 16384 candidates, plain and with
    # the solver what-if 4,4; then those two rows timed alone against C at 16384.
    phase_dirs
    export EVAL_FLAGS="--tta 8" XLA_PYTHON_CLIENT_PREALLOCATE=false; start_packer
    log "A: pretraining, compiles of open_bottle 16384 (plain, 4,4)"
    (compile_row open_bottle 16384 400 & solver_row --compile-only 400 & pretrain 200; wait)
    log "B: scratch 6-9, pre 6-9"
    (for s in 6 7 8 9; do m1_net scratch $s 240 100 & m1_net pre $s 240 100 & done; wait)
    grep -h mjx_compile_s $R/compile_*.log $R/big_*.log; m1_report
    log "C: timed"
    timed 100 --tasks open_bottle --populations 16384 --out $R/bench_cem_open_bottle_16384.json
    solver_row "" 100
    ;;
  s18)
    # Session 17, for the warm machine after s17 (<= 4 min; session 18 ran it after s19 on the warm H200): does MJX keep scaling past 16384?
    # open_bottle at 32768 candidates (compiled here) alone on the card, against C at 16384.
    phase_dirs
    timed 240 --tasks open_bottle --populations 32768 --c-populations 16384 --out $R/bench_cem_open_bottle_32768.json
    ;;
  s18r)
    # Session 18, on the warm machine after s18 (<= 4 min): the 16384 row of s17 timed again
    # against C: is s17's ratio repeatable on the same machine?
    phase_dirs
    timed 240 --tasks open_bottle --populations 16384 --out $R/bench_cem_open_bottle_16384_repeat.json
    ;;
  s19)
    # Session 17, for a machine after s17 (<= 7 min): four more seeds (SEEDS, default 10-13) of both
    # paper-size arms, eight nets side by side (s17's pretraining, or a new one on a new machine).
    # Session 18 ran it three times on one warm H200: the default, then SEEDS="14 15 16 17" and
    # SEEDS="18 19 20 21".
    phase_dirs
    export EVAL_FLAGS="--tta 8" XLA_PYTHON_CLIENT_PREALLOCATE=false; start_packer
    [ -d $R/pre/classification ] || pretrain 200
    (for s in ${SEEDS:-10 11 12 13}; do m1_net scratch $s 240 100 & m1_net pre $s 240 100 & done; wait)
    m1_report
    ;;
  s20)
    # Session 18, prepared for a fresh machine (<= 8 min; session 19 added the 32768 row): is
    # MJX >= 5x C at the best population once C is timed more than once? (Session 18's H200 gave
    # C 1616-1662 rollouts/s three times and 1053 once.) open_bottle and close_laptop at 16384
    # and open_bottle at 32768 (MJX's best so far), compiled side by side, then each timed alone
    # with the median of five C batches of 16384 (bench_cem.py --c-repeats 5, each kept).
    phase_dirs
    log "A: compiles"
    (compile_row open_bottle 16384 300 & compile_row close_laptop 16384 300 &
     compile_row open_bottle 32768 300 & wait)
    grep -h mjx_compile_s $R/compile_*.log
    log "B: timed, C five times"
    timed_c5 open_bottle 16384 150; timed_c5 close_laptop 16384 150; timed_c5 open_bottle 32768 150
    ;;
  s21)
    # Session 19, for a fresh machine (<= 8.5 min, A at most 4): does the GPU's TF32 change MJX's physics, and
    # what does full float32 cost? A: every task's grid of 60-120 candidate actions in C and in MJX
    # at the default precision and at highest (engine_agreement.py, one process a task) beside the
    # compiles of s20's rows and of open_bottle 16384 at highest; B: open_bottle 16384 timed alone
    # against the median of five C batches, then the same row at highest (no C: same plans).
    gpu_phase; start_packer
    log "A: agreement of the engines, compiles"
    (agree 240 $(all_tasks)
     compile_row open_bottle 16384 240 & compile_row close_laptop 16384 240 & compile_row open_bottle 32768 240 &
     compile_highest 240 & wait)
    kill $packer; agree_report
    log "B: timed"
    timed_c5 open_bottle 16384 150; timed_highest 100
    ;;
  s23)
    # Session 23, for a fresh machine (<= 9.5 min, A at most 220 s): s21's A (every task's grid in
    # C and in MJX at default and highest precision) beside the compiles of open_bottle 16384 at
    # the defaults, with the Triton GEMM emitter and at highest; B: that row timed alone against
    # the median of five C batches, then with the Triton emitter, then at highest (no C: same plans).
    gpu_phase; start_packer
    log "A: agreement of the engines, compiles"
    (agree 220 $(all_tasks)
     compile_row open_bottle 16384 220 & compile_triton 220 & compile_highest 220 & wait)
    kill $packer; agree_report
    log "B: timed"
    timed_c5 open_bottle 16384 140; timed_triton 90; timed_highest 90
    ;;
  s32a)
    # Session 32, for a fresh machine (<= 9.5 min), on the card if an H100 comes: open_bottle
    # 16384 timed alone against the median of five C batches (bench_cem compiles it first and times
    # the compile apart; s23's 140 s was too short on an H200), a tarball; then stir's grid in C and
    # in MJX at highest precision (s23 ran out of time there), a tarball. Timed part first: a call cut
    # short by the device time left still returns it.
    gpu_phase
    log "timed"
    timed_c5 open_bottle 16384 330
    log "stir's agreement at highest"
    timeout 200 python3 benchmarks/engine_agreement.py --tasks stir --precisions highest --out $R/agree_stir.json \
      > $R/agree_stir.log 2>&1
    agree_report
    ;;
  s36a)
    # Session 36, after s32a on an H100 (<= 8 min): where is MJX best on the H100? open_bottle at
    # 32768 against the median of five C batches of 16384 (C is saturated from ~512 on), then 65536
    # MJX only, then close_laptop at 16384 against five C batches. A tarball after each row.
    gpu_phase
    log "open_bottle 32768"; timed_c5 open_bottle 32768 200
    log "open_bottle 65536"; timed_mjx open_bottle 65536 150
    log "close_laptop 16384"; timed_c5 close_laptop 16384 170
    ;;
  s36b)
    # Session 36, calls 3 and 4 (run inline on the machine still warm from s36a, whose compiles
    # were in the cache; <= 6 min): open_bottle at 65536, then at 16384, each against the median
    # of five C batches of 16384, so that MJX's best population and the usual row pair with C
    # timings of one machine.
    gpu_phase
    log "open_bottle 65536"; timed_c5 open_bottle 65536 330
    log "open_bottle 16384"; timed_c5 open_bottle 16384 300
    ;;
  s36c)
    # Session 36 (<= 7.5 min): the "populations 64..4096 on each task" at 1024, never
    # measured: the six tasks compiled side by side, then each timed alone against C (median of
    # three batches), a tarball after each row.
    gpu_phase
    every_task_at 1024 170 60
    ;;
  s37a)
    # Session 37 (<= 7.5 min): the last population of the 64..4096 grid never measured,
    # 256, on every task, as s36c did 1024.
    gpu_phase
    every_task_at 256 170 60
    ;;
  s37b)
    # Session 37 (<= 9.5 min): close_laptop at MJX's best populations on the H100 (32768 against
    # the median of five C batches of 16384, then 65536 MJX only), then open_bottle at 32768
    # against five C batches, so that this machine's C rate is known beside the row that met 5x
    # on session 36's machine B.
    gpu_phase
    log "close_laptop 32768"; timed_c5 close_laptop 32768 220
    log "close_laptop 65536"; timed_mjx close_laptop 65536 150
    log "open_bottle 32768"; timed_c5 open_bottle 32768 200
    ;;
  s37c)
    # Session 37, call 3 (run inline on the machine still warm from s37b; <= 7 min): close_laptop
    # at 131072 against the median of five C batches of 16384: does its MJX rate still grow?
    gpu_phase
    log "close_laptop 131072"; timed_c5 close_laptop 131072 400
    ;;
  s37d)
    # Session 37 (<= 5.5 min): is close_laptop's lower MJX rate its solver caps? close_laptop at
    # 32768 with its own caps 6,12 and with the other scenes' 4,8, compiled side by side, then
    # each timed alone, MJX only.
    gpu_phase
    log "compiles"; compile_row close_laptop 32768 150 & compile_row close_laptop 32768 150 4_8 --solver 4,8 & wait
    log "close_laptop 32768, caps 6,12"; timed_mjx close_laptop 32768 90
    log "close_laptop 32768, caps 4,8"; timed_mjx close_laptop 32768 90 4_8 --solver 4,8
    ;;
  s38a)
    # Session 38 (<= 8 min): did the session's fixes (pitch and left_traj in the plans, MJX's
    # divergence test as C's, the reward's overflow guard) slow MJX? The same rows on the code
    # before them (the second argument: a checkout of 5f85f3f) and on this one, compiled side by
    # side, then timed twice each, the trees taking turns, MJX only: open_bottle at 32768 and
    # close_laptop at 512 (5 epochs each). Files: bench_cem_TASK_N_TREE_TAG.json.
    gpu_phase; R=$PWD/$R; OLD=${2:?a checkout of the code before session 38}; NEW=$PWD
    # TREE DIR TASK N LIMIT_S TAG [bench_cem.py flags]
    row() { local tree=$1 dir=$2 t=$3 n=$4 lim=$5 tag=$6; shift 6
      tree_bench $dir $lim $R/${tree}_${t}_${n}_$tag.log --tasks $t --populations $n --c-populations none "$@" \
        --out $R/bench_cem_${t}_${n}_${tree}_$tag.json; }
    log "compiles"
    for x in "old $OLD" "new $NEW"; do set -- $x
      row $1 $2 open_bottle 32768 200 compile --compile-only & row $1 $2 close_laptop 512 200 compile --compile-only &
    done; wait
    grep -hs mjx_compile_s $R/*_compile.log | cut -c1-160
    for k in 1 2; do for x in "old $OLD" "new $NEW"; do set -- $x
      log "$1 open_bottle 32768 ($k)"; row $1 $2 open_bottle 32768 90 r$k
      log "$1 close_laptop 512 ($k)"; row $1 $2 close_laptop 512 60 r$k; done; done
    grep -h "rollouts_per_s\|epochs_s" $R/*_r?.log | cut -c1-200
    pack
    ;;
  s38b|s38c)
    # Session 38 (<= 8 min each): bench_cem now times C on CEM's first-epoch candidates (what MJX
    # rolls out) instead of copies of the initial axis. MJX at 32768 against five C batches of
    # 16384 both ways, in the same call: s38b compiles both tasks and times close_laptop, s38c
    # (on the warm machine, the compiles cached) open_bottle.
    gpu_phase
    if [ "$1" = s38b ]; then
      log "compiles"; compile_row close_laptop 32768 150 & compile_row open_bottle 32768 150 & wait
      grep -hs mjx_compile_s $R/compile_*_32768.log | cut -c1-160; t=close_laptop
    else t=open_bottle; fi
    log "$t 32768 against C on the candidates"; timed_c5 $t 32768 230
    log "$t: C on copies of the initial axis"
    timed 170 --tasks $t --populations 16384 --skip-mjx --c-repeats 5 --c-plans initial \
      --out $R/bench_cem_${t}_16384_c5_initial.json
    grep -h '"c_rollouts_per_s"\|"mjx_rollouts_per_s"' $R/bench_cem_${t}_*.json | tr -s ' '
    ;;
  s39a)
    # Session 39 (<= 9.5 min): open_bottle's 5x rows were all measured with C on copies of the
    # initial axis; since session 38 C rolls out CEM's first-epoch candidates. Both revolute
    # tasks at 32768 against five C batches of 16384 on the candidates, on one machine:
    # compiles side by side, then open_bottle, then close_laptop, each timed alone.
    gpu_phase
    log "compiles"; compile_row open_bottle 32768 140 & compile_row close_laptop 32768 140 & wait
    grep -hs mjx_compile_s $R/compile_*_32768.log | cut -c1-160
    for t in open_bottle close_laptop; do log "$t 32768 against C on the candidates"; timed_c5 $t 32768 200; done
    grep -h '"c_rollouts_per_s"\|"mjx_rollouts_per_s"' $R/bench_cem_*.json | tr -s ' '
    ;;
  s43a)
    # Session 43 (<= 9.5 min): MJX computing the sensors only on the steps a record reads
    # (engines.sensed_step of 65a4b53, run from a checkout of it; reverted after this measurement,
    # docs/benchmarks.md). close_laptop at 32768 on the code before (the second argument: a
    # checkout of bbe62ea) and on this one, open_bottle at 32768 on this one, compiled side by
    # side; then the old close_laptop row timed alone (MJX only), then this code's close_laptop
    # and open_bottle each against five C batches of 16384 on all cores.
    gpu_phase; R=$PWD/$R; OLD=${2:?a checkout of the code before session 43}
    log "compiles"
    tree_bench $OLD 200 $R/compile_old.log --tasks close_laptop --populations 32768 --compile-only \
      --out $R/c_close_laptop_32768_old.json &
    compile_row close_laptop 32768 200 & compile_row open_bottle 32768 200 & wait
    grep -hs mjx_compile_s $R/compile_*.log | cut -c1-160
    log "old close_laptop 32768, MJX only"
    tree_bench $OLD 100 - --tasks close_laptop --populations 32768 --c-populations none \
      --out $R/bench_cem_close_laptop_32768_old.json; pack
    for t in close_laptop open_bottle; do log "$t 32768 against C"; timed_c5 $t 32768 170; done
    grep -h '"c_rollouts_per_s"\|"mjx_rollouts_per_s"' $R/bench_cem_*.json | tr -s ' '
    ;;
  s44a)
    # Session 44 (<= 5 min): close_laptop with its grasp caps 6,12 only until the manipulation
    # starts (4,8 after it) against the code before (the second argument: a checkout of
    # e2b569f, 6,12 at every step). Both at 32768, compiled side by side (each compile's time in
    # its JSON), then each timed alone (MJX only, the old first), then three C batches of 16384
    # on CEM's candidates on all cores (last, so that a call stopped at its limit keeps the MJX
    # rows; the session had little device time left).
    gpu_phase; R=$PWD/$R; OLD=${2:?a checkout of the code before}; NEW=$PWD
    row() { local tree=$1 dir=$2 lim=$3 tag=$4; shift 4
      tree_bench $dir $lim $R/${tree}_$tag.log --tasks close_laptop --populations 32768 --c-populations none "$@" \
        --out $R/bench_cem_close_laptop_32768_${tree}_$tag.json; }
    log "compiles"
    row old $OLD 170 compile --compile-only & row new $NEW 170 compile --compile-only & wait
    grep -hs mjx_compile_s $R/*_compile.log | cut -c1-160
    for x in "old $OLD" "new $NEW"; do set -- $x; log "$1 close_laptop 32768"; row $1 $2 75 r1; pack; done
    grep -h "rollouts_per_s" $R/*_r1.log | cut -c1-300
    [ -n "${NO_C:-}" ] && exit 0  # NO_C=1: the MJX rows only
    log "C, close_laptop 16384 x 3"
    timed 120 --tasks close_laptop --populations 16384 --c-repeats 3 --skip-mjx \
      --out $R/bench_cem_close_laptop_c3.json
    grep -h '"c_rollouts_per_s"' $R/bench_cem_close_laptop_c3.json | tr -s ' '
    ;;
  s46a)
    # Session 46 (<= 8 min): close_laptop's grasp caps (6,12 until the manipulation, 4,8 after),
    # MJX against C on one machine: the new code at 32768 against the median of five C batches of
    # 16384 on CEM's candidates, then the C engines alternating, three batches each: the code
    # before (the second argument: a checkout of 930ffda, 6,12 at every step), then the new again.
    gpu_phase; R=$PWD/$R; OLD=${2:?a checkout of the code before}
    log "close_laptop 32768 compile"; compile_row close_laptop 32768 170
    grep -hs mjx_compile_s $R/compile_*.log | cut -c1-160
    log "close_laptop 32768, C 16384 x 5"; timed_c5 close_laptop 32768 240
    grep -h '"mjx_rollouts_per_s"\|"c_rollouts_per_s"\|"mjx_over_c"' $R/bench_cem_close_laptop_32768_c5.json | tr -s ' '
    log "old C, 16384 x 3"
    tree_bench $OLD 120 $R/old_c3.log --tasks close_laptop --populations 16384 --c-repeats 3 --skip-mjx \
      --out $R/bench_cem_close_laptop_c3_old.json; pack
    log "new C, 16384 x 3"
    timed 120 --tasks close_laptop --populations 16384 --c-repeats 3 --skip-mjx \
      --out $R/bench_cem_close_laptop_c3_new.json
    grep -h '"c_rollouts_per_s"' $R/bench_cem_close_laptop_c3_*.json | tr -s ' '
    ;;
  s46b)
    # Session 46 (<= 6 min a call): the tasks named after the phase at 32768 candidates (MJX's
    # best population on open_bottle and close_laptop, not timed on the others), compiled side by
    # side, then each timed alone against the median of three C batches of 8192 (C's rate is flat
    # from ~512 on) on all cores, a tarball after each row.
    gpu_phase; shift; named="$*"
    log "compiles: $named"; for t in $named; do compile_row $t 32768 200 & done; wait
    grep -hs mjx_compile_s $R/compile_*_32768.log | cut -c1-160
    for t in $named; do log "$t 32768, C 8192 x 3"
      timed 200 --tasks $t --populations 32768 --c-populations 8192 --c-repeats 3 --out $R/bench_cem_${t}_32768.json
      grep -h '"mjx_rollouts_per_s"\|"c_rollouts_per_s"\|"mjx_over_c"' $R/bench_cem_${t}_32768.json | tr -s ' '; done
    ;;
  s47w)
    # Session 47 (<= 10 min): --backend mjx-warp (MJX's MuJoCo Warp implementation) on the tasks
    # named after the phase at POPS (default 32768) candidates, MJX rows only, EPOCHS (default 3)
    # timed after each compile, a tarball after each row. warp-lang 1.18.0 is unpacked at
    # $WARP_SITE by the calls before: its wheel is more than one call's working tree may carry.
    # (Session 47 ran it with bench_cem's --mjx-impl warp, since renamed; its JSON rows say mjx_impl.)
    # Session 48: MJXBS (default mjx-warp) lists the MJX backends, each row timed in turn, so that
    # the JAX implementation's rows can be measured on the same machine (MJXBS="mjx mjx-warp").
    warp_phase; shift; mjx_rows "${MJXBS:-mjx-warp}" "$@"
    ;;
  s51e)
    # Session 51 (<= 6 min): what the constants a traced Warp batch stored in its executable cost
    # (make_data's contact buffer, 16 KiB a world; screwjax.engines.warp_data_maker fills it in the
    # trace since). finetune.py on the stir at POP (default 131072), one epoch, XLA given half the
    # card: this tree's engine (its Warp kernels compile for a cold cache), then OLD_ENGINE's (a
    # copy of screwjax/engines.py from before, carried), then this tree's again, each with its own
    # empty XLA cache, so that the last two compile alike. Session 51 ran it on one H100:
    # docs/benchmarks.md, "Session 51".
    warp_phase
    for arm in new old new2; do log "$arm"
      if [ $arm = old ]; then cp screwjax/engines.py /tmp/engines_new.py && cp ${OLD_ENGINE:?} screwjax/engines.py; fi
      SCREWJAX_CACHE=$PWD/runs/jaxcache_$arm timeout ${LIM:-150} python3 scripts/finetune.py --task stir --backend mjx-warp \
        --population ${POP:-131072} --epochs 1 --trials 1 --no-plot --out $R/const_$arm > $R/const_$arm.log 2>&1
      echo "rc $?" >> $R/const_$arm.log
      if [ $arm = old ]; then cp /tmp/engines_new.py screwjax/engines.py; fi
      grep -h "captured\|wrote\|^rc " $R/const_$arm.log | cut -c1-200; pack; done
    ;;
  s49r)
    # Prepared in session 49, run in session 50 (benchmarks/results/h200_2026-12-24/s50/; <= 10 min a
    # call for two tasks): the rates of MJX's two implementations and of C on one machine, for
    # the tasks named after the phase: s47w's rows for both (MJXBS default "mjx mjx-warp"), then C
    # alone (bench_cem --skip-mjx) on CEM's candidates at CPOP (default 4096, as s47w's C rows), the
    # median of three batches on all cores, a tarball after each row.
    warp_phase; shift
    for t in "$@"; do mjx_rows "${MJXBS:-mjx mjx-warp}" $t; log "$t C ${CPOP:-4096} x 3"
      timed ${CLIM:-120} --tasks $t --populations ${CPOP:-4096} --skip-mjx --c-repeats 3 \
        --out $R/bench_c_$t.json > $R/c_$t.log 2>&1
      grep -h '"c_rollouts_per_s"' $R/bench_c_$t.json | tr -s ' '; done
    ;;
  s47g)
    # Prepared in session 47 (<= 10 min): is MuJoCo Warp's physics on the GPU C's?
    # engine_agreement.py's grid (12 directions a cell) for the tasks named after the phase, C on
    # the 16 cores against --mjx-backend mjx-warp, then against the JAX implementation on the same
    # grid (MJXBS, default "mjx-warp mjx", picks them); Warp from $WARP_SITE (benchmarks/warp_pieces.sh).
    warp_phase; shift
    tasks=$(echo "$@" | tr ' ' ,)
    for be in ${MJXBS:-mjx-warp mjx}; do log "agreement $be: $tasks"
      timeout ${LIM:-280} python3 benchmarks/engine_agreement.py --tasks $tasks --precisions default \
        --mjx-backend $be --out $R/agreement_$be.json > $R/agreement_$be.log 2>&1
      grep -v "^Module\|^Warp\|^   " $R/agreement_$be.log | tail -n 14; pack; done
    ;;
  s48m)
    # Prepared in session 48 (<= 10 min): what does a batch too big for the card do?
    # finetune.py on the stir at POP (default 32768), one epoch, XLA given GiB of the card (XLA_PYTHON_CLIENT_MEM_FRACTION from
    # the card's size), for each BACKEND:GIB of RUNS: mjx-warp at 2 GiB (the memory pre-check, which
    # counts one Warp world's buffers, 3.8 GiB, should refuse it before compiling), mjx-warp at 4 and
    # 5 GiB (past the pre-check: does Warp's run fit?) and the JAX implementation at 2 GiB. A clear
    # exit or a traceback? Session 49 ran it (one H200; mjx:2 and mjx-warp:4 in a second call,
    # mjx:2 at LIM 200): docs/benchmarks.md, "Session 49". Session 51 ran it on one H100 with XLA
    # given nearly all of the card (RUNS="mjx-warp:78.85" POP=262144, then RUNS="mjx-warp:78.15
    # mjx-warp:40" POP=131072), where Warp's own memory runs out: "Session 51".
    total=$(nvidia-smi --query-gpu=memory.total --format=csv,noheader,nounits | head -1)
    for bg in ${RUNS:-mjx-warp:2 mjx-warp:4 mjx-warp:5 mjx:2}; do b=${bg%:*} g=${bg#*:}; log "oom $b $g GiB"
      MEMFRAC=$(python3 -c "print(round($g * 1024 / $total, 4))") warp_phase
      timeout ${LIM:-200} python3 scripts/finetune.py --task stir --backend $b --population ${POP:-32768} \
        --epochs 1 --trials 1 --no-plot --out $R/oom_${b}_$g > $R/oom_${b}_$g.log 2>&1; echo "rc $?" >> $R/oom_${b}_$g.log
      grep -v "^Module\|^Warp\|^   " $R/oom_${b}_$g.log | tail -n 12; pack; done
    ;;
  s32b)
    # Session 32 (<= 9 min): does TF32 change the paper-size M1? Scratch regression nets, seeds
    # SEEDS (default 6-11), each trained and evaluated (8-turn TTA) at JAX's default precision and
    # at highest, twelve nets side by side; R/default and R/highest pair by seed
    # (benchmarks/tta_table.py R/default --paired R/highest).
    phase_dirs; mkdir -p $R/default $R/highest
    export XLA_PYTHON_CLIENT_PREALLOCATE=false; start_packer
    # (Session 34: PRECS, TRAIN_S and EVAL_S pick the precisions and limits, for a rerun of one arm.)
    (for s in ${SEEDS:-6 7 8 9 10 11}; do for prec in ${PRECS:-default highest}; do
       (EVAL_FLAGS="--tta 8 --matmul-precision $prec" train_eval $prec/scratch_$s ${TRAIN_S:-300} ${EVAL_S:-200} --seed $s \
          --nets regression --save-every 2000 --matmul-precision $prec) & done; done; wait)
    kill $packer; grep -h -E "^==|step (500|2000)/" $R/*/*.log
    [ "${PRECS:-default highest}" = "default highest" ] &&
      python3 benchmarks/tta_table.py $R/default --paired $R/highest | tee $R/paired.md; pack
    ;;
  s23t|s24m)
    # s23 for little device time. s23t (session 23, <= 6.5 min): the two revolute tasks' grids at
    # default and highest precision; s24m (session 24, <= 4 min): open_bottle's grid only, if it
    # finishes beside the compiles. Beside the grids, open_bottle 16384 compiled at the defaults
    # and with the Triton GEMM emitter; then the Triton row timed alone (MJX only), then the
    # default row against five C batches. A tarball every 30 s.
    gpu_phase; start_packer
    if [ "$1" = s24m ]; then lim=80 tr=45 c5=100 grid=open_bottle
    else lim=150 tr=90 c5=140 grid="open_bottle close_laptop"; fi
    log "A: agreement of the engines, compiles"
    (agree $lim $grid; compile_row open_bottle 16384 $lim & compile_triton $lim & wait)
    kill $packer; agree_report
    log "B: timed"
    timed_triton $tr; timed_c5 open_bottle 16384 $c5
    ;;
  s21s)
    # Session 19, s21 shortened for little device time (<= 6.5 min): the two revolute tasks'
    # grids at default and highest precision, and the open_bottle 16384 rows of s21.
    gpu_phase
    log "A: agreement of the engines, compiles"
    (agree 180 open_bottle close_laptop; compile_row open_bottle 16384 180 & compile_highest 180 & wait)
    agree_report
    log "B: timed"
    timed_c5 open_bottle 16384 120; timed_highest 80
    ;;
  s21t)
    # Session 19, the least of s21 (<= 5.5 min): the two revolute tasks' grids at default and
    # highest precision side by side, then open_bottle 16384 compiled and timed alone against
    # the median of five C batches.
    gpu_phase
    log "A: agreement of the engines"
    (agree 150 open_bottle close_laptop; wait)
    agree_report
    log "B: timed (with its compile)"
    timed_c5 open_bottle 16384 150
    ;;
  s21b)
    # Session 19, on the warm machine after s21 (<= 7.5 min): open_bottle 16384 with the Triton
    # GEMM emitter that MuJoCo's MJX tutorial recommends (compiled and timed, MJX only: s21 timed
    # the same row without it), then the other two rows of s20 from s21's compiles, each timed
    # alone against the median of five C batches of 16384.
    phase_dirs
    timed_triton 150; timed_c5 close_laptop 16384 150; timed_c5 open_bottle 32768 150
    ;;
  s12b)
    # Session 12, call 2 on the warm machine after s12a (<= 5 min): pre 2-5 and scratch 4-5
    # side by side, Table II on open_bottle with TTA beside them.
    phase_dirs
    export EVAL_FLAGS="--tta 8" XLA_PYTHON_CLIENT_PREALLOCATE=false; start_packer
    (table2_tta 290
     for s in 4 5; do m1_net scratch $s 180 80 & done; for s in 2 3 4 5; do m1_net pre $s 180 80 & done
     wait)
    kill $packer; grep -h -E "^==|step (500|2000)/" $R/*.log; tail -n 8 $R/self_improve_tta8.log; pack
    ;;
  s10)
    # The last ~3 min of device time (session 10): the never-measured 64-candidate rows,
    # each compiled then timed alone, a tarball after each. Run once in session 11 with limits
    # 50 25 on a warm H100: close_zipper compiled in 38 s and its timed row (13 s to load the
    # compile from the cache, 2.3 s of epochs) finished; insert_roll compiled in 40 s but its
    # timed row did not finish in 25 s, and stir did not compile in 50 s. Now 70 45.
    phase_dirs; measure_rows 70 45 64
    ;;
  sweep)
    log sweep open_bottle on one GPU
    timeout 300 python3 scripts/sweep.py --tasks open_bottle --noise-levels 1 3 5 --seeds 0 1 2 \
      --populations 512 --epochs 5 --backend mjx --no-progress --out "$OUT/sweep"
    ;;
esac
log done
