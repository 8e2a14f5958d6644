"""Shared building blocks: conv+BN units, re-parameterisable branches and BN folding.

Training-form modules here expose `fold() -> (weight, bias)` giving the single equivalent
convolution (PyTorch layouts), which reparam.py copies into inference-form `ConvAct` modules.
"""

import math

import torch
import torch.nn as nn
import torch.nn.functional as F

ACTS = ("none", "relu", "gelu", "silu")


def apply_act(x, act):
    if act == "none":
        return x
    if act == "relu":
        return F.relu(x)
    if act == "gelu":
        return F.gelu(x)  # exact erf form
    if act == "silu":
        return F.silu(x)
    raise ValueError(f"unknown activation '{act}'")


class ConvAct(nn.Conv2d):
    """Inference-form convolution: always has a bias, followed by an optional activation.

    The module owns exactly `weight` [out, in/groups, k, k] and `bias` [out], so its
    state_dict names are `<path>.weight` / `<path>.bias`.
    """

    def __init__(self, cin, cout, k, stride=1, groups=1, act="none"):
        super().__init__(cin, cout, k, stride=stride, padding=k // 2, groups=groups, bias=True)
        assert act in ACTS
        self.act = act

    def forward(self, x):
        return apply_act(super().forward(x), self.act)

    def extra_repr(self):
        return super().extra_repr() + f", act={self.act}"


def fuse_bn(weight, bias, bn):
    """Folds BN(conv(x; weight, bias)) into one conv. weight: [out, ...]; bias may be None."""
    t = bn.weight / torch.sqrt(bn.running_var + bn.eps)
    w = weight * t.reshape(-1, *([1] * (weight.dim() - 1)))
    b0 = bias if bias is not None else torch.zeros_like(bn.running_mean)
    b = bn.bias + (b0 - bn.running_mean) * t
    return w, b


def identity_kernel(channels, groups, k, like):
    """Kernel [channels, channels/groups, k, k] that maps input channel i to output i."""
    per = channels // groups
    w = torch.zeros(channels, per, k, k, dtype=like.dtype, device=like.device)
    for i in range(channels):
        w[i, i % per, k // 2, k // 2] = 1.0
    return w


def pad_kernel(w, k):
    """Zero-pads a kernel [o, i, kk, kk] centrally to k x k."""
    p = (k - w.shape[-1]) // 2
    return F.pad(w, [p, p, p, p])


class ConvBN(nn.Module):
    """conv (optional bias) -> BN -> activation. Children: conv, bn."""

    def __init__(self, cin, cout, k, stride=1, groups=1, act="none", conv_bias=False, bn_eps=1e-5,
                 bn_momentum=0.1):
        super().__init__()
        self.conv = nn.Conv2d(cin, cout, k, stride, k // 2, groups=groups, bias=conv_bias)
        self.bn = nn.BatchNorm2d(cout, eps=bn_eps, momentum=bn_momentum)
        self.act = act

    def forward(self, x):
        return apply_act(self.bn(self.conv(x)), self.act)

    def fold(self):
        return fuse_bn(self.conv.weight, self.conv.bias, self.bn)


class MobileOneBlock(nn.Module):
    """MobileOne block (train-time form): sum of conv-BN branches, a 1x1 scale branch (k > 1)
    and a skip BN (cin == cout and stride 1), then GELU when `act`.

    Children: conv.{j}.{conv,bn}, scale.{conv,bn}, skip (BatchNorm2d), se (classifier only).
    """

    def __init__(self, cin, cout, k, stride=1, groups=1, act=True, use_scale=True, n_conv=1,
                 use_skip=True, use_se=False):
        super().__init__()
        self.cin, self.cout, self.k, self.stride, self.groups = cin, cout, k, stride, groups
        self.act = "gelu" if act else "none"
        self.conv = nn.ModuleList([ConvBN(cin, cout, k, stride, groups) for _ in range(n_conv)])
        self.scale = ConvBN(cin, cout, 1, stride, groups) if (use_scale and k > 1) else None
        self.skip = nn.BatchNorm2d(cin) if (use_skip and cin == cout and stride == 1) else None
        self.se = SEBlock(cout) if use_se else None

    def forward(self, x):
        out = 0
        if self.skip is not None:
            out = self.skip(x)
        if self.scale is not None:
            out = out + self.scale(x)
        for c in self.conv:
            out = out + c(x)
        if self.se is not None:
            out = self.se(out)
        return apply_act(out, self.act)

    def fold(self):
        assert self.se is None, "SE blocks are not folded"
        ref = self.conv[0].conv.weight if len(self.conv) else self.skip.weight
        w = torch.zeros(self.cout, self.cin // self.groups, self.k, self.k, dtype=ref.dtype)
        b = torch.zeros(self.cout, dtype=ref.dtype)
        for c in self.conv:
            cw, cb = c.fold()
            w, b = w + cw, b + cb
        if self.scale is not None:
            sw, sb = self.scale.fold()
            w, b = w + pad_kernel(sw, self.k), b + sb
        if self.skip is not None:
            iw, ib = fuse_bn(identity_kernel(self.cin, self.groups, self.k, ref), None, self.skip)
            w, b = w + iw, b + ib
        return w, b


class SEBlock(nn.Module):
    """Squeeze-excite as in ml-fastvit (reduce ratio 0.0625); used only by the classifier head."""

    def __init__(self, c, rd_ratio=0.0625):
        super().__init__()
        self.reduce = nn.Conv2d(c, int(c * rd_ratio), 1, bias=True)
        self.expand = nn.Conv2d(int(c * rd_ratio), c, 1, bias=True)

    def forward(self, x):
        s = torch.sigmoid(self.expand(F.relu(self.reduce(x.mean((2, 3), keepdim=True)))))
        return x * s


class RepVGGBlock(nn.Module):
    """YOLOv6 RepVGG block: 3x3 conv-BN + 1x1 conv-BN + identity BN (cin == cout), then ReLU.
    Children: dense.{conv,bn}, one.{conv,bn}, skip."""

    def __init__(self, cin, cout):
        super().__init__()
        self.cin, self.cout = cin, cout
        self.dense = ConvBN(cin, cout, 3)
        self.one = ConvBN(cin, cout, 1)
        self.skip = nn.BatchNorm2d(cin) if cin == cout else None

    def forward(self, x):
        out = self.dense(x) + self.one(x)
        if self.skip is not None:
            out = out + self.skip(x)
        return F.relu(out)

    def fold(self):
        w, b = self.dense.fold()
        w1, b1 = self.one.fold()
        w, b = w + pad_kernel(w1, 3), b + b1
        if self.skip is not None:
            iw, ib = fuse_bn(identity_kernel(self.cin, 1, 3, w), None, self.skip)
            w, b = w + iw, b + ib
        return w, b


class RepBlock(nn.Module):
    """RepBlock(cin, cout, n): RepVGG cin->cout followed by n-1 RepVGG cout->cout. Children: {j}."""

    def __init__(self, cin, cout, n):
        super().__init__()
        self.blocks = nn.ModuleList([RepVGGBlock(cin if j == 0 else cout, cout) for j in range(n)])

    def forward(self, x):
        for b in self.blocks:
            x = b(x)
        return x


def trunc_normal_(t, std=0.02):
    with torch.no_grad():
        return nn.init.trunc_normal_(t, std=std, a=-2 * std, b=2 * std)


def randomize_bn_(model, generator):
    """Randomises every BatchNorm's affine parameters and running statistics (tests/export)."""
    for m in model.modules():
        if isinstance(m, nn.modules.batchnorm._BatchNorm):
            c = m.num_features
            with torch.no_grad():
                m.weight.copy_(0.6 + 0.8 * torch.rand(c, generator=generator))
                m.bias.copy_(0.1 * torch.randn(c, generator=generator))
                m.running_mean.copy_(0.1 * torch.randn(c, generator=generator))
                m.running_var.copy_(0.6 + 0.8 * torch.rand(c, generator=generator))


def gelu_new(x):
    return 0.5 * x * (1.0 + torch.tanh(math.sqrt(2.0 / math.pi) * (x + 0.044715 * x.pow(3))))
