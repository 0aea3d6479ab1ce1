#!/usr/bin/env python
"""PointNet regression training speed: Flax NNX (lax.scan, jax.jit per step) vs PyTorch.

    python benchmarks/bench_pointnet.py --out bench.json            # paper sizes, GPU
    python benchmarks/bench_pointnet.py --quick --out /tmp/b.json   # tiny, CPU smoke test

JAX: ``--steps`` training steps of batch ``--batch`` x ``--points`` with fresh on-device
augmentation every step, ``--steps-per-call`` steps per jit call (timed after compiling),
plus one jit call per step. PyTorch (if importable): the same network (T-Nets included,
Adam + L2 weight decay, MSE + 0.001 feature-transform regulariser, augmentation on the
device) eager and with ``torch.compile``; skipped cleanly when torch is missing.
"""
from __future__ import annotations

import argparse
import json
import math
import os
import platform
import sys
import time

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), ".."))
from screwjax.cli import exits_on_out_of_memory  # noqa: E402


def bench_jax(args) -> dict:
    import jax
    from nets import pointnet as pn
    from screwjax import learn
    cfg = pn.regression_config(args.width_scale, input_transform=not args.no_tnets,
                               feature_transform=not args.no_tnets)
    tc = learn.TrainConfig(batch=args.batch, points=args.points, lr_halve_every=10 ** 9)
    ex = learn.synthetic_bottle(n_points=max(3000, args.points), seed=0)
    pool = learn.make_pool([ex], args.points)
    tr = learn.Trainer(cfg, tc, pool)
    st = tr.init_state()
    spc = min(args.steps_per_call, args.steps)
    out = {}
    chunk = tr._chunk_fn(spc)
    t0 = time.perf_counter()
    st, l = chunk(st, pool)
    jax.block_until_ready(l)
    out["scan_compile_plus_first_call_s"] = time.perf_counter() - t0
    n_calls = max(1, args.steps // spc)
    t0 = time.perf_counter()
    for _ in range(n_calls):
        st, l = chunk(st, pool)
    jax.block_until_ready((st.params, l))
    dt = time.perf_counter() - t0
    out.update(scan_steps=n_calls * spc, scan_total_s=dt, scan_ms_per_step=1e3 * dt / (n_calls * spc),
               steps_per_call=spc)
    one = tr._chunk_fn(1)
    st, l = one(st, pool)
    jax.block_until_ready(l)
    n1 = max(5, min(200, args.steps // 10))
    t0 = time.perf_counter()
    for _ in range(n1):
        st, l = one(st, pool)
    jax.block_until_ready(l)
    out["jit_per_step_ms"] = 1e3 * (time.perf_counter() - t0) / n1
    out["final_loss"] = float(l[-1])
    return out


def bench_torch(args) -> dict:
    try:
        import torch
        import torch.nn as nn
    except ImportError as e:
        return {"skipped": f"torch not importable ({e})"}
    dev = "cuda" if torch.cuda.is_available() else "cpu"
    s = args.width_scale
    w = lambda v: max(4, int(round(v * s)))  # noqa: E731

    def mlp_pts(dims, last_relu=True):
        layers = []
        for i, (a, b) in enumerate(zip(dims[:-1], dims[1:])):
            layers += [nn.Conv1d(a, b, 1), nn.BatchNorm1d(b)]
            if last_relu or i < len(dims) - 2:
                layers.append(nn.ReLU())
        return nn.Sequential(*layers)

    def mlp_fc(dims):
        layers = []
        for a, b in zip(dims[:-1], dims[1:]):
            layers += [nn.Linear(a, b), nn.BatchNorm1d(b), nn.ReLU()]
        return nn.Sequential(*layers)

    class TNet(nn.Module):
        def __init__(self, k):
            super().__init__()
            self.k = k
            self.pts = mlp_pts((k, w(64), w(128), w(1024)))
            self.fc = mlp_fc((w(1024), w(512), w(256)))
            self.out = nn.Linear(w(256), k * k)
            nn.init.zeros_(self.out.weight)
            nn.init.zeros_(self.out.bias)

        def forward(self, x):  # x (B, k, N)
            a = self.out(self.fc(self.pts(x).max(-1).values)).view(-1, self.k, self.k)
            return a + torch.eye(self.k, device=x.device)

    class Net(nn.Module):
        def __init__(self):
            super().__init__()
            self.tin = None if args.no_tnets else TNet(3)
            self.c1 = mlp_pts((3, w(64)))
            self.tf = None if args.no_tnets else TNet(w(64))
            self.c2 = mlp_pts((w(64), w(128), w(1024)), last_relu=False)
            self.head = mlp_fc((w(1024), w(512), w(256)))
            self.drop = nn.Dropout(0.4)
            self.out = nn.Linear(w(256), 6)

        def forward(self, x):  # (B, 3, N)
            if self.tin is not None:
                x = torch.bmm(self.tin(x).transpose(1, 2), x)
            x = self.c1(x)
            a = None
            if self.tf is not None:
                a = self.tf(x)
                x = torch.bmm(a.transpose(1, 2), x)
            g = self.c2(x).max(-1).values
            return self.out(self.drop(self.head(g))), a

    torch.manual_seed(0)
    base = torch.randn(4096, 3, device=dev) * torch.tensor([0.035, 0.035, 0.1], device=dev)
    B, N = args.batch, args.points

    def batch():
        idx = torch.randint(0, base.shape[0], (B, N), device=dev)
        p = base[idx]
        yaw = torch.rand(B, device=dev) * 2 * math.pi
        c, sn = torch.cos(yaw), torch.sin(yaw)
        R = torch.zeros(B, 3, 3, device=dev)
        R[:, 0, 0], R[:, 0, 1], R[:, 1, 0], R[:, 1, 1], R[:, 2, 2] = c, -sn, sn, c, 1
        k = torch.where(torch.rand(B, device=dev) < 0.25, 0.8 + 0.45 * torch.rand(B, device=dev), torch.ones(B, device=dev))
        p = k[:, None, None] * torch.bmm(p, R.transpose(1, 2)) + 0.1 * (torch.rand(B, 1, 3, device=dev) - 0.5)
        p = p - p.mean(1, keepdim=True)
        p = p / p.norm(dim=-1).max(-1).values[:, None, None]
        tgt = torch.cat([R[:, :, 2], torch.zeros(B, 3, device=dev)], -1)
        return p.transpose(1, 2).contiguous(), tgt

    def run(compiled: bool) -> dict:
        net = Net().to(dev).train()
        opt = torch.optim.Adam(net.parameters(), lr=1e-3, weight_decay=1e-4)

        def step():
            x, y = batch()
            out, a = net(x)
            loss = ((out - y) ** 2).mean()
            if a is not None:
                eye = torch.eye(a.shape[1], device=dev)
                loss = loss + 1e-3 * ((a @ a.transpose(1, 2) - eye) ** 2).sum((1, 2)).mean()
            opt.zero_grad(set_to_none=True)
            loss.backward()
            opt.step()
            return loss
        fn = torch.compile(step) if compiled else step
        t0 = time.perf_counter()
        for _ in range(3):
            fn()
        if dev == "cuda":
            torch.cuda.synchronize()
        warm = time.perf_counter() - t0
        n = max(5, min(200, args.steps // 10))
        t0 = time.perf_counter()
        for _ in range(n):
            loss = fn()
        if dev == "cuda":
            torch.cuda.synchronize()
        return dict(ms_per_step=1e3 * (time.perf_counter() - t0) / n, steps=n, warmup_s=warm, final_loss=float(loss))

    out = dict(device=dev, version=torch.__version__, eager=run(False))
    if hasattr(torch, "compile"):
        try:
            out["compile"] = run(True)
        except Exception as e:  # no compiler toolchain on this machine, etc.
            out["compile"] = {"skipped": f"{type(e).__name__}: {str(e)[:200]}"}
    return out


@exits_on_out_of_memory("lower --batch or --points")
def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    # Defaults are None: --quick fills only the flags not given (an explicit value is kept and checked).
    p.add_argument("--steps", type=int, default=None,
                   help="JAX steps timed in scan calls (>= 1; default 2000, --quick 10); per-step jit and "
                        "PyTorch time steps // 10 (5..200)")
    p.add_argument("--batch", type=int, default=None, help="clouds per training batch (>= 1; default 16, --quick 4)")
    p.add_argument("--points", type=int, default=None,
                   help="points per cloud (>= 1; default 2048, the paper's; --quick 128)")
    p.add_argument("--width-scale", type=float, default=None,
                   help="multiply all layer widths, each at least 4 channels (> 0; default 1.0: the paper's net; "
                        "--quick 1/16)")
    p.add_argument("--steps-per-call", type=int, default=None,
                   help="JAX training steps per jit call (lax.scan), at most --steps (>= 1; default 500, --quick 5)")
    p.add_argument("--no-tnets", action="store_true", help="drop both T-Nets (a lighter network, for comparison)")
    p.add_argument("--no-torch", action="store_true", help="skip the PyTorch comparison")
    p.add_argument("--quick", action="store_true",
                   help="CPU smoke test: 10 steps, batch 4, 128 points, tiny widths (for the flags not given)")
    p.add_argument("--out", default="bench_pointnet.json",
                   help="output JSON file: args, devices, JAX and PyTorch timings (default bench_pointnet.json)")
    args = p.parse_args(argv)
    from screwjax.cli import require, require_net_sizes, require_writable, write_json
    require(p, args, steps=">= 1", steps_per_call=">= 1")
    require_net_sizes(p, args)
    require_writable(p, args, out="file")
    sizes = dict(steps=10, batch=4, points=128, width_scale=1 / 16, steps_per_call=5) if args.quick else \
        dict(steps=2000, batch=16, points=2048, width_scale=1.0, steps_per_call=500)
    for k, v in sizes.items():
        if getattr(args, k) is None:
            setattr(args, k, v)
    import jax
    res = dict(args=vars(args), devices=[str(d) for d in jax.devices()], jax=jax.__version__,
               python=platform.python_version(), host_cpus=os.cpu_count())
    print("jax.devices():", res["devices"])
    res["jax_flax"] = bench_jax(args)
    print("jax:", json.dumps(res["jax_flax"]))
    res["torch"] = {"skipped": "--no-torch"} if args.no_torch else bench_torch(args)
    print("torch:", json.dumps(res["torch"]))
    write_json(args.out, res)
    return 0


if __name__ == "__main__":
    sys.exit(main())
