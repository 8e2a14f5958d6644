#!/usr/bin/python3
"""Times the PyTorch reference (inference form) on a model file, for comparison with
potamoi-engine-info --time. Batch B, L text tokens, T intra-op threads.

  /usr/bin/python3 tests/engine/bench/torch_speed.py MODEL [--threads T] [--runs N] [--tokens L] [--batch B]

Prints JSON: forward_ms (whole model incl. ALBERT), text_ms (ALBERT alone) and
vision_ms (forward_ms - text_ms, i.e. what the engine's Session::Forward computes).
"""

import argparse
import json
import os
import sys
import time

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, os.path.join(HERE, "..", "..", "..", "tools", "reference"))

import torch  # noqa: E402

from potamoi_ref.checkpoint import load_inference  # noqa: E402


def timed(fn, runs):
    """(min wall ms, mean wall ms, min process CPU ms)."""
    for _ in range(2):
        fn()
    ts, cs = [], []
    for _ in range(runs):
        t0, c0 = time.perf_counter(), time.process_time()
        fn()
        ts.append((time.perf_counter() - t0) * 1e3)
        cs.append((time.process_time() - c0) * 1e3)
    return min(ts), sum(ts) / len(ts), min(cs)


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("model")
    ap.add_argument("--threads", type=int, default=1)
    ap.add_argument("--runs", type=int, default=5)
    ap.add_argument("--tokens", type=int, default=20)
    ap.add_argument("--batch", type=int, default=1)
    a = ap.parse_args()
    torch.set_num_threads(a.threads)
    m, _, _ = load_inference(a.model)
    cfg = m.cfg
    m.eval()
    h, w = cfg["input_size"]
    image = torch.sin(torch.arange(a.batch * 3 * h * w, dtype=torch.float32) * 1e-3).reshape(a.batch, 3, h, w)
    rvp = torch.zeros_like(image)
    rvp.view(-1)[::23] = 10.0
    ids = torch.full((a.batch, a.tokens), 5, dtype=torch.int64)
    ids[:, 0], ids[:, -1] = 2, 3
    mask = torch.ones(a.batch, a.tokens)
    with torch.no_grad():
        fmin, fmean, fcpu = timed(lambda: m(image, rvp, ids, mask), a.runs)
        tmin, tmean, tcpu = timed(lambda: m.txt(ids, mask), a.runs)
    print(json.dumps({"model": cfg["name"], "threads": a.threads, "batch": a.batch, "tokens": a.tokens,
                      "torch": torch.__version__, "forward_ms_min": fmin, "forward_ms_mean": fmean,
                      "text_ms_min": tmin, "vision_ms_min": fmin - tmin, "forward_cpu_ms_min": fcpu,
                      "text_cpu_ms_min": tcpu}))


if __name__ == "__main__":
    main()
