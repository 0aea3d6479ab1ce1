"""Shard CEM populations (and their rollouts) over devices and hosts with ``jax.sharding``.

One CEM epoch is still one jit-compiled call; with a :class:`jax.sharding.Mesh` of ``n``
devices (one mesh axis, :data:`AXIS` = ``"pop"``) it is laid out as:

- ``ask`` runs replicated: every device draws the *same* ``(P, D)`` perturbations from the
  replicated key, so the samples are bit-identical to the unsharded run;
- the population is padded to ``Pp = n * ceil(P / n)`` (:func:`padded_size`) with copies of
  a valid candidate (the current mean by default), constrained to
  ``NamedSharding(mesh, PartitionSpec("pop"))`` and evaluated (plans -> rollout -> score)
  under :func:`jax.shard_map`, so each device rolls out only its ``Pp / n`` rows and no
  device talks to another during the rollout;
- the per-episode signals come back sharded on ``"pop"``; the padded rows are cut off
  (rows ``P..Pp-1``) *before* ``tell``, so they never enter the archive, never rank and
  never count as successes; :func:`mask_padded_cost` is the same guarantee for callers
  that rank a padded array themselves (``+inf`` cost);
- ``tell`` and the CEM distribution (``mu``, ``sigma``, archive, key) are replicated.

Results therefore equal the unsharded run's up to floating-point order inside the
rollout (in practice identical). A mesh of one device is never used by
:func:`screwjax.finetune.run_trial`: it keeps the original, unsharded code path.

Multi-host: :func:`maybe_init_distributed` calls :func:`jax.distributed.initialize` when
the launcher set the environment (see its docstring); the mesh then spans every device
of every process, every process runs the same program on the same inputs, and only
process 0 writes results (:func:`is_main_process`).
"""
from __future__ import annotations

import json
import math
import os
from typing import Any, Callable, Optional, Sequence

import jax
import jax.numpy as jnp
import numpy as np
from jax import Array
from jax.sharding import Mesh, NamedSharding
from jax.sharding import PartitionSpec as PS

from screwjax import cem

AXIS = "pop"  # the one mesh axis: the CEM population

# Environment variables read by maybe_init_distributed (jax itself reads
# JAX_COORDINATOR_ADDRESS and JAX_LOCAL_DEVICE_IDS, but not the process count / id).
ENV_COORDINATOR = "JAX_COORDINATOR_ADDRESS"
ENV_NUM_PROCESSES = "JAX_NUM_PROCESSES"
ENV_PROCESS_ID = "JAX_PROCESS_ID"
ENV_AUTO = "SCREWJAX_DISTRIBUTED"  # "auto": let jax detect Slurm / Open MPI / TPU / k8s


# --------------------------------------------------------------------------- multi-host

def maybe_init_distributed(env: Optional[dict] = None) -> bool:
    """Call :func:`jax.distributed.initialize` if the launcher asked for several processes.

    Triggers (checked in this order):

    - ``JAX_COORDINATOR_ADDRESS=host:port`` together with ``JAX_NUM_PROCESSES=N`` and
      ``JAX_PROCESS_ID=i`` (``0 <= i < N``): explicit initialisation;
      ``JAX_LOCAL_DEVICE_IDS`` (read by jax itself) optionally pins this process's GPUs.
      ``JAX_NUM_PROCESSES=1`` is a no-op;
    - ``SCREWJAX_DISTRIBUTED=auto``: ``initialize()`` without arguments, so jax
      auto-detects Slurm, Open MPI, Cloud TPU or Kubernetes.

    Must run before any JAX computation. Calling it twice is harmless.

    Returns:
      True if the distributed runtime is (now) initialised, False for a single process.

    Raises:
      ValueError: if only some of the three explicit variables are set, or they are malformed.
    """
    env = os.environ if env is None else env
    if _distributed_is_initialized():
        return True
    names = (ENV_COORDINATOR, ENV_NUM_PROCESSES, ENV_PROCESS_ID)
    present = [n for n in names if env.get(n)]
    if present:
        if len(present) != 3:
            missing = [n for n in names if n not in present]
            raise ValueError(f"multi-host set-up: {', '.join(present)} set but {', '.join(missing)} "
                             f"missing; set all of {', '.join(names)} (or none)")
        try:
            n, i = int(env[ENV_NUM_PROCESSES]), int(env[ENV_PROCESS_ID])
        except ValueError as e:
            raise ValueError(f"{ENV_NUM_PROCESSES} and {ENV_PROCESS_ID} must be integers, got "
                             f"{env[ENV_NUM_PROCESSES]!r} and {env[ENV_PROCESS_ID]!r}") from e
        if n < 1 or not 0 <= i < n:
            raise ValueError(f"need {ENV_NUM_PROCESSES} >= 1 and 0 <= {ENV_PROCESS_ID} < "
                             f"{ENV_NUM_PROCESSES}, got {n} and {i}")
        if ":" not in env[ENV_COORDINATOR]:
            raise ValueError(f"{ENV_COORDINATOR} must be host:port, got {env[ENV_COORDINATOR]!r}")
        if n == 1:
            return False
        jax.distributed.initialize(coordinator_address=env[ENV_COORDINATOR], num_processes=n, process_id=i)
        return True
    mode = env.get(ENV_AUTO, "").strip().lower()
    if mode in ("", "0", "off", "no", "false"):
        return False
    if mode not in ("auto", "1", "on", "yes", "true"):
        raise ValueError(f"{ENV_AUTO} must be 'auto' (or unset), got {env[ENV_AUTO]!r}")
    jax.distributed.initialize()
    return True


def _distributed_is_initialized() -> bool:
    try:
        from jax._src import distributed as _d  # no public query in jax 0.10
        return _d.global_state.client is not None
    except Exception:  # pragma: no cover - private API moved
        return False


def is_main_process() -> bool:
    """True on process 0 (the only one that writes files or prints tables)."""
    return jax.process_index() == 0


def broadcast_from_main(x: np.ndarray) -> np.ndarray:
    """Process 0's value of a small host array on every process (identity on one process).

    Used so that host-side decisions (e.g. which sweep cells are already on disk, which
    only process 0 may see) are the same everywhere; otherwise processes would run
    different programs and hang.
    """
    if jax.process_count() == 1:
        return np.asarray(x)
    from jax.experimental import multihost_utils
    return np.asarray(multihost_utils.broadcast_one_to_all(np.asarray(x)))


# --------------------------------------------------------------------------- meshes

def available_devices() -> list:
    """Devices a population can be sharded over: this process's, or all of them if multi-host."""
    return list(jax.devices()) if jax.process_count() > 1 else list(jax.local_devices())


def make_mesh(devices: Optional[int | Sequence[Any]] = None) -> Mesh:
    """A one-axis (``"pop"``) mesh.

    Args:
      devices: ``None`` for every available device; an ``int`` ``n`` for the first ``n``
        local devices (multi-host: ``n`` per process, all processes); or an explicit list.

    Raises:
      ValueError: ``n < 1`` or more devices than available.
    """
    if devices is None or isinstance(devices, (int, np.integer)):
        local = list(jax.local_devices())
        n = len(local) if devices is None else int(devices)
        if n < 1:
            raise ValueError(f"devices must be >= 1, got {n}")
        if n > len(local):
            raise ValueError(f"asked for {n} devices but this process has only {len(local)} "
                             f"({jax.default_backend()}: {', '.join(str(d) for d in local)}); on a CPU, "
                             f"XLA_FLAGS=--xla_force_host_platform_device_count={n} (set before jax starts) "
                             f"fakes {n} devices")
        if jax.process_count() > 1:
            devs = [d for p in range(jax.process_count())
                    for d in [x for x in jax.devices() if x.process_index == p][:n]]
        else:
            devs = local[:n]
    else:
        devs = list(devices)
        if not devs:
            raise ValueError("devices: empty device list")
    return Mesh(np.asarray(devs, dtype=object), (AXIS,))


def padded_size(population: int, n_devices: int) -> int:
    """Smallest multiple of ``n_devices`` that holds ``population`` rows."""
    if population < 1 or n_devices < 1:
        raise ValueError(f"population and n_devices must be >= 1, got {population}, {n_devices}")
    return n_devices * math.ceil(population / n_devices)


def population_sharding(mesh: Mesh) -> NamedSharding:
    """Leading (population) axis split over ``"pop"``, the rest whole."""
    return NamedSharding(mesh, PS(AXIS))


def replicated(mesh: Mesh) -> NamedSharding:
    """Every array whole on every device of ``mesh``."""
    return NamedSharding(mesh, PS())


def replicate(tree: Any, mesh: Mesh) -> Any:
    """Put every leaf of ``tree`` (host or device arrays) on every device of ``mesh``.

    Built with :func:`jax.make_array_from_callback`, so it also works when the mesh spans
    devices of other processes (each process supplies its own identical copy).
    """
    sh = replicated(mesh)

    def put(x):
        if isinstance(x, jax.Array) and x.sharding == sh:
            return x
        a = np.asarray(x)
        return jax.make_array_from_callback(a.shape, sh, lambda idx: a[idx])
    return jax.tree.map(put, tree)


# --------------------------------------------------------------------------- padding

def pad_population(x: Array, size: int, fill: Optional[Array] = None) -> Array:
    """Pad ``x`` ``(P, ...)`` to ``(size, ...)`` with copies of ``fill`` (default: ``x[0]``).

    Padded rows only have to be *valid inputs* to the rollout (a finite axis); they are
    removed before ranking. ``x[0]`` is the current CEM mean when ``include_mean`` is on.
    """
    P = x.shape[0]
    if size < P:
        raise ValueError(f"pad size {size} < population {P}")
    if size == P:
        return x
    row = x[0] if fill is None else jnp.asarray(fill, x.dtype)
    return jnp.concatenate([x, jnp.broadcast_to(row, (size - P,) + x.shape[1:])], 0)


def valid_mask(population: int, size: int) -> Array:
    """``(size,)`` bool: True for the ``population`` real rows, False for padding."""
    return jnp.arange(size) < population


def mask_padded_cost(cost: Array, population: int) -> Array:
    """``(Pp,)`` costs with every padded row (index >= ``population``) set to ``+inf``."""
    return jnp.where(valid_mask(population, cost.shape[0]), cost, jnp.inf)


def unpad(tree: Any, population: int) -> Any:
    """First ``population`` rows of every leaf (drops the padding)."""
    return jax.tree.map(lambda x: x[:population], tree)


# --------------------------------------------------------------------------- the epoch

Evaluate = Callable[..., Any]
"""``evaluate(eps, *args) -> signals``: ``eps`` ``(B, D)`` -> a pytree of ``(B,)`` arrays with
at least ``waypoints``, ``mean_wrench`` and ``failure`` (e.g. :class:`screwjax.reward.Signals`).
Must work for any batch ``B`` (it sees ``Pp / n`` rows per device) and treat rows independently."""


def make_epoch(cfg: cem.CEMConfig, evaluate: Evaluate, mesh: Optional[Mesh] = None,
               n_args: int = 0, pad_fill: Optional[Callable[[cem.CEMState, Array], Array]] = None,
               return_padded: bool = False) -> Callable:
    """One CEM epoch ``(state, *args) -> (state, eps (P, D), signals (P,))`` as one jit call.

    Args:
      cfg: CEM settings (population ``P``).
      evaluate: rollout + score of a batch of perturbations (see :data:`Evaluate`).
      mesh: ``None``: no sharding (plain ``jit`` of ask -> evaluate -> tell, the same
        computation as :func:`screwjax.finetune._epoch_fns`' fused MJX step). Otherwise the
        population is padded to :func:`padded_size` and sharded over ``mesh``'s ``"pop"`` axis.
      n_args: number of extra arguments after ``state`` (replicated: the initial action,
        poses, ...), passed to ``evaluate`` after ``eps``.
      pad_fill: ``(state_after_ask, eps) -> (D,)`` row used for the padding (default:
        ``eps[0]``; a test hook to make padded rows the *best* candidates).
      return_padded: also return the padded, still sharded ``(Pp, D)`` eps and ``(Pp,)``
        signals (for tests and diagnostics).

    Returns:
      A jitted function. Its state/args/outputs are replicated over ``mesh``; pass them
      through :func:`replicate` first (``run_trial`` does) when several processes share it.
    """
    P = cfg.population

    def tell(st, eps, sig):
        return cem.tell(cfg, st, eps, sig.waypoints, sig.mean_wrench, sig.failure)

    if mesh is None:
        def plain(st, *args):
            st, eps = cem.ask(cfg, st)
            sig = evaluate(eps, *args)
            out = (tell(st, eps, sig), eps, sig)
            return out + (eps, sig) if return_padded else out
        return jax.jit(plain)

    n = mesh.devices.size
    Pp = padded_size(P, n)
    pop, rep = population_sharding(mesh), replicated(mesh)
    local = jax.shard_map(lambda e, *a: evaluate(e, *a), mesh=mesh,
                          in_specs=(PS(AXIS),) + (PS(),) * n_args, out_specs=PS(AXIS),
                          check_vma=False)

    def sharded(st, *args):
        st, eps = cem.ask(cfg, st)  # replicated: identical draws to the unsharded run
        fill = None if pad_fill is None else pad_fill(st, eps)
        eps_p = jax.lax.with_sharding_constraint(pad_population(eps, Pp, fill), pop)
        sig_p = local(eps_p, *args)
        sig_p = jax.lax.with_sharding_constraint(sig_p, pop)
        sig = jax.lax.with_sharding_constraint(unpad(sig_p, P), rep)  # padding never ranks
        out = (tell(st, eps, sig), eps, sig)
        return out + (eps_p, sig_p) if return_padded else out

    n_out = 5 if return_padded else 3
    out_sh = (rep,) * 3 + ((pop, pop) if return_padded else ())
    return jax.jit(sharded, in_shardings=(rep,) * (1 + n_args), out_shardings=out_sh[:n_out])


def describe(mesh: Optional[Mesh], population: int) -> dict:
    """JSON-friendly summary of how a population is laid out."""
    if mesh is None:
        return {"devices": 1, "processes": jax.process_count(), "population": population,
                "padded_population": population, "per_device": population, "sharded": False}
    n = mesh.devices.size
    Pp = padded_size(population, n)
    return {"devices": n, "processes": jax.process_count(), "population": population,
            "padded_population": Pp, "per_device": Pp // n, "sharded": n > 1,
            "device_kinds": sorted({d.device_kind for d in mesh.devices.flat})}


# --------------------------------------------------------------------------- timing

def bench(task_name: str = "open_bottle", populations: Sequence[int] = (256,),
          devices: Sequence[int] = (1,), epochs: int = 3, seed: int = 0) -> list[dict]:
    """Wall time of sharded MJX CEM epochs (after a compile epoch) for docs/scaling.md.

    Each row: task, population, devices, padded population, compile_s (first epoch),
    epoch_s (mean of ``epochs`` more), rollouts_per_s (real rows only). ``devices=1``
    times the unsharded fused step that ``run_trial`` uses for one device.
    """
    import time
    from screwjax.finetune import _epoch_fns
    from tasks import get_task
    from tasks.base import world_to_sim
    task = get_task(task_name)
    pose = task.sample_pose(np.random.default_rng(seed))
    true = task.true_action(pose)
    R_l, R_r = task.grasp_rotations(pose)
    consts = tuple(jnp.asarray(x, jnp.float32) for x in (R_l, R_r, world_to_sim(pose)))
    ini = cem.Init(s_hat=true.s_hat, q=true.q, h=jnp.zeros(()), g_l=true.g_l, g_r=true.g_r)
    rows = []
    for n in devices:
        mesh = make_mesh(n) if n > 1 else None
        for P in populations:
            cfg = cem.CEMConfig(population=P, elites=max(1, P // 10), epochs=epochs + 1)
            step = (_epoch_fns(task, 0, cfg, task.kind, "mjx", True) if mesh is None else
                    _epoch_fns(task, 0, cfg, task.kind, "mjx", True, mesh))
            st, a, c = cem.init_state(cfg, jax.random.PRNGKey(seed)), ini, consts
            if mesh is not None:
                st, a, c = replicate((st, a, c), mesh)
            t0 = time.perf_counter()
            st, _, sig = step(st, a, c)
            jax.block_until_ready(sig)
            compile_s = time.perf_counter() - t0
            t0 = time.perf_counter()
            for _ in range(epochs):
                st, _, sig = step(st, a, c)
            jax.block_until_ready(sig)
            dt = (time.perf_counter() - t0) / epochs
            rows.append({"task": task_name, "population": P, "devices": n * jax.process_count(),
                         "padded_population": padded_size(P, n * jax.process_count()),
                         "compile_s": compile_s, "epoch_s": dt, "rollouts_per_s": P / dt,
                         "device_kind": jax.devices()[0].device_kind})
            if is_main_process():
                print(json.dumps(rows[-1]), flush=True)
    return rows


def _main(argv: Optional[Sequence[str]] = None) -> None:
    """``python -m screwjax.shard [--task T --populations P,.. --devices N,..]``: MJX epoch timings
    for the table in docs/scaling.md."""
    import argparse
    p = argparse.ArgumentParser(prog="python -m screwjax.shard", description=_main.__doc__)
    p.add_argument("--task", default="open_bottle")
    p.add_argument("--populations", default="256", help="comma separated, e.g. 256,1024,4096")
    p.add_argument("--devices", default="1", help="comma separated device counts (per process), e.g. 1,2,4,8")
    p.add_argument("--epochs", type=int, default=3, help="timed epochs after the compile epoch")
    p.add_argument("--out", default=None, help="also write the rows to this JSON file")
    a = p.parse_args(argv)
    from screwjax.cli import number_list, require, setup_jax, write_json
    pops = number_list(p, "--populations", a.populations, int, minimum=1)
    devs = number_list(p, "--devices", a.devices, int, minimum=1)
    require(p, a, epochs=">= 1")
    setup_jax()
    maybe_init_distributed()
    n_local = len(jax.local_devices())
    if max(devs) > n_local:
        p.error(f"--devices {max(devs)} > {n_local} local devices ({jax.default_backend()})")
    rows = bench(a.task, pops, devs, a.epochs)
    if a.out and is_main_process():
        write_json(a.out, {"device": str(jax.devices()[0]), "processes": jax.process_count(), "rows": rows})


if __name__ == "__main__":
    _main()
