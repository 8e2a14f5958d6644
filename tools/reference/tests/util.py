"""Shared helpers for the reference tests (run with -t tools/reference so potamoi_ref imports)."""

import copy

import torch

from potamoi_ref.config import load_config, validate_config
from potamoi_ref.model import Potamoi, random_inputs, randomize_for_testing_

torch.set_num_threads(1)


def cfg_with(name, **changes):
    """Config `name` with dotted-key overrides, e.g. cfg_with("tiny", **{"mhsca.mode": "mhca"})."""
    cfg = copy.deepcopy(load_config(name))
    for key, value in changes.items():
        node = cfg
        *path, last = key.split(".")
        for p in path:
            node = node[p]
        node[last] = value
    return validate_config(cfg)


def random_model(cfg, seed=0):
    torch.manual_seed(seed)
    return randomize_for_testing_(Potamoi(cfg), seed)


def inputs_for(cfg, batch=2, hw=None, seed=1):
    return random_inputs(cfg, batch, hw or cfg["input_size"], torch.Generator().manual_seed(seed))


def max_rel_err(a, b):
    return float((a - b).abs().max() / (b.abs().max() + 1e-12))
