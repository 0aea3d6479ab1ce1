"""Populations far beyond the device's memory stop before XLA compiles or allocates
(``screwjax.memory``): the CEM archive when the state is made, a batch of rollouts when the
engine is traced. Each check is a lower bound from arrays whose sizes are certain, so the tests
shrink the device's memory (monkeypatched) rather than ask for terabytes."""
from __future__ import annotations

import jax
import numpy as np
import pytest

import screwjax.memory as memory
from screwjax import cem, engines
from screwjax.engines import CEngine, MJXEngine
from screwjax.execute import make_plans
from tasks import get_task, gripper

GiB = 2**30


@pytest.fixture
def one_gib(monkeypatch):
    """The device and the host have 1 GiB."""
    monkeypatch.setattr(memory, "device_memory_bytes", lambda device=None: GiB)
    monkeypatch.setattr(memory, "host_memory_bytes", lambda: GiB)


def test_the_cpu_has_the_hosts_memory():
    """Checked against other sources than the ``/proc/meminfo`` that ``host_memory_bytes`` reads:
    the kernel's page count (``sysconf``) and the swap areas of ``/proc/swaps`` (KiB each)."""
    import os
    if not os.path.exists("/proc/meminfo"):
        pytest.skip("no /proc/meminfo (not Linux): the host's memory is unknown and nothing is checked")
    ram = os.sysconf("SC_PAGE_SIZE") * os.sysconf("SC_PHYS_PAGES")
    swap = 0
    if os.path.exists("/proc/swaps"):
        with open("/proc/swaps") as f:
            swap = sum(1024 * int(line.split()[2]) for line in f.read().splitlines()[1:] if line.strip())
    limit = memory.cgroup_memory_limit_bytes()
    assert memory.host_memory_bytes() == min(ram, limit if limit is not None else ram) + swap
    assert memory.device_memory_bytes(jax.devices("cpu")[0]) == memory.host_memory_bytes()


@pytest.mark.parametrize("text, want", [("8589934592\n", 8 * GiB), ("max\n", None),
                                        ("9223372036854771712\n", 2**63 - 4096)])
def test_a_cgroup_memory_limit_is_read(tmp_path, text, want):
    """cgroup v2 writes a limit or ``max``; v1 writes a number near 2**63 for none; files that
    cannot be read are skipped."""
    (tmp_path / "limit").write_text(text)
    assert memory.cgroup_memory_limit_bytes((str(tmp_path / "absent"), str(tmp_path / "limit"))) == want
    assert memory.cgroup_memory_limit_bytes((str(tmp_path / "absent"),)) is None


def test_the_cgroup_paths_cover_the_group_and_its_ancestors():
    """v2's ``0::/path`` and v1's ``N:memory:/path`` each give the group and every group above it;
    the mount points' own files come last."""
    paths = memory.cgroup_memory_limit_paths("0::/batch.slice/job7.scope\n", root="/r")
    assert paths[:6] == ("/r/batch.slice/job7.scope/memory.max", "/r/unified/batch.slice/job7.scope/memory.max",
                         "/r/batch.slice/memory.max", "/r/unified/batch.slice/memory.max",
                         "/r/memory.max", "/r/unified/memory.max")
    paths = memory.cgroup_memory_limit_paths("4:memory:/a/b\n3:cpuset:/\n1:cpu,cpuacct:/c\n", root="/r")
    assert paths == ("/r/memory/a/b/memory.limit_in_bytes", "/r/memory/a/memory.limit_in_bytes",
                     "/r/memory/memory.limit_in_bytes", "/r/memory.max", "/r/unified/memory.max")
    assert memory.cgroup_memory_limit_paths("", root="/r") == (
        "/r/memory.max", "/r/unified/memory.max", "/r/memory/memory.limit_in_bytes")
    outside = memory.cgroup_memory_limit_paths("0::/../../outside\n", root="/r")  # beyond the namespace
    assert outside == memory.cgroup_memory_limit_paths("", root="/r")


@pytest.mark.parametrize("version", ["v1", "v2"])
def test_a_nested_groups_limit_counts_and_the_lowest_wins(tmp_path, version):
    """A batch job's own group limited below its parent (no cgroup namespace, so the path shows);
    then a container whose ``/proc/self/cgroup`` names a host path that is not mounted inside it:
    the limit at the mount's root still counts."""
    if version == "v2":
        proc, name, none = "0::/jobs/j1\n", "memory.max", "max\n"
        job, top = tmp_path / "jobs" / "j1", tmp_path
    else:
        proc, name, none = "5:memory:/jobs/j1\n", "memory.limit_in_bytes", f"{2**63 - 4096}\n"
        job, top = tmp_path / "memory" / "jobs" / "j1", tmp_path / "memory"
    job.mkdir(parents=True)
    (top / name).write_text(none)
    (job.parent / name).write_text(none)
    (job / name).write_text(f"{3 * GiB}\n")
    paths = memory.cgroup_memory_limit_paths(proc, root=str(tmp_path))
    assert memory.cgroup_memory_limit_bytes(paths) == 3 * GiB
    (job.parent / name).write_text(f"{2 * GiB}\n")  # a lower limit above the group binds it
    assert memory.cgroup_memory_limit_bytes(paths) == 2 * GiB
    (top / name).write_text(f"{5 * GiB}\n")
    in_container = memory.cgroup_memory_limit_paths(proc.replace("/jobs/j1", "/docker/abc"), root=str(tmp_path))
    assert memory.cgroup_memory_limit_bytes(in_container) == 5 * GiB


def test_a_cgroup_limit_below_the_ram_caps_the_host(monkeypatch):
    import os
    if not os.path.exists("/proc/meminfo"):
        pytest.skip("no /proc/meminfo (not Linux)")
    monkeypatch.setattr(memory, "cgroup_memory_limit_bytes", lambda: None)
    whole = memory.host_memory_bytes()
    monkeypatch.setattr(memory, "cgroup_memory_limit_bytes", lambda: GiB)
    with open("/proc/meminfo") as f:
        kib = {k: int(v.split()[0]) for k, v in (line.split(":", 1) for line in f)}
    swap = 1024 * kib.get("SwapTotal", 0)
    assert memory.host_memory_bytes() == GiB + swap < whole
    monkeypatch.setattr(memory, "cgroup_memory_limit_bytes", lambda: 2**63 - 4096)  # v1's "no limit"
    assert memory.host_memory_bytes() == whole


def test_check_fits_names_what_and_both_sizes(one_gib):
    memory.check_fits(GiB, "exactly the memory")  # a lower bound equal to the memory may fit
    with pytest.raises(memory.TooLargeForDevice) as e:
        memory.check_fits(3 * GiB, "three arrays")
    assert str(e.value) == "three arrays: at least 3.0 GiB, more than the device's 1.0 GiB"
    assert e.value.where == memory.device_name()
    with pytest.raises(memory.TooLargeForDevice, match="more than the host's 1.0 GiB") as e:
        memory.check_fits(3 * GiB, "three arrays", host=True)
    assert e.value.where == "cpu"


def test_unknown_memory_refuses_nothing(monkeypatch):
    monkeypatch.setattr(memory, "device_memory_bytes", lambda device=None: None)
    monkeypatch.setattr(memory, "host_memory_bytes", lambda: None)
    memory.check_fits(2**60, "anything")
    memory.check_fits(2**60, "anything", host=True)


def test_the_cem_archive_is_checked_before_it_is_allocated(one_gib):
    cfg = cem.CEMConfig(population=10**8, elites=10, epochs=5)  # 5e8 x 7 float32: 13 GiB
    with pytest.raises(memory.TooLargeForDevice, match=r"the CEM archive \(5 epochs x 100,000,000 episodes, "
                                                      r"6 parameters and a cost each\): at least 13\.0 GiB"):
        cem.init_state(cfg, jax.random.PRNGKey(0))
    small = cem.init_state(cem.CEMConfig(population=1000, elites=10, epochs=5), jax.random.PRNGKey(0))
    assert small.archive_eps.shape == (5000, 6)


@pytest.fixture(scope="module")
def big_plans():
    """Shapes only (no memory): open_bottle's plans for 10 million rollouts."""
    task = get_task("open_bottle")
    pose = task.sample_pose(np.random.default_rng(0))
    plans = make_plans(task, task.true_action(pose), [pose])
    big = jax.tree.map(lambda x: jax.ShapeDtypeStruct((10**7,) + x.shape[1:], x.dtype), plans)
    per = sum(int(np.prod(x.shape[1:])) * x.dtype.itemsize for x in jax.tree.leaves(plans))
    m = task.model(0)
    return task, big, per + task.timing.nrecord * (4 * m.nsensordata + 1)


@pytest.fixture(scope="module")
def mjx_engine(big_plans):
    task = big_plans[0]
    # One vmap of the whole batch (no CPU chunks): every rollout's state is alive at once.
    return MJXEngine(task.model(0), task.timing, gripper.FINGER_OPEN, chunk=None)


def test_mjx_refuses_a_batch_while_tracing(one_gib, big_plans, mjx_engine):
    task, big, per = big_plans
    per += mjx_engine.state_bytes
    # eval_shape traces the jitted rollout without compiling it: the check runs at trace time.
    with pytest.raises(memory.TooLargeForDevice) as e:
        jax.eval_shape(mjx_engine._run, big)
    msg = str(e.value)
    assert msg.startswith(f"10,000,000 rollouts at once (their plans, recorded sensors and simulation states, "
                          f"{per / 1024:.1f} KiB each)")
    assert f"at least {10**7 * per / GiB:,.1f} GiB, more than the device's 1.0 GiB" in msg


def test_mjx_counts_one_simulation_state_a_rollout(one_gib, big_plans, mjx_engine):
    """A batch whose plans and traces fit in 1 GiB but not with one ``mjx.Data`` a rollout
    beside them is refused: the state is what a rollout's scan carries."""
    from mujoco import mjx
    task, _, per = big_plans
    state = mjx_engine.state_bytes
    assert state == engines.tree_bytes(mjx.make_data(mjx_engine.mx)) > 4 * task.model(0).nv ** 2
    n = int(GiB / (per + state / 2))
    assert n * per < GiB < n * (per + state)
    plans = jax.tree.map(lambda x: jax.ShapeDtypeStruct((n,) + x.shape[1:], x.dtype), big_plans[1])
    with pytest.raises(memory.TooLargeForDevice, match=f"{n:,} rollouts at once"):
        jax.eval_shape(mjx_engine._run, plans)
    fits = jax.tree.map(lambda x: jax.ShapeDtypeStruct((n // 2,) + x.shape[1:], x.dtype), big_plans[1])
    mjx_engine.check_fits(fits)
    # Chunked (a sequential lax.map of vmapped chunks), only a chunk's states are alive at once:
    # the batch of n fits, since its plans and traces do. (Checked directly: tracing the chunked
    # episode to its end would cost about a minute here.)
    chunked = MJXEngine(task.model(0), task.timing, gripper.FINGER_OPEN, chunk=32)
    assert chunked.states_bytes(n) == 32 * state and chunked.states_bytes(8) == 8 * state
    chunked.check_fits(plans)


def test_c_refuses_a_batch_before_its_controls(one_gib, big_plans):
    task, big, _ = big_plans
    eng = CEngine(task.model(0), task.timing, gripper.FINGER_OPEN, nthread=1)
    with pytest.raises(memory.TooLargeForDevice, match="10,000,000 rollouts at once.*more than the host's") as e:
        eng.rollout(big)
    assert e.value.where == "cpu"  # MuJoCo C's trace lives on the host
    # What it counts a rollout covers what rollout() holds for the whole batch: the control
    # sequences in float32 and float64, the float64 sensor records and their float32 trace.
    import re
    counted = float(re.search(r"plans, controls and recorded sensors, ([0-9.]+) KiB each", str(e.value)).group(1))
    pose = task.sample_pose(np.random.default_rng(1))
    qpos, ctrl = eng.controls(make_plans(task, task.true_action(pose), [pose]))
    m = task.model(0)
    held = 1.5 * (ctrl.nbytes + qpos.nbytes) + task.timing.nrecord * m.nsensordata * (8 + 4)
    assert counted * 1024 >= held > 10 * task.timing.nrecord * (4 * m.nsensordata + 1)


def test_finetune_stops_a_population_beyond_the_device_before_compiling(one_gib, tmp_path, capsys):
    """The whole script on the MJX engine: the archive fits, the epoch's batch does not; the
    check fires while the fused epoch is traced, so nothing is compiled."""
    from scripts_util import load_script, refused
    # --init gt: the demo's fit and bootstrap (two compiles, about a minute here) are not what is tested
    msg = refused(load_script("finetune").main, ["--backend", "mjx", "--population", "1000000", "--init", "gt",
                                                 "--out", str(tmp_path / "ft"), "--no-plot"], capsys)
    assert msg.startswith("out of memory on the cpu: 1,000,000 rollouts at once")
    assert "more than the device's 1.0 GiB; lower --population" in msg
    assert not (tmp_path / "ft").exists()


def test_finetune_on_c_checks_the_host_before_computing_the_plans(one_gib, tmp_path, capsys):
    """The C engine's batch lives on the host. 30 million candidates: the archive (0.8 GiB)
    fits the 1 GiB, the plans (81 GB) would not fit this machine's real memory either, so the
    check must come before they are computed (after them, XLA's own error would be the message).
    Dispatch is made synchronous so that the plans, were they computed first, would fail first."""
    from scripts_util import load_script, refused
    was = jax.config.values["jax_cpu_enable_async_dispatch"]
    jax.config.update("jax_cpu_enable_async_dispatch", False)
    try:
        msg = refused(load_script("finetune").main, ["--backend", "c", "--population", "30000000", "--epochs", "1",
                                                     "--init", "gt", "--out", str(tmp_path / "ft"), "--no-plot"],
                      capsys)
    finally:
        jax.config.update("jax_cpu_enable_async_dispatch", was)
    assert msg.startswith("out of memory on the cpu: 30,000,000 rollouts at once"), msg
    assert "more than the host's 1.0 GiB" in msg
    # already on --backend c: the host's hint, not the advice to switch to it or to shard over GPUs
    assert msg.splitlines()[0].endswith("; lower --population") and "--devices" not in msg, msg


def test_finetune_checks_the_batch_before_the_archive_and_the_draws(one_gib, tmp_path, capsys, monkeypatch):
    """A population whose archive fits but whose rollouts do not stops before the archive and
    the first epoch's draws are allocated (several GB at 50 million candidates, minutes on a
    CPU before the message came)."""
    from scripts_util import load_script, refused
    monkeypatch.setattr(cem, "init_state", lambda *a, **k: pytest.fail("the archive came before the batch check"))
    # --init gt, as above: the demo's fit and bootstrap compiled for 46 s here in session 41's cold suite
    msg = refused(load_script("finetune").main, ["--backend", "c", "--population", "30000000", "--epochs", "1",
                                                 "--init", "gt", "--out", str(tmp_path / "ft"), "--no-plot"], capsys)
    assert msg.startswith("out of memory on the cpu: 30,000,000 rollouts at once"), msg
