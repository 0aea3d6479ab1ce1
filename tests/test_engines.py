"""The same episodes in MJX and in MuJoCo C give the same outcome (issue: two engines).

The MJX model compiles in a few minutes on a 2-core CPU, so CI runs two tasks with a
batch of three (true, slightly wrong, badly wrong), open_bottle's in chunks; all six tasks
unchunked are marked ``slow``.
Tolerances: same success and failure mode; waypoints within 3 of 20; mean wrench within
30% + 1 N (MJX runs in float32, MuJoCo C in float64; contacts are solved iteratively).
"""
from __future__ import annotations

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from screwjax.execute import make_plans, rollout_plans, score
from screwjax.screw import ScrewAction
from tasks import TASKS, available_tasks, get_task

CI_TASKS = ("open_bottle", "close_laptop")


def batch(task):
    pose = task.sample_pose(np.random.default_rng(7))
    t = task.true_action(pose)
    x = jnp.asarray(pose.matrix()[:3, 0], jnp.float32)
    n = jnp.cross(t.s_hat, x)
    n = jnp.where(jnp.linalg.norm(n) < 1e-3, jnp.asarray(pose.matrix()[:3, 1], jnp.float32), n)
    n = n / jnp.linalg.norm(n)
    tilt = lambda deg: t.s_hat * np.cos(np.radians(deg)) + jnp.cross(n, t.s_hat) * np.sin(np.radians(deg))
    s = jnp.stack([t.s_hat, tilt(5.0), tilt(25.0)])
    q = jnp.stack([t.q, t.q + 0.01 * n, t.q + 0.04 * n])
    A = ScrewAction(g_l=jnp.broadcast_to(t.g_l, (3, 3)), g_r=jnp.broadcast_to(t.g_r, (3, 3)), s_hat=s, q=q,
                    kind=t.kind)
    return make_plans(task, A, [pose] * 3)


def check_engines_agree(name):
    if name not in available_tasks():
        pytest.skip(f"task {name} not in this checkout")
    task = get_task(name)
    plans = batch(task)
    out = {}
    for be in ("c", "mjx"):
        out[be] = jax.tree.map(np.asarray, score(task, rollout_plans(task, plans, backend=be)))
    assert_signals_agree(out["c"], out["mjx"])


def assert_signals_agree(c, m):
    np.testing.assert_array_equal(c.success, m.success)
    np.testing.assert_array_equal(c.failure, m.failure)
    assert np.all(np.abs(c.waypoints - m.waypoints) <= 3), (c.waypoints, m.waypoints)
    np.testing.assert_allclose(m.mean_wrench, c.mean_wrench, rtol=0.3, atol=1.0)


def test_chunked_mjx_matches_c():
    """A batch rolled out as a sequential ``lax.map`` of vmapped chunks (what jaxlib < 0.11
    needs on a CPU for large batches, ``engines.cpu_chunk``) has MuJoCo C's outcomes. Chunks
    of 1: a chunk size that does not divide the batch would only add ``lax.map``'s own
    remainder vmap, a second compile of the episode (about 45 s on the 2-core CPU). This is
    CI's open_bottle comparison of the signals: the same episode function as the unchunked
    one, mapped over chunks instead of vmapped once. The unchunked open_bottle episode would be a
    third MJX compile (about 65 s), so it is compared with C only in the ``slow`` run below."""
    from screwjax.engines import MJXEngine
    from tasks import gripper
    task = get_task("open_bottle")
    plans = batch(task)
    eng = MJXEngine(task.model(0), task.timing, gripper.FINGER_OPEN, chunk=1)
    m = jax.tree.map(np.asarray, score(task, eng.rollout(plans)))
    c = jax.tree.map(np.asarray, score(task, rollout_plans(task, plans, backend="c")))
    assert_signals_agree(c, m)


def test_cpu_chunk_only_for_old_jaxlib_on_a_cpu(monkeypatch):
    import jaxlib
    from screwjax import engines
    monkeypatch.setattr(jax, "default_backend", lambda: "cpu")
    monkeypatch.setattr(jaxlib, "__version__", "0.10.2")
    assert engines.cpu_chunk(23) == 32  # stir: measured to hang at 64, run at 32
    assert engines.cpu_chunk(17) == 79 and engines.cpu_chunk(60) == 1
    monkeypatch.setattr(jaxlib, "__version__", "0.11.2")
    assert engines.cpu_chunk(23) is None
    monkeypatch.setattr(jaxlib, "__version__", "0.10.2")
    monkeypatch.setattr(jax, "default_backend", lambda: "gpu")
    assert engines.cpu_chunk(23) is None


# This test once found MJX losing the grasp at a yawed bottle where C held it (rotated-box
# edge contacts); the bottle's square cap (commit 285586e) made the engines agree, and the
# expected-failure mark went. The batch's pose (rng 7) is yawed, so it keeps that case.

@pytest.mark.parametrize("name", [t for t in CI_TASKS if t != "open_bottle"])  # open_bottle: chunked, above
def test_mjx_matches_c(name):
    check_engines_agree(name)


def test_engine_agreement_benchmark_on_a_tiny_grid(tmp_path):
    """``benchmarks/engine_agreement.py`` end to end: three candidates of close_laptop, a batch
    of three as above, so in this file (one process under ``--dist loadfile``) MJX's episode
    is the one ``test_mjx_matches_c[close_laptop]`` compiled (about 65 s on the 2-core CPU)."""
    import json

    from scripts_util import load_script
    out = tmp_path / "agree.json"
    load_script("engine_agreement", "benchmarks").main(
        ["--tasks", "close_laptop", "--angles-deg", "0,5,25", "--offsets-cm", "0", "--directions", "1",
         "--precisions", "default", "--out", str(out)])
    row = json.loads(out.read_text())["tasks"]["close_laptop"]
    assert row["candidates"] == 3 and [c[0] for c in row["cells"]] == [0.0, 5.0, 25.0]
    # The true axis succeeds and a 25 deg tilt fails (docs/tasks.md), in C:
    assert row["c"]["success"][0] and not row["c"]["success"][2]
    ag = row["mjx"]["default"]
    assert ag["same_success"] == 3 and ag["same_failure"] == 3 and ag["differ"] == []
    assert ag["waypoints_within_3"] == 3 and ag["mjx_s"] > 0
    # One compiled episode for this run and test_mjx_matches_c[close_laptop] (a batch of another
    # shape would compile a second one, about 65 s of a cold suite).
    from screwjax.execute import _task_engine
    assert _task_engine(get_task("close_laptop"), 0, "mjx")._run._cache_size() == 1


@pytest.mark.slow
@pytest.mark.parametrize("name", [t for t in TASKS if t not in CI_TASKS] + ["open_bottle"])
def test_mjx_matches_c_all(name):
    check_engines_agree(name)


def test_mjx_calls_a_state_diverged_where_mujoco_c_does():
    from screwjax.engines import MAX_STATE_VALUE, state_is_sane
    z = np.zeros(3, np.float32)
    assert bool(state_is_sane(z, z, z))
    assert bool(state_is_sane(z + 0.9 * MAX_STATE_VALUE, z, z))
    for bad in (np.inf, np.nan, 2 * MAX_STATE_VALUE, -2 * MAX_STATE_VALUE):
        x = z.copy()
        x[1] = bad
        assert not bool(state_is_sane(x, z, z)) and not bool(state_is_sane(z, x, z))
        assert not bool(state_is_sane(z, z, x))


def test_c_engine_chunks_change_nothing():
    """The C engine steps close_laptop in two ``mujoco.rollout`` segments (its grasp caps), chunk by
    chunk: chunks of 2 over a batch of three (one partial chunk), then a batch of one, then the
    three again on the same engine, give what one chunk gives, bit for bit. (The batch of one is
    compared with a batch of one: the jitted controls of another batch shape may differ in the
    last float32 bit.)"""
    from screwjax.engines import CEngine
    from tasks import gripper
    task = get_task("close_laptop")
    plans = batch(task)
    one = jax.tree.map(lambda x: x[2:], plans)
    make = lambda **kw: CEngine(task.model(0), task.timing, gripper.FINGER_OPEN, m_grasp=task.grasp_model(0), **kw)
    eng, ref = make(chunk=2), make()
    assert eng.grasp_steps > 0  # the two-segment path is the one under test
    got = [eng.rollout(plans), eng.rollout(one), eng.rollout(plans)]
    want = [ref.rollout(plans), ref.rollout(one)]
    for g, w in zip(got, want + want[:1]):
        np.testing.assert_array_equal(np.asarray(g.sensordata), np.asarray(w.sensordata))
        np.testing.assert_array_equal(np.asarray(g.finite), np.asarray(w.finite))
    assert np.asarray(got[0].finite).any() and np.isfinite(np.asarray(got[0].sensordata)).all()


def test_c_divergence_is_cut_and_its_warning_counted():
    """MuJoCo C resets a diverging simulation (time back to 0) and warns: the engine's mask
    ends the rollout there, and the warning is counted, not printed."""
    import mujoco
    from mujoco import rollout as mjrollout
    from screwjax import engines
    # A hinge with a huge spring and a large step: explicit integration blows up in a few steps.
    m = mujoco.MjModel.from_xml_string("""
    <mujoco><option timestep="0.05" integrator="Euler"/>
      <worldbody><body><joint type="hinge" stiffness="1e9" damping="0"/>
        <geom type="capsule" size="0.02 0.2" fromto="0 0 0 0.4 0 0" mass="0.1"/></body></worldbody>
    </mujoco>""")
    d = mujoco.MjData(m)
    d.qpos[0] = 0.5
    n = mujoco.mj_stateSize(m, mujoco.mjtState.mjSTATE_FULLPHYSICS)
    s0 = np.zeros((1, n))
    mujoco.mj_getState(m, d, s0[0], mujoco.mjtState.mjSTATE_FULLPHYSICS)
    engines.install_warning_counter()
    before, _ = engines.physics_warnings()
    state, _ = mjrollout.Rollout(nthread=1).rollout(m, [mujoco.MjData(m)], s0, np.zeros((1, 40, 0)))
    ok = engines.valid_until_diverged(state[:, :, 0], state)
    after, msg = engines.physics_warnings()
    if mujoco.get_mju_user_warning() is engines._count_warning:  # not someone else's handler
        assert after > before and msg
    assert ok[0, 0] and not ok[0, -1]  # valid at first, cut for good once it diverged
    k = int(np.argmin(ok[0]))
    assert np.all(ok[0, :k]) and not np.any(ok[0, k:])
    assert state[0, k, 0] <= state[0, k - 1, 0]  # the time did jump back there
    # Synthetic: a NaN ends the valid part too, and a clean rollout stays valid.
    t = np.tile(np.arange(1.0, 6.0), (2, 1))
    x = np.zeros((2, 5, 2))
    x[1, 2, 0] = np.nan
    np.testing.assert_array_equal(engines.valid_until_diverged(t, x), [[1, 1, 1, 1, 1], [1, 1, 0, 0, 0]])


def test_backend_names_agree_and_mjx_warp_without_warp_says_what_to_install(monkeypatch):
    """``--backend``'s choices (spelled out in the jax-free cli) are the engines' names, and
    ``mjx-warp`` without the Warp release MJX 3.17 needs stops with what to install, both from
    the library (``ValueError``) and from a script (its exit message), before anything compiles."""
    from importlib import metadata
    from screwjax import cli, engines
    assert set(cli.BACKEND_CHOICES) == set(engines.BACKENDS)
    real = metadata.version

    def version(name, have):
        if name != "warp-lang":
            return real(name)
        if have is None:
            raise metadata.PackageNotFoundError(name)
        return have

    for have, says in ((None, "is not installed"), ("1.17.0", "is 1.17.0")):
        monkeypatch.setattr(metadata, "version", lambda n, h=have: version(n, h))
        with pytest.raises(ValueError, match=f"warp-lang==1.18.0, which {says}"):
            engines.resolve_backend("mjx-warp")
        with pytest.raises(SystemExit, match=r"--backend mjx-warp: .*pip install 'screwjax\[warp\]'"):
            cli.note_backend("mjx-warp")
    with pytest.raises(ValueError, match="accepted: mjx, mjx-warp, c, auto"):
        engines.resolve_backend("warp")


def _warp_installed() -> bool:
    from screwjax import engines
    try:
        engines.check_warp()
        return True
    except ValueError:
        return False


# MuJoCo Warp compiles its kernels for the CPU on first use (about 30-90 s a model on the 2-core
# CPU, cached in ~/.cache/warp after); CI installs no Warp, so this runs where it is installed.
@pytest.mark.skipif(not _warp_installed(), reason="warp-lang 1.18.0 not installed (pip install 'screwjax[warp]')")
def test_mjx_warp_matches_c_and_marks_an_overflowed_world_failed():
    """``mjx-warp`` (MJX's MuJoCo Warp implementation) has MuJoCo C's outcomes on close_laptop,
    whose grasp model steps the first records (two Warp models in one episode); and a world
    whose contacts overflow Warp's preallocated buffer is failed from that step on, not stepped
    without them."""
    from screwjax.engines import MJXEngine
    from tasks import gripper
    task = get_task("close_laptop")
    plans = batch(task)
    w = jax.tree.map(np.asarray, score(task, rollout_plans(task, plans, backend="mjx-warp")))
    c = jax.tree.map(np.asarray, score(task, rollout_plans(task, plans, backend="c")))
    assert_signals_agree(c, w)
    tight = MJXEngine(task.model(0), task.timing, gripper.FINGER_OPEN, m_grasp=task.grasp_model(0), impl="warp")
    tight.warp_ncon = 1  # read while tracing: one contact a world, fewer than the grasp needs
    ok = np.asarray(tight.rollout(plans).finite)
    assert ok[:, 0].all() and not ok[:, -1].any()
    # The memory pre-check counts Warp's preallocated buffers: more state a world than JAX's.
    jax_state = MJXEngine(task.model(0), task.timing, gripper.FINGER_OPEN).state_bytes
    assert tight.state_bytes > 2 * jax_state


@pytest.mark.skipif(not _warp_installed(), reason="warp-lang 1.18.0 not installed (pip install 'screwjax[warp]')")
def test_warp_start_state_is_make_datas_and_a_batch_captures_no_more_constants_than_a_small_one():
    """The Warp state a rollout starts from is ``mjx.make_data``'s (the same tree, shapes, dtypes
    and values) with its contact buffer filled in the trace, so the constants a traced batch
    stores in its executable do not grow with the batch (they did: 16 KiB a world on the stir)."""
    from mujoco import mjx
    from screwjax.engines import MJXEngine
    from tasks import gripper
    task = get_task("stir")
    eng = MJXEngine(task.model(0), task.timing, gripper.FINGER_OPEN, impl="warp")
    rows = 5 * eng.warp_ncon
    ref = mjx.make_data(eng.m, impl="warp", naconmax=rows, njmax=eng.warp_njmax)
    got = eng._warp_data(rows)
    assert jax.tree.structure(got) == jax.tree.structure(ref)
    for x, y in zip(jax.tree.leaves(got), jax.tree.leaves(ref)):
        assert x.dtype == y.dtype
        np.testing.assert_array_equal(np.asarray(x), np.asarray(y))
    one = batch(task)

    def constant_bytes(n):
        plans = jax.tree.map(lambda x: jax.ShapeDtypeStruct((n,) + x.shape[1:], x.dtype), one)
        return sum(getattr(c, "nbytes", 0) for c in jax.make_jaxpr(eng._batched)(plans).consts)
    assert constant_bytes(512) == constant_bytes(8) < 10**6
