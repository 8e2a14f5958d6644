#!/usr/bin/python3
"""Extra parity fixtures for the engine tests, beyond tools/reference/fixtures.py (which
covers the `tiny` config): one directory per configuration variant, built with the
reference's own modules (potamoi_ref), in the same layout:

  <out>/<variant>/model.safetensors    inference-form weights (random, seeded)
  <out>/<variant>/inputs.safetensors   input.image, input.rvp (absent if vision_only),
                                       input.ids, input.mask (int64, padded to max_tokens)
  <out>/<variant>/outputs.safetensors  every module-boundary tap (forward_debug)
  <out>/<variant>/costs.json           the reference counter's params / MACs per module

  /usr/bin/python3 tests/engine/engine_fixtures.py --out DIR [--variants a,b,...] [--fp16-variant]
"""

import argparse
import copy
import json
import os
import sys

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, os.path.join(HERE, "..", "..", "tools", "reference"))

import torch  # noqa: E402

from potamoi_ref import flops  # noqa: E402
from potamoi_ref.checkpoint import export_inference, load_inference  # noqa: E402
from potamoi_ref.config import load_config, validate_config  # noqa: E402
from potamoi_ref.model import Potamoi, randomize_for_testing_  # noqa: E402
from potamoi_ref.safetensors_io import save_safetensors  # noqa: E402
from potamoi_ref.tokenizer import default_tokenizer_bytes  # noqa: E402


def variant_config(name):
    if name == "tiny":
        return load_config("tiny")
    if name == "nano":
        return load_config("nano")
    cfg = copy.deepcopy(load_config("tiny"))
    if name == "tiny_mhca":
        cfg["mhsca"]["mode"] = "mhca"
    elif name == "tiny_vision":
        cfg["vision_only"] = True
    elif name == "tiny_arw_scaled":
        cfg["radar_encoder"]["arw_channel_weights"] = "scaled_softmax"
    elif name == "tiny_wide":
        # Non-square input, deeper stages, attention in two stages, RepCPE twice, 2-conv
        # RepBlocks, other SPPM bins, odd mlp ratio, more classes.
        cfg["input_size"] = [128, 192]
        ie = cfg["image_encoder"]
        ie["layers"] = [2, 1, 2, 2]
        ie["mixers"] = ["R", "R", "A", "A"]
        ie["repcpe"] = [False, True, False, True]
        ie["mlp_ratio"] = 2.5
        cfg["pan"]["repblock_n"] = 2
        cfg["res_head"]["cm_bins"] = [1, 3, 6]
        cfg["rec_head"]["nc"] = 3
        cfg["max_tokens"] = 40
    else:
        raise SystemExit(f"unknown variant {name}")
    cfg["name"] = name
    return validate_config(cfg)


def make_inputs(cfg, seed, lengths):
    g = torch.Generator().manual_seed(seed)
    b, (h, w), lmax = len(lengths), cfg["input_size"], cfg["max_tokens"]
    image = torch.randn(b, 3, h, w, generator=g)
    rvp = torch.zeros(b, 3, h, w)
    hit = torch.rand(b, 1, h, w, generator=g) < 0.05  # sparse radar pixels
    rvp = torch.where(hit, torch.rand(b, 3, h, w, generator=g) * torch.tensor([60.0, 8.0, 30.0])[:, None, None] -
                      torch.tensor([0.0, 4.0, 0.0])[:, None, None], rvp)
    vocab = cfg["text_encoder"]["vocab_size"]
    ids = torch.zeros(b, lmax, dtype=torch.int64)
    mask = torch.zeros(b, lmax, dtype=torch.int64)
    for i, n in enumerate(lengths):
        ids[i, 0], ids[i, n - 1] = 2, 3
        if n > 2:
            ids[i, 1:n - 1] = torch.randint(5, vocab, (n - 2,), generator=g)
        mask[i, :n] = 1
    return image, rvp, ids, mask


def costs(imodel, cfg):
    macs = flops.group_by_prefix(flops.count_macs(imodel.eval(), flops.example_inputs(cfg)), 1)
    params = flops.param_counts(imodel, 1)
    return {"macs": dict(macs), "params": dict(params)}


def write_variant(out, name, seed):
    cfg = variant_config(name)
    os.makedirs(out, exist_ok=True)
    torch.manual_seed(seed)
    model = randomize_for_testing_(Potamoi(cfg), seed).eval()
    export_inference(model, os.path.join(out, "model.safetensors"),
                     default_tokenizer_bytes(min(cfg["text_encoder"]["vocab_size"], 200)), f"engine-fixture-{name}")
    imodel, _, _ = load_inference(os.path.join(out, "model.safetensors"))
    lengths = [cfg["max_tokens"], 7, 2][: 3 if name != "nano" else 2]
    image, rvp, ids, mask = make_inputs(cfg, seed + 1, lengths)
    with torch.no_grad():
        debug, _ = imodel.forward_debug(image, rvp, ids, mask)
    inputs = {"input.image": image, "input.ids": ids, "input.mask": mask}
    if not cfg["vision_only"]:
        inputs["input.rvp"] = rvp
    save_safetensors(os.path.join(out, "inputs.safetensors"), inputs)
    save_safetensors(os.path.join(out, "outputs.safetensors"), {k: v.contiguous() for k, v in debug.items()})
    with open(os.path.join(out, "costs.json"), "w") as f:
        json.dump(costs(imodel, cfg), f, indent=1)


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--out", required=True)
    ap.add_argument("--variants", default="tiny,tiny_mhca,tiny_vision,tiny_arw_scaled,tiny_wide,nano")
    ap.add_argument("--seed", type=int, default=3)
    a = ap.parse_args()
    torch.set_num_threads(1)
    for name in a.variants.split(","):
        write_variant(os.path.join(a.out, name), name, a.seed)
    print(f"wrote engine fixtures {a.variants} to {a.out}")


if __name__ == "__main__":
    main()
