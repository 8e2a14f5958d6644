"""Radar encoder, training form (spec §6.2, §8.4). ARW lives in infer.py (no BN, same in both forms)."""

import torch
import torch.nn as nn

from . import infer
from .layers import ConvBN


def convbn_to_inference(cb, act=None):
    conv = cb.conv
    c = infer.ConvAct(conv.in_channels, conv.out_channels, conv.kernel_size[0], conv.stride[0], conv.groups,
                      act=cb.act if act is None else act)
    w, b = cb.fold()
    with torch.no_grad():
        c.weight.copy_(w)
        c.bias.copy_(b)
    return c


class RadarEncoder(nn.Module):
    """Stem: 2 x conv3x3 s2-BN-ReLU; stage i: 3x3 s1 (Cin->Cin), 1x1 (Cin->Cin), 3x3 s_i (Cin->C_i)."""

    def __init__(self, re_):
        super().__init__()
        self.re_ = re_
        s0, s1 = re_["stem_dims"]
        self.stem = nn.Sequential(ConvBN(3, s0, 3, 2, act="relu"), ConvBN(s0, s1, 3, 2, act="relu"))
        stages, cin = [], s1
        for c, st in zip(re_["dims"], re_["strides"]):
            stages.append(nn.Sequential(ConvBN(cin, cin, 3, act="relu"), ConvBN(cin, cin, 1, act="relu"),
                                        ConvBN(cin, c, 3, st, act="relu")))
            cin = c
        self.stages = nn.ModuleList(stages)

    forward = infer.IRadarEncoder.forward

    def to_inference(self):
        m = infer.IRadarEncoder(self.re_)
        m.stem = nn.Sequential(*[convbn_to_inference(c) for c in self.stem])
        m.stages = nn.ModuleList([nn.Sequential(*[convbn_to_inference(c) for c in st]) for st in self.stages])
        return m
