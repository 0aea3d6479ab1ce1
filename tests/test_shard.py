"""Population sharding (screwjax/shard.py), multi-host set-up and scripts/sweep.py.

Fake CPU devices need ``XLA_FLAGS=--xla_force_host_platform_device_count=N`` before jax
initialises, so the device checks run this file as a script in a subprocess. The rollout
there is a cheap pure-JAX stand-in (a score of each candidate axis) pushed through the
same :func:`screwjax.shard.make_epoch` that ``run_trial`` uses for MJX; MJX itself
compiles for about a minute on a 2-core CPU, so its sharded check is marked ``slow``
(``python -m pytest -m slow tests/test_shard.py``). The sweep test replaces the trial by a
stub to check the grid, the resume logic, the table and the plot in about a second.
"""
from __future__ import annotations

import json
import os
import pathlib
import socket
import subprocess
import sys
import tempfile

import pytest

_FILE = pathlib.Path(__file__).resolve()
_ROOT = _FILE.parents[1]


# --------------------------------------------------------------------------- subprocess side

def _standin(cfg, target_s, target_q):
    """``evaluate(eps (B, D), init) -> Signals (B,)``: waypoints grow as the candidate axis
    nears a hidden true axis, the 'mean wrench' is the distance (tie-break), full marks are
    a success; NaN-free. Pure JAX, row-independent, any batch size."""
    import jax.numpy as jnp
    from screwjax import cem
    from screwjax.reward import Signals

    def evaluate(eps, init):
        s, q, *_ = cem.candidates(cfg, init, eps)
        d = jnp.sum((s - target_s) ** 2, -1) / 0.01 + jnp.sum((q - target_q) ** 2, -1) / 0.0004
        wp = jnp.floor(8.0 * jnp.exp(-d)).astype(jnp.int32)
        fail = jnp.where(wp < 8, 1, 0).astype(jnp.int32)
        z = jnp.zeros_like(d)
        return Signals(fail, wp, 10.0 * d, wp >= 8, z, z.astype(jnp.int32))
    return evaluate


def _run(cfg, mesh, seed: int = 0, pad_best: bool = False) -> dict:
    """Epochs of the stand-in CEM; per-epoch eps, signals, distribution, final elites/axis."""
    import jax
    import jax.numpy as jnp
    import numpy as np
    from screwjax import cem, shard

    ts = jnp.asarray([0.1, 0.05, 0.99], jnp.float32)
    ts = ts / jnp.linalg.norm(ts)
    tq = jnp.asarray([0.31, -0.02, 0.12], jnp.float32)
    init = cem.Init(s_hat=jnp.asarray([0.0, 0.0, 1.0]), q=jnp.asarray([0.3, 0.0, 0.1]),
                    h=jnp.zeros(()), g_l=jnp.zeros(3), g_r=jnp.zeros(3))
    # pad_best: padded rows are exactly the true axis, so they would win if they ranked.
    fill = None
    if pad_best:
        e_true = jnp.concatenate([ts - init.s_hat, tq - init.q])
        fill = lambda st, eps: e_true
    step = shard.make_epoch(cfg, _standin(cfg, ts, tq), mesh, n_args=1, pad_fill=fill, return_padded=True)
    st = cem.init_state(cfg, jax.random.PRNGKey(seed))
    if mesh is not None:
        st, init = shard.replicate((st, init), mesh)
    out = {"eps": [], "waypoints": [], "mean_wrench": [], "success": [], "mu": [], "sigma": [],
           "pad_success": [], "eps_sharding": None}
    for _ in range(cfg.epochs):
        st, eps, sig, eps_p, sig_p = step(st, init)
        out["eps"].append(np.asarray(eps).tolist())
        out["waypoints"].append(np.asarray(sig.waypoints).tolist())
        out["mean_wrench"].append(np.asarray(sig.mean_wrench).tolist())
        out["success"].append(np.asarray(sig.success).tolist())
        out["mu"].append(np.asarray(st.mu).tolist())
        out["sigma"].append(np.asarray(st.sigma).tolist())
        if jax.process_count() == 1:  # a sharded array spanning other processes can't be fetched
            out["pad_success"].append(np.asarray(sig_p.success)[cfg.population:].tolist())
        out["padded_shape"] = list(eps_p.shape)
        out["eps_sharding"] = str(getattr(eps_p.sharding, "spec", None))
        out["mu_sharding"] = str(st.mu.sharding.spec) if mesh is not None else None
        out["n_shards"] = len(eps_p.addressable_shards)
    order = np.argsort(np.asarray(st.archive_cost), kind="stable")[: cfg.elites]
    out["elite_index"] = order.tolist()
    out["elite_eps"] = np.asarray(st.archive_eps)[order].tolist()
    out["archive_cost"] = np.asarray(st.archive_cost).tolist()
    e, _ = cem.best(cfg, st)
    s, q, *_ = cem.candidates(cfg, init, jnp.asarray(e)[None])
    out["final_s"], out["final_q"] = np.asarray(s)[0].tolist(), np.asarray(q)[0].tolist()
    return out


def _child_fake4() -> dict:
    """4 fake CPU devices: sharded vs unsharded for P = 6 (padded to 8) and a 'best padding' run."""
    import jax
    from screwjax import cem, shard
    assert jax.device_count() == 4, jax.devices()
    res = {"devices": jax.device_count()}
    mesh = shard.make_mesh(4)
    cfg = cem.CEMConfig(population=6, elites=3, epochs=4)
    res["P6"] = {"plain": _run(cfg, None), "sharded": _run(cfg, mesh)}
    cfg = cem.CEMConfig(population=6, elites=3, epochs=4)
    res["pad_best"] = _run(cfg, mesh, pad_best=True)
    try:
        shard.make_mesh(5)
        res["too_many"] = None
    except ValueError as e:
        res["too_many"] = str(e)
    return res


def _child_multihost() -> dict:
    """One of 2 processes x 2 fake devices (jax.distributed from the env)."""
    import jax
    from screwjax import cem, shard
    assert shard.maybe_init_distributed()
    mesh = shard.make_mesh(None)
    cfg = cem.CEMConfig(population=6, elites=3, epochs=3)
    r = _run(cfg, mesh)
    return {"process": jax.process_index(), "processes": jax.process_count(), "devices": jax.device_count(),
            "main": shard.is_main_process(), "mu": r["mu"], "elite_index": r["elite_index"], "eps": r["eps"],
            "broadcast": shard.broadcast_from_main(__import__("numpy").full(3, jax.process_index())).tolist()}


def _child_mjx4() -> dict:
    """A tiny real MJX model (a point mass pushed by eps) rolled out sharded over 4 devices."""
    import jax
    import jax.numpy as jnp
    import mujoco
    import numpy as np
    from mujoco import mjx
    from screwjax import cem, shard
    from screwjax.reward import Signals
    xml = """<mujoco><option timestep="0.01"/><worldbody><body>
      <joint name="x" type="slide" axis="1 0 0"/><joint name="y" type="slide" axis="0 1 0"/>
      <geom type="sphere" size="0.05" mass="1"/></body></worldbody>
      <actuator><motor joint="x"/><motor joint="y"/></actuator></mujoco>"""
    m = mujoco.MjModel.from_xml_string(xml)
    mx = mjx.put_model(m)
    target = jnp.asarray([0.05, -0.03])

    def one(e):
        def step(d, _):
            return mjx.step(mx, d.replace(ctrl=10.0 * e[:2])), None
        d, _ = jax.lax.scan(step, mjx.make_data(mx), None, length=20)
        return d.qpos

    def evaluate(eps):
        dist = jnp.linalg.norm(jax.vmap(one)(eps) - target, axis=-1)
        wp = jnp.floor(8 * jnp.exp(-dist / 0.02)).astype(jnp.int32)
        z = jnp.zeros_like(dist)
        return Signals(jnp.where(wp < 8, 1, 0).astype(jnp.int32), wp, dist, wp >= 8, z, z.astype(jnp.int32))

    cfg = cem.CEMConfig(population=6, elites=3, epochs=2)
    mesh = shard.make_mesh(4)
    out = {}
    for name, ms in (("plain", None), ("sharded", mesh)):
        step = shard.make_epoch(cfg, evaluate, ms)
        st = cem.init_state(cfg, jax.random.PRNGKey(0))
        st = shard.replicate(st, ms) if ms is not None else st
        eps_l, w_l = [], []
        for _ in range(cfg.epochs):
            st, eps, sig = step(st)
            eps_l.append(np.asarray(eps).tolist())
            w_l.append(np.asarray(sig.mean_wrench).tolist())
        out[name] = {"eps": eps_l, "dist": w_l, "mu": np.asarray(st.mu).tolist()}
    return out


def _spawn(mode: str, n_dev: int, extra_env: dict | None = None) -> subprocess.Popen:
    """Start ``python tests/test_shard.py MODE`` with ``n_dev`` fake CPU devices. The child
    writes its JSON result to a file of its own, not to stdout: gloo's C++ logging shares
    the child's stdout and once landed inside the result line (CI, session 7)."""
    fd, result_path = tempfile.mkstemp(prefix=f"shard_{mode}_", suffix=".json")
    os.close(fd)
    env = dict(os.environ)
    env["SCREWJAX_TEST_RESULT"] = result_path
    env["XLA_FLAGS"] = (env.get("XLA_FLAGS", "") + f" --xla_force_host_platform_device_count={n_dev}").strip()
    env["JAX_PLATFORMS"] = "cpu"
    env["PYTHONPATH"] = str(_ROOT) + os.pathsep + env.get("PYTHONPATH", "")
    env.update(extra_env or {})
    p = subprocess.Popen([sys.executable, str(_FILE), mode], env=env, cwd=_ROOT, text=True,
                         stdout=subprocess.PIPE, stderr=subprocess.PIPE)
    p.result_path = pathlib.Path(result_path)
    return p


def _result(p: subprocess.Popen, timeout: int = 150) -> dict:
    try:
        out, err = p.communicate(timeout=timeout)
        assert p.returncode == 0, f"child failed (rc {p.returncode}):\n{err[-4000:]}"
        text = p.result_path.read_text()
        assert text, f"child wrote no result; its stdout ends:\n{out[-2000:]}"
        return json.loads(text)
    finally:
        p.result_path.unlink(missing_ok=True)


# --------------------------------------------------------------------------- tests

@pytest.fixture(scope="module")
def children() -> dict:
    """All device checks, started at once (3 processes: one with 4 fake devices, and two
    that form one 2-process x 2-device cluster over jax.distributed / gloo)."""
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    env = {"JAX_COORDINATOR_ADDRESS": f"127.0.0.1:{port}", "JAX_NUM_PROCESSES": "2"}
    procs = {"fake4": _spawn("fake4", 4)}
    procs.update({f"mh{i}": _spawn("multihost", 2, {**env, "JAX_PROCESS_ID": str(i)}) for i in range(2)})
    try:
        return {k: _result(p) for k, p in procs.items()}
    finally:
        for p in procs.values():
            if p.poll() is None:
                p.kill()


@pytest.fixture(scope="module")
def fake4(children) -> dict:
    return children["fake4"]


def test_sharded_equals_unsharded(fake4):
    """Population 6 over 4 devices (padded to 8): same samples, signals, elites, axis."""
    import numpy as np
    a, b = fake4["P6"]["plain"], fake4["P6"]["sharded"]
    assert fake4["devices"] == 4
    assert b["padded_shape"] == [8, 6] and b["n_shards"] == 4
    assert b["eps_sharding"] in ("P('pop',)", "PartitionSpec('pop',)") and b["mu_sharding"] in ("P()", "PartitionSpec()")
    assert a["eps"] == b["eps"]  # the same samples every epoch (ask is replicated)
    assert a["waypoints"] == b["waypoints"] and a["success"] == b["success"]
    np.testing.assert_allclose(a["mean_wrench"], b["mean_wrench"], rtol=1e-6, atol=1e-7)
    assert a["elite_index"] == b["elite_index"]
    np.testing.assert_allclose(a["elite_eps"], b["elite_eps"], rtol=0, atol=1e-7)
    np.testing.assert_allclose(a["mu"], b["mu"], rtol=1e-6, atol=1e-7)
    np.testing.assert_allclose(a["sigma"], b["sigma"], rtol=1e-6, atol=1e-7)
    np.testing.assert_allclose(a["final_s"], b["final_s"], rtol=0, atol=1e-6)
    np.testing.assert_allclose(a["final_q"], b["final_q"], rtol=0, atol=1e-6)
    # the stand-in is not trivial: CEM makes progress on it
    assert max(b["waypoints"][-1]) > max(b["waypoints"][0]) or max(b["waypoints"][0]) == 8


def test_padding_never_ranks(fake4):
    """Population 6 over 4 devices -> 8 rows; the 2 padded rows are the *true* axis (they
    would succeed and rank first) yet never reach the archive, the elites or the successes."""
    import numpy as np
    pad, plain = fake4["pad_best"], fake4["P6"]["plain"]
    assert pad["padded_shape"] == [8, 6]
    assert all(ps == [True, True] for ps in pad["pad_success"])  # padding would have won
    assert all(len(w) == 6 for w in pad["waypoints"])
    assert len(pad["archive_cost"]) == 4 * 6  # 4 epochs of the 6 real rows, no padded ones
    # identical to the unpadded, unsharded run: padding changed nothing
    assert pad["eps"] == plain["eps"] and pad["success"] == plain["success"]
    assert pad["elite_index"] == plain["elite_index"]
    np.testing.assert_allclose(pad["mu"], plain["mu"], rtol=1e-6, atol=1e-7)


def test_too_many_devices_is_a_clear_error(fake4):
    assert fake4["too_many"] and "asked for 5 devices" in fake4["too_many"]
    assert "xla_force_host_platform_device_count" in fake4["too_many"]


def test_mask_and_pad_helpers():
    import jax.numpy as jnp
    import numpy as np
    from screwjax import shard
    assert [shard.padded_size(p, 4) for p in (1, 4, 5, 6, 8)] == [4, 4, 8, 8, 8]
    x = jnp.arange(12.0).reshape(6, 2)
    xp = shard.pad_population(x, 8)
    assert xp.shape == (8, 2) and np.array_equal(xp[6:], np.stack([x[0], x[0]]))
    np.testing.assert_array_equal(shard.pad_population(x, 8, jnp.asarray([7.0, 7.0]))[6:], 7.0)
    c = shard.mask_padded_cost(jnp.asarray([-3.0, -1, 0, -8, -9, -9, -99, -99]), 6)
    assert np.isinf(c[6:]).all() and int(jnp.argmin(c)) == 4
    with pytest.raises(ValueError):
        shard.pad_population(x, 4)
    with pytest.raises(ValueError):
        shard.make_mesh(0)


def test_maybe_init_distributed_env_checks():
    from screwjax import shard
    assert shard.maybe_init_distributed({}) is False
    assert shard.maybe_init_distributed({"JAX_COORDINATOR_ADDRESS": "h:1", "JAX_NUM_PROCESSES": "1",
                                         "JAX_PROCESS_ID": "0"}) is False
    with pytest.raises(ValueError, match="JAX_PROCESS_ID"):
        shard.maybe_init_distributed({"JAX_COORDINATOR_ADDRESS": "h:1", "JAX_NUM_PROCESSES": "2"})
    with pytest.raises(ValueError, match="0 <= JAX_PROCESS_ID"):
        shard.maybe_init_distributed({"JAX_COORDINATOR_ADDRESS": "h:1", "JAX_NUM_PROCESSES": "2",
                                      "JAX_PROCESS_ID": "2"})
    with pytest.raises(ValueError, match="host:port"):
        shard.maybe_init_distributed({"JAX_COORDINATOR_ADDRESS": "h", "JAX_NUM_PROCESSES": "2",
                                      "JAX_PROCESS_ID": "0"})
    with pytest.raises(ValueError, match="SCREWJAX_DISTRIBUTED"):
        shard.maybe_init_distributed({"SCREWJAX_DISTRIBUTED": "maybe"})


def test_multihost_two_processes(children):
    """2 processes x 2 fake CPU devices (gloo): one 4-device mesh, the same numbers on
    both processes and as on one process with 4 devices; only process 0 is main."""
    import numpy as np
    r0, r1, fake4 = children["mh0"], children["mh1"], children["fake4"]
    assert (r0["process"], r1["process"]) == (0, 1) and r0["processes"] == 2 and r0["devices"] == 4
    assert r0["main"] and not r1["main"]
    assert r0["broadcast"] == r1["broadcast"] == [0, 0, 0]
    assert r0["eps"] == r1["eps"] and r0["mu"] == r1["mu"] and r0["elite_index"] == r1["elite_index"]
    one = fake4["P6"]["sharded"]
    assert r0["eps"] == one["eps"][:3]
    np.testing.assert_allclose(r0["mu"], one["mu"][:3], rtol=1e-6, atol=1e-7)


@pytest.mark.slow
def test_mjx_sharded_tiny():
    """Real MJX rollouts (a 2-DoF point mass) under the sharded epoch: ~1 min of compiling."""
    import numpy as np
    r = _result(_spawn("mjx4", 4), timeout=600)
    assert r["plain"]["eps"] == r["sharded"]["eps"]
    np.testing.assert_allclose(r["plain"]["dist"], r["sharded"]["dist"], rtol=1e-5, atol=1e-6)
    np.testing.assert_allclose(r["plain"]["mu"], r["sharded"]["mu"], rtol=1e-5, atol=1e-6)


def _load_sweep():
    from scripts_util import load_script
    return load_script("sweep")


def test_sweep_grid_resume_table_plot(tmp_path, monkeypatch):
    """scripts/sweep.py with a stub trial: every cell once, resume skips, table and plot."""
    sweep = _load_sweep()
    calls = []

    def fake_cell(task, level, seed, population, a, mesh=None):
        calls.append((task, level, seed, population))
        ok = (level + seed) % 3 != 0
        return {"task": task, "noise_level": level, "seed": seed, "population": population, "elites": 3,
                "epochs_budget": a.epochs, "success": ok, "episodes": 3 + level if ok else a.epochs * population,
                "epochs": 0 if ok else a.epochs, "true_kind": "revolute", "init_kind": "revolute",
                "init_axis_error_deg": float(level), "init_axis_error_cm": 0.1, "axis_error_deg": 0.5,
                "axis_error_cm": 0.1, "wall_s": 0.0, "trial": {}}

    monkeypatch.setattr(sweep, "run_cell", fake_cell)
    args = ["--tasks", "open_bottle,stir", "--noise-levels", "1", "3", "5", "--seeds", "0", "1",
            "--populations", "5", "--epochs", "2", "--backend", "c", "--out", str(tmp_path), "--no-progress"]
    out = sweep.main(args)
    assert len(calls) == 2 * 3 * 2 and len(out["cells"]) == 12 and len(out["summary"]) == 6
    assert len(list((tmp_path / "cells").glob("*.json"))) == 12
    row = next(r for r in out["summary"] if r["task"] == "stir" and r["noise_level"] == 1)
    assert row["trials"] == 2 and row["successes"] == 2 and row["success_rate"] == 1.0
    assert row["episodes_to_success_mean"] == 4.0
    row = next(r for r in out["summary"] if r["task"] == "stir" and r["noise_level"] == 3)
    assert row["successes"] == 1 and row["episodes_to_success_mean"] == 6.0
    csv_lines = (tmp_path / "sweep.csv").read_text().splitlines()
    assert csv_lines[0].startswith("task,noise_level,population,trials,successes,success_rate") and len(csv_lines) == 7
    assert (tmp_path / "sweep.png").stat().st_size > 5000
    assert json.loads((tmp_path / "sweep.json").read_text())["summary"] == out["summary"]
    calls.clear()  # resume: nothing left to do; one more level -> only its cells run
    sweep.main(args)
    assert calls == []
    sweep.main(args[:6] + ["2"] + args[6:])
    assert sorted(calls) == sorted((t, 2, s, 5) for t in ("open_bottle", "stir") for s in (0, 1))
    with pytest.raises(SystemExit):  # same folder, other settings: refused
        sweep.main([x if x != "2" else "4" for x in args])
    calls.clear()  # summarise what is there: a missing level is listed and left out, nothing runs
    only = sweep.main(args[:6] + ["2", "4"] + args[6:] + ["--summarize-only", "--no-plot"])
    assert calls == [] and len(only["cells"]) == 16 and {r["noise_level"] for r in only["summary"]} == {1, 2, 3, 5}
    with pytest.raises(SystemExit):
        sweep.main(["--tasks", "cut"] + args[2:] + ["--summarize-only"])  # none of its cells exist
    for bad in (["--noise-levels", "7"], ["--populations", "0"], ["--tasks", "nope"], ["--devices", "0"],
                ["--seeds", "x"]):
        with pytest.raises(SystemExit):
            sweep.parse(bad)


def test_sweep_cell_error_is_recorded_and_retried(tmp_path, monkeypatch):
    """A cell that raises is written as .error.json, left out of the table, and rerun on resume."""
    sweep = _load_sweep()
    calls, broken = [], {("stir", 3)}

    def cell(task, level, seed, population, a, mesh=None):
        calls.append((task, level))
        if (task, level) in broken:
            raise ValueError("right: frame 8 rotation is not orthonormal")
        return {"task": task, "noise_level": level, "seed": seed, "population": population, "elites": 3,
                "epochs_budget": a.epochs, "success": True, "episodes": 2, "epochs": 0, "true_kind": "revolute",
                "init_kind": "revolute", "init_axis_error_deg": 1.0, "init_axis_error_cm": 0.1,
                "axis_error_deg": 0.5, "axis_error_cm": 0.1, "wall_s": 0.0, "trial": {}}

    monkeypatch.setattr(sweep, "run_cell", cell)
    args = ["--tasks", "open_bottle,stir", "--noise-levels", "1", "3", "--seeds", "0", "--populations", "5",
            "--epochs", "2", "--backend", "c", "--out", str(tmp_path), "--no-progress", "--no-plot"]
    out = sweep.main(args)
    assert len(calls) == 4 and len(out["cells"]) == 3  # the cells after the bad one still ran
    assert [e["cell"] for e in out["errors"]] == ["stir__L3__s0__P5"]
    assert "not orthonormal" in out["errors"][0]["error"]
    err = json.loads((tmp_path / "cells" / "stir__L3__s0__P5.error.json").read_text())
    assert err["error"].startswith("ValueError") and err["traceback"]
    assert {(r["task"], r["noise_level"]) for r in out["summary"]} == {("open_bottle", 1), ("open_bottle", 3), ("stir", 1)}
    calls.clear()
    broken.clear()  # fixed: the rerun retries only that cell and removes its error file
    out = sweep.main(args)
    assert calls == [("stir", 3)] and out["errors"] == [] and len(out["cells"]) == 4
    assert not (tmp_path / "cells" / "stir__L3__s0__P5.error.json").exists()


def test_sweep_with_every_cell_failed_still_finishes_with_a_plot_asked_for(tmp_path, monkeypatch):
    sweep = _load_sweep()

    def cell(task, level, seed, population, a, mesh=None):
        raise ValueError("the demo fit failed")

    monkeypatch.setattr(sweep, "run_cell", cell)
    out = sweep.main(["--tasks", "stir", "--noise-levels", "1", "--populations", "5", "--epochs", "1",
                      "--backend", "c", "--out", str(tmp_path), "--no-progress"])
    assert out["summary"] == [] and len(out["errors"]) == 1
    assert (tmp_path / "sweep.json").exists() and not (tmp_path / "sweep.png").exists()


def test_sweep_help():
    r = subprocess.run([sys.executable, str(_ROOT / "scripts" / "sweep.py"), "--help"], capture_output=True,
                       text=True, cwd=_ROOT, timeout=60)
    assert r.returncode == 0 and "--noise-levels" in r.stdout and "resume" in r.stdout


if __name__ == "__main__":  # the subprocess side: python tests/test_shard.py MODE
    sys.path.insert(0, str(_ROOT))
    import jax
    _cache = os.environ.get("SCREWJAX_CACHE", str(pathlib.Path.home() / ".cache" / "screwjax" / "jax"))
    pathlib.Path(_cache).mkdir(parents=True, exist_ok=True)
    jax.config.update("jax_compilation_cache_dir", _cache)  # as conftest.py: reruns skip compiles
    jax.config.update("jax_persistent_cache_min_compile_time_secs", 0.5)
    mode = sys.argv[1]
    res = {"fake4": _child_fake4, "multihost": _child_multihost, "mjx4": _child_mjx4}[mode]()
    pathlib.Path(os.environ["SCREWJAX_TEST_RESULT"]).write_text(json.dumps(res))
