"""Small helpers shared by the command-line scripts (cache, seeds, JSON, progress)."""
from __future__ import annotations

import functools
import json
import math
import os
import pathlib
import re
import sys
import time
from typing import Callable, NoReturn, Optional


def setup_jax(cache: bool = True) -> None:
    """Persistent compilation cache (reruns skip MJX/XLA compiles) and quiet logs."""
    os.environ.setdefault("TF_CPP_MIN_LOG_LEVEL", "2")
    import jax
    if cache:
        d = os.environ.get("SCREWJAX_CACHE", str(pathlib.Path.home() / ".cache" / "screwjax" / "jax"))
        pathlib.Path(d).mkdir(parents=True, exist_ok=True)
        jax.config.update("jax_compilation_cache_dir", d)
        jax.config.update("jax_persistent_cache_min_compile_time_secs", 1.0)


def start_distributed(parser) -> None:
    """:func:`setup_jax`, then ``jax.distributed`` from the environment when it is set;
    a malformed environment becomes an argument error instead of a traceback."""
    setup_jax()
    from screwjax import shard
    try:
        shard.maybe_init_distributed()
    except ValueError as e:
        parser.error(str(e))


_BOUNDS = {">= 0": (0.0, False), "> 0": (0.0, True), ">= 1": (1.0, False)}


def require(parser, args, **rules: str) -> None:
    """Refuse out-of-range numeric flags with ``parser.error`` (exit 2, before any compile).

    ``rules``: attribute name -> ``">= 0"``, ``"> 0"``, ``">= 1"``, an inclusive range
    ``"LOW..HIGH"`` (e.g. ``"0..180"``) or one that leaves its low end out, ``"LOW<..HIGH"``
    (``"0<..16"``: above 0, at most 16); the flag is ``--name-with-dashes``. Unset (``None``)
    flags are skipped; NaN and inf are refused (``float("nan") < 0`` is False, so a plain
    comparison would let NaN through).
    """
    import math
    for name, rule in rules.items():
        v = getattr(args, name)
        if v is None:
            continue
        if ".." in rule:
            low_text, high_text = rule.split("..")
            open_low = low_text.endswith("<")
            low_text = low_text.rstrip("<")
            low, high = float(low_text), float(high_text)
            ok = math.isfinite(v) and (low < v if open_low else low <= v) and v <= high
            text = f"in {'(' if open_low else '['}{low_text}, {high_text}]"
        else:
            low, strict = _BOUNDS[rule]
            ok, text = math.isfinite(v) and (v > low if strict else v >= low), rule
        if not ok:
            what = "an integer" if isinstance(v, int) else "a finite number"
            parser.error(f"--{name.replace('_', '-')} must be {what} {text}, got {v}")


# Ranges of the PointNet scripts' size flags. The upper bounds are far past any real run (the paper: 2048
# points, batch 16, lr 1e-3) and low enough that a typo is an argument error rather than NumPy's
# or MLIR's traceback on a size that does not fit an integer, or an allocation that never ends.
NET_SIZE_LIMITS = {"points": "1..1000000", "batch": "1..65536", "width_scale": "0<..16", "lr": "0<..10"}


def require_net_sizes(parser, args) -> None:
    """:func:`require` with :data:`NET_SIZE_LIMITS` on those of ``--points``, ``--batch``,
    ``--width-scale`` and ``--lr`` the script has."""
    require(parser, args, **{k: v for k, v in NET_SIZE_LIMITS.items() if hasattr(args, k)})


# CEMConfig fields -> the flags that set them, for CEMConfig.validate()'s messages.
CEM_FLAGS = {"population": "--population", "elites": "--elites", "epochs": "--epochs", "sigma_s": "--sigma-s",
             "sigma_q": "--sigma-q", "elite_pool": "--elite-pool", "param": "--param"}


def require_cem_config(parser, build):
    """``build()``, a validated :class:`screwjax.cem.CEMConfig`, or ``parser.error`` naming the
    flag whose value ``CEMConfig.validate`` refused (before anything compiles)."""
    try:
        return build()
    except ValueError as e:
        name = str(e).split()[0]
        flag = CEM_FLAGS.get(name)
        parser.error(f"{flag}{str(e)[len(name):]}" if flag else f"CEM settings: {e}")


# jax.random.PRNGKey takes 32 bits: a larger seed aliases a smaller one (2**32 is 0) or overflows.
SEED_MAX = 2**32 - 1
SEED_RANGE = f"0..{SEED_MAX}"


def holds_checkpoints(folder) -> bool:
    """Whether ``folder`` holds orbax checkpoints (step-numbered subfolders), as a training run
    leaves them; a new run must not mistake them for its own (orbax skips a save whose step exists)."""
    folder = pathlib.Path(folder)
    return folder.is_dir() and any(d.name.isdigit() for d in folder.iterdir())


def path_arg(text: str) -> pathlib.Path:
    """``type=`` of a path flag: a :class:`pathlib.Path`, refusing an empty string (argparse's
    exit 2, the flag named), which ``pathlib.Path("")`` would silently turn into ``.``, the
    current folder."""
    import argparse
    if not text.strip():
        raise argparse.ArgumentTypeError("empty path; give a file or folder name")
    return pathlib.Path(text)


def require_writable(parser, args, **kinds: str) -> None:
    """Refuse an output path that could not be written, with ``parser.error`` (exit 2) before
    any work starts, rather than a traceback when the results are written at the end of a run.

    ``kinds``: attribute name -> ``"dir"`` (a folder, created by the script if missing) or
    ``"file"`` (its folder is created if missing; it must not be a folder itself). The flag is
    ``--name-with-dashes``; unset (``None``) flags are skipped, an empty one is refused. Nothing
    is left behind: the nearest existing folder above the path must take a test file, written
    and removed at once (``os.access`` says yes to root everywhere, even in ``/proc``).
    """
    import tempfile
    for name, kind in kinds.items():
        v = getattr(args, name)
        if v is None:
            continue
        flag, path = f"--{name.replace('_', '-')}", pathlib.Path(v)
        if not str(v).strip():
            parser.error(f"{flag}: empty path; give a {'folder' if kind == 'dir' else 'file name'}")
        if kind == "dir" and path.exists() and not path.is_dir():
            parser.error(f"{flag}: {path} is a file; give a folder for the results (created if missing)")
        if kind == "file" and path.is_dir():
            parser.error(f"{flag}: {path} is a folder; give a file name")
        folder = (path if kind == "dir" else path.parent).absolute()
        existing = next(d for d in (folder, *folder.parents) if d.exists())
        if not existing.is_dir():
            parser.error(f"{flag}: cannot create the folder {folder}: {existing} is a file")
        try:
            with tempfile.TemporaryFile(dir=existing):
                pass
        except OSError as e:
            parser.error(f"{flag}: cannot write in {existing} ({e.strerror or e})")


def number_list(parser, flag: str, values, typ: type = float, minimum: float = 0.0,
                maximum: float = float("inf")) -> list:
    """A list of numbers given on the command line, or ``parser.error`` naming ``flag``.

    ``values`` is one string (``"0,2,4"``) or several from ``nargs="+"`` (``["1,2", "3"]``);
    commas and spaces both separate. Each value must parse as ``typ`` (``int`` or ``float``),
    be finite and lie in ``[minimum, maximum]``; at least one is needed. Order is kept, repeats
    dropped.
    """
    import math
    text = " ".join(values) if isinstance(values, (list, tuple)) else str(values)
    kind = "integers" if typ is int else "numbers"
    fmt = (lambda x: str(int(x))) if typ is int else (lambda x: f"{x:g}")
    span = f"in {fmt(minimum)}..{fmt(maximum)}" if math.isfinite(maximum) else f">= {fmt(minimum)}"
    hint = f"{flag}: expected a comma-separated list of {kind} {span}"
    try:
        v = [typ(x) for x in text.replace(",", " ").split()]
    except ValueError:
        parser.error(f"{hint}, got {text!r}")
    if not v or any(not math.isfinite(x) or not minimum <= x <= maximum for x in v):
        parser.error(f"{hint}, got {text!r}")
    return list(dict.fromkeys(v))


def add_grid_args(p, angles: str, offsets: str, directions: int) -> None:
    """``--angles-deg``, ``--offsets-cm``, ``--directions``, ``--seed``: the grid of actions around
    a task's true axis (:func:`screwjax.screw.perturbation_grid`) that the benchmarks roll out."""
    p.add_argument("--angles-deg", default=angles, help=f"axis tilts (deg, 0-180; default {angles})")
    p.add_argument("--offsets-cm", default=offsets,
                   help=f"axis shifts (cm, 0-100; prismatic tasks use 0 only; default {offsets})")
    p.add_argument("--directions", type=int, default=directions,
                   help=f"random directions per cell (>= 1; default {directions})")
    p.add_argument("--seed", type=int, default=0, help="seeds the poses and perturbation directions (default 0)")


# What a benchmark over that grid asks to lower when it runs out of memory
# (:func:`exits_on_out_of_memory`).
GRID_OUT_OF_MEMORY_HINT = "lower --directions, or give fewer --angles-deg / --offsets-cm"


def grid_args(parser, args) -> tuple[list[float], list[float]]:
    """The tilts (deg) and shifts (cm) of :func:`add_grid_args`, checked (``parser.error``), and
    its ``--seed``."""
    require(parser, args, directions=">= 1", seed=SEED_RANGE)
    # A tilt past 180 deg would wrap round to a smaller one; a shift past 1 m leaves any scene.
    return (number_list(parser, "--angles-deg", args.angles_deg, maximum=180.0),
            number_list(parser, "--offsets-cm", args.offsets_cm, maximum=100.0))


# JAX's float32 matmul precisions (``jax.default_matmul_precision``): on an NVIDIA GPU since
# Ampere ``default`` lets matmuls run in TF32; ``high`` is bf16 x 3, ``highest`` full float32.
MATMUL_PRECISIONS = ("default", "high", "highest")


def add_precision_arg(p) -> None:
    """Add ``--matmul-precision`` (one of :data:`MATMUL_PRECISIONS`) to parser ``p``."""
    p.add_argument("--matmul-precision", default="default", choices=MATMUL_PRECISIONS,
                   help="JAX float32 matmul precision for every jit in this run (default: JAX's default, "
                        "TF32 on recent NVIDIA GPUs; see benchmarks/engine_agreement.py)")


def set_precision(args) -> None:
    """Apply ``--matmul-precision`` (``default`` leaves JAX's setting alone, so compiles stay
    the ones every other script makes)."""
    if getattr(args, "matmul_precision", "default") != "default":
        import jax
        jax.config.update("jax_default_matmul_precision", args.matmul_precision)


def add_budget_args(p) -> None:
    """``--budget paper|batched|custom`` and ``--population``, ``--epochs``, ``--elites``
    (resolved by :func:`budget_args`; the budgets are :data:`screwjax.cem.BUDGETS`)."""
    p.add_argument("--budget", choices=["paper", "batched", "custom"], default=None,
                   help="paper: 5 epochs x 5 episodes, 3 elites; batched: 5 x 256, 26 elites; "
                        "custom: --population/--epochs/--elites, each defaulting to the paper's. Default: "
                        "paper, or custom when any of those three is given. A named budget (paper, batched) "
                        "is exactly that budget: giving it together with --population/--epochs/--elites "
                        "is refused, so the JSON's budget is always what ran")
    p.add_argument("--population", type=int, help="episodes per epoch (a custom budget; default 5)")
    p.add_argument("--epochs", type=int, help="CEM epochs (a custom budget; default 5)")
    p.add_argument("--elites", type=int, help="elite set size, 1..population (a custom budget; default 3)")


def budget_args(parser, args) -> None:
    """Resolve :func:`add_budget_args`' flags in place (``args.budget`` becomes ``paper``,
    ``batched`` or ``custom``, the three numbers are filled in), or ``parser.error`` for a named
    budget with any of the numbers given, a number out of range, or elites past the population."""
    from screwjax.cem import BUDGETS
    given = [k for k in ("population", "epochs", "elites") if getattr(args, k) is not None]
    if args.budget in BUDGETS and given:
        P, E, T = BUDGETS[args.budget]
        parser.error(f"--budget {args.budget} is {E} epochs x {P} episodes, {T} elites; it cannot be combined "
                     f"with {', '.join('--' + k for k in given)} (use --budget custom, or leave --budget out, "
                     "to set them)")
    if args.budget is None:
        args.budget = "custom" if given else "paper"
    require(parser, args, population=">= 1", epochs=">= 1", elites=">= 1")
    P, E, T = BUDGETS.get(args.budget, BUDGETS["paper"])
    if args.elites is None and args.population is not None and args.population < T:
        parser.error(f"--population {args.population} is smaller than the paper budget's {T} elites; also give "
                     f"--elites between 1 and {args.population}, or a --population of at least {T}")
    args.population = P if args.population is None else args.population
    args.epochs = E if args.epochs is None else args.epochs
    args.elites = T if args.elites is None else args.elites
    require_elites(parser, args.elites, args.population)


def require_elites(parser, elites, population: int, bound: str = "--population") -> None:
    """Refuse an elite set outside ``1 .. population`` (``None``: unset, skipped); ``bound``
    names what ``population`` is in the message."""
    if elites is not None and not 1 <= elites <= population:
        parser.error(f"--elites must be between 1 and {bound} ({population}), got {elites}")


def add_cem_search_args(p) -> None:
    """The CEM search flags that finetune.py and sweep.py share (defaults of
    :class:`screwjax.cem.CEMConfig`'s paper settings)."""
    p.add_argument("--sigma-s", type=float, default=0.08,
                   help="initial spread of each s_hat component (unitless, ~rad; default 0.08)")
    p.add_argument("--sigma-q", type=float, default=0.015,
                   help="initial spread of each q component, m (default 0.015)")
    p.add_argument("--elite-pool", choices=["all", "epoch"], default="all",
                   help="draw elites from every episode so far (all, Algorithm 1) or this epoch only")
    p.add_argument("--param", choices=["q", "plucker"], default="q",
                   help="perturb the axis point q (default) or the Pl\u00fccker moment m = q x s_hat")


TTA_MAX = 1024  # turned copies of one cloud, each a forward pass


def _tta_count(text: str) -> int:
    try:
        k = int(text)
    except ValueError:
        k = 0
    if not 1 <= k <= TTA_MAX:
        import argparse
        raise argparse.ArgumentTypeError(
            f"must be an integer in 1..{TTA_MAX} (1: no test-time augmentation), got {text!r}")
    return k


def add_tta_arg(p, when: str = "") -> None:
    """``--tta K`` of the scripts that run the regression net; ``None`` stands for
    :data:`screwjax.predict.DEFAULT_TTA` (not imported here: it pulls in jax, and ``--help``
    should stay fast). ``when`` prefixes the help (e.g. ``"--init model only: "``)."""
    p.add_argument("--tta", type=_tta_count, default=None, metavar="K",
                   help=f"{when}average each predicted axis over K yaw turns of its cloud (test-time augmentation; "
                        "default screwjax.predict.DEFAULT_TTA = 8; 1: the plain prediction)")


SOLVER_CAP_MAX = 1000  # MuJoCo C converges within 50,50 on every scene (docs/finetune.md)


def _solver_caps(text: str) -> tuple[int, int]:
    try:
        caps = tuple(int(x) for x in text.split(","))
    except ValueError:
        caps = ()
    if len(caps) != 2 or min(caps) < 1 or max(caps) > SOLVER_CAP_MAX:
        import argparse
        raise argparse.ArgumentTypeError(f"must be two integers in 1..{SOLVER_CAP_MAX}, ITERATIONS,LS_ITERATIONS "
                                         f"(the scenes' own: 4,8), got {text!r}")
    return caps


def add_solver_arg(p) -> None:
    """``--solver ITERS,LS`` of the benchmarks: a what-if of the Newton solver's caps
    (``tasks.base.Task.with_solver``); ``None`` keeps the scenes' own."""
    p.add_argument("--solver", type=_solver_caps, default=None, metavar="ITERS,LS",
                   help="what-if: cap the Newton solver at ITERS iterations and its line search at LS "
                        "(both engines; default: each task's own, 4,8, close_laptop 6,12)")


def require_gl(parser, flag: str = "--video") -> None:
    """``parser.error`` naming ``flag`` unless an offscreen OpenGL render works here
    (:func:`screwjax.render.gl_available`): for a script to call before its rollouts, not after."""
    from screwjax.render import gl_available
    ok, why = gl_available()
    if not ok:
        parser.error(f"{flag}: {why}")


# The depth-camera flags: (attribute, flag, default).
CAMERA_FLAGS = (("camera_size", "--camera-size", "160x160"), ("depth_noise", "--depth-noise", 0.0),
                ("mask_bleed", "--mask-bleed", 0))


def refuse_unused_camera_flags(parser, args, used: bool, who: str) -> None:
    """``parser.error`` for a camera flag set away from its default where no camera runs
    (``used`` False): a cloud from ``--synthetic`` or ``--demo-dir`` would silently ignore
    it, and the results would still record it."""
    if used:
        return
    for attr, flag, default in CAMERA_FLAGS:
        if getattr(args, attr) != default:
            parser.error(f"{flag} applies to {who} only (the simulated depth camera); drop it")


def add_camera_args(p, what: str = "--task") -> None:
    """``--camera-size WxH``, ``--depth-noise M`` and ``--mask-bleed PX`` of the scripts that see an object through
    the simulated depth camera (:class:`screwjax.camera.CameraConfig`; ``train.camera_config``
    turns them into one). ``what`` says which clouds they are for, in the help."""
    d = {attr: default for attr, _, default in CAMERA_FLAGS}
    p.add_argument("--camera-size", default=d["camera_size"],
                   help=f"{what}: depth-camera window WxH pixels (default {d['camera_size']})")
    p.add_argument("--depth-noise", type=float, default=d["depth_noise"], metavar="M",
                   help=f"{what}: m, Gaussian noise along each camera ray (default 0: exact geometry; the paper's "
                        "Orbbec Astra S reads about 0.001 at 0.5-1.2 m, docs/pointnet.md)")
    p.add_argument("--mask-bleed", type=int, default=d["mask_bleed"], metavar="PX",
                   help=f"{what}: grow the object's segmentation mask by PX pixels, so the cloud also holds "
                        "the table just beside and behind the object, as a detector's mask spills over its edge "
                        "(default 0: the exact silhouette)")


def add_pretrained_args(p) -> None:
    """``--pretrained DIR`` and ``--encoder-lr-scale F`` of the scripts that train a regression
    PointNet (train.py, self_improve.py); :func:`check_pretrained` checks them."""
    p.add_argument("--pretrained", metavar="DIR",
                   help="start the regression net's encoder from this classifier checkpoint "
                        "(train.py --pretrain writes one in OUT/classification); default: from scratch")
    p.add_argument("--encoder-lr-scale", type=float, default=1.0,
                   help="--pretrained: the pretrained encoder learns at this fraction of --lr (default 1: "
                        "one learning rate, the paper's; 0: frozen encoder)")


def check_pretrained(parser, args, width_scale: float) -> None:
    """Refuse (``parser.error``) a ``--pretrained`` checkpoint that is missing or whose encoder
    does not fit a regression net of ``width_scale``, and ``--encoder-lr-scale`` without
    ``--pretrained``: before any camera or training compile, not deep inside a run."""
    require(parser, args, encoder_lr_scale=">= 0")
    if args.encoder_lr_scale != 1.0 and not args.pretrained:
        parser.error("--encoder-lr-scale needs --pretrained (it slows the pretrained encoder's learning; "
                     "a net trained from scratch has one learning rate)")
    if not args.pretrained:
        return
    from nets import pointnet as pn
    from screwjax import learn
    try:
        learn.check_pretrained_encoder(args.pretrained, pn.regression_config(width_scale))
    except ValueError as e:
        parser.error(f"--pretrained {args.pretrained}: {e}")


def device_info() -> dict:
    """What ran a result, for its JSON: jax version, backend, devices, CPU count, machine, Python,
    and ``XLA_FLAGS`` when set."""
    import jax
    import platform
    info = {"jax": jax.__version__, "backend": jax.default_backend(),
            "devices": [str(d) for d in jax.devices()], "cpu_count": os.cpu_count(),
            "machine": platform.machine(), "python": platform.python_version()}
    if os.environ.get("XLA_FLAGS"):  # code generation flags change timings: a row says which ran
        info["xla_flags"] = os.environ["XLA_FLAGS"]
    return info


def write_json(path, obj) -> pathlib.Path:
    """Write ``obj`` as indented JSON (numpy scalars and arrays as numbers and lists, NaN and
    +-inf as ``null``, so that every JSON reader takes the file), creating the parent folder;
    returns the path."""
    p = pathlib.Path(path)
    p.parent.mkdir(parents=True, exist_ok=True)
    p.write_text(json.dumps(_finite(json.loads(json.dumps(obj, default=_default))), indent=2,
                            allow_nan=False))
    return p


def finite_number(v) -> bool:
    """Whether ``v``, a value read from a JSON file, is a finite int or float (not a bool,
    ``None`` or NaN): the numbers a table reader may format."""
    return isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v)


def read_json_object(path, what: str) -> dict:
    """The JSON object in file ``path``, or ``ValueError`` naming the file, what is wrong with it
    (missing, a folder, unreadable, not JSON, not an object) and ``what`` it should be (e.g.
    ``"an eval.json written by scripts/evaluate.py"``): inputs a user hands to a script."""
    import json as _json
    p = pathlib.Path(path)
    try:
        text = p.read_text(encoding="utf-8")
    except FileNotFoundError:
        raise ValueError(f"{p}: no such file; expected {what}") from None
    except IsADirectoryError:
        raise ValueError(f"{p}: is a folder, not a file; expected {what}") from None
    except UnicodeDecodeError as e:
        raise ValueError(f"{p}: not valid JSON (not UTF-8 text: {e}); expected {what}") from None
    except OSError as e:
        raise ValueError(f"{p}: cannot be read ({e.strerror or e}); expected {what}") from None
    try:
        obj = _json.loads(text)
    except ValueError as e:
        raise ValueError(f"{p}: not valid JSON ({e}); expected {what}") from None
    if not isinstance(obj, dict):
        raise ValueError(f"{p}: holds a JSON {type(obj).__name__}, not an object; expected {what}")
    return obj


def _finite(o):
    """``o`` (parsed JSON) with non-finite floats replaced by ``None``."""
    import math
    if isinstance(o, float):
        return o if math.isfinite(o) else None
    if isinstance(o, dict):
        return {k: _finite(v) for k, v in o.items()}
    if isinstance(o, list):
        return [_finite(v) for v in o]
    return o


def _default(o):
    import numpy as np
    if isinstance(o, (np.floating, np.integer)):
        return o.item()
    if isinstance(o, np.ndarray):
        return o.tolist()
    raise TypeError(f"not JSON serialisable: {type(o)}")


def task_names(parser, names, flag: str = "--tasks", allow_all: bool = True, one: bool = False) -> list[str]:
    """Task names from a comma string or a list (``nargs="+"``; commas and spaces both separate,
    repeats dropped); ``all`` (when allowed) means every task. An unknown name, none, or (with
    ``one``) more than one is an argument error that names ``flag`` and lists what is accepted."""
    from tasks import TASKS
    text = " ".join(names) if isinstance(names, (list, tuple)) else str(names)
    names = list(dict.fromkeys(text.replace(",", " ").split()))
    if allow_all and names == ["all"]:
        return list(TASKS)
    accepted = ", ".join(TASKS) + (", all" if allow_all else "")
    if allow_all and "all" in names:
        parser.error(f"{flag}: 'all' already means every task; give it alone or list tasks "
                     f"({', '.join(TASKS)})")
    if not names:
        parser.error(f"{flag}: give at least one task; accepted: {accepted}")
    for t in names:
        if t not in TASKS:
            parser.error(f"{flag}: unknown task {t!r}; accepted: {accepted}")
    if one and len(names) > 1:
        parser.error(f"{flag}: give one task, got {len(names)} ({', '.join(names)})")
    return list(names)


def fail(parser, msg: str) -> NoReturn:
    """Exit with a clear argument error (no traceback)."""
    parser.error(msg)


def out_of_memory_message(err: BaseException, hint: str, host_hint: Optional[str] = None,
                         backend: Optional[str] = None) -> str:
    """The message for XLA's ``RESOURCE_EXHAUSTED`` error ``err``, MuJoCo Warp running out of memory
    beside XLA (``WARP_OUT_OF_MEMORY``) or failing to start on the GPU (``WARP_CANNOT_START``), or
    :class:`screwjax.memory.TooLargeForDevice` (found before
    compiling): which device ran out, how large the allocation that failed was (GiB or MiB, where
    the error says) or what the batch needs, and
    ``hint`` (the script's flags that set the sizes), or ``host_hint`` where given and ``backend``
    (the engine the script resolved, see :func:`note_backend`) is ``"c"``: advice to shard over
    GPUs or to switch to ``--backend c`` does not apply there; on a GPU after XLA's error also the other usual cause, a second JAX
    process that has preallocated most of the card's memory."""
    import jax
    from screwjax.memory import TooLargeForDevice, device_name
    advice = host_hint if host_hint and backend == "c" else hint
    if isinstance(err, TooLargeForDevice):
        return f"out of memory on the {err.where}: {err}; {advice}"
    if isinstance(err, MemoryError):  # NumPy's, on the host, whichever engine runs
        return f"out of memory on the host: {err}; {host_hint or hint}"
    text, dev = str(err), device_name()
    where = f"out of memory on the {dev}"
    # "allocate 123 bytes" (XLA's CPU client, Warp) or "... request for 2.00GiB (2147483648B)"
    # (XLA's GPU allocator); Warp's message always has its size.
    m = re.search(r"allocat\w* (\d+) bytes|\((\d+)B\)", text)
    n = int(m.group(1) or m.group(2)) if m else 0
    size = f"{n / 2**30:,.1f} GiB" if n >= 2**30 else f"{n / 2**20:,.1f} MiB"
    warp_said = warp_memory_error(text)
    if warp_said:
        if warp_said.re is WARP_CANNOT_START:
            # Warp's exception gives no reason; CUDA's is the "Warp CUDA error" line Warp printed
            # before it (out of memory, on an H100 whose XLA had 78.85 of its 79.65 GiB, session 51).
            what = (f"MuJoCo Warp could not start on the {dev} (Warp: \"{warp_said.group(0)}\"; "
                    "the \"Warp CUDA error\" line printed above gives CUDA's reason: \"out of memory\" there "
                    "means XLA's share leaves Warp too little)")
        elif m:
            what = f"{where}: MuJoCo Warp could not allocate {size}"
        else:
            what = f"{where}: MuJoCo Warp ran out of memory ({warp_said.group(0)})"
        return f"{what}; {advice}; {warp_memory_split()}"
    if m:
        what = f"one allocation of {size} failed; "
    else:  # XLA's own first line, so that nothing it said is lost
        lines = text.strip().splitlines()
        what = f"{lines[0][:300]}; " if lines else ""
    msg = f"{where}: {what}{advice}"
    if jax.default_backend() == "gpu":
        msg += ("; if another JAX process shares this GPU, each preallocates 75% of its memory: "
                "set XLA_PYTHON_CLIENT_PREALLOCATE=false in both")
    return msg


# MuJoCo Warp's errors (warp-lang 1.18.0, warp/_src/context.py) for the memory it takes outside
# XLA's buffers: its allocator's, and any CUDA call's error 2 (cudaErrorMemoryAllocation), e.g. a
# CUDA graph's ("Graph creation error: Warp CUDA error 2: out of memory (in function
# wp_cuda_graph_create_exec, ...)", seen on an H100 in session 51). Inside MJX-Warp's kernels (XLA
# FFI calls) they reach the script as XLA's "UNKNOWN: FFI callback error: RuntimeError: ...", not as
# RESOURCE_EXHAUSTED.
WARP_OUT_OF_MEMORY = re.compile(r"Failed to allocate \d+ bytes (?:with \w+ )?on device '[^']*'"
                                r"|Warp CUDA error 2: out of memory")
# Warp failing to set up its CUDA context, streams or events, at the first Warp kernel a trace
# meets: its exception names no cause (session 51, an H100 with 0.8 GiB left beside XLA: "Failed to
# create stream on device cuda:0", after Warp printed "Warp CUDA error 2: out of memory").
WARP_CANNOT_START = re.compile(r"Failed to (?:create stream|create event) on device \S+"
                               r"|Failed to acquire primary context for device \S+")


def warp_memory_error(text: str) -> Optional[re.Match]:
    """Where ``text`` (an exception's) is MuJoCo Warp out of memory or unable to start, the match
    of ``WARP_OUT_OF_MEMORY`` or ``WARP_CANNOT_START`` in it; else None."""
    return WARP_OUT_OF_MEMORY.search(text) or WARP_CANNOT_START.search(text)


def warp_memory_split() -> str:
    """How XLA's share of the GPU leaves MuJoCo Warp its memory, with this process's setting."""
    frac = os.environ.get("XLA_PYTHON_CLIENT_MEM_FRACTION")
    now = f"it is {frac} here" if frac else "0.75 when XLA_PYTHON_CLIENT_MEM_FRACTION is unset"
    return ("Warp allocates beside XLA, which takes XLA_PYTHON_CLIENT_MEM_FRACTION of a GPU at its first "
            f"use ({now}): 0.5 leaves Warp half")


# ``--backend``'s choices: screwjax.engines.BACKENDS, spelled out here because importing the
# engines (and jax) would cost every --help about 3 s (tests/test_engines.py keeps the two equal).
BACKEND_CHOICES = ("auto", "mjx", "mjx-warp", "c")


def add_backend_arg(p: argparse.ArgumentParser, default: str, what: str) -> None:
    """``--backend`` (:data:`BACKEND_CHOICES`): ``what`` says what the script's choices mean, then
    the Warp implementation and the default."""
    p.add_argument("--backend", choices=BACKEND_CHOICES, default=default,
                   help=f"{what}; mjx-warp: MJX's MuJoCo Warp implementation, the fastest on a GPU "
                        f"(needs warp-lang: pip install 'screwjax[warp]') (default {default})")


def add_mjx_backend_arg(p: argparse.ArgumentParser, what: str) -> None:
    """``--mjx-backend``, for the benchmarks that time or check MJX beside C: ``mjx`` (its JAX
    implementation, the default) or ``mjx-warp``; ``what`` says what it picks."""
    p.add_argument("--mjx-backend", choices=[b for b in BACKEND_CHOICES if b.startswith("mjx")], default="mjx",
                   help=f"{what}: mjx (MJX's JAX implementation, default) or mjx-warp (its MuJoCo Warp "
                        f"implementation; needs warp-lang: pip install 'screwjax[warp]')")


# The rollout engine ("mjx", "mjx-warp" or "c") the running script's main resolved (note_backend), read by
# exits_on_out_of_memory: a decorator cannot see the flags that main parses.
_backend_in_use: list[Optional[str]] = [None]


def note_backend(name: str, flag: str = "--backend") -> str:
    """Resolve ``name`` (``auto``, ``mjx``, ``mjx-warp`` or ``c``: :func:`screwjax.engines.resolve_backend`) and
    remember it for the running script's out-of-memory message (:func:`exits_on_out_of_memory`):
    under MuJoCo C any such error, XLA's too, gets the script's ``host_hint``. Returns ``"mjx"``,
    ``"mjx-warp"`` or ``"c"``; exits with the reason (``SystemExit``, naming ``flag``) for a backend
    that cannot run here."""
    from screwjax.engines import resolve_backend
    try:
        _backend_in_use[0] = resolve_backend(name)
    except ValueError as e:  # an unknown name, or mjx-warp without Warp: say so, no traceback
        raise SystemExit(f"error: {flag} {name}: {e}") from None
    return _backend_in_use[0]


def devices_mesh(parser, backend: str, devices: Optional[int], main_proc: bool = True):
    """The mesh that shards each population over ``--devices`` devices, for a script's resolved
    ``backend`` (:func:`note_backend`): a ``jax.sharding.Mesh`` under ``mjx`` (``devices`` None: all
    local devices, :func:`screwjax.shard.make_mesh`); None, unsharded, under the others. There
    ``--devices`` above 1 is refused under ``mjx-warp`` (it runs on one device) and noted, then
    ignored, under ``c`` (its threads are CPU cores). Exits naming ``--devices`` for a count the
    machine does not have."""
    if backend == "mjx":
        from screwjax import shard
        try:
            return shard.make_mesh(devices)
        except ValueError as e:
            parser.error(f"--devices: {e}")
    if devices not in (None, 1):
        if backend == "mjx-warp":
            parser.error(f"--devices {devices}: sharding needs --backend mjx; mjx-warp runs on one device")
        if main_proc:
            print(f"note: --devices {devices} ignored: the MuJoCo C engine runs on CPU threads "
                  f"(use --backend mjx to shard over devices)", flush=True)
    return None


def exits_on_out_of_memory(hint: str, host_hint: Optional[str] = None) -> Callable[[Callable], Callable]:
    """Decorator for a script's ``main``: XLA's ``RESOURCE_EXHAUSTED`` (a population, batch or
    camera too large for the device), MuJoCo Warp out of memory or unable to start beside XLA
    (``WARP_OUT_OF_MEMORY``, ``WARP_CANNOT_START``, under ``--backend mjx-warp``), NumPy's ``MemoryError`` on the host and
    :class:`screwjax.memory.TooLargeForDevice` become
    ``SystemExit`` with :func:`out_of_memory_message` (exit status 1, no traceback from inside
    JAX). ``hint`` names the flags to lower, e.g. ``"lower --population"``; ``host_hint``, for
    scripts with ``--backend``, what to say when ``main`` has called :func:`note_backend` and it
    resolved to ``"c"`` (MuJoCo C's batch too large for the host, or XLA's plans or archive beside
    it). Other errors pass through unchanged."""
    def wrap(main: Callable) -> Callable:
        @functools.wraps(main)
        def run(*args, **kwargs):
            outer, _backend_in_use[0] = _backend_in_use[0], None
            try:
                return main(*args, **kwargs)
            except Exception as e:
                # jax and screwjax.memory are looked up only now: importing jax up front would
                # cost every --help and every argument error about 3 s. Neither error can come
                # from a module that was never imported.
                jax, mem = sys.modules.get("jax"), sys.modules.get("screwjax.memory")
                too_large = mem is not None and isinstance(e, mem.TooLargeForDevice)
                xla_oom = (jax is not None and isinstance(e, jax.errors.JaxRuntimeError)
                           and "RESOURCE_EXHAUSTED" in str(e))
                warp_oom = isinstance(e, RuntimeError) and warp_memory_error(str(e))
                if not (too_large or xla_oom or warp_oom or isinstance(e, MemoryError)):
                    raise
                raise SystemExit(out_of_memory_message(e, hint, host_hint, _backend_in_use[0])) from None
            finally:
                _backend_in_use[0] = outer
        run.out_of_memory_hint, run.out_of_memory_host_hint = hint, host_hint
        return run
    return wrap


class Timer:
    """``with Timer() as t: ...``; afterwards ``t.dt`` is the wall time in seconds."""

    def __enter__(self):
        self.t0 = time.perf_counter()
        return self

    def __exit__(self, *a):
        self.dt = time.perf_counter() - self.t0


def eprint(*a) -> None:
    """Print to stderr, flushed (progress and warnings, apart from a script's results)."""
    print(*a, file=sys.stderr, flush=True)
