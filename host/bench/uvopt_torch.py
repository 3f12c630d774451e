#!/usr/bin/env python3
"""Reference implementation of tuv's UV-optimization objective and step in PyTorch (CPU), for
tuv bench (host/bench/cases.cpp) to time beside the OpenCL step, in the same run.

The same objective as host/optimize/objective.hpp: texel positions p per foreground pixel,
bilinear splat of the frame through p (index_add), bilinear lookup, image term
255^2 mean((R - I)^2), first-order alpha1 mean |dp|^2 and second-order alpha2 terms over
same-part neighbours; autograd; one Adam step (lr 0.05).

  /usr/bin/python3 uvopt_torch.py --image image.npy --iuv iuv.npy --tile 200 --steps 5
prints "loss <L>", "ms_per_step <t>" (the median step) and "spread <s>" (half the range over the
median). Needs Debian's python3-torch and python3-numpy.
"""
import argparse
import os
import statistics
import time

import numpy as np
import torch


def build(image, iuv, tile):
    h, w, _ = iuv.shape
    part = iuv[:, :, 0].astype(np.int64)
    fg = np.flatnonzero(part.ravel() > 0)
    n = tile - 1
    pos = np.stack([iuv[:, :, 1].ravel()[fg] * n, (1 - iuv[:, :, 2].ravel()[fg]) * n], 1)
    # DensePose atlas: part p at tile row (p-1) % 6, column (p-1) // 6; 4N wide.
    tex_w = 4 * tile
    offsets = np.array([0] + [((p - 1) % 6) * tile * tex_w + ((p - 1) // 6) * tile for p in range(1, 25)])
    flat = part.ravel()

    def same(a, b):  # boolean masks of same-part pairs
        return (a > 0) & (a == b)

    pr = part
    masks = {
        "x": same(pr[:, :-1], pr[:, 1:]),
        "y": same(pr[:-1, :], pr[1:, :]),
        "xx": same(pr[:, 1:-1], pr[:, :-2]) & same(pr[:, 1:-1], pr[:, 2:]),
        "yy": same(pr[1:-1, :], pr[:-2, :]) & same(pr[1:-1, :], pr[2:, :]),
        "xy": same(pr[:-1, :-1], pr[:-1, 1:]) & same(pr[:-1, :-1], pr[1:, :-1]) & same(pr[:-1, :-1], pr[1:, 1:]),
    }
    return {
        "h": h, "w": w, "tile": tile, "tex_w": tex_w, "texels": tex_w * 6 * tile,
        "fg": torch.from_numpy(fg), "base": torch.from_numpy(offsets[flat[fg]]),
        "colour": torch.from_numpy(image.reshape(-1, 3)[fg].astype(np.float32)),
        "pos": torch.tensor(pos, dtype=torch.float32, requires_grad=True),
        "masks": {k: torch.from_numpy(v) for k, v in masks.items()},
    }


def objective(s, alpha1=100.0, alpha2=10.0):
    p, n = s["pos"], s["tile"] - 1
    x = p[:, 0].clamp(0, n)
    y = p[:, 1].clamp(0, n)
    x0 = torch.clamp(torch.floor(x), max=n - 1).detach()
    y0 = torch.clamp(torch.floor(y), max=n - 1).detach()
    fx, fy = x - x0, y - y0
    t0 = s["base"] + y0.long() * s["tex_w"] + x0.long()
    idx = [t0, t0 + 1, t0 + s["tex_w"], t0 + s["tex_w"] + 1]
    wts = [(1 - fx) * (1 - fy), fx * (1 - fy), (1 - fx) * fy, fx * fy]
    colour = s["colour"]
    num = torch.zeros(s["texels"], 3)
    den = torch.zeros(s["texels"])
    for i, wk in zip(idx, wts):
        num = num.index_add(0, i, wk[:, None] * colour)
        den = den.index_add(0, i, wk)
    tex = num / den.clamp_min(1e-12)[:, None]
    rebuilt = sum(wk[:, None] * tex[i] for i, wk in zip(idx, wts))
    image_term = 255.0 ** 2 * ((rebuilt - colour) ** 2).mean()
    grid = torch.zeros(s["h"] * s["w"], 2).index_copy(0, s["fg"], p).view(s["h"], s["w"], 2)
    m = s["masks"]

    def mean_sq(d, mask):
        return (d ** 2).sum(-1)[mask].mean() if mask.any() else torch.zeros(())

    first = alpha1 * (mean_sq(grid[:, 1:] - grid[:, :-1], m["x"]) + mean_sq(grid[1:] - grid[:-1], m["y"]))
    second = alpha2 * (mean_sq(grid[:, 2:] - 2 * grid[:, 1:-1] + grid[:, :-2], m["xx"])
                       + mean_sq(grid[2:] - 2 * grid[1:-1] + grid[:-2], m["yy"])
                       + 2 * mean_sq(grid[1:, 1:] - grid[1:, :-1] - grid[:-1, 1:] + grid[:-1, :-1], m["xy"]))
    return image_term + first + second


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--image", required=True)
    ap.add_argument("--iuv", required=True)
    ap.add_argument("--tile", type=int, default=200)
    ap.add_argument("--steps", type=int, default=5)
    ap.add_argument("--threads", type=int, default=os.cpu_count())
    a = ap.parse_args()
    torch.set_num_threads(a.threads)
    s = build(np.load(a.image), np.load(a.iuv), a.tile)
    opt = torch.optim.Adam([s["pos"]], lr=0.05)

    def step():
        opt.zero_grad()
        loss = objective(s)
        loss.backward()
        opt.step()
        return loss.item()

    step()  # warm-up
    times = []
    for _ in range(a.steps):
        t = time.perf_counter()
        loss = step()
        times.append(time.perf_counter() - t)
    times.sort()
    median = statistics.median(times)
    print("loss", loss)
    print("ms_per_step", 1e3 * median)
    print("spread", (times[-1] - times[0]) / 2 / median)


if __name__ == "__main__":
    main()
