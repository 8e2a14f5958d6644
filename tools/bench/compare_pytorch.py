#!/usr/bin/python3
"""Latency of the PyTorch reference vs the C++ engine (potamoi-bench) on one model.

  /usr/bin/python3 tools/bench/compare_pytorch.py --bench build/engine/bench/potamoi-bench \
      --config nano [--resolution 640] [--batch 1] [--threads 2] [--iters 5] [--warmup 1] [--json]

Exports ONE random-weight model with tools/reference/export.py (same weights for both
sides), then in the same run:
  * PyTorch: the reference's inference form (potamoi_ref.checkpoint.load_inference, BN and
    branches folded), TorchScript-traced and frozen, torch.set_num_threads(--threads),
    forward(image, rvp, ids, mask) on random image/RVP tensors and the bench's prompt
    tokenised by the reference tokenizer (padded to the longest prompt, as the engine does);
  * C++: potamoi-bench --model <same file> with the same batch/threads/iterations.
The two sides alternate for --rounds rounds of --iters timed iterations each (after
--warmup untimed ones), so a change in the machine's load hits both. Prints both latencies
(mean / p50 / min over all rounds, ms) and the speed ratios PyTorch / engine. The engine's
number is a whole Engine::Run (cached text, forward, post-processing, batch stacking);
its forward-only time (Run minus "text" and "postprocess") is reported as well.
"""

import argparse
import json
import os

# PyTorch's OpenMP threads spin while waiting by default; on a shared, oversubscribed machine
# that makes a 2-thread forward 10-50x slower (measured: nano 5 s instead of 0.11 s). Passive
# waiting is PyTorch's best setting there; set OMP_WAIT_POLICY yourself to override. Must be
# set before torch is imported.
os.environ.setdefault("OMP_WAIT_POLICY", "PASSIVE")
import statistics
import subprocess
import sys
import tempfile
import time

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
sys.path.insert(0, os.path.join(ROOT, "tools", "reference"))

PROMPT = "the red boat moving towards us on the left, about 25 m away"  # as potamoi-bench


def export(config, resolution, seed, out_dir):
    from potamoi_ref.config import load_config
    cfg_arg = config
    if resolution:
        cfg = load_config(config)
        cfg["input_size"] = [resolution, resolution]
        cfg_arg = os.path.join(out_dir, "config.json")
        with open(cfg_arg, "w") as f:
            json.dump(cfg, f)
    path = os.path.join(out_dir, "model.safetensors")
    subprocess.run([sys.executable, os.path.join(ROOT, "tools", "reference", "export.py"), "--config", cfg_arg,
                    "--random-init", "--seed", str(seed), "--out", path], check=True, stdout=subprocess.DEVNULL)
    return path


def torch_runner(path, batch, threads, warmup):
    """Loads, traces and freezes the reference model; returns (run(iters) -> [ms], info)."""
    import torch
    import warnings
    from potamoi_ref.checkpoint import load_inference
    from potamoi_ref.tokenizer import Tokenizer
    warnings.filterwarnings("ignore", category=torch.jit.TracerWarning)
    torch.set_num_threads(threads)
    model, meta, tok_bytes = load_inference(path)
    cfg = model.cfg
    h, w = cfg["input_size"]
    g = torch.Generator().manual_seed(0)
    image = torch.randn(batch, 3, h, w, generator=g)
    rvp = torch.zeros(batch, 3, h, w)
    rvp[:, :, ::37, ::41] = torch.rand(batch, 3, len(range(0, h, 37)), len(range(0, w, 41)), generator=g) * 30
    tok = Tokenizer(tok_bytes, cfg["max_tokens"])
    ids, mask, _ = tok.encode_batch([PROMPT] * batch, pad_to_max=False)

    class Flat(torch.nn.Module):  # tuple outputs: trace cannot mix lists and tensors in a dict
        def __init__(self, m):
            super().__init__()
            self.m = m

        def forward(self, image, rvp, ids, mask):
            out = self.m(image, rvp, ids, mask)
            return tuple(out["rec"]) + (out["seg"],)

    with torch.no_grad():
        traced = torch.jit.trace(Flat(model).eval(), (image, rvp, ids, mask), check_trace=False)
        traced = torch.jit.freeze(traced.eval())
        for _ in range(max(warmup, 1)):
            traced(image, rvp, ids, mask)

    def run(iters):
        times = []
        with torch.no_grad():
            for _ in range(iters):
                t0 = time.perf_counter()
                traced(image, rvp, ids, mask)
                times.append((time.perf_counter() - t0) * 1e3)
        return times

    return run, {"torch": torch.__version__, "input": [h, w], "omp_wait_policy": os.environ.get("OMP_WAIT_POLICY")}


def bench_engine(bench, path, batch, threads, iters, warmup):
    out = subprocess.run([bench, "--model", path, "--batch", str(batch), "--threads", str(threads),
                          "--iters", str(iters), "--warmup", str(warmup), "--json"],
                         check=True, capture_output=True, text=True).stdout
    return json.loads(out)


def summary(times):
    return {"mean": statistics.fmean(times), "p50": statistics.median(times), "min": min(times), "n": len(times)}


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--bench", default=os.path.join(ROOT, "build", "engine", "bench", "potamoi-bench"))
    ap.add_argument("--config", default="nano")
    ap.add_argument("--resolution", type=int, default=0, help="square input size (default: the config's)")
    ap.add_argument("--batch", type=int, default=1)
    ap.add_argument("--threads", type=int, default=2)
    ap.add_argument("--iters", type=int, default=5)
    ap.add_argument("--warmup", type=int, default=1)
    ap.add_argument("--rounds", type=int, default=3, help="alternating engine/PyTorch rounds")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--json", action="store_true")
    a = ap.parse_args(argv)
    with tempfile.TemporaryDirectory(prefix="potamoi-compare-") as d:
        path = export(a.config, a.resolution, a.seed, d)
        run_torch, tinfo = torch_runner(path, a.batch, a.threads, a.warmup)
        pt_times, eng_times, eng_forward, eng = [], [], [], None
        # Rounds alternate the two sides so that a change in the machine's load hits both.
        for r in range(a.rounds):
            eng = bench_engine(a.bench, path, a.batch, a.threads, a.iters, a.warmup)
            eng_times += eng["samples_ms"]
            stages = {s["name"]: s["ms"] for s in eng.get("stages_ms", [])}
            eng_forward.append(eng["latency_ms"]["mean"] - stages.get("text", 0) - stages.get("postprocess", 0))
            pt_times += run_torch(a.iters)
    pt, en = summary(pt_times), summary(eng_times)
    res = {"config": a.config, "input": tinfo["input"], "batch": a.batch, "threads": a.threads,
           "iters_per_round": a.iters, "rounds": a.rounds, "warmup": a.warmup,
           "pytorch_ms": pt, "engine_ms": en, "engine_forward_ms": statistics.fmean(eng_forward),
           "engine_stages_ms_last_round": eng.get("stages_ms"), "macs_per_sample": eng["macs_per_sample"],
           "speedup_mean": pt["mean"] / en["mean"], "speedup_p50": pt["p50"] / en["p50"],
           "speedup_min": pt["min"] / en["min"], "torch": tinfo["torch"],
           "omp_wait_policy": tinfo["omp_wait_policy"], "load_average": os.getloadavg()}
    if a.json:
        print(json.dumps(res, indent=1))
    else:
        h, w = tinfo["input"]
        print(f"{a.config} {w}x{h} batch {a.batch} threads {a.threads} "
              f"({a.rounds} rounds x {a.iters} iters, {a.warmup} warm-up)")
        print(f"  PyTorch {tinfo['torch']} TorchScript frozen: mean {pt['mean']:.2f}  p50 {pt['p50']:.2f}  "
              f"min {pt['min']:.2f} ms")
        print(f"  potamoi Engine::Run:                 mean {en['mean']:.2f}  p50 {en['p50']:.2f}  "
              f"min {en['min']:.2f} ms  (forward only ~{res['engine_forward_ms']:.2f} ms)")
        print(f"  speed ratio PyTorch / engine: mean {res['speedup_mean']:.2f}x  p50 {res['speedup_p50']:.2f}x  "
              f"min {res['speedup_min']:.2f}x   (OMP_WAIT_POLICY={tinfo['omp_wait_policy']}, "
              f"load average {os.getloadavg()[0]:.1f})")


if __name__ == "__main__":
    main()
