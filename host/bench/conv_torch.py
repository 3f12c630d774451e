#!/usr/bin/env python3
"""PyTorch (CPU) timing of one Conv2d forward + backward (dx, dW, db), for
tuv bench (host/bench/cases.cpp) to time beside tuv's Conv2d, in the same run.

  /usr/bin/python3 conv_torch.py --batch 32 --in 128 --out 128 --kernel 7 --size 32 --threads 2
prints "ms_per_pass <t>", the median of at least --repeats passes and at least --seconds of
them after one warm-up, and "spread <s>" (half their range over the median). Needs Debian's
python3-torch.
"""
import argparse
import statistics
import time

import torch


def main():
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--batch", type=int, required=True)
    p.add_argument("--in", dest="cin", type=int, required=True)
    p.add_argument("--out", type=int, required=True)
    p.add_argument("--kernel", type=int, required=True)
    p.add_argument("--stride", type=int, default=1)
    p.add_argument("--size", type=int, required=True)
    p.add_argument("--threads", type=int, required=True)
    p.add_argument("--repeats", type=int, default=5)
    p.add_argument("--seconds", type=float, default=2.0)
    a = p.parse_args()
    torch.set_num_threads(a.threads)
    torch.manual_seed(0)
    conv = torch.nn.Conv2d(a.cin, a.out, a.kernel, stride=a.stride, padding=a.kernel // 2)
    x = torch.randn(a.batch, a.cin, a.size, a.size, requires_grad=True)

    def one_pass():
        conv.zero_grad()
        x.grad = None
        y = conv(x)
        y.backward(torch.ones_like(y))

    one_pass()
    times = []
    while len(times) < a.repeats or sum(times) < a.seconds:
        t0 = time.perf_counter()
        one_pass()
        times.append(time.perf_counter() - t0)
    median = statistics.median(times)
    print("ms_per_pass %.3f" % (1e3 * median))
    print("spread %.4f" % ((max(times) - min(times)) / 2 / median))
    print("torch %s, %d threads" % (torch.__version__, torch.get_num_threads()))


if __name__ == "__main__":
    main()
