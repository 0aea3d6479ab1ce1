"""Cross-entropy method over screw-axis parameters (paper Algorithm 1, section IV-C).

A candidate is the initial axis plus a perturbation ``eps``:
``s_hat = normalize(s_init + eps[0:3])`` and either ``q = q_init + eps[3:6]`` (``param="q"``)
or the Plücker moment ``m = m_init + eps[3:6]``, ``q = s_hat x m`` (``param="plucker"``);
optionally the pitch (``eps[6]``, m/rad) and grasp points (``eps[7:13]``, m; the paper's
future work) are explored too. ``eps`` is drawn from a diagonal Gaussian ``N(mu, sigma^2)``
(or, in the first epoch, uniformly within ``+-sigma`` as the authors' robot code does),
refit to the elite set every epoch with per-dimension floors. ``antithetic=True`` draws
the candidates in mirrored pairs ``mu +- d`` (an option; not the paper's).

Ranking (:func:`screwjax.reward.rank_key`): waypoints completed before a sensed failure,
ties broken by lower mean wrench, NaN rollouts last. Elites come from every episode so
far (``elite_pool="all"``, Algorithm 1) or from the current epoch (``"epoch"``).

The interface is ``ask`` / ``tell`` around an engine, so the same code drives MJX and
MuJoCo C; with MJX a whole epoch (ask, rollout, score, tell) is one jit-compiled call.
"""
from __future__ import annotations

import dataclasses
from typing import Optional

import jax
import jax.numpy as jnp
from flax import struct
from jax import Array

from screwjax.memory import check_fits
from screwjax.reward import rank_key
from screwjax.screw import normalize


@dataclasses.dataclass(frozen=True)
class CEMConfig:
    """Static CEM settings (hashable: a change recompiles).

    Sigmas: ``sigma_s`` is per component of ``s_hat`` (unitless, ~rad for small angles),
    ``sigma_q`` in m (also used for the Plücker moment, m), ``sigma_h`` m/rad, ``sigma_g`` m.
    """

    population: int = 5
    elites: int = 3
    epochs: int = 5
    sigma_s: float = 0.08
    sigma_q: float = 0.015
    sigma_h: float = 0.002
    sigma_g: float = 0.01
    floor_s: float = 0.01
    floor_q: float = 0.004
    smoothing: float = 0.7  # sigma <- max(floor, a * std(elites) + (1 - a) * sigma)
    first_uniform: bool = True
    include_mean: bool = True  # candidate 0 of each epoch is the current mean (population 1: of the first epoch only)
    antithetic: bool = False  # candidates after the mean come in pairs mu +- d
    elite_pool: str = "all"  # "all" | "epoch"
    param: str = "q"  # "q" | "plucker"
    explore_pitch: bool = False
    explore_grasp: bool = False
    use_wrench: bool = True  # mean-wrench tie-break (Table IV ablation when False)

    def validate(self) -> "CEMConfig":
        """``self`` if every setting is in range, else ``ValueError`` naming the setting, its value
        and what is accepted (before anything compiles)."""
        if self.population < 1:
            raise ValueError(f"population must be >= 1, got {self.population}")
        if not 1 <= self.elites <= self.population:
            raise ValueError(f"elites must be in 1..population ({self.population}), got {self.elites}")
        if self.epochs < 1:
            raise ValueError(f"epochs must be >= 1, got {self.epochs}")
        # Upper bounds: a spread of 2 per component of a unit direction already covers every
        # direction, and 1 m (or 1 m/rad of pitch) more than any scene; larger values (1e39 is
        # inf in float32) only mean a typo.
        for k, top, unit in (("sigma_s", 2.0, ""), ("floor_s", 2.0, ""), ("sigma_q", 1.0, " m"),
                             ("floor_q", 1.0, " m"), ("sigma_g", 1.0, " m"), ("sigma_h", 1.0, " m/rad")):
            v = getattr(self, k)
            if not 0 <= v <= top:
                raise ValueError(f"{k} must be a number in [0, {top:g}]{unit}, got {v}")
        if not 0.0 < self.smoothing <= 1.0:
            raise ValueError(f"smoothing must be in (0, 1], got {self.smoothing}")
        if self.elite_pool not in ("all", "epoch"):
            raise ValueError(f"elite_pool must be 'all' or 'epoch', got {self.elite_pool!r}")
        if self.param not in ("q", "plucker"):
            raise ValueError(f"param must be 'q' or 'plucker', got {self.param!r}")
        return self

    @property
    def dim(self) -> int:
        """``D``, the perturbation's length: ``s_hat`` 3, ``q`` (or ``m``) 3, pitch 1, grasps 6."""
        return 6 + (1 if self.explore_pitch else 0) + (6 if self.explore_grasp else 0)

    def sigma0(self) -> Array:
        """The first epoch's spreads ``(D,)``, in the units of the class docstring."""
        s = [self.sigma_s] * 3 + [self.sigma_q] * 3
        s += [self.sigma_h] if self.explore_pitch else []
        s += [self.sigma_g] * 6 if self.explore_grasp else []
        return jnp.asarray(s, jnp.float32)

    def floors(self) -> Array:
        """The spreads' lower bounds ``(D,)``: ``floor_s`` / ``floor_q``, or the first spread where
        that is smaller (``sigma_s = 0`` keeps the direction fixed in every epoch); the pitch's
        and grasps' a tenth of their first spread."""
        f = [min(self.floor_s, self.sigma_s)] * 3 + [min(self.floor_q, self.sigma_q)] * 3
        f += [0.1 * self.sigma_h] if self.explore_pitch else []
        f += [0.1 * self.sigma_g] * 6 if self.explore_grasp else []
        return jnp.asarray(f, jnp.float32)


# The two regimes of Table I: (population, epochs, elites). "paper" is the unit of the paper's
# tables (5 epochs x 5 episodes); "batched" is what batched MJX rollouts make cheap.
BUDGETS = {"paper": (5, 5, 3), "batched": (256, 5, 26)}


@struct.dataclass
class CEMState:
    """Distribution, archive of all episodes so far, and the PRNG key."""

    key: Array
    epoch: Array  # int, epochs completed
    mu: Array  # (D,)
    sigma: Array  # (D,)
    archive_eps: Array  # (epochs * population, D)
    archive_cost: Array  # (epochs * population,) +inf where empty


@struct.dataclass
class Init:
    """The initial screw action the perturbations are added to (world frame)."""

    s_hat: Array  # (3,)
    q: Array  # (3,) m
    h: Array  # () m/rad
    g_l: Array  # (3,) m
    g_r: Array  # (3,) m

    @staticmethod
    def of(action) -> "Init":
        """From a :class:`screwjax.screw.ScrewAction` (world frame), as float32."""
        return Init(*(jnp.asarray(getattr(action, k), jnp.float32) for k in ("s_hat", "q", "h", "g_l", "g_r")))


def init_state(cfg: CEMConfig, key: Array, sigma: Optional[Array] = None) -> CEMState:
    """Empty archive, ``mu = 0`` and ``sigma = cfg.sigma0()`` or the given ``sigma (D,)``.

    A per-trial ``sigma`` (e.g. :func:`screwjax.finetune.sigma_from_uncertainty`) lives in
    the state, not in the static config, so it changes nothing that is compiled.
    """
    n = cfg.epochs * cfg.population
    # A population far beyond the device's memory stops here, before the zeros are touched
    # (on a CPU that overcommits, the out-of-memory killer would end the process instead).
    check_fits(4 * n * (cfg.dim + 1), f"the CEM archive ({cfg.epochs} epochs x {cfg.population:,} episodes, "
                                      f"{cfg.dim} parameters and a cost each)")
    if sigma is None:
        sigma = cfg.sigma0()
    else:
        sigma = jnp.asarray(sigma, jnp.float32)
        if sigma.shape != (cfg.dim,):
            raise ValueError(f"sigma must have shape ({cfg.dim},) for this config, got {sigma.shape}")
        if not bool(jnp.all(jnp.isfinite(sigma) & (sigma >= 0))):
            raise ValueError(f"sigma must be finite and >= 0, got {sigma.tolist()}")
    return CEMState(key=key, epoch=jnp.zeros((), jnp.int32), mu=jnp.zeros(cfg.dim, jnp.float32),
                    sigma=sigma, archive_eps=jnp.zeros((n, cfg.dim), jnp.float32),
                    archive_cost=jnp.full((n,), jnp.inf, jnp.float32))


def ask(cfg: CEMConfig, st: CEMState) -> tuple[CEMState, Array]:
    """Sample ``(population, D)`` perturbations ``eps``."""
    key, k1 = jax.random.split(st.key)
    P, D = cfg.population, cfg.dim
    gauss = st.mu + st.sigma * jax.random.normal(k1, (P, D))
    unif = st.mu + st.sigma * jax.random.uniform(k1, (P, D), minval=-1.0, maxval=1.0)
    eps = jnp.where((st.epoch == 0) & cfg.first_uniform, unif, gauss)
    if cfg.antithetic:
        # Mirror every second deviation about mu (pairs 1-2, 3-4, ... with the mean at 0, or
        # 0-1, 2-3, ... without it): each pair probes both sides of the current mean.
        first = 1 if cfg.include_mean else 0
        i = jnp.arange(P)
        src = jnp.clip(i - ((i - first) % 2), 0, P - 1)
        sign = jnp.where((i - first) % 2 == 0, 1.0, -1.0)
        eps = st.mu + sign[:, None] * (eps[src] - st.mu)
    if cfg.include_mean and P > 1:
        eps = eps.at[0].set(st.mu)
    elif cfg.include_mean:
        # A population of one that replayed the mean every epoch would never explore: the
        # initial action is tried once, then every epoch draws.
        eps = jnp.where(st.epoch == 0, st.mu[None], eps)
    return st.replace(key=key), eps


def candidates(cfg: CEMConfig, init: Init, eps: Array) -> tuple[Array, Array, Array, Array, Array]:
    """Perturbations ``(P, D)`` -> ``(s_hat (P, 3) unit, q (P, 3) m, pitch (P,) m/rad, g_l (P, 3) m,
    g_r (P, 3) m)`` in the frame of ``init``."""
    s = normalize(init.s_hat + eps[:, 0:3])
    if cfg.param == "plucker":
        m = jnp.cross(init.q, init.s_hat) + eps[:, 3:6]
        m = m - jnp.sum(m * s, -1, keepdims=True) * s  # a moment must be normal to s
        q = jnp.cross(s, m)
    else:
        q = init.q + eps[:, 3:6]
    i = 6
    h = jnp.broadcast_to(init.h, s.shape[:1])
    if cfg.explore_pitch:
        h = h + eps[:, i]
        i += 1
    g_l = jnp.broadcast_to(init.g_l, s.shape)
    g_r = jnp.broadcast_to(init.g_r, s.shape)
    if cfg.explore_grasp:
        g_l, g_r = g_l + eps[:, i:i + 3], g_r + eps[:, i + 3:i + 6]
    return s, q, h, g_l, g_r


def tell(cfg: CEMConfig, st: CEMState, eps: Array, waypoints: Array, mean_wrench: Array,
         failure: Array) -> CEMState:
    """Rank this epoch's episodes (with the archive if ``elite_pool="all"``) and refit.

    ``eps`` ``(P, D)`` are the epoch's perturbations, ``waypoints`` / ``mean_wrench`` (N) /
    ``failure`` ``(P,)`` their episodes' signals. Diverged episodes (``FAIL_NAN``) never enter
    the refit. The archive holds ``cfg.epochs`` epochs: call at most that many times per state.
    """
    cost = rank_key(waypoints, mean_wrench, failure, cfg.use_wrench)
    P = cfg.population
    start = st.epoch * P
    a_eps = jax.lax.dynamic_update_slice(st.archive_eps, eps, (start, 0))
    a_cost = jax.lax.dynamic_update_slice(st.archive_cost, cost, (start,))
    if cfg.elite_pool == "all":
        pool_eps, pool_cost = a_eps, a_cost
    else:
        pool_eps, pool_cost = eps, cost
    # Stable sort: equal costs keep their order (earlier episodes first).
    order = jnp.argsort(pool_cost, stable=True)[: cfg.elites]
    elite = pool_eps[order]
    # Diverged rollouts (cost +inf) rank last but still fill the elite set when fewer than
    # `elites` episodes are finite; only the finite ones may move the distribution. The
    # all-finite case keeps the plain mean / std (bitwise the same as without the mask).
    valid = jnp.isfinite(pool_cost[order])
    n = jnp.sum(valid)
    wgt = (valid / jnp.maximum(n, 1)).astype(elite.dtype)[:, None]
    mu_v = jnp.sum(wgt * elite, 0)
    std_v = jnp.sqrt(jnp.sum(wgt * (elite - mu_v) ** 2, 0))
    every = n == cfg.elites
    mu = jnp.where(every, jnp.mean(elite, 0), mu_v)
    std = jnp.where(every, jnp.std(elite, 0), std_v)
    sigma = jnp.maximum(cfg.floors(), cfg.smoothing * std + (1.0 - cfg.smoothing) * st.sigma)
    # No finite episode: keep the distribution; too few for a spread (one of several elites):
    # move the mean, keep sigma. Non-finite perturbations themselves also keep the old one.
    ok_mu = (n >= 1) & jnp.all(jnp.isfinite(mu))
    ok_sigma = ok_mu & (n >= min(2, cfg.elites)) & jnp.all(jnp.isfinite(sigma))
    mu = jnp.where(ok_mu, mu, st.mu)
    sigma = jnp.where(ok_sigma, sigma, st.sigma)
    return st.replace(epoch=st.epoch + 1, mu=mu, sigma=sigma, archive_eps=a_eps, archive_cost=a_cost)


def best(cfg: CEMConfig, st: CEMState) -> tuple[Array, Array]:
    """Best perturbation in the archive and its cost."""
    i = jnp.argmin(st.archive_cost)
    return st.archive_eps[i], st.archive_cost[i]
