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
models must have the same configuration apart from those thresholds, and one tokenizer. A .pt output is an
inference-form checkpoint that export.py, the calibrate_*.py tools and train.py --init take;
it carries the mean of the runs' uncertainty weights when every input is a training run's
checkpoint with the same --rec-boost, so that a fine-tuning from it starts where they were.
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
    """(InferencePotamoi, checkpoint dict, version) from a .pt or .safetensors file; an
    export's dict holds only its tokenizer."""
    if path.endswith(".safetensors"):
        model, meta, tok = load_inference(path)
        return model, {"tokenizer": tok}, str(meta.get("version", os.path.basename(path)))
    model, ck = load_checkpoint(path)
    if not isinstance(model, InferencePotamoi):
        model = reparameterize(model.eval())
    return model.eval(), ck, str(ck.get("version", os.path.basename(path)))


def average_task_weights(checkpoints, weights):
    """The training state train.py --init reads besides the weights: the mean of the runs'
    uncertainty weights ("loss") with the --rec-boost they carry, when every input has them
    and all were boosted alike; else {} (train.py then settles them from the first batches)."""
    boosts = {float((ck.get("args") or {}).get("rec_boost", 1.0)) for ck in checkpoints}
    if any(ck.get("loss") is None for ck in checkpoints) or len(boosts) != 1:
        return {}
    weights = normalised(weights, len(checkpoints))
    return {"loss": average_state([ck["loss"] for ck in checkpoints], weights),
            "args": {"rec_boost": boosts.pop()}}


def network_config(cfg):
    cfg = copy.deepcopy(cfg)
    for section, key in THRESHOLD_KEYS:
        cfg.get(section, {}).pop(key, None)
    return cfg


def normalised(weights, n):
    """weights (None: equal) scaled to sum to 1."""
    weights = [1.0] * n if weights is None else [float(w) for w in weights]
    if len(weights) != n or any(w < 0 for w in weights) or sum(weights) <= 0:
        raise ValueError("need one non-negative weight per model, not all zero")
    return [w / sum(weights) for w in weights]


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
    weights = normalised(weights, len(models))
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
    tokenizer = loaded[-1][1].get("tokenizer")
    if tokenizer is None:
        ap.error(f"{a.models[-1]} carries no tokenizer")
    if any(ck.get("tokenizer") not in (None, tokenizer) for _, ck, _ in loaded):
        ap.error("the models have different tokenizers: their text embeddings do not line up")
    version = a.version or "soup-" + "+".join(v for _, _, v in loaded)
    if a.out.endswith(".safetensors"):
        export_inference(soup, a.out, tokenizer, version)
    else:
        task_weights = average_task_weights([ck for _, ck, _ in loaded], a.weights)
        torch.save(dict(task_weights, config=soup.cfg, model=soup.state_dict(), form="inference",
                        tokenizer=tokenizer, version=version, soup_of=list(a.models),
                        soup_weights=a.weights or [1.0] * len(a.models)), a.out)
    print(f"wrote {a.out}: the average of {len(a.models)} models, version {version}")


if __name__ == "__main__":
    main()
