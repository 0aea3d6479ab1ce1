"""Numeric flags of the scripts: one range check (``screwjax.cli.require``) that refuses
negative, zero, NaN and infinite values with exit code 2 and the flag's name, before any
import of the heavy parts or any compile; and the scripts' exit on XLA running out of memory
(``screwjax.cli.exits_on_out_of_memory``), which names the flags that size the work."""
from __future__ import annotations

import argparse
import pathlib

import pytest

from scripts_util import load_script, refused
from screwjax.cli import devices_mesh, number_list, require, require_writable, task_names


def _parser():
    p = argparse.ArgumentParser(prog="t")
    p.add_argument("--steps", type=int, default=1)
    p.add_argument("--lr", type=float, default=1e-3)
    p.add_argument("--noise-deg", type=float, default=0.0)
    p.add_argument("--devices", type=int, default=None)
    return p


@pytest.mark.parametrize("argv, msg", [
    (["--steps", "0"], "--steps must be an integer >= 1, got 0"),
    (["--lr", "0"], "--lr must be a finite number > 0, got 0.0"),
    (["--lr", "inf"], "--lr must be a finite number > 0, got inf"),
    (["--noise-deg", "nan"], "--noise-deg must be a finite number >= 0, got nan"),
    (["--noise-deg", "-1"], "--noise-deg must be a finite number >= 0, got -1.0"),
    (["--devices", "0"], "--devices must be an integer >= 1, got 0"),
])
def test_require_refuses(argv, msg, capsys):
    p = _parser()
    a = p.parse_args(argv)
    with pytest.raises(SystemExit) as e:
        require(p, a, steps=">= 1", lr="> 0", noise_deg=">= 0", devices=">= 1")
    assert e.value.code == 2
    assert msg in capsys.readouterr().err


def test_devices_mesh_shards_under_mjx_only(capsys):
    """``--devices`` (finetune.py and sweep.py): a mesh under MJX's JAX implementation, refused
    above 1 under mjx-warp and beyond the machine's devices, noted and ignored under MuJoCo C."""
    import jax
    p = _parser()
    mesh = devices_mesh(p, "mjx", 1)
    assert mesh is not None and mesh.devices.size == 1
    for backend, devices, msg in (("mjx-warp", 2, "--devices 2: sharding needs --backend mjx"),
                                  ("mjx", jax.device_count() + 1, "--devices: ")):
        assert msg in refused(lambda argv: devices_mesh(p, backend, devices), [], capsys)
    assert devices_mesh(p, "mjx-warp", 1) is None and devices_mesh(p, "c", None) is None
    assert capsys.readouterr().out == ""
    assert devices_mesh(p, "c", 4) is None
    assert "--devices 4 ignored: the MuJoCo C engine runs on CPU threads" in capsys.readouterr().out
    assert devices_mesh(p, "c", 4, main_proc=False) is None and capsys.readouterr().out == ""


def test_require_range(capsys):
    p = _parser()
    assert require(p, p.parse_args(["--noise-deg", "180"]), noise_deg="0..180") is None
    for v in ("180.5", "-1", "nan"):
        with pytest.raises(SystemExit) as e:
            require(p, p.parse_args(["--noise-deg", v]), noise_deg="0..180")
        assert e.value.code == 2 and "--noise-deg must be a finite number in [0, 180]" in capsys.readouterr().err


def test_require_range_without_its_low_end(capsys):
    """``"0<..10"``: above 0 and at most 10, one check and one message (was ``"> 0"`` and then
    ``"0..10"``, whose message offered 0)."""
    p = _parser()
    for v in ("1e-9", "10"):
        assert require(p, p.parse_args(["--lr", v]), lr="0<..10") is None
    assert require(p, p.parse_args(["--lr", "0"]), lr="0..10") is None  # the closed range keeps 0
    for v in ("0", "-1", "10.5", "nan", "inf"):
        with pytest.raises(SystemExit) as e:
            require(p, p.parse_args(["--lr", v]), lr="0<..10")
        assert e.value.code == 2 and f"--lr must be a finite number in (0, 10], got {float(v)}" in capsys.readouterr().err


def test_require_accepts_bounds_and_skips_unset(capsys):
    p = _parser()
    a = p.parse_args(["--steps", "1", "--noise-deg", "0", "--lr", "1e-9"])  # --devices unset: None
    # Each value sits exactly on (or just inside) its bound: a strict '>' for '>=' would exit 2.
    assert require(p, a, steps=">= 1", lr="> 0", noise_deg=">= 0", devices=">= 1") is None
    assert capsys.readouterr().err == ""
    assert (a.steps, a.noise_deg, a.lr, a.devices) == (1, 0.0, 1e-9, None)  # arguments left as they were


def test_number_list_reads_commas_spaces_and_nargs():
    p = _parser()
    assert number_list(p, "--angles-deg", "0,2.5, 4") == [0.0, 2.5, 4.0]
    assert number_list(p, "--seeds", ["7,11", "23", "7"], int) == [7, 11, 23]  # repeats dropped, order kept
    assert number_list(p, "--noise-levels", ["0", "5"], int, maximum=5) == [0, 5]  # both bounds inclusive


@pytest.mark.parametrize("values, kw, msg", [
    ("2,x", {}, "--f: expected a comma-separated list of numbers >= 0, got '2,x'"),
    ("1.5", {"typ": int}, "--f: expected a comma-separated list of integers >= 0, got '1.5'"),
    ("", {}, "--f: expected a comma-separated list of numbers >= 0, got ''"),
    ("1,nan", {}, "got '1,nan'"),
    ("0", {"typ": int, "minimum": 1}, "--f: expected a comma-separated list of integers >= 1, got '0'"),
    (["3", "6"], {"typ": int, "maximum": 5}, "--f: expected a comma-separated list of integers in 0..5, got '3 6'"),
])
def test_number_list_refuses(values, kw, msg, capsys):
    with pytest.raises(SystemExit) as e:
        number_list(_parser(), "--f", values, **kw)
    assert e.value.code == 2 and msg in capsys.readouterr().err


def test_task_names_accepts_lists_and_refuses_unknown_or_none(capsys):
    from tasks import TASKS
    p = _parser()
    assert task_names(p, "stir, cut,stir") == ["stir", "cut"]
    assert task_names(p, ["open_bottle,stir", "cut"]) == ["open_bottle", "stir", "cut"]
    assert task_names(p, "all") == list(TASKS)
    assert task_names(p, "cut,cut", one=True) == ["cut"]
    one_task = {"flag": "--task", "allow_all": False, "one": True}
    for names, kw, msg in (("", {}, "--tasks: give at least one task"),
                           ("stir,open_jar", {}, "--tasks: unknown task 'open_jar'"),
                           ("all", one_task, "--task: unknown task 'all'"),
                           ("all,stir", {}, "--tasks: 'all' already means every task"),
                           ("stir,cut", one_task, "--task: give one task, got 2 (stir, cut)")):
        with pytest.raises(SystemExit):
            task_names(p, names, **kw)
        assert msg in capsys.readouterr().err


@pytest.mark.parametrize("script, call, argv, flag", [
    ("finetune", "parse", ["--init", "gt", "--init-noise-deg", "nan"], "--init-noise-deg must be a finite number"),
    # With --init gt: otherwise the flag is refused as another source's before its range is checked.
    ("finetune", "parse", ["--init", "gt", "--init-noise-cm", "-2"], "--init-noise-cm must be a finite number"),
    ("finetune", "parse", ["--sigma-q", "nan"], "--sigma-q"),
    ("train", "main", ["--task", "open_bottle", "--steps", "-3", "--out", "{tmp}"], "--steps"),
    ("train", "main", ["--task", "open_bottle", "--lr", "0", "--out", "{tmp}"], "--lr"),
    ("evaluate", "main", ["--checkpoint", "{tmp}", "--task", "open_bottle", "--points", "0", "--out", "{tmp}/e.json"],
     "--points"),
    ("self_improve", "parse", ["--steps", "0"], "--steps"),
    ("self_improve", "parse", ["--population", "3", "--elites", "4"], "--elites"),
    ("ablate", "parse", ["--axis-noise-deg", "nan"], "--axis-noise-deg"),
    ("sweep", "parse", ["--sigma-s", "nan"], "--sigma-s"),
    ("finetune", "main", ["--instance", "9", "--out", "{tmp}"], "--instance"),
    ("sweep", "main", ["--instance", "9", "--tasks", "stir", "--out", "{tmp}"], "--instance"),
    ("finetune", "parse", ["--seed", "-1"], "--seed must be an integer in [0, 4294967295], got -1"),
    ("rollout", "main", ["--seed", "-1"], "--seed must be an integer in [0, 4294967295], got -1"),
    # jax.random.PRNGKey would overflow on it, not say which flag.
    ("finetune", "parse", ["--seed", str(2 ** 63)], "--seed must be an integer in [0, 4294967295]"),
    ("sweep", "parse", ["--seeds", "0", str(2 ** 32)], "--seeds: expected a comma-separated list of integers in "
                                                      "0..4294967295"),
    # CEMConfig's own bounds, before any cell runs (were one .error.json a cell).
    ("sweep", "parse", ["--sigma-s", "100"], "--sigma-s must be a number in [0, 2], got 100.0"),
    ("sweep", "parse", ["--demo-sigma-scale", "1e6"], "--demo-sigma-scale must be a finite number in (0, 100]"),
    ("sweep", "parse", ["--demo-sigma", "fixed", "--demo-sigma-scale", "3"], "--demo-sigma-scale applies to"),
    ("ablate", "parse", ["--axis-noise-cm", "1e6"], "--axis-noise-cm must be a finite number in [0, 100]"),
    ("train", "main", ["--pretrain", "--loss", "geometric", "--out", "{tmp}"],
     "--loss applies to training on a data source only"),
    ("train", "main", ["--pretrain", "--nets", "segmentation", "--out", "{tmp}"], "--nets applies to"),
    ("train", "main", ["--synthetic", "bottle", "--demo-noise-level", "2", "--out", "{tmp}"],
     "--demo-noise-level applies to --task only"),
    ("train", "main", ["--pretrain", "--pretrain-views", "4", "--out", "{tmp}"],
     "--pretrain-views applies to --pretrain --pretrain-data tasks only"),
    ("train", "main", ["--pretrain", "--pretrain-data", "tasks", "--pretrain-holdout", "foo", "--out", "{tmp}"],
     "--pretrain-holdout 'foo': not a task"),
    ("train", "main", ["--task", "open_bottle", "--seed", "-1", "--out", "{tmp}"], "--seed"),
    ("sweep_noise", "main", ["--trajectories", str(2 ** 40), "--out", "{tmp}"],
     "--trajectories must be an integer in 1..100,000"),
    ("ablate", "parse", ["--seed0", "4294967295", "--seeds", "2"], "the last seed, 4294967296, is past 4294967295"),
    # Flags no camera or no regression net would read (the results still recorded them).
    ("train", "main", ["--synthetic", "bottle", "--depth-noise", "0.01", "--out", "{tmp}"],
     "--depth-noise applies to --task or --pretrain --pretrain-data tasks only"),
    ("train", "main", ["--pretrain", "--mask-bleed", "3", "--out", "{tmp}"], "--mask-bleed applies to"),
    ("train", "main", ["--pretrain", "--pretrained", "{tmp}", "--out", "{tmp}"],
     "--pretrained starts a regression net's encoder"),
    ("train", "main", ["--synthetic", "bottle", "--nets", "segmentation", "--pretrained", "{tmp}", "--out", "{tmp}"],
     "--pretrained starts a regression net's encoder"),
    ("evaluate", "main", ["--checkpoint", "{tmp}", "--synthetic", "bottle", "--depth-noise", "0.005",
                          "--out", "{tmp}/e.json"], "--depth-noise applies to --task only"),
    # Sizes past what fits an integer or memory: were NumPy and MLIR tracebacks, or runs that never ended.
    ("train", "main", ["--synthetic", "bottle", "--points", str(2 ** 70), "--out", "{tmp}"],
     "--points must be an integer in [1, 1000000]"),
    ("train", "main", ["--synthetic", "bottle", "--batch", str(2 ** 70), "--out", "{tmp}"],
     "--batch must be an integer in [1, 65536]"),
    ("train", "main", ["--synthetic", "bottle", "--width-scale", "1e30", "--out", "{tmp}"],
     "--width-scale must be a finite number in (0, 16]"),
    ("train", "main", ["--synthetic", "bottle", "--lr", "1e30", "--out", "{tmp}"],
     "--lr must be a finite number in (0, 10]"),
    ("train", "main", ["--pretrain", "--pretrain-data", "tasks", "--pretrain-views", str(2 ** 70), "--out", "{tmp}"],
     "--pretrain-views must be an integer in [1, 10000]"),
    ("evaluate", "main", ["--checkpoint", "{tmp}", "--synthetic", "bottle", "--poses", str(2 ** 70),
                          "--out", "{tmp}/e.json"], "--poses must be an integer in [1, 100000]"),
    ("evaluate", "main", ["--checkpoint", "{tmp}", "--synthetic", "bottle", "--tta", str(2 ** 70),
                          "--out", "{tmp}/e.json"], "--tta: must be an integer in 1..1024"),
    ("self_improve", "parse", ["--points", str(2 ** 70)], "--points must be an integer in [1, 1000000]"),
    ("self_improve", "parse", ["--lr", "1e30"], "--lr must be a finite number in (0, 10]"),
    ("rollout", "main", ["--pose", "0.5,0,3.4e38"], "--pose: the yaw 3.4e+38 rad is more than a turn"),
])
def test_scripts_refuse_bad_numbers(script, call, argv, flag, tmp_path, capsys):
    mod = load_script(script)
    argv = [x.replace("{tmp}", str(tmp_path / "out")) for x in argv]
    with pytest.raises(SystemExit) as e:
        getattr(mod, call)(argv)
    assert e.value.code == 2
    err = capsys.readouterr().err
    assert flag in err and "Traceback" not in err
    assert not (tmp_path / "out").exists()  # refused before writing anything


def _out_parser():
    p = argparse.ArgumentParser(prog="t")
    p.add_argument("--out")
    p.add_argument("--json")
    return p


@pytest.fixture
def a_file(tmp_path):
    """A file where a script might be given a folder."""
    f = tmp_path / "results.txt"
    f.write_text("not a folder")
    return f


@pytest.mark.parametrize("argv, msg", [
    (["--out", "{file}"], "--out: {file} is a file; give a folder"),
    (["--out", "{file}/sub"], "--out: cannot create the folder {file}/sub: {file} is a file"),
    (["--json", "{tmp}"], "--json: {tmp} is a folder; give a file name"),
    (["--json", "{file}/r.json"], "--json: cannot create the folder {file}: {file} is a file"),
])
def test_require_writable_refuses(argv, msg, a_file, tmp_path, capsys):
    p = _out_parser()
    argv = [x.format(file=a_file, tmp=tmp_path) for x in argv]
    with pytest.raises(SystemExit) as e:
        require_writable(p, p.parse_args(argv), out="dir", json="file")
    assert e.value.code == 2 and msg.format(file=a_file, tmp=tmp_path) in capsys.readouterr().err


def test_require_writable_tries_a_write_and_refuses_empty_paths(tmp_path, capsys):
    # os.access says yes to root everywhere; a write into /proc fails for root too.
    p = _out_parser()
    cases = [(["--out", ""], "--out: empty path; give a folder"), (["--json", " "], "--json: empty path")]
    if pathlib.Path("/proc/self").exists():
        cases.append((["--out", "/proc/screwjax_out"], "--out: cannot write in /proc"))
    for argv, msg in cases:
        with pytest.raises(SystemExit) as e:
            require_writable(p, p.parse_args(argv), out="dir", json="file")
        assert e.value.code == 2 and msg in capsys.readouterr().err


def test_write_json_writes_non_finite_numbers_as_null(tmp_path):
    import json

    import numpy as np
    from screwjax.cli import write_json
    f = write_json(tmp_path / "r.json", {"a": float("inf"), "b": np.float32("nan"), "c": [np.arange(2), -np.inf]})
    assert json.loads(f.read_text(), parse_constant=lambda c: pytest.fail(f"{c} in the JSON")) == {
        "a": None, "b": None, "c": [[0, 1], None]}


def test_require_writable_accepts_new_paths_and_creates_nothing(tmp_path):
    p = _out_parser()
    a = p.parse_args(["--out", str(tmp_path / "a" / "b"), "--json", str(tmp_path / "c" / "r.json")])
    assert require_writable(p, a, out="dir", json="file") is None
    assert require_writable(p, p.parse_args([]), out="dir", json="file") is None  # unset: skipped
    assert list(tmp_path.iterdir()) == []


@pytest.mark.parametrize("script, call, argv", [
    ("finetune", "parse", ["--out", "{file}"]),
    ("ablate", "parse", ["--out", "{file}"]),
    ("sweep", "parse", ["--out", "{file}"]),
    ("self_improve", "parse", ["--out", "{file}"]),
    ("rollout", "main", ["--out", "{file}/r.json"]),
])
def test_scripts_refuse_an_output_they_could_not_write(script, call, argv, a_file, capsys):
    """A long run must not end in a traceback when it writes its results."""
    with pytest.raises(SystemExit) as e:
        getattr(load_script(script), call)([x.format(file=a_file) for x in argv])
    err = capsys.readouterr().err
    assert e.value.code == 2 and "--out" in err and str(a_file) in err and "Traceback" not in err


@pytest.mark.parametrize("folder, script, argv", [
    ("scripts", "finetune", ["--out", ""]), ("scripts", "finetune", ["--init", "model", "--checkpoint", " "]),
    ("scripts", "sweep_noise", ["--out", ""]), ("scripts", "rollout", ["--plot", ""]),
    ("scripts", "extract_demo", ["", "--out", "x"]), ("benchmarks", "success_region", ["--out", ""]),
    ("benchmarks", "ranking_bound", ["--out", ""]), ("benchmarks", "engine_agreement", ["--out", ""]),
    ("benchmarks", "solver_iterations", ["--out", ""]), ("benchmarks", "uncertainty_calibration", ["--out", ""]),
])
def test_path_flags_refuse_an_empty_path(folder, script, argv, capsys):
    """``pathlib.Path("")`` is ``.``: an empty --out wrote the results into the current folder."""
    err = refused(load_script(script, folder).main, argv, capsys, code=2)
    assert "empty path; give a file or folder name" in err


@pytest.mark.parametrize("argv, msg", [(["--demos", "1"], "--demos must be an integer in [2, 10000], got 1"),
                                       (["--demos", str(2 ** 70)], "--demos must be an integer in [2, 10000]")])
def test_uncertainty_calibration_bounds_its_demos(argv, msg, capsys):
    assert msg in refused(load_script("uncertainty_calibration", "benchmarks").main, argv, capsys, code=2)


def test_device_info_names_the_xla_flags_that_ran(monkeypatch):
    from screwjax.cli import device_info
    monkeypatch.delenv("XLA_FLAGS", raising=False)
    assert "xla_flags" not in device_info()
    # Read when the row is written: jax has started, so the flag itself has no effect here.
    monkeypatch.setenv("XLA_FLAGS", "--xla_gpu_triton_gemm_any=True")
    assert device_info()["xla_flags"] == "--xla_gpu_triton_gemm_any=True"


def _out_of_memory():
    """Raise the genuine XLA error: a 256 TiB array, past x86-64's 128 TiB of user address space,
    so that no machine (not even one that overcommits memory) can give it."""
    import jax
    import jax.numpy as jnp
    jax.jit(lambda: jnp.ones((2**46,), jnp.float32))().block_until_ready()


def test_out_of_memory_exits_with_the_device_size_and_hint():
    from screwjax.cli import exits_on_out_of_memory
    with pytest.raises(SystemExit) as e:
        exits_on_out_of_memory("lower --population")(_out_of_memory)()
    msg = e.value.code
    # (the suite runs on the CPU; on a GPU the card's name follows "gpu", then the preallocation hint)
    assert isinstance(msg, str) and msg.startswith("out of memory on the ")
    assert "one allocation of 262,144.0 GiB failed; lower --population" in msg
    import jax
    if jax.default_backend() == "cpu":
        assert msg == "out of memory on the cpu: one allocation of 262,144.0 GiB failed; lower --population"


def test_numpy_out_of_memory_exits_with_the_host_hint():
    """NumPy's MemoryError (a 2**70-point cloud in train.py) was a traceback."""
    import numpy as np
    from screwjax.cli import exits_on_out_of_memory
    with pytest.raises(SystemExit) as e:
        exits_on_out_of_memory("lower --points", host_hint="lower --batch")(lambda: np.empty(2**46, np.float32))()
    assert e.value.code.startswith("out of memory on the host: Unable to allocate 256. TiB")
    assert e.value.code.endswith("; lower --batch")


@pytest.mark.parametrize("xla, said", [
    ("RESOURCE_EXHAUSTED: Failed to allocate request for 256.00MiB (268435456B) on device ordinal 0",
     "one allocation of 256.0 MiB failed; "),
    ("RESOURCE_EXHAUSTED: Out of memory while trying to allocate 4294967296 bytes.\nBufferAssignment ...",
     "one allocation of 4.0 GiB failed; "),
    ("RESOURCE_EXHAUSTED: some other wording\nmore lines", "RESOURCE_EXHAUSTED: some other wording; "),
])
def test_out_of_memory_message_reads_xla_gpu_sizes_or_quotes_xla(xla, said):
    """XLA's GPU allocator gives its size as ``(NB)``; a wording with no size is quoted (its first
    line), not dropped (on an H200, session 49, a Warp batch's XLA error gave no size)."""
    import jax
    from screwjax.cli import exits_on_out_of_memory

    def out_of_memory():
        raise jax.errors.JaxRuntimeError(xla)

    with pytest.raises(SystemExit) as e:
        exits_on_out_of_memory("lower --population")(out_of_memory)()
    assert f": {said}lower --population" in e.value.code


# Warp's errors, worded as warp-lang 1.18.0 raises them (its warp/_src/context.py); the graph's
# and the stream's are copied from the log of finetune.py on an H100 with XLA given 78.15 and
# 78.85 of the card's 79.65 GiB (session 51), where both were tracebacks.
_GRAPH_OOM = ("Graph creation error: Warp CUDA error 2: out of memory (in function wp_cuda_graph_create_exec, "
              "/builds/omniverse/warp/warp/native/warp.cu:3660)")


@pytest.mark.parametrize("text, wrapped, said", [
    ("Failed to allocate 3221225472 bytes on device 'cuda:0'", True, "MuJoCo Warp could not allocate 3.0 GiB; "),
    ("Failed to allocate 3221225472 bytes on device 'cuda:0'", False, "MuJoCo Warp could not allocate 3.0 GiB; "),
    ("Failed to allocate 3221225472 bytes with CudaManagedAllocator on device 'cuda:0'", False,
     "MuJoCo Warp could not allocate 3.0 GiB; "),
    (_GRAPH_OOM, True, "MuJoCo Warp ran out of memory (Warp CUDA error 2: out of memory); "),
    ("Failed to create stream on device cuda:0", False,
     'MuJoCo Warp could not start on the cpu (Warp: "Failed to create stream on device cuda:0"; '),
    ("Failed to acquire primary context for device cuda:0", False,
     'MuJoCo Warp could not start on the cpu (Warp: "Failed to acquire primary context for device cuda:0"; '),
], ids=["allocator-in-mjx-warp-kernel", "allocator-in-warp", "managed-allocator", "cuda-graph", "stream",
        "context"])
def test_warp_out_of_memory_exits_with_the_memory_split(text, wrapped, said, monkeypatch):
    """Warp out of memory beside XLA, as XLA passes it on from an FFI call (error code UNKNOWN, not
    RESOURCE_EXHAUSTED) or raised directly, exits with what failed and how XLA's share is set."""
    import jax
    from screwjax.cli import exits_on_out_of_memory
    monkeypatch.setenv("XLA_PYTHON_CLIENT_MEM_FRACTION", "0.958")

    def warp_out_of_memory():
        if wrapped:
            raise jax.errors.JaxRuntimeError(f"UNKNOWN: FFI callback error: RuntimeError: {text} "
                                             "[executable_name='jit_fused']")
        raise RuntimeError(text)

    with pytest.raises(SystemExit) as e:
        exits_on_out_of_memory("lower --population")(warp_out_of_memory)()
    msg = e.value.code
    assert said in msg
    assert said.startswith("MuJoCo Warp could not start") or msg.startswith("out of memory on the cpu: ")
    assert msg.endswith("; lower --population; Warp allocates beside XLA, which takes "
                        "XLA_PYTHON_CLIENT_MEM_FRACTION of a GPU at its first use (it is 0.958 here): "
                        "0.5 leaves Warp half")


def test_warp_memory_split_says_xlas_default_where_unset(monkeypatch):
    from screwjax.cli import warp_memory_split
    monkeypatch.delenv("XLA_PYTHON_CLIENT_MEM_FRACTION", raising=False)
    assert "(0.75 when XLA_PYTHON_CLIENT_MEM_FRACTION is unset): 0.5 leaves Warp half" in warp_memory_split()


def test_other_errors_pass_through_the_out_of_memory_guard():
    import jax
    from screwjax.cli import exits_on_out_of_memory

    def internal():
        raise jax.errors.JaxRuntimeError("INTERNAL: something else")

    with pytest.raises(jax.errors.JaxRuntimeError, match="INTERNAL"):
        exits_on_out_of_memory("x")(internal)()

    for other in ("Failed to launch kernel on device 'cuda:0'", "Warp CUDA error 700: an illegal memory access"):
        def other_runtime_error():
            raise RuntimeError(other)

        with pytest.raises(RuntimeError, match=other[:20]):
            exits_on_out_of_memory("x")(other_runtime_error)()
    assert exits_on_out_of_memory("x")(lambda v: v + 1)(1) == 2


# Every entry point that sizes device work from its flags; the hint must name flags it has.
GUARDED = [("scripts", n) for n in ("finetune", "sweep", "ablate", "rollout", "self_improve", "train", "evaluate",
                                    "sweep_noise")] + \
          [("benchmarks", n) for n in ("bench_cem", "bench_pointnet", "engine_agreement", "success_region")]


@pytest.mark.parametrize("folder, name", GUARDED, ids=[n for _, n in GUARDED])
def test_scripts_name_their_own_flags_when_out_of_memory(folder, name, capsys):
    import re
    main = load_script(name, folder).main
    hint = getattr(main, "out_of_memory_hint", None)
    assert hint, f"{folder}/{name}.py: main is not wrapped by exits_on_out_of_memory"
    with pytest.raises(SystemExit) as e:
        main(["--help"])
    assert e.value.code == 0
    helptext = capsys.readouterr().out
    host_hint = getattr(main, "out_of_memory_host_hint", None) or ""
    for flag in re.findall(r"--[a-z][a-z-]*", hint + " " + host_hint):
        assert re.search(rf"{flag}\b", helptext), f"{name}: the hint names {flag}, which --help does not list"
    # A script that can roll out on MuJoCo C and advises --backend c or GPUs has a hint for its
    # host-side batch that does not.
    if re.search(r"--backend\b", helptext) and re.search(r"--backend|--devices", hint):
        assert host_hint, f"{name}: the hint advises --backend / --devices, and there is no host_hint for MuJoCo C"
    assert "--backend" not in host_hint and "--devices" not in host_hint
    # The guard gives host_hint only for the engine main recorded, so a script with one must record
    # it on the path main really takes (test_main_records_its_engine_before_any_rollout).
    assert not host_hint or name in HOST_HINTED, f"{name}: has a host_hint; add it to HOST_HINTED"


class _Reached(Exception):
    """Raised by the stand-in for note_backend: main got there, and nothing heavy ran after."""


# The scripts with a host_hint and the flags that keep their default run out of the tree.
HOST_HINTED = {"finetune": ["--out", "{tmp}/ft"], "ablate": ["--out", "{tmp}/ab"], "rollout": [],
               "self_improve": ["--out", "{tmp}/si"], "sweep": ["--out", "{tmp}/sw"]}


@pytest.mark.parametrize("name", sorted(HOST_HINTED))
def test_main_records_its_engine_before_any_rollout(name, monkeypatch, tmp_path):
    """The out-of-memory guard says host_hint only for the engine main recorded with note_backend,
    so each such script, run with its defaults and ``--backend c``, must reach note_backend with
    ``"c"`` and write nothing before it: the stand-in stops main there. (A script that rolled out
    before recording would also reach it, only slowly; the suite's time is that check.)"""
    import screwjax.cli

    def reached(backend):
        raise _Reached(backend)

    # The scripts bind note_backend when they are loaded, so the stand-in goes in first.
    monkeypatch.setattr(screwjax.cli, "note_backend", reached)
    main = load_script(name).main
    argv = ["--backend", "c"] + [x.format(tmp=tmp_path) for x in HOST_HINTED[name]]
    with pytest.raises(_Reached) as e:
        main(argv)
    assert e.value.args == ("c",)
    assert not list(tmp_path.iterdir()), f"{name} wrote {list(tmp_path.iterdir())} before recording its engine"


@pytest.mark.parametrize("backend", ["mjx", "c"])
def test_finetune_out_of_memory_is_a_clear_exit(backend, monkeypatch, tmp_path, capsys):
    """XLA's error inside a trial: under MJX the hint offers MuJoCo C; under MuJoCo C (where XLA
    still computes the plans) only the flag that sizes the batch."""
    import screwjax.cli
    import screwjax.finetune
    from scripts_util import refused
    monkeypatch.setattr(screwjax.finetune, "run_trial", lambda *a, **k: _out_of_memory())
    # --init gt: the demo's fit and bootstrap (two compiles, about a minute here) are not what is tested
    msg = refused(load_script("finetune").main, ["--backend", backend, "--init", "gt", "--out", str(tmp_path / "ft")],
                  capsys)
    assert "out of memory on the " in msg and "lower --population" in msg
    assert ("--backend c" in msg) == (backend == "mjx"), msg
    if backend == "c":
        assert msg.split("\n")[0].endswith("GiB failed; lower --population"), msg  # (stderr follows)
    assert screwjax.cli._backend_in_use[0] is None  # the guard forgets the engine when main is done


def test_self_improve_refuses_an_out_holding_an_earlier_runs_nets(tmp_path, capsys):
    # orbax skips a save whose step exists: the new run would quietly predict with the old nets.
    mod = load_script("self_improve")
    mod.parse(["--out", str(tmp_path)])  # an empty or new folder is fine
    (tmp_path / "M2" / "regression" / "400").mkdir(parents=True)
    with pytest.raises(SystemExit) as e:
        mod.parse(["--out", str(tmp_path)])
    assert e.value.code == 2
    assert "already holds M2's checkpoints from an earlier run" in capsys.readouterr().err
