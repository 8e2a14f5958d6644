"""REC heads (YOLOv8 legacy decoupled, spec §3) and RES head (PP-LiteSeg, spec §4), training form."""

import math

import torch
import torch.nn as nn

from . import infer
from .layers import ConvBN
from .radar import convbn_to_inference


def _yolo_conv(cin, cout):
    return ConvBN(cin, cout, 3, act="silu", bn_eps=1e-3, bn_momentum=0.03)


def _plain_to_inference(conv):
    c = infer.ConvAct(conv.in_channels, conv.out_channels, conv.kernel_size[0])
    with torch.no_grad():
        c.weight.copy_(conv.weight)
        c.bias.copy_(conv.bias if conv.bias is not None else torch.zeros(conv.out_channels))
    return c


class RecHead(nn.Module):
    """One level: box = Conv3x3 -> Conv3x3 -> 1x1 (4*reg_max); cls = Conv3x3 -> Conv3x3 -> 1x1 (nc).
    Output [box | cls] channels."""

    def __init__(self, cin, rh, stride, input_h):
        super().__init__()
        self.cin, self.rh = cin, rh
        c2, c3 = rh["c2"], rh["c3"]
        self.box = nn.Sequential(_yolo_conv(cin, c2), _yolo_conv(c2, c2), nn.Conv2d(c2, 4 * rh["reg_max"], 1))
        self.cls = nn.Sequential(_yolo_conv(cin, c3), _yolo_conv(c3, c3), nn.Conv2d(c3, rh["nc"], 1))
        with torch.no_grad():
            self.box[2].bias.fill_(rh["box_bias_init"])
            # Ultralytics prior: 5 objects per 640x640 image. Fixed at 640 as ultralytics does:
            # scaling it to a small input (64-256 px) starts P5 near probability 0.2-0.8,
            # which swamps the first epochs of from-scratch training.
            self.cls[2].bias.fill_(math.log(5 / rh["nc"] / (640 / stride) ** 2))

    forward = infer.IRecHead.forward

    def to_inference(self):
        m = infer.IRecHead(self.cin, self.rh)
        m.box = nn.Sequential(convbn_to_inference(self.box[0]), convbn_to_inference(self.box[1]),
                              _plain_to_inference(self.box[2]))
        m.cls = nn.Sequential(convbn_to_inference(self.cls[0]), convbn_to_inference(self.cls[1]),
                              _plain_to_inference(self.cls[2]))
        return m


class UAFM(nn.Module):
    """PP-LiteSeg UAFM with spatial attention."""

    def __init__(self, cx, cy, cout):
        super().__init__()
        self.conv_x = ConvBN(cx, cy, 3, act="relu")
        self.att_0 = ConvBN(4, 2, 3, act="relu")
        self.att_1 = ConvBN(2, 1, 3)
        self.conv_out = ConvBN(cy, cout, 3, act="relu")

    forward = infer.IUAFM.forward

    def to_inference(self):
        m = infer.IUAFM(self.conv_x.conv.in_channels, self.conv_x.conv.out_channels, self.conv_out.conv.out_channels)
        for name in ("conv_x", "att_0", "att_1", "conv_out"):
            setattr(m, name, convbn_to_inference(getattr(self, name)))
        return m


class SPPM(nn.Module):
    def __init__(self, cin, cm, sizes):
        super().__init__()
        self.sizes = list(sizes)
        self.bins = nn.ModuleList([ConvBN(cin, cm, 1, act="relu", conv_bias=True) for _ in sizes])
        self.out = ConvBN(cm, cm, 3, act="relu")

    forward = infer.ISPPM.forward

    def to_inference(self):
        m = infer.ISPPM(self.bins[0].conv.in_channels, self.out.conv.out_channels, self.sizes)
        m.bins = nn.ModuleList([convbn_to_inference(b) for b in self.bins])
        m.out = convbn_to_inference(self.out)
        return m


class SegHead(nn.Module):
    def __init__(self, cin, mid, nc):
        super().__init__()
        self.conv = ConvBN(cin, mid, 3, act="relu")
        self.cls = nn.Conv2d(mid, nc, 1, bias=False)

    def forward(self, x):
        return self.cls(self.conv(x))

    def to_inference(self):
        m = infer.ISegHead(self.conv.conv.in_channels, self.conv.conv.out_channels, self.cls.out_channels)
        m.conv = convbn_to_inference(self.conv)
        m.cls = _plain_to_inference(self.cls)
        return m


class ResHead(nn.Module):
    """SPPM on P4, UAFM x32 -> x16 -> x8, three seg heads (x8 used at inference)."""

    def __init__(self, cfg):
        super().__init__()
        self.cfg = cfg
        rh = cfg["res_head"]
        self.sppm = SPPM(infer.pan_out_channels(cfg)[2], rh["cm_out_ch"], rh["cm_bins"])
        self.arm = nn.ModuleList([UAFM(*c) for c in infer.res_arm_channels(cfg)])
        self.heads = nn.ModuleList([SegHead(rh["arm_out_chs"][i], rh["seg_head_inter_chs"][i], rh["num_classes"])
                                    for i in range(3)])

    def _decode(self, feats, debug=None):
        y = self.sppm(feats[2])
        if debug is not None:
            debug["res.sppm"] = y
        outs = [None] * 3
        for i in (2, 1, 0):
            y = self.arm[i](feats[i], y)
            outs[i] = y
            if debug is not None:
                debug[f"res.arm{i}"] = y
        return outs

    def forward(self, feats, out_hw, debug=None):
        s8 = self.heads[0](self._decode(feats, debug)[0])
        if debug is not None:
            debug["res.seg8"] = s8
        return infer.up_to(s8, out_hw)

    def forward_train(self, feats, out_hw):
        outs = self._decode(feats)
        segs = [infer.up_to(h(o), out_hw) for h, o in zip(self.heads, outs)]
        return segs[0], segs[1:]

    def to_inference(self):
        m = infer.IResHead(self.cfg)
        m.sppm = self.sppm.to_inference()
        m.arm = nn.ModuleList([a.to_inference() for a in self.arm])
        m.head = self.heads[0].to_inference()
        return m
