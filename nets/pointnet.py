"""PointNet (Qi et al. 2017) in Flax NNX, sized as in the ScrewMimic appendix.

Three networks share one encoder class:

- :class:`PointNetRegressor` (paper "Screw Axis Regression"): per-point layers
  ``(64, 128, 1024)`` -> max-pool -> FC ``1024 -> 512 -> 256 -> 6`` predicting
  ``(s_raw (3,), q (3,))``. Dropout 0.4 in the head.
- :class:`PointNetSegmenter` (paper "Grasp Contact Segmentation"): per-point layers
  ``(64, 128, 128, 512, 2048)``, every local feature concatenated with the tiled global
  feature, then per-point ``256, 256, 128, 3`` -> per-point log-probabilities of the
  contact labels (0 none, 1 left grasp, 2 right grasp).
- :class:`PointNetClassifier`: encoder + FC head for shape classification (used to
  pretrain the encoder as a stand-in for ModelNet-40).

Conventions
-----------
- Inputs are channels-last ``(B, N, 3)`` float32 clouds that have been *normalised* with
  :func:`normalize_cloud` (centred on the centroid, scaled into the unit sphere). A
  per-point ``Conv1d(kernel=1)`` is an :class:`nnx.Linear` on the last axis.
- The regression output ``q`` is a point of the axis in the normalised frame, i.e.
  relative to the cloud centroid in units of the cloud radius; :func:`denormalize_axis`
  maps a prediction back to metres in the world frame.
- T-Nets (input 3x3, feature kxk) start at the identity: their last layer is zero
  initialised and the identity is added.
- Randomness is explicit: dropout takes a PRNG key argument, the modules hold no RNG
  state, so a module's state is only ``nnx.Param`` + ``nnx.BatchStat`` (simple to
  checkpoint and to resume exactly).
"""
from __future__ import annotations

import dataclasses
from typing import Optional, Sequence

import jax
import jax.numpy as jnp
from flax import nnx
from jax import Array

NUM_CONTACT_CLASSES = 3  # 0 none, 1 left grasp, 2 right grasp


@dataclasses.dataclass(frozen=True)
class PointNetConfig:
    """Architecture of one PointNet. Frozen and JSON-able (stored with checkpoints).

    Attributes:
      kind: ``"regression"``, ``"segmentation"`` or ``"classification"``.
      point_widths: widths of the shared per-point layers of the encoder.
      feature_transform_after: index of the per-point layer whose output gets the feature
        T-Net (0 -> after the 64-wide layer, as in the PointNet classifier; 2 -> after the
        third layer, as in the PointNet part-segmentation net).
      head_widths: hidden widths of the head (FC for regression/classification, per-point
        for segmentation); the output layer of width ``num_outputs`` is added.
      num_outputs: 6 (regression), 3 (contact classes) or the number of shape classes.
      input_transform, feature_transform: use the T-Nets.
      tnet_point_widths, tnet_head_widths: T-Net sizes (original: 64-128-1024, 512-256).
      dropout: dropout rate before the last head layer (regression/classification).
      bn_momentum: Flax BatchNorm momentum (0.9 == PyTorch's default momentum 0.1).
    """

    kind: str = "regression"
    point_widths: tuple[int, ...] = (64, 128, 1024)
    feature_transform_after: int = 0
    head_widths: tuple[int, ...] = (512, 256)
    num_outputs: int = 6
    input_transform: bool = True
    feature_transform: bool = True
    tnet_point_widths: tuple[int, ...] = (64, 128, 1024)
    tnet_head_widths: tuple[int, ...] = (512, 256)
    dropout: float = 0.4
    bn_momentum: float = 0.9

    def __post_init__(self):
        if self.kind not in ("regression", "segmentation", "classification"):
            raise ValueError(f"PointNetConfig.kind must be regression, segmentation or "
                             f"classification, got {self.kind!r}")
        if not 0 <= self.feature_transform_after < len(self.point_widths) - 1:
            raise ValueError("feature_transform_after must index a per-point layer before the last one")
        if self.kind == "regression" and self.num_outputs != 6:
            raise ValueError("a regression PointNet predicts (s_hat, q): num_outputs must be 6")

    def to_dict(self) -> dict:
        """JSON-ready settings (stored in a checkpoint's metadata)."""
        return dataclasses.asdict(self)

    @classmethod
    def from_dict(cls, d: dict) -> "PointNetConfig":
        """The inverse of :meth:`to_dict` (JSON lists back to tuples)."""
        d = dict(d)
        for k in ("point_widths", "head_widths", "tnet_point_widths", "tnet_head_widths"):
            if k in d:
                d[k] = tuple(int(v) for v in d[k])
        return cls(**d)

    def encoder_dict(self) -> dict:
        """The fields that define the encoder (must match to transfer pretrained weights)."""
        d = self.to_dict()
        return {k: d[k] for k in ("point_widths", "feature_transform_after", "input_transform",
                                  "feature_transform", "tnet_point_widths", "tnet_head_widths",
                                  "bn_momentum")}


def _scaled(widths: Sequence[int], width_scale: float) -> tuple[int, ...]:
    return tuple(max(4, int(round(w * width_scale))) for w in widths)


def regression_config(width_scale: float = 1.0, **overrides) -> PointNetConfig:
    """Paper regression net (``width_scale`` < 1 shrinks every width, e.g. for tests)."""
    cfg = dict(kind="regression", point_widths=_scaled((64, 128, 1024), width_scale),
               feature_transform_after=0, head_widths=_scaled((512, 256), width_scale), num_outputs=6,
               tnet_point_widths=_scaled((64, 128, 1024), width_scale),
               tnet_head_widths=_scaled((512, 256), width_scale))
    cfg.update(overrides)
    return PointNetConfig(**cfg)


def segmentation_config(width_scale: float = 1.0, **overrides) -> PointNetConfig:
    """Paper segmentation net: per-point (64,128,128,512,2048) then (256,256,128,3)."""
    cfg = dict(kind="segmentation", point_widths=_scaled((64, 128, 128, 512, 2048), width_scale),
               feature_transform_after=2, head_widths=_scaled((256, 256, 128), width_scale),
               num_outputs=NUM_CONTACT_CLASSES, tnet_point_widths=_scaled((64, 128, 1024), width_scale),
               tnet_head_widths=_scaled((512, 256), width_scale), dropout=0.0)
    cfg.update(overrides)
    return PointNetConfig(**cfg)


def classification_config(num_classes: int, like: Optional[PointNetConfig] = None,
                          **overrides) -> PointNetConfig:
    """Classifier whose encoder equals ``like``'s (default: the paper regression encoder)."""
    like = like or regression_config()
    cfg = dict(like.encoder_dict(), kind="classification", head_widths=like.head_widths
               if like.kind != "segmentation" else (512, 256), num_outputs=int(num_classes),
               dropout=0.4)
    cfg.update(overrides)
    return PointNetConfig(**cfg)


class _PointLayer(nnx.Module):
    """Shared per-point layer: Linear (== Conv1d k=1) + BatchNorm (+ ReLU)."""

    def __init__(self, din: int, dout: int, momentum: float, relu: bool, rngs: nnx.Rngs):
        self.linear = nnx.Linear(din, dout, rngs=rngs)
        self.bn = nnx.BatchNorm(dout, momentum=momentum, rngs=rngs)
        self.relu = relu

    def __call__(self, x: Array, train: bool) -> Array:
        x = self.bn(self.linear(x), use_running_average=not train)
        return jax.nn.relu(x) if self.relu else x


class TNet(nnx.Module):
    """Predicts a ``(B, k, k)`` transform from ``(B, N, k)`` features; identity at init."""

    def __init__(self, k: int, point_widths: Sequence[int], head_widths: Sequence[int],
                 momentum: float, rngs: nnx.Rngs):
        self.k = k
        dims = (k,) + tuple(point_widths)
        self.point = nnx.List([_PointLayer(a, b, momentum, True, rngs) for a, b in zip(dims[:-1], dims[1:])])
        hdims = (dims[-1],) + tuple(head_widths)
        self.head = nnx.List([_PointLayer(a, b, momentum, True, rngs) for a, b in zip(hdims[:-1], hdims[1:])])
        # Zero-initialised last layer + identity: the T-Net starts as a no-op, so an
        # untrained network sees the cloud unchanged (original PointNet).
        self.out = nnx.Linear(hdims[-1], k * k, kernel_init=nnx.initializers.zeros,
                              bias_init=nnx.initializers.zeros, rngs=rngs)

    def __call__(self, x: Array, train: bool) -> Array:
        for layer in self.point:
            x = layer(x, train)
        x = jnp.max(x, axis=-2)
        for layer in self.head:
            x = layer(x, train)
        a = self.out(x).reshape(x.shape[:-1] + (self.k, self.k))
        return a + jnp.eye(self.k, dtype=a.dtype)


class PointNetEncoder(nnx.Module):
    """Input T-Net -> per-point layers (feature T-Net after one of them) -> max-pool.

    ``__call__(x (B, N, 3), train) -> (global (B, F), locals [(B, N, w_i)], A_feat)``
    where ``A_feat`` is the ``(B, k, k)`` feature transform (``None`` without it). The last
    per-point layer has BatchNorm but no ReLU before the max-pool (original PointNet).
    """

    def __init__(self, cfg: PointNetConfig, rngs: nnx.Rngs):
        m = cfg.bn_momentum
        self.cfg_ft_after = cfg.feature_transform_after
        self.input_tnet = (TNet(3, cfg.tnet_point_widths, cfg.tnet_head_widths, m, rngs)
                           if cfg.input_transform else None)
        k_feat = cfg.point_widths[cfg.feature_transform_after]
        self.feature_tnet = (TNet(k_feat, cfg.tnet_point_widths, cfg.tnet_head_widths, m, rngs)
                             if cfg.feature_transform else None)
        dims = (3,) + tuple(cfg.point_widths)
        n = len(cfg.point_widths)
        self.layers = nnx.List([_PointLayer(dims[i], dims[i + 1], m, i < n - 1, rngs) for i in range(n)])

    def __call__(self, x: Array, train: bool):
        if self.input_tnet is not None:
            x = jnp.einsum("bnk,bkj->bnj", x, self.input_tnet(x, train))
        locals_, a_feat = [], None
        for i, layer in enumerate(self.layers):
            x = layer(x, train)
            if i == self.cfg_ft_after and self.feature_tnet is not None:
                a_feat = self.feature_tnet(x, train)
                x = jnp.einsum("bnk,bkj->bnj", x, a_feat)
            locals_.append(x)
        return jnp.max(x, axis=-2), locals_, a_feat


class _FCHead(nnx.Module):
    """FC head: (Linear, BN, ReLU) per hidden width, dropout, Linear to outputs."""

    def __init__(self, din: int, widths: Sequence[int], dout: int, dropout: float, momentum: float,
                 rngs: nnx.Rngs):
        dims = (din,) + tuple(widths)
        self.hidden = nnx.List([_PointLayer(a, b, momentum, True, rngs) for a, b in zip(dims[:-1], dims[1:])])
        self.dropout = nnx.Dropout(dropout) if dropout > 0 else None
        self.out = nnx.Linear(dims[-1], dout, rngs=rngs)

    def __call__(self, x: Array, train: bool, dropout_key: Optional[Array]) -> Array:
        for layer in self.hidden:
            x = layer(x, train)
        if self.dropout is not None and train:
            if dropout_key is None:
                raise ValueError("training with dropout needs a dropout_key (jax PRNG key)")
            x = self.dropout(x, deterministic=False, rngs=dropout_key)
        return self.out(x)


class PointNetRegressor(nnx.Module):
    """Screw-axis regression: normalised cloud ``(B, N, 3)`` -> ``(B, 6)`` = (s_raw, q_n).

    ``s_raw`` is not unit length (normalise it); ``q_n`` is a point of the axis relative to
    the cloud centroid in units of the cloud radius (see :func:`denormalize_axis`).
    Returns ``(out (B, 6), A_feat (B, k, k) or None)``.
    """

    def __init__(self, cfg: PointNetConfig, rngs: nnx.Rngs):
        if cfg.kind != "regression":
            raise ValueError(f"PointNetRegressor needs a regression config, got kind={cfg.kind!r}")
        self.encoder = PointNetEncoder(cfg, rngs)
        self.head = _FCHead(cfg.point_widths[-1], cfg.head_widths, 6, cfg.dropout, cfg.bn_momentum, rngs)

    def __call__(self, x: Array, train: bool = False, dropout_key: Optional[Array] = None):
        g, _, a_feat = self.encoder(x, train)
        return self.head(g, train, dropout_key), a_feat


class PointNetClassifier(nnx.Module):
    """Shape classification (pretraining): ``(B, N, 3)`` -> logits ``(B, C)``, ``A_feat``."""

    def __init__(self, cfg: PointNetConfig, rngs: nnx.Rngs):
        if cfg.kind != "classification":
            raise ValueError(f"PointNetClassifier needs a classification config, got kind={cfg.kind!r}")
        self.encoder = PointNetEncoder(cfg, rngs)
        self.head = _FCHead(cfg.point_widths[-1], cfg.head_widths, cfg.num_outputs, cfg.dropout,
                            cfg.bn_momentum, rngs)

    def __call__(self, x: Array, train: bool = False, dropout_key: Optional[Array] = None):
        g, _, a_feat = self.encoder(x, train)
        return self.head(g, train, dropout_key), a_feat


class PointNetSegmenter(nnx.Module):
    """Contact segmentation: ``(B, N, 3)`` -> per-point log-probabilities ``(B, N, C)``.

    Every per-point feature (after the feature transform where it applies) is concatenated
    with the tiled global feature (PointNet part segmentation), then per-point layers
    ``head_widths`` and a linear layer to ``C`` classes, log-softmax. Returns
    ``(log_probs, A_feat)``.
    """

    def __init__(self, cfg: PointNetConfig, rngs: nnx.Rngs):
        if cfg.kind != "segmentation":
            raise ValueError(f"PointNetSegmenter needs a segmentation config, got kind={cfg.kind!r}")
        self.encoder = PointNetEncoder(cfg, rngs)
        din = sum(cfg.point_widths) + cfg.point_widths[-1]
        dims = (din,) + tuple(cfg.head_widths)
        self.hidden = nnx.List([_PointLayer(a, b, cfg.bn_momentum, True, rngs) for a, b in zip(dims[:-1], dims[1:])])
        self.out = nnx.Linear(dims[-1], cfg.num_outputs, rngs=rngs)

    def __call__(self, x: Array, train: bool = False, dropout_key: Optional[Array] = None):
        del dropout_key  # no dropout in the segmentation net (as in PointNet part-seg)
        g, locals_, a_feat = self.encoder(x, train)
        n = x.shape[-2]
        tiled = jnp.broadcast_to(g[:, None, :], g.shape[:1] + (n,) + g.shape[1:])
        h = jnp.concatenate(locals_ + [tiled], axis=-1)
        for layer in self.hidden:
            h = layer(h, train)
        return jax.nn.log_softmax(self.out(h), axis=-1), a_feat


def build_model(cfg: PointNetConfig, seed: int = 0) -> nnx.Module:
    """The module for ``cfg.kind`` with parameters initialised from ``seed``."""
    rngs = nnx.Rngs(params=seed)
    return {"regression": PointNetRegressor, "segmentation": PointNetSegmenter,
            "classification": PointNetClassifier}[cfg.kind](cfg, rngs)


# ----------------------------------------------------------------------------- frames

def normalize_cloud(cloud: Array, eps: float = 1e-6) -> tuple[Array, Array, Array]:
    """Centre a cloud on its centroid and scale it into the unit sphere.

    ``cloud (..., N, 3)`` metres, any frame -> ``(cloud_n (..., N, 3), centroid (..., 3) m,
    scale (...) m)`` with ``cloud = cloud_n * scale + centroid``.
    """
    c = jnp.mean(cloud, axis=-2)
    d = cloud - c[..., None, :]
    scale = jnp.maximum(jnp.max(jnp.linalg.norm(d, axis=-1), axis=-1), eps)
    return d / scale[..., None, None], c, scale


def canonical_axis_point(s_hat: Array, q_n: Array) -> Array:
    """Point of the line ``(s_hat, q_n)`` closest to the origin (the cloud centroid).

    ``q`` is only defined up to a shift along the axis; regressing the foot of the
    perpendicular from the centroid makes the MSE target unique. ``(..., 3)``.
    """
    s = s_hat / jnp.linalg.norm(s_hat, axis=-1, keepdims=True)
    return q_n - jnp.sum(q_n * s, -1, keepdims=True) * s


def to_normalized_axis(s_hat: Array, q: Array, centroid: Array, scale: Array) -> tuple[Array, Array]:
    """World axis (``s_hat (..., 3)``, ``q (..., 3)`` m) -> normalised-frame target."""
    s = s_hat / jnp.linalg.norm(s_hat, axis=-1, keepdims=True)
    q_n = (q - centroid) / scale[..., None]
    return s, canonical_axis_point(s, q_n)


def denormalize_axis(out: Array, centroid: Array, scale: Array) -> tuple[Array, Array]:
    """Regression output ``(..., 6)`` -> world axis ``(s_hat (..., 3) unit, q (..., 3) m)``."""
    s = out[..., :3] / jnp.maximum(jnp.linalg.norm(out[..., :3], axis=-1, keepdims=True), 1e-9)
    return s, out[..., 3:] * scale[..., None] + centroid
