"""Two rollout engines for one episode definition: MJX (``vmap`` of ``lax.scan``) and
MuJoCo C (``mujoco.rollout`` with one thread per core). MJX runs its JAX implementation
(backend ``mjx``) or its MuJoCo Warp implementation (``mjx-warp``: the same ``mjx.step`` API and
episode, stepped by Warp kernels; needs ``warp-lang``, see :func:`check_warp`).

Both take a batch of :class:`screwjax.episode.Plan` and return the same trace:
``sensordata`` every ``timing.record_every`` steps ``(B, R, nsensordata)`` and a finite
flag ``(B, R)``. Scoring (:func:`screwjax.reward.episode_signals`) never knows which
engine ran. ``auto`` picks MJX when a GPU/TPU is present and C on a CPU.
"""
from __future__ import annotations

import functools
import os
import threading
from typing import Callable, NamedTuple, Optional

import jax
import jax.numpy as jnp
import numpy as np

from screwjax.episode import Plan, Timing, control_sequence, controls_at, initial_hand_qpos
from screwjax.memory import check_fits

BACKENDS = ("mjx", "mjx-warp", "c", "auto")
# The MJX backends (MJXEngine: a rollout is one jit call) and the MJX implementation of each.
MJX_IMPLS = {"mjx": "jax", "mjx-warp": "warp"}
MJX_BACKENDS = tuple(MJX_IMPLS)
# MJX 3.17 carries MuJoCo Warp and needs this NVIDIA Warp release for it.
WARP_VERSION = "1.18.0"


class Trace(NamedTuple):
    """A batch of recorded episodes: the sensors every ``Timing.record_every`` steps."""

    sensordata: jax.Array  # (B, R, nsensordata)
    finite: jax.Array  # (B, R) bool


def resolve_backend(name: str) -> str:
    """``mjx``, ``mjx-warp`` or ``c`` for a backend name; ``auto`` is MJX (its JAX
    implementation) on a GPU or TPU, MuJoCo C on a CPU. Raises ``ValueError`` listing the
    accepted names, or :func:`check_warp`'s for ``mjx-warp`` without Warp."""
    if name not in BACKENDS:
        raise ValueError(f"unknown backend {name!r}; accepted: {', '.join(BACKENDS)}")
    if name == "auto":
        return "mjx" if jax.default_backend() in ("gpu", "cuda", "rocm", "tpu") else "c"
    if name == "mjx-warp":
        check_warp()
    return name


def check_warp() -> None:
    """Raise ``ValueError`` saying what to install unless MJX's Warp implementation can load:
    ``warp-lang`` importable at the version MJX 3.17 was built against."""
    from importlib import metadata
    try:
        have = metadata.version("warp-lang")
    except metadata.PackageNotFoundError:
        have = None
    if have != WARP_VERSION:
        found = "is not installed" if have is None else f"is {have}"
        raise ValueError(f"backend 'mjx-warp' (MJX's MuJoCo Warp implementation) needs "
                         f"warp-lang=={WARP_VERSION}, which {found}: pip install 'screwjax[warp]' "
                         f"(a CUDA GPU, or slowly a CPU); accepted backends without it: mjx, c, auto")


def _initial_qpos(m, plan: Plan, finger_open: float):
    """Initial ``qpos`` for one plan: wrists at pre-grasp, fingers open, objects at rest."""
    ql, qr = initial_hand_qpos(plan)
    qpos = jnp.asarray(m.qpos0, plan.left_pre.dtype)
    adr = lambda n: int(m.joint(n).qposadr[0])
    qpos = qpos.at[adr("l_free"):adr("l_free") + 7].set(ql)
    qpos = qpos.at[adr("r_free"):adr("r_free") + 7].set(qr)
    for f in ("l_fa", "l_fb", "r_fa", "r_fb"):
        qpos = qpos.at[adr(f)].set(finger_open)
    return qpos


# jaxlib < 0.11 on a CPU: a vmapped batch of Cholesky factorisations (MJX factors the mass
# matrix and the Newton Hessian every step) large enough for jaxlib's LAPACK kernel to split it
# over XLA's intra-op thread pool can deadlock that pool when two such factorisations run at
# once (measured on the 2-core CPU: stir, nv = 23, hangs at 0 % CPU from 64 rollouts and runs at
# 32; the tasks with nv = 17-19 ran 120). jaxlib 0.11 reportedly runs the kernel inline (not
# checked here: no jaxlib 0.11 installs on this CPU). Such batches are
# rolled out in sequential chunks of at most this many rollouts of an nv = 23 model (scaled by
# (23 / nv)^3, the factorisation's work).
_CPU_CHOLESKY_SAFE = (32, 23)


def cpu_chunk(nv: int) -> Optional[int]:
    """Rollouts per vmapped chunk for MJX on this machine: ``None`` (no chunks) except on a
    CPU backend with jaxlib < 0.11 (see ``_CPU_CHOLESKY_SAFE``)."""
    import jaxlib
    major_minor = tuple(int(x) for x in jaxlib.__version__.split(".")[:2])
    if jax.default_backend() != "cpu" or major_minor >= (0, 11):
        return None
    n, nv_ref = _CPU_CHOLESKY_SAFE
    return max(1, int(n * (nv_ref / max(nv, 1)) ** 3))


def tree_bytes(tree) -> int:
    """Bytes of the arrays (or ``jax.ShapeDtypeStruct`` shapes) of a pytree."""
    return sum(int(np.prod(x.shape)) * np.dtype(x.dtype).itemsize for x in jax.tree.leaves(tree))


def check_batch_fits(plans: Plan, nrecord: int, nsensordata: int, host: bool = False, extra_per_rollout: int = 0,
                     what: Optional[str] = None, states_bytes: int = 0) -> None:
    """Raise :class:`screwjax.memory.TooLargeForDevice` if a batch's plans ``(B, ...)`` and its
    trace (``(B, nrecord, nsensordata)`` float32 sensors and ``(B, nrecord)`` finite flags), plus
    ``extra_per_rollout`` bytes each and ``states_bytes`` for the simulation states alive at once
    (:meth:`MJXEngine.states_bytes`), alone exceed the memory of the first device (``host=True``:
    of the host). Works on tracers: it runs while tracing, before XLA compiles the rollout."""
    n = jax.tree.leaves(plans)[0].shape[0]
    need = (tree_bytes(plans) + n * (nrecord * (4 * nsensordata + 1) + int(extra_per_rollout))
            + int(states_bytes))
    if what is None:
        what = ("their plans, recorded sensors and simulation states" if states_bytes
                else "their plans and recorded sensors")
    check_fits(need, f"{n:,} rollouts at once ({what}, {need / max(n, 1) / 1024:.1f} KiB each"
                     f"{'' if states_bytes else ', before any simulation state'})", host=host)


# MuJoCo C's mjMAXVAL: C treats a larger |qpos|, |qvel| or |qacc| as diverged and resets that
# simulation, so MJX calls such a state diverged too (a finite 1e12 m is no physics either).
MAX_STATE_VALUE = 1e10


def state_is_sane(qpos: jax.Array, qvel: jax.Array, qacc: jax.Array) -> jax.Array:
    """Scalar bool: every entry of ``qpos``, ``qvel`` and ``qacc`` is finite and at most
    :data:`MAX_STATE_VALUE` in magnitude (MuJoCo C's own divergence test)."""
    ok = lambda x: jnp.all(jnp.isfinite(x) & (jnp.abs(x) <= MAX_STATE_VALUE))
    return ok(qpos) & ok(qvel) & ok(qacc)


def grasp_records(timing: Timing, m, m_grasp) -> int:
    """How many of an episode's records are stepped with ``m_grasp``: those before the
    manipulation starts, or none when ``m_grasp`` is ``None`` or ``m`` itself."""
    return 0 if m_grasp is None or m_grasp is m else timing.manip_start // timing.record_every


# MJX's Warp implementation allocates contacts and constraint rows up front (JAX's sizes them
# from the model): per world, this many times the JAX implementation's maximum. Warp's convex
# collisions can return more contacts a pair than JAX's, and a world past either cap is marked
# failed (``MJXEngine._fits``) rather than stepped without the contacts it lost.
_WARP_HEADROOM = 4
# Warp prints a line whenever a Newton or line-search iteration cap is reached; the scenes' caps
# are reached by design (MuJoCo C, which stops there too, says nothing), so only the overflows
# of its preallocated buffers are reported.
_WARP_QUIET = ("ITERATIONS", "LS_ITERATIONS")


class MJXEngine:
    """Batched rollouts in MJX; one jit-compiled function per (model, timing, batch shape).

    ``chunk``: rollouts per vmapped chunk (the batch then runs as a sequential ``lax.map`` of
    chunks inside the same jit), ``None`` for one vmap of the whole batch; ``"auto"``:
    :func:`cpu_chunk` of the model (the JAX implementation's; Warp's runs unchunked).
    ``m_grasp``: the model of the steps before the manipulation (``Task.grasp_model``: the same
    scene with other solver caps), ``None`` for ``m`` throughout; a second model is a second step
    function in the episode's compile. ``impl``: ``"jax"`` or ``"warp"`` (MJX's MuJoCo Warp
    implementation: backend ``mjx-warp``).
    """

    def __init__(self, m, timing: Timing, finger_open: float, chunk: Optional[int] | str = "auto",
                 m_grasp=None, impl: str = "jax"):
        from mujoco import mjx
        names = {v: k for k, v in MJX_IMPLS.items()}
        if impl not in names:
            raise ValueError(f"impl must be one of {', '.join(map(repr, names))}, got {impl!r}")
        self.impl, self.name = impl, names[impl]  # name: the backend's
        self.m = m
        self.timing = timing
        self.finger_open = finger_open
        self.grasp_records = grasp_records(timing, m, m_grasp)
        self.m_grasp = m_grasp if self.grasp_records else m
        if impl == "warp":
            check_warp()
            self.mx, self.mx_grasp = (_put_warp_model(x) for x in (m, self.m_grasp))
            self.chunk = None if chunk == "auto" else chunk
            dj = mjx.make_data(m, impl="jax")
            self.warp_ncon = _WARP_HEADROOM * max(int(dj._impl.ncon), 1)
            self.warp_njmax = _WARP_HEADROOM * max(int(dj._impl.nefc), 1)
            self.warp_fatal = _warp_overflows()
            self._warp_data = warp_data_maker(m, self.warp_ncon, self.warp_njmax)
        else:
            self.mx = mjx.put_model(m)
            self.mx_grasp = mjx.put_model(m_grasp) if self.grasp_records else self.mx
            self.chunk = cpu_chunk(m.nv) if chunk == "auto" else chunk
        # One world's Data (Warp's with its preallocated contacts and constraint rows), which a
        # rollout carries through its scan.
        self.state_bytes = tree_bytes(jax.eval_shape(lambda: self._data(1)))
        self._run = jax.jit(self._batched)

    def states_bytes(self, n: int) -> int:
        """Bytes of the simulation states alive at once in a batch of ``n`` rollouts: one
        :attr:`state_bytes` a rollout of a vmapped chunk (the whole batch when unchunked)."""
        return self.state_bytes * (n if self.chunk is None else min(n, self.chunk))

    def check_fits(self, plans: Plan) -> None:
        """:func:`check_batch_fits` in the device's memory: plans ``(B, ...)`` (arrays, tracers or
        ``jax.ShapeDtypeStruct``), their traces and the simulation states alive at once."""
        n = jax.tree.leaves(plans)[0].shape[0]
        check_batch_fits(plans, self.timing.nrecord, self.m.nsensordata, states_bytes=self.states_bytes(n))

    def _batched(self, plans: Plan) -> tuple[jax.Array, jax.Array]:
        n = jax.tree.leaves(plans)[0].shape[0]
        # Shapes are known while tracing (a device's share of a population under shard_map),
        # so a hopeless batch stops here rather than after compiling.
        self.check_fits(plans)
        if self.chunk is None or n <= self.chunk:
            return jax.vmap(functools.partial(self._one, worlds=n))(plans)
        return jax.lax.map(functools.partial(self._one, worlds=self.chunk), plans, batch_size=self.chunk)

    def _data(self, worlds: int):
        from mujoco import mjx
        if self.impl == "jax":
            return mjx.make_data(self.mx)
        # Warp's contact buffer is shared by the worlds of one vmapped call.
        return self._warp_data(worlds * self.warp_ncon)

    def _fits(self, d) -> jax.Array:
        """Scalar bool: no overflow of Warp's preallocated buffers (contacts, constraint rows,
        collision work) this step or before: those drop contacts or rows, unlike an iteration cap."""
        if self.impl == "jax":
            return jnp.bool_(True)
        return jnp.all((d._impl.overflow & self.warp_fatal) == 0)

    def _one(self, plan: Plan, worlds: int) -> tuple[jax.Array, jax.Array]:
        from mujoco import mjx
        tm, mx, n0 = self.timing, self.mx, self.grasp_records
        d = self._data(worlds)
        d = d.replace(qpos=_initial_qpos(self.m, plan, self.finger_open).astype(d.qpos.dtype))
        c0 = controls_at(plan, 0, tm, self.finger_open)
        d = d.replace(mocap_pos=c0.mocap_pos, mocap_quat=c0.mocap_quat, ctrl=c0.ctrl)
        d = mjx.forward(self.mx_grasp, d)

        def records(model, d, rs):
            def step(carry, t):
                d, fits = carry
                c = controls_at(plan, t, tm, self.finger_open)
                d = d.replace(ctrl=c.ctrl, mocap_pos=c.mocap_pos, mocap_quat=c.mocap_quat)
                d = mjx.step(model, d)
                return (d, fits & self._fits(d)), None

            def record(carry, r):
                ts = r * tm.record_every + jnp.arange(tm.record_every)
                (d, fits), _ = jax.lax.scan(step, carry, ts)
                ok = state_is_sane(d.qpos, d.qvel, d.qacc) & fits
                return (d, fits), (d.sensordata, ok)

            return jax.lax.scan(record, (d, jnp.bool_(True)), rs)

        if not n0:
            return records(mx, d, jnp.arange(tm.nrecord))[1]
        # Two scans, not a cond in one: the solver caps are static, and a cond on the step
        # index would compile both step functions anyway.
        carry, (sd0, ok0) = records(self.mx_grasp, d, jnp.arange(n0))
        _, (sd1, ok1) = records(mx, carry[0], jnp.arange(n0, tm.nrecord))
        return jnp.concatenate([sd0, sd1]), jnp.concatenate([ok0, ok1 & carry[1]])

    def rollout(self, plans: Plan) -> Trace:
        """Roll out plans ``(B, ...)`` (simulation frame) in one jit call (compiled per batch size)."""
        sd, ok = self._run(plans)
        return Trace(sd, ok)


_WARNINGS = {"count": 0, "first": None}
_WARN_LOCK = threading.Lock()


def _count_warning(msg: str) -> None:
    with _WARN_LOCK:
        _WARNINGS["count"] += 1
        if _WARNINGS["first"] is None:
            _WARNINGS["first"] = str(msg).strip()


def install_warning_counter() -> bool:
    """Count MuJoCo C warnings (:func:`physics_warnings`) instead of printing them, unless
    a handler is already installed. Returns whether this call installed it."""
    import mujoco
    if mujoco.get_mju_user_warning() is not None:
        return False
    mujoco.set_mju_user_warning(_count_warning)
    return True


def valid_until_diverged(time: np.ndarray, state: np.ndarray) -> np.ndarray:
    """``(B, T)`` bool: True while a C rollout is finite and its time still advances.

    ``time (B, T)`` s and ``state (B, T, S)`` from ``mujoco.rollout``. MuJoCo C resets a
    diverged simulation to ``qpos0`` (its time jumps back to 0) instead of producing NaN,
    so a non-increasing time marks the divergence; everything after it is invalid too.
    """
    advancing = np.concatenate([np.ones((time.shape[0], 1), bool), np.diff(time, axis=1) > 0], 1)
    ok = advancing & np.all(np.isfinite(state), -1)
    return np.minimum.accumulate(ok, axis=1)


def physics_warnings() -> tuple[int, Optional[str]]:
    """``(count, first message)`` of MuJoCo C warnings since start-up (see :class:`CEngine`)."""
    with _WARN_LOCK:
        return _WARNINGS["count"], _WARNINGS["first"]


class CEngine:
    """Batched rollouts in MuJoCo C via ``mujoco.rollout.Rollout`` (threads over the batch).

    A diverging rollout makes MuJoCo print "Nan, Inf or huge value in QACC" (and append to
    ``MUJOCO_LOG.TXT`` in the working directory) and reset that simulation; the trace below
    marks such rollouts failed (``nan``) anyway, so unless a handler is already installed
    the engine counts these warnings instead (:func:`physics_warnings`) and callers report
    the count once.
    """

    name = "c"

    def __init__(self, m, timing: Timing, finger_open: float, nthread: int | None = None,
                 chunk: int = 256, m_grasp=None):
        import mujoco
        from mujoco import rollout as mjrollout
        self.mujoco = mujoco
        self.m = m
        # The steps before the manipulation run with m_grasp (MJXEngine's m_grasp), as a first
        # mujoco.rollout call whose last state starts the second.
        self.grasp_steps = grasp_records(timing, m, m_grasp) * timing.record_every
        self.m_grasp = m_grasp if self.grasp_steps else m
        self.timing = timing
        self.finger_open = finger_open
        self.nthread = nthread or os.cpu_count() or 1
        self.chunk = chunk
        self._datas = [mujoco.MjData(m) for _ in range(self.nthread)]
        self._pool = mjrollout.Rollout(nthread=self.nthread)
        install_warning_counter()
        self.spec = int(mujoco.mjtState.mjSTATE_CTRL | mujoco.mjtState.mjSTATE_MOCAP_POS
                        | mujoco.mjtState.mjSTATE_MOCAP_QUAT)
        self._controls = jax.jit(jax.vmap(self._controls_one))

    def model_at(self, step: int):
        """The model that steps physics step ``step`` (0-based): ``m_grasp`` before the
        manipulation, ``m`` after (``m`` throughout without a grasp model)."""
        return self.m_grasp if step < self.grasp_steps else self.m

    def _controls_one(self, plan: Plan):
        c = control_sequence(plan, self.timing, self.finger_open)
        T = self.timing.nstep
        ctrl = jnp.concatenate([c.ctrl, c.mocap_pos.reshape(T, -1), c.mocap_quat.reshape(T, -1)], -1)
        return _initial_qpos(self.m, plan, self.finger_open), ctrl

    def controls(self, plans: Plan) -> tuple[np.ndarray, np.ndarray]:
        """Initial joint positions ``(B, nq)`` and the control vector of every step
        ``(B, nstep, nu + 7 nmocap)`` (actuator controls, mocap positions, mocap quaternions:
        the layout of ``self.spec`` for ``mj_setState``), float64."""
        qpos, ctrl = jax.tree.map(np.asarray, self._controls(plans))
        return qpos.astype(np.float64), ctrl.astype(np.float64)

    def check_fits(self, plans: Plan) -> None:
        """:func:`check_batch_fits` in the host's memory, where this engine's traces live; takes
        arrays or ``jax.ShapeDtypeStruct`` (to check before the plans are computed).

        Counts what :meth:`rollout` holds for the whole batch at once besides the float32 trace:
        the control sequences (float32 and their float64 copy), the initial joint positions and
        states, and the float64 sensor records."""
        m, tm = self.m, self.timing
        nstate = self.mujoco.mj_stateSize(m, self.mujoco.mjtState.mjSTATE_FULLPHYSICS)
        extra = (12 * tm.nstep * (m.nu + 7 * m.nmocap) + 12 * m.nq + 8 * nstate
                 + 8 * tm.nrecord * m.nsensordata)
        check_batch_fits(plans, tm.nrecord, m.nsensordata, host=True, extra_per_rollout=extra,
                         what="their plans, controls and recorded sensors")

    def rollout(self, plans: Plan) -> Trace:
        """Roll out plans ``(B, ...)`` (simulation frame) with ``mujoco.rollout`` on ``nthread`` threads."""
        mj, m, tm = self.mujoco, self.m, self.timing
        self.check_fits(plans)
        qpos, ctrl = self.controls(plans)
        B = qpos.shape[0]
        nstate = mj.mj_stateSize(m, mj.mjtState.mjSTATE_FULLPHYSICS)
        d = mj.MjData(m)
        state0 = np.zeros((B, nstate))
        for b in range(B):
            d.qpos[:] = qpos[b]
            d.qvel[:] = 0
            d.time = 0.0
            mj.mj_getState(m, d, state0[b], mj.mjtState.mjSTATE_FULLPHYSICS)
        rec = np.arange(tm.nrecord) * tm.record_every + tm.record_every - 1
        sd_out = np.empty((B, tm.nrecord, m.nsensordata))
        ok_out = np.empty((B, tm.nrecord), bool)
        n0 = self.grasp_steps
        segments = [(self.m_grasp, 0, n0), (m, n0, tm.nstep)] if n0 else [(m, 0, tm.nstep)]
        for s in range(0, B, self.chunk):
            e = min(B, s + self.chunk)
            start, parts = state0[s:e], []
            for model, a, b in segments:  # each segment starts from the last state of the one before
                parts.append(self._pool.rollout(model, self._datas, start, ctrl[s:e, a:b], control_spec=self.spec))
                start = parts[-1][0][:, -1]
            state, sd = (np.concatenate(z, 1) for z in zip(*parts)) if n0 else parts[0]
            finite = valid_until_diverged(state[:, :, 0], state)
            sd_out[s:e] = sd[:, rec]
            ok_out[s:e] = finite[:, rec]
        return Trace(jnp.asarray(sd_out, jnp.float32), jnp.asarray(ok_out))


@functools.lru_cache(maxsize=None)
def _cached_engine(backend: str, m_id: int, m, timing: Timing, finger_open: float, g_id: int, m_grasp):
    if backend == "c":
        return CEngine(m, timing, finger_open, m_grasp=m_grasp)
    return MJXEngine(m, timing, finger_open, m_grasp=m_grasp, impl=MJX_IMPLS[backend])


def warp_data_maker(m, ncon: int, njmax: int) -> Callable[[int], "mjx.Data"]:
    """A function ``rows -> mjx.Data`` of MJX's Warp implementation equal to ``mjx.make_data(m,
    impl="warp", naconmax=rows, njmax=njmax)``: one world's state with a contact buffer of ``rows``
    contacts (``ncon`` a world times the worlds of a vmapped call), which it fills on the device
    (``jnp.full``). make_data fills it on the host: traced, its arrays become constants stored in
    the compiled executable, and the buffer grows with the batch (16 KiB a world on the stir, 8.6
    GB at 524288 candidates, session 51). Built from two host Datas of ``ncon`` and ``2 ncon``
    contacts; raises ``RuntimeError`` if anything but uniform contact rows and their counts differs
    between them (an MJX release that sizes more by ``naconmax``)."""
    from mujoco import mjx
    a, b = (mjx.make_data(m, impl="warp", naconmax=rows, njmax=njmax) for rows in (ncon, 2 * ncon))
    grows, counts = {}, []

    def unexpected(what: str) -> RuntimeError:
        return RuntimeError(f"mjx.make_data(impl='warp') sizes {what} by naconmax; screwjax.engines."
                            f"warp_data_maker knows only uniform contact rows (mujoco-mjx {mjx.__version__}?)")

    for name in (f.name for f in type(a._impl).fields()):
        x, y = getattr(a._impl, name), getattr(b._impl, name)
        if isinstance(x, int):
            if x != y:
                if (x, y) != (ncon, 2 * ncon):
                    raise unexpected(f"{name} ({x} -> {y})")
                counts.append(name)
            continue
        x, y = np.asarray(x), np.asarray(y)
        if x.shape == y.shape:
            if not np.array_equal(x, y):
                raise unexpected(f"the values of {name}")
            continue
        one = x.reshape(-1)[:1]
        if (y.shape != (2 * x.shape[0],) + x.shape[1:] or not (x == one).all() or not (y == one).all()):
            raise unexpected(f"{name} {x.shape} -> {y.shape}, not uniform rows")
        grows[name] = (x.shape[1:], one[0] if one.size else 0, x.dtype)
    for x, y in zip(jax.tree.leaves(a.replace(_impl=None)), jax.tree.leaves(b.replace(_impl=None))):
        if np.shape(x) != np.shape(y):
            raise unexpected(f"a public field {np.shape(x)} -> {np.shape(y)}")

    def make(rows: int) -> "mjx.Data":
        new = {name: jnp.full((rows,) + shape, v, dtype) for name, (shape, v, dtype) in grows.items()}
        return a.replace(_impl=a._impl.replace(**new, **{name: rows for name in counts}))
    return make


def _warp_overflows() -> int:
    """Bitmask of MuJoCo Warp's overflow flags other than ``_WARP_QUIET``'s: its preallocated
    buffers' (contacts, constraint rows, collision work), which Warp prints and the engine fails."""
    from mujoco.mjx.third_party.mujoco_warp._src.types import OverflowType
    quiet = functools.reduce(lambda a, b: a | b, (OverflowType[k] for k in _WARP_QUIET))
    return int(OverflowType.ALL & ~quiet)


def _put_warp_model(m):
    from mujoco import mjx
    return mjx.put_model(m, impl="warp").tree_replace({"opt._impl.warn_overflow": _warp_overflows()})


def make_engine(backend: str, m, timing: Timing, finger_open: float, m_grasp=None) -> MJXEngine | CEngine:
    """Engine for a compiled ``MjModel`` (cached, so jit compilations are shared); ``m_grasp``:
    the model of the steps before the manipulation (``Task.grasp_model``), ``None`` for ``m``."""
    b = resolve_backend(backend)
    return _cached_engine(b, id(m), m, timing, finger_open, id(m_grasp), m_grasp)
