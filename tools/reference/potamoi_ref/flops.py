"""MACs and parameter counts per module.

MACs count multiply-accumulates of convolutions, transposed convolutions, linears and attention
matmuls (biases, norms, activations and element-wise ops are not counted), for batch 1. Counting
runs the model with forward hooks; pass device="meta" to get shapes without computing.

CLI: /usr/bin/python3 -m potamoi_ref.flops --config sa24 [--inference] [--depth 2] [--size H W]
"""

import argparse
from collections import OrderedDict

import torch
import torch.nn as nn

from . import fusion, infer
from .albert import AlbertLayer
from .fastvit import MHSA


def _attn_macs(module, args):
    if isinstance(module, (MHSA, infer.IMHSA)):
        _, c, h, w = args[0].shape
        return 2 * (h * w) ** 2 * c
    if isinstance(module, AlbertLayer):
        _, l, d = args[0].shape
        return 2 * l * l * d
    if isinstance(module, (fusion.MHSCA, infer.IMHSCA)):
        _, d, h, w = args[0].shape
        l, n = args[1].shape[1], module.agent_size ** 2
        return 2 * n * l * d + 2 * h * w * n * d
    if isinstance(module, (fusion.MHCA, infer.IMHCA)):
        _, d, h, w = args[0].shape
        return 2 * h * w * args[1].shape[1] * d
    return 0


def _layer_macs(module, args, out):
    if isinstance(module, (nn.Conv1d, nn.Conv2d)):
        k = 1
        for s in module.kernel_size:
            k *= s
        return out[0].numel() * (module.in_channels // module.groups) * k
    if isinstance(module, nn.ConvTranspose2d):
        k = module.kernel_size[0] * module.kernel_size[1]
        return args[0][0].numel() * (module.out_channels // module.groups) * k
    if isinstance(module, nn.Linear):
        return out[0].numel() * module.in_features
    return 0


def count_macs(model, inputs, fn=None):
    """Runs fn(model, *inputs) (default model(*inputs)) with batch-1 inputs; returns an
    OrderedDict module-name -> own MACs (leaf layers and attention modules)."""
    names = {m: n for n, m in model.named_modules()}
    macs = OrderedDict()

    def hook(m, args, out):
        v = _layer_macs(m, args, out) + _attn_macs(m, args)
        if v:
            macs[names[m]] = macs.get(names[m], 0) + v

    hs = [m.register_forward_hook(hook) for m in model.modules()]
    try:
        with torch.no_grad():
            (fn or (lambda mm, *a: mm(*a)))(model, *inputs)
    finally:
        for h in hs:
            h.remove()
    return macs


def group_by_prefix(values, depth):
    out = OrderedDict()
    for name, v in values.items():
        key = ".".join(name.split(".")[:depth]) or "<root>"
        out[key] = out.get(key, 0) + v
    return out


def param_counts(model, depth=2):
    return group_by_prefix(OrderedDict((n, p.numel()) for n, p in model.named_parameters()), depth)


def example_inputs(cfg, hw=None, device="cpu"):
    h, w = hw or cfg["input_size"]
    L = cfg["max_tokens"]
    ids = torch.full((1, L), 5, dtype=torch.int64, device=device)
    return (torch.zeros(1, 3, h, w, device=device), torch.zeros(1, 3, h, w, device=device), ids,
            torch.ones(1, L, device=device))


def report(model, cfg, depth=2, hw=None):
    macs = group_by_prefix(count_macs(model.eval(), example_inputs(cfg, hw)), depth)
    params = param_counts(model, depth)
    keys = list(OrderedDict.fromkeys(list(params) + list(macs)))
    lines = [f"{'module':40s} {'params':>12s} {'GMACs':>10s}"]
    for k in keys:
        lines.append(f"{k:40s} {params.get(k, 0):12,d} {macs.get(k, 0) / 1e9:10.4f}")
    lines.append(f"{'total':40s} {sum(params.values()):12,d} {sum(macs.values()) / 1e9:10.4f}")
    return "\n".join(lines)


def main(argv=None):
    from .config import load_config
    from .model import Potamoi
    from .reparam import reparameterize
    ap = argparse.ArgumentParser(description="Potamoi MACs / params per module")
    ap.add_argument("--config", required=True)
    ap.add_argument("--inference", action="store_true", help="count the reparameterised form")
    ap.add_argument("--depth", type=int, default=2)
    ap.add_argument("--size", type=int, nargs=2, metavar=("H", "W"))
    a = ap.parse_args(argv)
    cfg = load_config(a.config)
    m = Potamoi(cfg).eval()
    if a.inference:
        m = reparameterize(m)
    print(report(m, cfg, a.depth, a.size))


if __name__ == "__main__":
    main()
