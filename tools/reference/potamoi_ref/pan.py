"""Lite Rep-PAN, option A (spec §5), training form."""

import torch
import torch.nn as nn

from . import infer
from .layers import ConvBN, RepBlock
from .radar import convbn_to_inference


def _repblock_to_inference(rb):
    seq = []
    for b in rb.blocks:
        c = infer.ConvAct(b.cin, b.cout, 3, act="relu")
        w, bias = b.fold()
        with torch.no_grad():
            c.weight.copy_(w)
            c.bias.copy_(bias)
        seq.append(c)
    return nn.Sequential(*seq)


class PAN(nn.Module):
    def __init__(self, cfg):
        super().__init__()
        self.cfg = cfg
        d, p = cfg["image_encoder"]["dims"], cfg["pan"]
        n = p["repblock_n"]
        self.r4 = ConvBN(d[3], p["r4"], 1, act="relu")
        self.up4 = nn.ConvTranspose2d(p["r4"], p["r4"], 2, 2)
        self.n3 = RepBlock(p["r4"] + d[2], p["n3"], n)
        self.r3 = ConvBN(p["n3"], p["r3"], 1, act="relu")
        self.up3 = nn.ConvTranspose2d(p["r3"], p["r3"], 2, 2)
        self.p2 = RepBlock(p["r3"] + d[1], p["p2"], n)
        self.down2 = ConvBN(p["p2"], p["down2"], 3, 2, act="relu")
        self.p3 = RepBlock(p["down2"] + p["r3"], p["p3"], n)
        self.down3 = ConvBN(p["p3"], p["down3"], 3, 2, act="relu")
        self.p4 = RepBlock(p["down3"] + p["r4"], p["p4"], n)
        self.down4 = ConvBN(p["p4"], p["down4"], 3, 2, act="relu")
        self.p5 = RepBlock(p["down4"], p["p5"], n)

    forward = infer.IPAN.forward

    def to_inference(self):
        m = infer.IPAN(self.cfg)
        for name in ("r4", "r3", "down2", "down3", "down4"):
            setattr(m, name, convbn_to_inference(getattr(self, name)))
        for name in ("n3", "p2", "p3", "p4", "p5"):
            setattr(m, name, _repblock_to_inference(getattr(self, name)))
        m.up4.load_state_dict(self.up4.state_dict())
        m.up3.load_state_dict(self.up3.state_dict())
        return m
