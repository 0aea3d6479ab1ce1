"""Device memory, checked before XLA compiles or allocates: a population far too large for the
device stops with a clear error instead of a long compile that ends in XLA's out-of-memory
error, the host's out-of-memory killer (a CPU overcommits, then kills the process when the
pages are touched) or, on a GPU, a crash (measured on an H200: 50 million open_bottle rollouts
segfaulted; 200 million overflowed an int32 dimension inside XLA).

The checks count only arrays whose size is certain (inputs, outputs, the CEM archive), so they
are lower bounds: they never refuse work that could fit, and work that passes may still run
out of memory in XLA (``screwjax.cli.exits_on_out_of_memory`` reports that one).
"""
from __future__ import annotations

from typing import Optional

import jax


class TooLargeForDevice(MemoryError):
    """Arrays whose sizes are known before compiling already exceed the memory of ``where``
    (:func:`device_name` of the device, or ``"cpu"`` for the host)."""

    def __init__(self, message: str, where: str):
        super().__init__(message)
        self.where = where


def device_name(device: Optional[jax.Device] = None) -> str:
    """``"cpu"``, or the platform and the card, e.g. ``"gpu NVIDIA H200"`` (default: the first device)."""
    d = device or jax.devices()[0]
    return d.platform if d.device_kind.lower() == d.platform else f"{d.platform} {d.device_kind}"


CGROUP_ROOT = "/sys/fs/cgroup"


def cgroup_memory_limit_paths(proc_cgroup: str, root: str = CGROUP_ROOT) -> tuple[str, ...]:
    """The files that may hold a memory limit on this process, given the text of
    ``/proc/self/cgroup``: for the process's own group and each group above it, cgroup v2's
    ``memory.max`` (under ``root``, and under ``root/unified`` on a host that mounts both
    versions) and v1's ``memory/.../memory.limit_in_bytes``. Both versions limit a group by the
    lowest limit on its path, so all of them count. The mount points' own files come last and
    always: inside a container without a cgroup namespace, ``/proc/self/cgroup`` names a path
    that exists only on the host, and the container's limit sits at the root of its mount."""
    v2, v1 = [], []
    for line in proc_cgroup.splitlines():
        parts = line.strip().split(":", 2)
        if len(parts) != 3:
            continue
        _, controllers, group = parts
        names = [p for p in group.split("/") if p]
        if ".." in names:  # a group outside this cgroup namespace: not under root
            continue
        groups = ["/".join(names[:i]) for i in range(len(names), -1, -1)]  # the group, ..., the root ""
        if controllers == "":  # "0::/path", the unified (v2) hierarchy
            v2 += [_path(base, g, "memory.max") for g in groups for base in (root, f"{root}/unified")]
        elif "memory" in controllers.split(","):
            v1 += [_path(root, "memory", g, "memory.limit_in_bytes") for g in groups]
    mounts = [f"{root}/memory.max", f"{root}/unified/memory.max", f"{root}/memory/memory.limit_in_bytes"]
    return tuple(dict.fromkeys(v2 + v1 + mounts))  # in order, each once


def _path(*parts: str) -> str:
    """The parts joined by ``/``, empty ones (the root group) left out."""
    return "/".join(p for p in parts if p)


def cgroup_memory_limit_bytes(paths: Optional[tuple[str, ...]] = None) -> Optional[int]:
    """The lowest memory limit in bytes among ``paths`` that can be read (default:
    :func:`cgroup_memory_limit_paths` of this process's ``/proc/self/cgroup``, so a limit set on a
    batch job's nested group counts as well as a container's own); ``None`` where there is none
    (``max`` in cgroup v2; v1 writes a number near 2**63 instead, which the caller's ``min``
    ignores)."""
    if paths is None:
        try:
            with open("/proc/self/cgroup") as f:
                paths = cgroup_memory_limit_paths(f.read())
        except OSError:
            paths = cgroup_memory_limit_paths("")
    limits = []
    for path in paths:
        try:
            with open(path) as f:
                text = f.read().strip()
        except OSError:
            continue
        if text.isdigit():
            limits.append(int(text))
    return min(limits) if limits else None


def host_memory_bytes() -> Optional[int]:
    """Bytes the host can give this process (Linux ``/proc/meminfo``): its physical memory, or its
    control group's limit where that is lower (:func:`cgroup_memory_limit_bytes`), plus swap;
    ``None`` elsewhere. Swap is counted whole even where a cgroup limits it, so that the checks stay
    lower bounds."""
    try:
        with open("/proc/meminfo") as f:
            kib = {k: int(v.split()[0]) for k, v in (line.split(":", 1) for line in f if ":" in line)}
        ram = 1024 * kib["MemTotal"]
        swap = 1024 * kib.get("SwapTotal", 0)
    except (OSError, KeyError, ValueError, IndexError):
        return None
    limit = cgroup_memory_limit_bytes()
    return min(ram, limit if limit is not None else ram) + swap


def device_memory_bytes(device: Optional[jax.Device] = None) -> Optional[int]:
    """Bytes XLA may allocate on ``device`` (default: the first device): a GPU's or TPU's
    ``bytes_limit`` (the share of the card XLA's allocator was given), a CPU's
    :func:`host_memory_bytes`; ``None`` where it is not known."""
    d = device or jax.devices()[0]
    if d.platform == "cpu":
        return host_memory_bytes()
    try:
        return int((d.memory_stats() or {})["bytes_limit"])
    except (KeyError, TypeError, ValueError, NotImplementedError):
        return None


def check_fits(need: int, what: str, device: Optional[jax.Device] = None, host: bool = False) -> None:
    """Raise :class:`TooLargeForDevice` if ``need`` bytes (a lower bound of what ``what``, a
    phrase such as ``"the CEM archive"``, takes) exceed the memory of ``device`` (default: the
    first device) or, with ``host=True``, of the host (numpy arrays, MuJoCo C); do nothing where
    that memory is not known."""
    have = host_memory_bytes() if host else device_memory_bytes(device)
    if have is not None and need > have:
        raise TooLargeForDevice(f"{what}: at least {need / 2**30:,.1f} GiB, more than the "
                                f"{'host' if host else 'device'}'s {have / 2**30:,.1f} GiB",
                                "cpu" if host else device_name(device))
