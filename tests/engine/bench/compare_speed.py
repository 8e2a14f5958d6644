#!/usr/bin/python3
"""Engine vs PyTorch speed on one model, interleaved to share the machine's noise.

  /usr/bin/python3 tests/engine/bench/compare_speed.py MODEL --info BUILD/engine/tools/potamoi-engine-info
      [--threads T] [--rounds R] [--runs N] [--tokens L]

Each round runs the engine (N timed passes) then PyTorch (N passes); reported numbers are
the minimum over all passes. "engine" is EncodeText + Forward (what the PyTorch forward
computes: ALBERT included); "vision" excludes the text encoder on both sides.
"""

import argparse
import json
import os
import subprocess
import sys

HERE = os.path.dirname(os.path.abspath(__file__))


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("model")
    ap.add_argument("--info", required=True)
    ap.add_argument("--threads", type=int, default=1)
    ap.add_argument("--rounds", type=int, default=3)
    ap.add_argument("--runs", type=int, default=5)
    ap.add_argument("--tokens", type=int, default=20)
    a = ap.parse_args()
    eng, eng_text, tor, tor_text, eng_cpu, tor_cpu, tor_text_cpu = [], [], [], [], [], [], []
    for _ in range(a.rounds):
        out = subprocess.run([a.info, a.model, "--time", str(a.runs), "--threads", str(a.threads), "--tokens",
                              str(a.tokens)], check=True, capture_output=True, text=True).stdout
        t = json.loads(out)["timing"]
        eng.append(t["forward_ms_min"])
        eng_cpu.append(t["cpu_ms_min"])
        eng_text.append(t["encode_text_ms"])
        out = subprocess.run([sys.executable, os.path.join(HERE, "torch_speed.py"), a.model, "--threads",
                              str(a.threads), "--runs", str(a.runs), "--tokens", str(a.tokens)],
                             check=True, capture_output=True, text=True).stdout
        t = json.loads(out)
        tor.append(t["forward_ms_min"])
        tor_cpu.append(t["forward_cpu_ms_min"])
        tor_text_cpu.append(t["text_cpu_ms_min"])
        tor_text.append(t["text_ms_min"])
    e_vis, e_txt, t_all, t_txt = min(eng), min(eng_text), min(tor), min(tor_text)
    res = {"model": os.path.basename(a.model), "threads": a.threads, "engine_forward_ms": e_vis,
           "engine_text_ms": e_txt, "engine_total_ms": e_vis + e_txt, "torch_total_ms": t_all,
           "torch_vision_ms": t_all - t_txt, "speedup_total": t_all / (e_vis + e_txt),
           "speedup_vision": (t_all - t_txt) / e_vis,
           "engine_forward_cpu_ms": min(eng_cpu), "torch_vision_cpu_ms": min(tor_cpu) - min(tor_text_cpu),
           "speedup_vision_cpu": (min(tor_cpu) - min(tor_text_cpu)) / min(eng_cpu)}
    print(json.dumps(res))


if __name__ == "__main__":
    main()
