"""PointNet nets, augmentation, training, checkpoints (CPU, tiny nets, few points)."""
from __future__ import annotations

import dataclasses

import jax
import jax.numpy as jnp
import numpy as np
import pytest
from flax import nnx

from nets import pointnet as pn
from screwjax import augment as aug
from screwjax import learn
from screwjax.metrics import axis_angle_error_deg, line_distance

POINTS, BATCH, SPC = 32, 4, 2
# Tiny regression net; no input T-Net in the training tests (saves compile time, the
# feature T-Net and its regulariser stay in the loop).
TINY = pn.regression_config(1 / 16, input_transform=False)
TCFG = learn.TrainConfig(batch=BATCH, points=POINTS, seed=3, lr_halve_every=2)


@pytest.fixture(scope="module")
def bottle():
    return learn.synthetic_bottle(n_points=400, seed=0)


@pytest.fixture(scope="module")
def pool(bottle):
    return learn.make_pool([bottle], POINTS)


def _params_equal(a, b) -> bool:
    return all(bool(jnp.all(x == y)) for x, y in zip(jax.tree.leaves(a), jax.tree.leaves(b)))


# ------------------------------------------------------------------ augmentation

def test_augment_keeps_axis_and_labels_consistent():
    key = jax.random.PRNGKey(0)
    s = jnp.array([0.2, -0.1, 0.97]) / jnp.linalg.norm(jnp.array([0.2, -0.1, 0.97]))
    q = jnp.array([0.1, 0.05, 0.0])
    cloud = jax.random.uniform(key, (50, 3), minval=-0.1, maxval=0.1)
    # points 0 and 1 lie on the axis: after the transform they must lie on the new axis,
    # and their difference must be parallel to the new direction
    cloud = cloud.at[0].set(q + 0.03 * s).at[1].set(q - 0.07 * s)
    labels = jnp.arange(50, dtype=jnp.int32) % 3
    cfg = aug.AugmentConfig(jitter_sigma=0.0, scale_prob=1.0)
    B = 8
    c2, l2, s2, q2 = jax.jit(aug.augment_batch, static_argnums=5)(jax.random.PRNGKey(1), jnp.tile(cloud, (B, 1, 1)), jnp.tile(labels, (B, 1)),
                                       jnp.tile(s, (B, 1)), jnp.tile(q, (B, 1)), cfg)
    assert c2.shape == (B, 50, 3) and s2.shape == (B, 3)
    np.testing.assert_array_equal(np.asarray(l2), np.tile(labels, (B, 1)))  # contact labels unchanged
    np.testing.assert_allclose(np.linalg.norm(s2, axis=-1), 1.0, atol=1e-5)  # direction stays unit
    for i in (0, 1):
        assert float(jnp.max(aug.point_line_distance(c2[:, i], s2, q2))) < 1e-5
    d = c2[:, 0] - c2[:, 1]
    cosang = jnp.abs(jnp.sum(d * s2, -1)) / jnp.linalg.norm(d, axis=-1)
    np.testing.assert_allclose(np.asarray(cosang), 1.0, atol=1e-5)
    # per-sample keys: the samples differ; yaw covers the circle, tilt stays small
    assert float(jnp.std(s2[:, 0])) > 1e-3
    R = jax.vmap(lambda k: aug.random_transform(k, aug.AugmentConfig(max_tilt=0.0))[0])(
        jax.random.split(jax.random.PRNGKey(0), 2000))
    yaw = np.arctan2(np.asarray(R[:, 1, 0]), np.asarray(R[:, 0, 0]))
    assert yaw.min() < -0.95 * np.pi and yaw.max() > 0.95 * np.pi  # the full circle, not a part of it
    assert float(jnp.min(s2 @ jnp.array([0.0, 0, 1]))) > np.cos(np.arccos(float(s[2])) + cfg.max_tilt) - 1e-5
    # rigid + uniform scale: pairwise distance ratios are preserved
    d0 = jnp.linalg.norm(cloud[2] - cloud[3]) / jnp.linalg.norm(cloud[4] - cloud[5])
    d1 = jnp.linalg.norm(c2[:, 2] - c2[:, 3], axis=-1) / jnp.linalg.norm(c2[:, 4] - c2[:, 5], axis=-1)
    np.testing.assert_allclose(np.asarray(d1), float(d0), rtol=1e-4)


def test_batch_labels_follow_points(pool):
    make_batch = jax.jit(learn.make_batch, static_argnums=(2, 3, 4))
    # Unaugmented, every batch point is a pool point: its label and the axis are checked exactly.
    b = make_batch(jax.random.PRNGKey(2), pool, BATCH, POINTS, aug.NO_AUGMENT)
    x_w = np.asarray(b["x"] * b["scale"][:, None, None] + b["centroid"][:, None, :])
    cloud, labels = np.asarray(pool.cloud[0]), np.asarray(pool.labels[0])
    assert len(np.unique(labels)) == 3  # none, left, right: a shuffled label would show
    d = np.linalg.norm(x_w[:, :, None, :] - cloud[None, None], axis=-1)  # (B, n, pool points)
    assert float(d.min(-1).max()) < 1e-5
    np.testing.assert_array_equal(np.asarray(b["labels"]), labels[d.argmin(-1)])
    s_w, q_w = pn.denormalize_axis(jnp.concatenate([b["s"], b["q"]], -1), b["centroid"], b["scale"])
    assert float(jnp.max(axis_angle_error_deg(s_w, pool.s_hat[0]))) < 1e-2
    assert float(jnp.max(line_distance(s_w, q_w, pool.s_hat[0], pool.q[0]))) < 1e-5

    b = make_batch(jax.random.PRNGKey(2), pool, BATCH, POINTS, aug.AugmentConfig())
    assert b["x"].shape == (BATCH, POINTS, 3) and b["labels"].shape == (BATCH, POINTS)
    assert float(jnp.max(jnp.linalg.norm(b["x"], axis=-1))) <= 1.0 + 1e-5
    # the normalised-frame axis maps back onto the world axis of the (augmented) cloud
    s_w, q_w = pn.denormalize_axis(jnp.concatenate([b["s"], b["q"]], -1), b["centroid"], b["scale"])
    assert float(jnp.max(jnp.abs(jnp.sum(b["q"] * b["s"], -1)))) < 1e-5  # canonical: foot from centroid
    np.testing.assert_allclose(np.linalg.norm(s_w, axis=-1), 1.0, atol=1e-5)


def test_resample_cloud():
    c = np.random.default_rng(0).normal(size=(100, 3)).astype(np.float32)
    lab = (np.arange(100) % 3).astype(np.int32)
    c2, l2 = aug.resample_cloud(jax.random.PRNGKey(0), c, lab, n=64)
    assert c2.shape == (64, 3) and l2.shape == (64,)
    # labels follow their points
    idx = [int(np.argmin(np.linalg.norm(c - p, axis=1))) for p in np.asarray(c2)]
    np.testing.assert_array_equal(lab[idx], np.asarray(l2))
    assert aug.resample_cloud(jax.random.PRNGKey(0), c, n=150, allow_repeat=True).shape == (150, 3)


# ------------------------------------------------------------------ networks

@pytest.mark.parametrize("make", [lambda: pn.regression_config(1 / 16), lambda: pn.segmentation_config(1 / 16),
                                  lambda: pn.classification_config(5, pn.regression_config(1 / 16))])
def test_output_shapes_and_tnet_identity(make):
    cfg = make()
    model = pn.build_model(cfg, seed=0)
    x = jax.random.normal(jax.random.PRNGKey(0), (3, 40, 3))
    # jit the forward: eager NNX dispatches (and compiles) op by op, much slower on a CPU
    out, a = nnx.jit(lambda m, x: m(x, train=False))(model, x)
    expect = {"regression": (3, 6), "segmentation": (3, 40, 3), "classification": (3, 5)}[cfg.kind]
    assert out.shape == expect
    k = cfg.point_widths[cfg.feature_transform_after]
    assert a.shape == (3, k, k)
    np.testing.assert_array_equal(np.asarray(a), np.broadcast_to(np.eye(k), a.shape))  # identity at init
    a_in = nnx.jit(lambda t, x: t(x, train=False))(model.encoder.input_tnet, x)
    np.testing.assert_array_equal(np.asarray(a_in), np.broadcast_to(np.eye(3), (3, 3, 3)))
    assert float(learn.feature_transform_regularizer(a)) == 0.0
    if cfg.kind == "segmentation":
        np.testing.assert_allclose(np.asarray(jnp.exp(out).sum(-1)), 1.0, atol=1e-5)


def test_losses_geometry():
    s = jnp.array([[0.0, 0, 1]])
    q = jnp.array([[0.1, 0.0, 0.0]])
    # sign-flipped direction and a point shifted along the axis: zero geometric loss
    out = jnp.array([[0.0, 0, -1, 0.1, 0.0, 0.7]])
    assert float(learn.geometric_axis_loss(out, s, q)) < 1e-6
    assert float(learn.mse_axis_loss(out, s, q)) > 0.1
    assert float(learn.geometric_axis_loss(jnp.array([[1.0, 0, 0, 0.3, 0, 0]]), s, q)) > 0.5
    # A predicted point exactly on the true line: the loss is smooth there (its gradient was
    # NaN through the norm of a zero vector, and one exact hit poisoned the parameters).
    g = jax.grad(lambda o: learn.geometric_axis_loss(o, s, q))(jnp.array([[0.1, 0.2, 0.9, 0.1, 0.0, 0.5]]))
    assert np.all(np.isfinite(np.asarray(g)))
    np.testing.assert_allclose(np.asarray(g)[0, 3:], 0.0, atol=1e-6)


# ------------------------------------------------------------------ training + checkpoints

def test_one_step_reduces_loss(pool):
    tr = learn.Trainer(TINY, TCFG, pool)
    st = tr.init_state()
    batch = jax.jit(learn.make_batch, static_argnums=(2, 3, 4))(jax.random.PRNGKey(5), pool, BATCH, POINTS,
                                                                learn.aug.AugmentConfig())
    k = jax.random.PRNGKey(6)
    st2, before = tr.train_on_batch(st, batch, k)  # returns the loss before the step
    _, after = tr.train_on_batch(st2, batch, k)  # same batch and dropout mask
    assert int(st2.step) == 1 and after < before


def test_encoder_lr_scale_scales_only_the_encoder_steps(pool):
    batch = jax.jit(learn.make_batch, static_argnums=(2, 3, 4))(jax.random.PRNGKey(5), pool, BATCH, POINTS,
                                                                learn.aug.AugmentConfig())
    k = jax.random.PRNGKey(6)

    def step_of(scale):
        tr = learn.Trainer(TINY, dataclasses.replace(TCFG, encoder_lr_scale=scale), pool)
        st = tr.init_state()
        st2, _ = tr.train_on_batch(st, batch, k)
        d = jax.tree.map(lambda a, b: a - b, nnx.to_pure_dict(st2.params), nnx.to_pure_dict(st.params))
        return d["encoder"], {n: v for n, v in d.items() if n != "encoder"}

    enc1, head1 = step_of(1.0)
    enc_half, head_half = step_of(0.5)
    enc0, head0 = step_of(0.0)
    assert max(float(jnp.max(jnp.abs(x))) for x in jax.tree.leaves(enc1)) > 0  # the encoder does learn at 1
    assert all(bool(jnp.all(x == 0)) for x in jax.tree.leaves(enc0))  # frozen
    # (steps of ~1e-3 read as differences of ~1-sized float32 weights: atol of a few ulp)
    for a, b in zip(jax.tree.leaves(enc_half), jax.tree.leaves(enc1)):
        np.testing.assert_allclose(a, 0.5 * b, rtol=1e-3, atol=3e-7)
    for h in (head_half, head0):  # the head's step is the same whatever the encoder's scale
        for a, b in zip(jax.tree.leaves(h), jax.tree.leaves(head1)):
            np.testing.assert_allclose(a, b, rtol=1e-3, atol=3e-7)
    with pytest.raises(ValueError, match="encoder_lr_scale must be a finite number >= 0"):
        learn.TrainConfig(encoder_lr_scale=-0.1)


def test_resume_with_other_train_settings_is_refused(pool, tmp_path):
    # Trained with the module's TCFG, whose training chunk the other tests here compile too.
    tr = learn.Trainer(TINY, TCFG, pool)
    tr.train(tr.init_state(), 2, SPC, checkpoint_dir=str(tmp_path))
    for scale in (0.5, 0.1):
        with pytest.raises(ValueError, match=f"trained with encoder_lr_scale 1, this run asks for {scale}"):
            learn.Trainer(TINY, dataclasses.replace(TCFG, encoder_lr_scale=scale), pool).restore(str(tmp_path))
    # every other setting too, each differing field named
    other = dataclasses.replace(tr.cfg, lr=2 * tr.cfg.lr, seed=tr.cfg.seed + 1)
    with pytest.raises(ValueError, match=rf"lr {tr.cfg.lr:g}, this run asks for {2 * tr.cfg.lr:g}; "
                                         rf"seed {tr.cfg.seed}, this run asks for {tr.cfg.seed + 1}: resume"):
        learn.Trainer(TINY, other, pool).restore(str(tmp_path))
    assert int(learn.Trainer(TINY, tr.cfg, pool).restore(str(tmp_path)).step) == 2
    # a checkpoint written before a field existed reads it as its default
    meta = dict(tr.cfg.to_dict())
    del meta["encoder_lr_scale"]
    assert learn._train_config_diff(meta, TCFG) == []
    assert learn._train_config_diff(meta, dataclasses.replace(TCFG, encoder_lr_scale=0.5)) == [
        ("encoder_lr_scale", "1", "0.5")]


def test_checkpoint_roundtrip_and_exact_resume(pool, tmp_path):
    full = learn.Trainer(TINY, TCFG, pool)
    s_full = full.train(full.init_state(), 4, SPC, checkpoint_dir=str(tmp_path / "full"))
    # round trip: what was saved is what comes back
    back = learn.Trainer(TINY, TCFG, pool)
    s_back = back.restore(str(tmp_path / "full"))
    assert int(s_back.step) == 4 and back.history == full.history
    assert _params_equal(s_full._asdict(), s_back._asdict())
    # interrupted after 2 steps, then resumed by a fresh trainer: identical to the full run
    part = learn.Trainer(TINY, TCFG, pool)
    part.train(part.init_state(), 4, SPC, checkpoint_dir=str(tmp_path / "cut"), stop_after=2)
    res = learn.Trainer(TINY, TCFG, pool)
    s_res = res.restore(str(tmp_path / "cut"))
    assert int(s_res.step) == 2
    s_res = res.train(s_res, 4, SPC, checkpoint_dir=str(tmp_path / "cut"))
    assert res.history == full.history
    assert _params_equal(s_full.params, s_res.params) and _params_equal(s_full.rest, s_res.rest)
    assert _params_equal(s_full.opt_state, s_res.opt_state)
    # ... and the restored state reused the fresh run's compiled chunk: orbax's arrays are
    # committed to a device, and jit compiles a committed placement apart (10-20 s here).
    assert full._chunk_fn(SPC)._cache_size() == 1
    # a checkpoint from a different architecture is refused clearly
    other = learn.Trainer(pn.regression_config(1 / 8, input_transform=False), TCFG, pool)
    with pytest.raises(ValueError, match="different architecture"):
        other.restore(str(tmp_path / "full"))
    with pytest.raises(ValueError, match="no checkpoint"):
        other.restore(str(tmp_path / "missing"))


def test_a_diverged_last_update_is_not_saved_nor_a_nan_checkpoint_restored(pool, tmp_path, monkeypatch):
    """A loss is that of the weights before its step's update, so the last update of a run is
    checked on its own (a run with a huge learning rate saved a NaN net, and evaluate.py printed
    its NaN errors), and so is a checkpoint that an older run left."""
    tr = learn.Trainer(TINY, TCFG, pool)
    good = tr.train(tr.init_state(), SPC, SPC)
    chunk, nan = tr._chunk_fn(SPC), lambda st: jax.tree.map(lambda x: x * jnp.nan, st)

    def poisoned(k):
        def run(state, data):
            st, losses = chunk(state, data)  # finite losses: the weights before the last update
            return st._replace(params=nan(st.params)), losses
        return run

    monkeypatch.setattr(tr, "_chunk_fn", poisoned)
    with pytest.raises(FloatingPointError, match=f"training weights became NaN/inf by step {SPC}"):
        tr.train(tr.init_state(), SPC, SPC, checkpoint_dir=str(tmp_path / "bad"))
    assert not any(d.name.isdigit() for d in (tmp_path / "bad").iterdir())  # nothing saved
    learn.Trainer(TINY, TCFG, pool).save(str(tmp_path / "nan"), good._replace(params=nan(good.params)))
    with pytest.raises(ValueError, match=r"step 2\) holds NaN/inf weights: the run that wrote it diverged"):
        learn.load_trained(str(tmp_path / "nan"))
    # An empty step folder (a run killed while saving) was orbax's KeyError.
    (tmp_path / "empty" / "7").mkdir(parents=True)
    with pytest.raises(ValueError, match=r"empty/7: no readable checkpoint metadata \(KeyError"):
        learn.read_meta(str(tmp_path / "empty"))


# ------------------------------------------------------------------ bad input

def test_bad_inputs(bottle):
    nan_cloud = bottle.cloud.copy()
    nan_cloud[5, 1] = np.nan
    with pytest.raises(ValueError, match="NaN"):
        learn.make_pool([bottle._replace(cloud=nan_cloud)], POINTS)
    with pytest.raises(ValueError, match="NaN"):
        aug.resample_cloud(jax.random.PRNGKey(0), nan_cloud, n=POINTS)
    with pytest.raises(ValueError, match="fewer"):
        learn.make_pool([bottle], 10_000)
    with pytest.raises(ValueError, match="fewer"):
        aug.resample_cloud(jax.random.PRNGKey(0), bottle.cloud, n=10_000)
    with pytest.raises(ValueError, match="no contact labels"):
        learn.make_pool([bottle._replace(labels=np.zeros_like(bottle.labels))], POINTS, need_contacts=True)
    with pytest.raises(ValueError, match="labels"):
        learn.make_pool([bottle._replace(labels=bottle.labels[:-1])], POINTS)
    with pytest.raises(ValueError, match="zero length"):
        learn.make_pool([bottle._replace(s_hat=np.zeros(3))], POINTS)
    with pytest.raises(ValueError):
        pn.PointNetConfig(kind="regression", num_outputs=3)
    with pytest.raises(ValueError, match="loss"):
        learn.TrainConfig(loss="l1")


def test_class_pool_batches_carry_each_cloud_class(bottle):
    rng = np.random.default_rng(0)
    box = rng.uniform(-0.05, 0.05, (300, 3)).astype(np.float32)
    p = learn.class_pool([bottle.cloud, box], [3, 5], POINTS)
    assert p.cloud.shape == (2, 4 * POINTS, 3) and set(np.unique(np.asarray(p.labels))) == {3, 5}
    cfg = pn.classification_config(6, TINY)
    tr = learn.Trainer(cfg, TCFG, p)
    b = tr._batch(jax.random.PRNGKey(1), p)
    assert b["x"].shape == (BATCH, POINTS, 3) and set(np.asarray(b["y"]).tolist()) <= {3, 5}
    with pytest.raises(ValueError, match="cloud 1 must be"):
        learn.class_pool([bottle.cloud, box[:10]], [0, 1], POINTS)
    with pytest.raises(ValueError, match="one class per cloud"):
        learn.class_pool([bottle.cloud], [0, 1], POINTS)


def _equivariant_fwd(bias):
    """A stand-in regression net, exactly yaw-equivariant plus a fixed ``bias (3,)`` added to
    its direction in whatever frame the cloud arrives in (the part TTA should remove): the
    direction is from the centroid to the cloud's first point, the line passes the centroid."""
    def fwd(clouds):
        x, c, scale = pn.normalize_cloud(clouds)
        s = x[:, 0] / jnp.linalg.norm(x[:, 0], axis=-1, keepdims=True) + bias
        return jnp.concatenate([s, jnp.zeros_like(s)], -1), c, scale
    return fwd


def test_yaw_tta_undoes_turns_and_averages_out_a_non_equivariant_bias():
    key = jax.random.PRNGKey(3)
    clouds = jax.random.normal(key, (3, 16, 3)) * 0.05 + jnp.array([0.4, -0.1, 0.8])
    c = clouds.mean(1)
    plain = _equivariant_fwd(jnp.zeros(3))
    s0, q0 = pn.denormalize_axis(*plain(clouds))
    # An equivariant net: every turned prediction turned back is the unturned one.
    s, q = learn._yaw_averaged_axes(plain, clouds, 6)
    np.testing.assert_allclose(s, s0, atol=1e-5)
    np.testing.assert_allclose(q, c, atol=1e-6)  # foot of the perpendicular from the centroid
    # A horizontal bias fixed in the net's input frame turns with the cloud, so over a full
    # circle of turns it mostly cancels (not exactly: each turned direction is normalised
    # before the average).
    biased_fwd = _equivariant_fwd(jnp.array([0.3, 0.0, 0.0]))
    biased, _ = pn.denormalize_axis(*biased_fwd(clouds))
    err_plain = np.asarray(learn.axis_angle_error_deg(biased, s0))
    err_tta = np.asarray(learn.axis_angle_error_deg(learn._yaw_averaged_axes(biased_fwd, clouds, 6)[0], s0))
    assert err_plain.min() > 5.0  # the bias is visible without TTA
    assert np.all(err_tta < 0.2 * err_plain), (err_tta, err_plain)


def test_predictor_tta_argument_is_checked(pool):
    tr = learn.Trainer(TINY, TCFG, pool)
    pred = learn.Predictor(tr, tr.init_state())
    clouds = jnp.concatenate([pool.cloud[:1], pool.cloud[:1] + 0.1])
    s1, q1 = pred.axes(clouds)
    s4, q4 = pred.axes(clouds, tta=4)
    assert s4.shape == s1.shape == (2, 3) and np.all(np.isfinite(s4)) and np.all(np.isfinite(q4))
    np.testing.assert_allclose(jnp.linalg.norm(s4, axis=-1), 1.0, atol=1e-5)
    # One forward pass gives both what evaluate.py reports: the averaged and the unturned axes.
    (sa, qa), (su, qu) = pred.axes_and_unturned(clouds, tta=4)
    for got, want in ((sa, s4), (qa, q4), (su, s1), (qu, q1)):
        np.testing.assert_allclose(got, want, atol=1e-5)
    assert np.abs(np.asarray(sa) - np.asarray(su)).max() > 1e-4  # an untrained net is not equivariant
    for bad in (0, -1, 2.5):
        with pytest.raises(ValueError, match="tta must be an integer >= 1"):
            pred.axes(clouds, tta=bad)
    # A net trained without full-circle yaw augmentation is not turned.
    narrow = learn.Trainer(TINY, dataclasses.replace(TCFG, augment=aug.AugmentConfig(yaw_range=1.0)), pool)
    narrow_pred = learn.Predictor(narrow, narrow.init_state())
    with pytest.raises(ValueError, match="yaw augmentation over 57 deg only"):
        narrow_pred.axes(clouds, tta=4)
    # ... and a flag left unset means no turns for it, the default number for the others.
    from screwjax.predict import DEFAULT_TTA, resolve_tta
    assert resolve_tta(None, narrow_pred) == 1 and resolve_tta(None, pred) == DEFAULT_TTA


def test_tta_flag_help_states_the_library_default():
    import argparse
    from screwjax.cli import add_tta_arg
    from screwjax.predict import DEFAULT_TTA, resolve_tta
    p = argparse.ArgumentParser()
    add_tta_arg(p)
    assert f"DEFAULT_TTA = {DEFAULT_TTA};" in p.format_help().replace("\n", " ").replace("  ", " ")
    assert resolve_tta(p.parse_args([]).tta) == DEFAULT_TTA and resolve_tta(p.parse_args(["--tta", "1"]).tta) == 1
