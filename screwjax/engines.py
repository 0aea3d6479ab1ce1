"""Two rollout engines for one episode definition: MJX (``vmap`` of ``lax.scan``) and
MuJoCo C (``mujoco.rollout`` with one thread per core).

Both take a batch of :class:`screwjax.episode.Plan` and return the same trace:
``sensordata`` every ``timing.record_every`` steps ``(B, R, nsensordata)`` and a finite
flag ``(B, R)``. Scoring (:func:`screwjax.reward.episode_signals`) never knows which
engine ran. ``auto`` picks MJX when a GPU/TPU is present and C on a CPU.
"""
from __future__ import annotations

import functools
import os
from typing import NamedTuple

import jax
import jax.numpy as jnp
import numpy as np

from screwjax.episode import Plan, Timing, control_sequence, controls_at, initial_hand_qpos

BACKENDS = ("mjx", "c", "auto")


class Trace(NamedTuple):
    sensordata: jax.Array  # (B, R, nsensordata)
    finite: jax.Array  # (B, R) bool


def resolve_backend(name: str) -> str:
    if name not in BACKENDS:
        raise ValueError(f"unknown backend {name!r}; accepted: {', '.join(BACKENDS)}")
    if name == "auto":
        return "mjx" if jax.default_backend() in ("gpu", "cuda", "rocm", "tpu") else "c"
    return name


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


class MJXEngine:
    """Batched rollouts in MJX; one jit-compiled function per (model, timing, batch shape)."""

    name = "mjx"

    def __init__(self, m, timing: Timing, finger_open: float):
        from mujoco import mjx
        self.m = m
        self.mx = mjx.put_model(m)
        self.timing = timing
        self.finger_open = finger_open
        self._run = jax.jit(jax.vmap(self._one))

    def _one(self, plan: Plan) -> tuple[jax.Array, jax.Array]:
        from mujoco import mjx
        tm, mx = self.timing, self.mx
        d = mjx.make_data(mx)
        d = d.replace(qpos=_initial_qpos(self.m, plan, self.finger_open).astype(d.qpos.dtype))
        c0 = controls_at(plan, 0, tm, self.finger_open)
        d = d.replace(mocap_pos=c0.mocap_pos, mocap_quat=c0.mocap_quat, ctrl=c0.ctrl)
        d = mjx.forward(mx, d)

        def step(d, t):
            c = controls_at(plan, t, tm, self.finger_open)
            d = d.replace(ctrl=c.ctrl, mocap_pos=c.mocap_pos, mocap_quat=c.mocap_quat)
            return mjx.step(mx, d), None

        def record(d, r):
            ts = r * tm.record_every + jnp.arange(tm.record_every)
            d, _ = jax.lax.scan(step, d, ts)
            ok = jnp.all(jnp.isfinite(d.qpos)) & jnp.all(jnp.isfinite(d.qvel))
            return d, (d.sensordata, ok)

        _, (sd, ok) = jax.lax.scan(record, d, jnp.arange(tm.nrecord))
        return sd, ok

    def rollout(self, plans: Plan) -> Trace:
        sd, ok = self._run(plans)
        return Trace(sd, ok)


class CEngine:
    """Batched rollouts in MuJoCo C via ``mujoco.rollout.Rollout`` (threads over the batch)."""

    name = "c"

    def __init__(self, m, timing: Timing, finger_open: float, nthread: int | None = None,
                 chunk: int = 256):
        import mujoco
        from mujoco import rollout as mjrollout
        self.mujoco = mujoco
        self.m = m
        self.timing = timing
        self.finger_open = finger_open
        self.nthread = nthread or os.cpu_count() or 1
        self.chunk = chunk
        self._datas = [mujoco.MjData(m) for _ in range(self.nthread)]
        self._pool = mjrollout.Rollout(nthread=self.nthread)
        self.spec = int(mujoco.mjtState.mjSTATE_CTRL | mujoco.mjtState.mjSTATE_MOCAP_POS
                        | mujoco.mjtState.mjSTATE_MOCAP_QUAT)
        self._controls = jax.jit(jax.vmap(self._controls_one))

    def _controls_one(self, plan: Plan):
        c = control_sequence(plan, self.timing, self.finger_open)
        T = self.timing.nstep
        ctrl = jnp.concatenate([c.ctrl, c.mocap_pos.reshape(T, -1), c.mocap_quat.reshape(T, -1)], -1)
        return _initial_qpos(self.m, plan, self.finger_open), ctrl

    def rollout(self, plans: Plan) -> Trace:
        mj, m, tm = self.mujoco, self.m, self.timing
        qpos, ctrl = jax.tree.map(np.asarray, self._controls(plans))
        B = qpos.shape[0]
        nstate = mj.mj_stateSize(m, mj.mjtState.mjSTATE_FULLPHYSICS)
        d = mj.MjData(m)
        state0 = np.zeros((B, nstate))
        for b in range(B):
            d.qpos[:] = qpos[b]
            d.qvel[:] = 0
            d.time = 0.0
            mj.mj_getState(m, d, state0[b], mj.mjtState.mjSTATE_FULLPHYSICS)
        ctrl = ctrl.astype(np.float64)
        rec = np.arange(tm.nrecord) * tm.record_every + tm.record_every - 1
        sd_out = np.empty((B, tm.nrecord, m.nsensordata))
        ok_out = np.empty((B, tm.nrecord), bool)
        for s in range(0, B, self.chunk):
            e = min(B, s + self.chunk)
            state, sd = self._pool.rollout(m, self._datas, state0[s:e], ctrl[s:e], control_spec=self.spec)
            time = state[:, :, 0]
            # MuJoCo C resets a diverged simulation to qpos0 (time jumps back): mark it failed.
            diverged = np.minimum.accumulate(np.r_[np.ones((1, e - s), bool),
                                                   (np.diff(time, axis=1) > 0).T].T, axis=1)
            finite = np.all(np.isfinite(state), -1) & diverged
            finite = np.minimum.accumulate(finite, axis=1)
            sd_out[s:e] = sd[:, rec]
            ok_out[s:e] = finite[:, rec]
        return Trace(jnp.asarray(sd_out, jnp.float32), jnp.asarray(ok_out))


@functools.lru_cache(maxsize=None)
def _cached_engine(backend: str, m_id: int, m, timing: Timing, finger_open: float):
    cls = MJXEngine if backend == "mjx" else CEngine
    return cls(m, timing, finger_open)


def make_engine(backend: str, m, timing: Timing, finger_open: float):
    """Engine for a compiled ``MjModel`` (cached, so jit compilations are shared)."""
    b = resolve_backend(backend)
    return _cached_engine(b, id(m), m, timing, finger_open)
