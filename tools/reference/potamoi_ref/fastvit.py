"""FastViT image encoder, training form (after apple/ml-fastvit; spec §1).

Taps after each stage's blocks (network indices 0, 2, 4, 7), no fork_feat BNs. Each module
has `to_inference()` returning its folded counterpart from infer.py.
"""

import torch
import torch.nn as nn
import torch.nn.functional as F

from . import infer
from .layers import ConvBN, MobileOneBlock, fuse_bn, identity_kernel, pad_kernel, trunc_normal_


def _set(conv, w, b):
    with torch.no_grad():
        conv.weight.copy_(w)
        conv.bias.copy_(b)
    return conv


def _mob_to_conv(block, act):
    w, b = block.fold()
    c = infer.ConvAct(block.cin, block.cout, block.k, block.stride, block.groups, act=act)
    return _set(c, w, b)


class ConvFFN(nn.Module):
    """dw7x7 conv (no bias) -> BN -> 1x1 C->rC -> GELU -> 1x1 rC->C."""

    def __init__(self, c, hidden):
        super().__init__()
        self.dw = ConvBN(c, c, 7, groups=c)
        self.fc1 = nn.Conv2d(c, hidden, 1)
        self.fc2 = nn.Conv2d(hidden, c, 1)
        for m in self.modules():
            if isinstance(m, nn.Conv2d):
                trunc_normal_(m.weight)
                if m.bias is not None:
                    nn.init.zeros_(m.bias)

    def forward(self, x):
        return self.fc2(F.gelu(self.fc1(self.dw(x))))

    def to_inference(self, out_scale):
        """out_scale [C]: layer scale folded into fc2's output rows."""
        f = infer.IConvFFN(self.fc1.in_channels, self.fc1.out_channels)
        _set(f.dw, *self.dw.fold())
        _set(f.fc1, self.fc1.weight, self.fc1.bias)
        _set(f.fc2, self.fc2.weight * out_scale.reshape(-1, 1, 1, 1), self.fc2.bias * out_scale)
        return f


class RepMixer(nn.Module):
    """x + ls * (mixer(x) - norm(x)); mixer = dw MobileOne (no act), norm = skip BN only."""

    def __init__(self, c, k, ls_init):
        super().__init__()
        self.c, self.k = c, k
        self.norm = MobileOneBlock(c, c, k, groups=c, act=False, use_scale=False, n_conv=0)
        self.mix = MobileOneBlock(c, c, k, groups=c, act=False)
        self.layer_scale = nn.Parameter(ls_init * torch.ones(c, 1, 1))

    def forward(self, x):
        return x + self.layer_scale * (self.mix(x) - self.norm(x))

    def fold(self):
        wm, bm = self.mix.fold()
        wn, bn = self.norm.fold()
        ls = self.layer_scale.reshape(-1)
        w = identity_kernel(self.c, self.c, self.k, wm) + ls.reshape(-1, 1, 1, 1) * (wm - wn)
        return w, ls * (bm - bn)


class RepMixerBlock(nn.Module):
    def __init__(self, c, hidden, k, ls_init):
        super().__init__()
        self.mixer = RepMixer(c, k, ls_init)
        self.ffn = ConvFFN(c, hidden)
        self.layer_scale = nn.Parameter(ls_init * torch.ones(c, 1, 1))

    def forward(self, x):
        x = self.mixer(x)
        return x + self.layer_scale * self.ffn(x)

    def to_inference(self):
        c, k = self.mixer.c, self.mixer.k
        blk = infer.IRepMixerBlock(c, self.ffn.fc1.out_channels, k)
        _set(blk.mixer, *self.mixer.fold())
        blk.ffn = self.ffn.to_inference(self.layer_scale.reshape(-1))
        return blk


class MHSA(nn.Module):
    """FastViT attention: qkv Linear C->3C without bias, proj Linear C->C, head_dim 32."""

    def __init__(self, c, head_dim):
        super().__init__()
        self.head_dim = head_dim
        self.qkv = nn.Linear(c, 3 * c, bias=False)
        self.proj = nn.Linear(c, c)
        for m in (self.qkv, self.proj):
            trunc_normal_(m.weight)
        nn.init.zeros_(self.proj.bias)

    def forward(self, x):
        return infer.mhsa_tokens(self.qkv, self.proj, x, self.head_dim)


class AttentionBlock(nn.Module):
    """x + ls1 * MHSA(BN(x)); x + ls2 * ConvFFN(x)."""

    def __init__(self, c, hidden, head_dim, ls_init):
        super().__init__()
        self.norm = nn.BatchNorm2d(c)
        self.attn = MHSA(c, head_dim)
        self.ffn = ConvFFN(c, hidden)
        self.layer_scale_1 = nn.Parameter(ls_init * torch.ones(c, 1, 1))
        self.layer_scale_2 = nn.Parameter(ls_init * torch.ones(c, 1, 1))

    def forward(self, x):
        x = x + self.layer_scale_1 * self.attn(self.norm(x))
        return x + self.layer_scale_2 * self.ffn(x)

    def to_inference(self):
        c = self.norm.num_features
        blk = infer.IAttentionBlock(c, self.ffn.fc1.out_channels, self.attn.head_dim)
        t = self.norm.weight / torch.sqrt(self.norm.running_var + self.norm.eps)
        shift = self.norm.bias - self.norm.running_mean * t
        wq = self.attn.qkv.weight
        ls1 = self.layer_scale_1.reshape(-1)
        _set(blk.attn.qkv, wq * t[None, :], wq @ shift)
        _set(blk.attn.proj, self.attn.proj.weight * ls1[:, None], self.attn.proj.bias * ls1)
        blk.ffn = self.ffn.to_inference(self.layer_scale_2.reshape(-1))
        return blk


class ReparamLargeKernelConv(nn.Module):
    """7x7 conv-BN + 3x3 conv-BN, grouped, stride 2, summed; no activation (FastViT quirk)."""

    def __init__(self, cin, cout, k, stride):
        super().__init__()
        self.cin, self.cout, self.k, self.stride = cin, cout, k, stride
        self.large = ConvBN(cin, cout, k, stride, groups=cin)
        self.small = ConvBN(cin, cout, 3, stride, groups=cin)

    def forward(self, x):
        return self.large(x) + self.small(x)

    def fold(self):
        w, b = self.large.fold()
        ws, bs = self.small.fold()
        return w + pad_kernel(ws, self.k), b + bs


class PatchEmbed(nn.Module):
    def __init__(self, cin, cout, k):
        super().__init__()
        self.lk = ReparamLargeKernelConv(cin, cout, k, 2)
        self.pw = MobileOneBlock(cout, cout, 1)

    def forward(self, x):
        return self.pw(self.lk(x))

    def to_inference(self):
        pe = infer.IPatchEmbed(self.lk.cin, self.lk.cout, self.lk.k)
        _set(pe.lk, *self.lk.fold())
        pe.pw = _mob_to_conv(self.pw, "gelu")
        return pe


class RepCPE(nn.Module):
    """x + DWConv_k(x) with bias."""

    def __init__(self, c, k):
        super().__init__()
        self.pe = nn.Conv2d(c, c, k, 1, k // 2, groups=c, bias=True)

    def forward(self, x):
        return x + self.pe(x)

    def to_inference(self):
        c, k = self.pe.out_channels, self.pe.kernel_size[0]
        conv = infer.ConvAct(c, c, k, groups=c)
        return _set(conv, identity_kernel(c, c, k, self.pe.weight) + self.pe.weight, self.pe.bias)


class Stage(nn.Module):
    def __init__(self, ie, s):
        super().__init__()
        dims, c = ie["dims"], ie["dims"][s]
        hidden, ls = int(c * ie["mlp_ratio"]), ie["layer_scale_init"]
        self.down = PatchEmbed(dims[s - 1], c, ie["down_patch_size"]) if s > 0 else None
        self.cpe = RepCPE(c, ie["cpe_kernel"]) if ie["repcpe"][s] else None
        if ie["mixers"][s] == "R":
            blocks = [RepMixerBlock(c, hidden, ie["repmixer_kernel"], ls) for _ in range(ie["layers"][s])]
        else:
            blocks = [AttentionBlock(c, hidden, ie["attn_head_dim"], ls) for _ in range(ie["layers"][s])]
        self.blocks = nn.Sequential(*blocks)

    forward = infer.IStage.forward


class FastViT(nn.Module):
    """Image encoder: stem (3 MobileOne blocks, stride 4) and 4 stages; returns 4 taps.

    With `classifier=True` it also carries ml-fastvit's ImageNet head (conv_exp: MobileOne dw
    3x3 C->2C with SE, GAP, Linear 2C->1000), used only for parameter-count checks.
    """

    def __init__(self, ie, classifier=False, num_classes=1000):
        super().__init__()
        self.ie = ie
        c0 = ie["dims"][0]
        self.stem = nn.Sequential(MobileOneBlock(3, c0, 3, 2), MobileOneBlock(c0, c0, 3, 2, groups=c0),
                                  MobileOneBlock(c0, c0, 1))
        self.stages = nn.ModuleList([Stage(ie, s) for s in range(4)])
        if classifier:
            c = ie["dims"][-1]
            self.conv_exp = MobileOneBlock(c, 2 * c, 3, groups=c, use_se=True)
            self.head = nn.Linear(2 * c, num_classes)
        else:
            self.conv_exp = self.head = None

    def forward(self, x):
        x = self.stem(x)
        outs = []
        for st in self.stages:
            x = st(x)
            outs.append(x)
        return outs

    def classify(self, x):
        y = self.conv_exp(self.forward(x)[-1])
        return self.head(y.mean((2, 3)))

    def to_inference(self):
        m = infer.IFastViT(self.ie)
        m.stem = nn.Sequential(*[_mob_to_conv(b, "gelu") for b in self.stem])
        for st, ist in zip(self.stages, m.stages):
            ist.down = st.down.to_inference() if st.down is not None else None
            ist.cpe = st.cpe.to_inference() if st.cpe is not None else None
            ist.blocks = nn.Sequential(*[b.to_inference() for b in st.blocks])
        return m
