#!/usr/bin/python3
"""Average the weights of several Potamoi models of one configuration (a "model soup").

  /usr/bin/python3 tools/reference/average_checkpoints.py --out SOUP.pt|SOUP.safetensors \
      [--weights W1 W2 ...] [--version V] MODEL1 MODEL2 ...

Each MODEL is a checkpoint (.pt, training or inference form) or an exported .safetensors
file. Training-form models are reparameterised first, so the average is taken over the
inference form: every convolution there has its BatchNorm folded in, which makes the mean
of two models an ordinary network again (averaging BN running statistics would not be).
This only makes sense for models on one fine-tuning path (e.g. the stages of
scripts/train-default, each initialised from the one before); two independent trainings
do not average into a working model.

The configuration (with its thresholds) and the tokenizer come from the last MODEL; all
models must have the same configuration apart from those thresholds. A .pt output is an
inference-form checkpoint that export.py, the calibrate_*.py tools and train.py --init take.
"""

import argparse
import copy
import os
import sys

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))

import torch  # noqa: E402

from potamoi_ref.checkpoint import export_inference, load_checkpoint, load_inference  # noqa: E402
from potamoi_ref.infer import InferencePotamoi  # noqa: E402
from potamoi_ref.reparam import reparameterize  # noqa: E402

# Serving thresholds live in the config but do not change the network.
THRESHOLD_KEYS = (("res_head", "mask_threshold"), ("rec_head", "nms_iou_threshold"),
                  ("rec_head", "score_threshold"))


def load_any(path):
    """(InferencePotamoi, tokenizer bytes or None, version) from a .pt or .safetensors file."""
    if path.endswith(".safetensors"):
        model, meta, tok = load_inference(path)
        return model, tok, str(meta.get("version", os.path.basename(path)))
    model, ck = load_checkpoint(path)
    if not isinstance(model, InferencePotamoi):
        model = reparameterize(model.eval())
    return model.eval(), ck.get("tokenizer"), str(ck.get("version", os.path.basename(path)))


def network_config(cfg):
    cfg = copy.deepcopy(cfg)
    for section, key in THRESHOLD_KEYS:
        cfg.get(section, {}).pop(key, None)
    return cfg


def average_state(states, weights):
    """Weighted mean of float tensors; other tensors (integer buffers) must agree."""
    out = {}
    for name, ref in states[-1].items():
        if ref.is_floating_point():
            out[name] = sum(w * s[name].double() for s, w in zip(states, weights)).to(ref.dtype)
        else:
            for s in states:
                if not torch.equal(s[name], ref):
                    raise ValueError(f"non-float tensor '{name}' differs between models")
            out[name] = ref.clone()
    return out


def average_models(models, weights=None):
    """The weighted average of InferencePotamoi models of one configuration, as a new model
    with the last model's configuration. weights default to equal; they are normalised."""
    if len(models) < 2:
        raise ValueError("need at least two models to average")
    weights = [1.0] * len(models) if weights is None else [float(w) for w in weights]
    if len(weights) != len(models) or any(w < 0 for w in weights) or sum(weights) <= 0:
        raise ValueError("need one non-negative weight per model, not all zero")
    weights = [w / sum(weights) for w in weights]
    want = network_config(models[-1].cfg)
    for i, m in enumerate(models):
        if network_config(m.cfg) != want:
            raise ValueError(f"model {i + 1} has a different configuration from the last model")
    soup = InferencePotamoi(copy.deepcopy(models[-1].cfg))
    soup.load_state_dict(average_state([m.state_dict() for m in models], weights))
    return soup.eval()


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("models", nargs="+", help="checkpoints (.pt) or exported .safetensors files")
    ap.add_argument("--out", required=True, help="output: .pt (inference-form checkpoint) or .safetensors")
    ap.add_argument("--weights", type=float, nargs="+", help="one weight per model (default: equal)")
    ap.add_argument("--version", help="version string (default: soup of the inputs' versions)")
    a = ap.parse_args(argv)
    torch.set_num_threads(max(1, min(2, torch.get_num_threads())))

    loaded = [load_any(p) for p in a.models]
    try:
        soup = average_models([m for m, _, _ in loaded], a.weights)
    except ValueError as e:
        ap.error(str(e))
    tokenizer = loaded[-1][1]
    if tokenizer is None:
        ap.error(f"{a.models[-1]} carries no tokenizer")
    version = a.version or "soup-" + "+".join(v for _, _, v in loaded)
    if a.out.endswith(".safetensors"):
        export_inference(soup, a.out, tokenizer, version)
    else:
        torch.save({"config": soup.cfg, "model": soup.state_dict(), "form": "inference",
                    "tokenizer": tokenizer, "version": version, "soup_of": list(a.models),
                    "soup_weights": a.weights or [1.0] * len(a.models)}, a.out)
    print(f"wrote {a.out}: the average of {len(a.models)} models, version {version}")


if __name__ == "__main__":
    main()
