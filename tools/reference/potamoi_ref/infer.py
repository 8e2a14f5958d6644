"""Inference-form Potamoi: the module tree whose state_dict names and op sequence are the
contract with the C++ engine (documented in docs/model-format.md).

Every convolution is a `ConvAct` (weight + bias + activation); every BN, re-parameterisable
branch and layer scale has been folded by reparam.py. Build with `InferencePotamoi(cfg)`
and fill with `load_state_dict` (from a weight file) or `reparameterize(training_model)`.
"""

import torch
import torch.nn as nn
import torch.nn.functional as F

from .albert import AlbertEncoder
from .config import arw_scaled_softmax, stage_hw
from .layers import ConvAct

FUSED_STAGES = (1, 2, 3)  # 0-based image stages fused with radar and text (paper stages 2-4)


# ---------------------------------------------------------------------------- image encoder
class IConvFFN(nn.Module):
    def __init__(self, c, hidden):
        super().__init__()
        self.dw = ConvAct(c, c, 7, groups=c)
        self.fc1 = ConvAct(c, hidden, 1, act="gelu")
        self.fc2 = ConvAct(hidden, c, 1)

    def forward(self, x):
        return self.fc2(self.fc1(self.dw(x)))


class IRepMixerBlock(nn.Module):
    def __init__(self, c, hidden, k):
        super().__init__()
        self.mixer = ConvAct(c, c, k, groups=c)
        self.ffn = IConvFFN(c, hidden)

    def forward(self, x):
        x = self.mixer(x)
        return x + self.ffn(x)


def mhsa_tokens(qkv, proj, x, head_dim):
    """Self-attention over the H*W tokens of x [B, C, H, W] (row-major), BN already in qkv."""
    b, c, h, w = x.shape
    t = x.flatten(2).transpose(1, 2)  # [B, N, C]
    nh = c // head_dim
    q, k, v = qkv(t).reshape(b, h * w, 3, nh, head_dim).permute(2, 0, 3, 1, 4)
    a = torch.softmax((q * head_dim ** -0.5) @ k.transpose(-2, -1), dim=-1)
    o = (a @ v).transpose(1, 2).reshape(b, h * w, c)
    return proj(o).transpose(1, 2).reshape(b, c, h, w)


class IMHSA(nn.Module):
    def __init__(self, c, head_dim):
        super().__init__()
        self.head_dim = head_dim
        self.qkv = nn.Linear(c, 3 * c)
        self.proj = nn.Linear(c, c)

    def forward(self, x):
        return mhsa_tokens(self.qkv, self.proj, x, self.head_dim)


class IAttentionBlock(nn.Module):
    def __init__(self, c, hidden, head_dim):
        super().__init__()
        self.attn = IMHSA(c, head_dim)
        self.ffn = IConvFFN(c, hidden)

    def forward(self, x):
        x = x + self.attn(x)
        return x + self.ffn(x)


class IPatchEmbed(nn.Module):
    def __init__(self, cin, cout, k):
        super().__init__()
        self.lk = ConvAct(cin, cout, k, stride=2, groups=cin)  # no activation (FastViT quirk)
        self.pw = ConvAct(cout, cout, 1, act="gelu")

    def forward(self, x):
        return self.pw(self.lk(x))


class IStage(nn.Module):
    def __init__(self, ie, s):
        super().__init__()
        dims, c = ie["dims"], ie["dims"][s]
        hidden = int(c * ie["mlp_ratio"])
        self.down = IPatchEmbed(dims[s - 1], c, ie["down_patch_size"]) if s > 0 else None
        self.cpe = ConvAct(c, c, ie["cpe_kernel"], groups=c) if ie["repcpe"][s] else None
        if ie["mixers"][s] == "R":
            blocks = [IRepMixerBlock(c, hidden, ie["repmixer_kernel"]) for _ in range(ie["layers"][s])]
        else:
            blocks = [IAttentionBlock(c, hidden, ie["attn_head_dim"]) for _ in range(ie["layers"][s])]
        self.blocks = nn.Sequential(*blocks)

    def forward(self, x):
        if self.down is not None:
            x = self.down(x)
        if self.cpe is not None:
            x = self.cpe(x)
        return self.blocks(x)


class IFastViT(nn.Module):
    def __init__(self, ie):
        super().__init__()
        c0 = ie["dims"][0]
        self.stem = nn.Sequential(ConvAct(3, c0, 3, 2, act="gelu"), ConvAct(c0, c0, 3, 2, groups=c0, act="gelu"),
                                  ConvAct(c0, c0, 1, act="gelu"))
        self.stages = nn.ModuleList([IStage(ie, s) for s in range(4)])

    def forward(self, x):
        x = self.stem(x)
        outs = []
        for st in self.stages:
            x = st(x)
            outs.append(x)
        return outs


# ---------------------------------------------------------------------------- radar + ARW
class IRadarEncoder(nn.Module):
    def __init__(self, re_):
        super().__init__()
        s0, s1 = re_["stem_dims"]
        self.stem = nn.Sequential(ConvAct(3, s0, 3, 2, act="relu"), ConvAct(s0, s1, 3, 2, act="relu"))
        stages, cin = [], s1
        for c, st in zip(re_["dims"], re_["strides"]):
            stages.append(nn.Sequential(ConvAct(cin, cin, 3, act="relu"), ConvAct(cin, cin, 1, act="relu"),
                                        ConvAct(cin, c, 3, stride=st, act="relu")))
            cin = c
        self.stages = nn.ModuleList(stages)

    def forward(self, x):
        x = self.stem(x)
        outs = []
        for st in self.stages:
            x = st(x)
            outs.append(x)
        return outs


class ARW(nn.Module):
    """Adaptive radar weighting (paper eq. 1-2 with spec §8.6). No BN: the same module serves
    the training and the inference form. The paper's channel weights are a softmax over C,
    ~1/C each, and the spatial weight is computed from the features they shrank, so the
    output is ~1e-4 of the input and trained models ignore the radar (docs/model-card.md);
    `scaled_softmax` multiplies the softmax by C (mean weight 1) to keep the scale."""

    def __init__(self, c, scaled_softmax=False):
        super().__init__()
        self.proj = ConvAct(c, c, 1, act="gelu")
        self.spatial = ConvAct(c, 1, 1, act="gelu")
        self.channel_gain = float(c) if scaled_softmax else 1.0

    def forward(self, r):
        h = self.proj(r)                                           # F^_R  [B, C, H, W]
        w_ca = torch.softmax(h.mean((2, 3), keepdim=True), dim=1)  # W_CA  [B, C, 1, 1]
        if self.channel_gain != 1.0:
            w_ca = w_ca * self.channel_gain
        cw = h * w_ca                                              # F_R^CW
        return cw * self.spatial(cw)                               # W_SA [B, 1, H, W]


# ---------------------------------------------------------------------------- text fusion
def resize_pos(pos, hw):
    if tuple(pos.shape[-2:]) == tuple(hw):
        return pos
    return F.interpolate(pos, size=hw, mode="bilinear", align_corners=False)


def mask_bias(mask, dtype):
    """[B, L] 1/0 attention mask -> additive bias [B, 1, 1, L] (0 or -10000)."""
    return ((1.0 - mask.to(dtype)) * -10000.0)[:, None, None, :]


def agent_attention(q, k, v, heads, agent_size, bias):
    """MHSCA core. q [B, D, H, W] (P_S added); k, v [B, L, D] (P_T added); bias [B,1,1,L].
    Returns F_TS [B, D, H, W] (before the residual)."""
    b, d, h, w = q.shape
    dh = d // heads
    a = F.adaptive_avg_pool2d(q, agent_size).flatten(2)                # [B, D, n]
    a = a.reshape(b, heads, dh, -1).transpose(-2, -1)                  # [B, h, n, dh]
    qh = q.flatten(2).reshape(b, heads, dh, h * w).transpose(-2, -1)   # [B, h, N, dh]
    kh = k.reshape(b, -1, heads, dh).transpose(1, 2)                   # [B, h, L, dh]
    vh = v.reshape(b, -1, heads, dh).transpose(1, 2)
    scale = dh ** -0.5
    p1 = torch.softmax(a @ kh.transpose(-2, -1) * scale + bias, dim=-1)   # [B, h, n, L]
    va = p1 @ vh                                                          # [B, h, n, dh]
    p2 = torch.softmax(qh @ a.transpose(-2, -1) * scale, dim=-1)          # [B, h, N, n]
    o = p2 @ va                                                           # [B, h, N, dh]
    return o.transpose(-2, -1).reshape(b, d, h, w)


def cross_attention(q, k, v, heads, bias):
    """MHCA core on token tensors q [B, N, D], k, v [B, L, D]. Returns [B, N, D]."""
    b, n, d = q.shape
    dh = d // heads
    qh = q.reshape(b, n, heads, dh).transpose(1, 2)
    kh = k.reshape(b, -1, heads, dh).transpose(1, 2)
    vh = v.reshape(b, -1, heads, dh).transpose(1, 2)
    p = torch.softmax(qh @ kh.transpose(-2, -1) * dh ** -0.5 + bias, dim=-1)
    return (p @ vh).transpose(1, 2).reshape(b, n, d)


class IMHSCA(nn.Module):
    def __init__(self, d, hidden, heads, agent_size, pos_hw, max_tokens):
        super().__init__()
        self.heads, self.agent_size = heads, agent_size
        self.q = ConvAct(d, d, 1, groups=d)
        self.pos_q = nn.Parameter(torch.zeros(1, d, *pos_hw))
        self.k = nn.Linear(hidden, d)   # text projection and depthwise W_K folded
        self.v = nn.Linear(hidden, d)
        self.pos_t = nn.Parameter(torch.zeros(1, max_tokens, d))
        self.out = ConvAct(d, d, 1, groups=d)

    def text_kv(self, t):
        pt = self.pos_t[:, : t.shape[1]]
        return self.k(t) + pt, self.v(t) + pt

    def forward(self, fs, t, mask, debug=None, tag=""):
        q = self.q(fs) + resize_pos(self.pos_q, fs.shape[-2:])
        k, v = self.text_kv(t)
        if debug is not None:
            debug[f"{tag}.k"], debug[f"{tag}.v"] = k, v
        o = agent_attention(q, k, v, self.heads, self.agent_size, mask_bias(mask, fs.dtype))
        return self.out(o + fs)


class IMHCA(nn.Module):
    def __init__(self, d, hidden, heads):
        super().__init__()
        self.heads = heads
        self.q = nn.Linear(d, d)
        self.k = nn.Linear(hidden, d)   # text projection folded
        self.v = nn.Linear(hidden, d)
        self.out = nn.Linear(d, d)

    def forward(self, fs, t, mask, debug=None, tag=""):
        b, d, h, w = fs.shape
        k, v = self.k(t), self.v(t)
        if debug is not None:
            debug[f"{tag}.k"], debug[f"{tag}.v"] = k, v
        tok = fs.flatten(2).transpose(1, 2)
        o = self.out(cross_attention(self.q(tok), k, v, self.heads, mask_bias(mask, fs.dtype)))
        return fs + o.transpose(1, 2).reshape(b, d, h, w)


# ---------------------------------------------------------------------------- PAN and heads
def _rep(cin, cout, n):
    return nn.Sequential(*[ConvAct(cin if j == 0 else cout, cout, 3, act="relu") for j in range(n)])


class IPAN(nn.Module):
    def __init__(self, cfg):
        super().__init__()
        d, p = cfg["image_encoder"]["dims"], cfg["pan"]
        n = p["repblock_n"]
        self.r4 = ConvAct(d[3], p["r4"], 1, act="relu")
        self.up4 = nn.ConvTranspose2d(p["r4"], p["r4"], 2, 2)
        self.n3 = _rep(p["r4"] + d[2], p["n3"], n)
        self.r3 = ConvAct(p["n3"], p["r3"], 1, act="relu")
        self.up3 = nn.ConvTranspose2d(p["r3"], p["r3"], 2, 2)
        self.p2 = _rep(p["r3"] + d[1], p["p2"], n)
        self.down2 = ConvAct(p["p2"], p["down2"], 3, 2, act="relu")
        self.p3 = _rep(p["down2"] + p["r3"], p["p3"], n)
        self.down3 = ConvAct(p["p3"], p["down3"], 3, 2, act="relu")
        self.p4 = _rep(p["down3"] + p["r4"], p["p4"], n)
        self.down4 = ConvAct(p["p4"], p["down4"], 3, 2, act="relu")
        self.p5 = _rep(p["down4"], p["p5"], n)

    def forward(self, t2, t3, t4):
        r4 = self.r4(t4)
        n3 = self.n3(torch.cat([self.up4(r4), t3], 1))
        r3 = self.r3(n3)
        p2 = self.p2(torch.cat([self.up3(r3), t2], 1))
        p3 = self.p3(torch.cat([self.down2(p2), r3], 1))
        p4 = self.p4(torch.cat([self.down3(p3), r4], 1))
        p5 = self.p5(self.down4(p4))
        return [p2, p3, p4, p5]


def pan_out_channels(cfg):
    p = cfg["pan"]
    return [p["p2"], p["p3"], p["p4"], p["p5"]]


class IRecHead(nn.Module):
    def __init__(self, cin, rh):
        super().__init__()
        c2, c3 = rh["c2"], rh["c3"]
        self.box = nn.Sequential(ConvAct(cin, c2, 3, act="silu"), ConvAct(c2, c2, 3, act="silu"),
                                 ConvAct(c2, 4 * rh["reg_max"], 1))
        self.cls = nn.Sequential(ConvAct(cin, c3, 3, act="silu"), ConvAct(c3, c3, 3, act="silu"),
                                 ConvAct(c3, rh["nc"], 1))

    def forward(self, x):
        return torch.cat([self.box(x), self.cls(x)], 1)


def uafm_fuse(x, y, att0, att1, conv_out):
    """x: prepared low-level feature, y: deeper feature already resized to x."""
    s = torch.cat([x.mean(1, keepdim=True), x.amax(1, keepdim=True),
                   y.mean(1, keepdim=True), y.amax(1, keepdim=True)], 1)
    alpha = torch.sigmoid(att1(att0(s)))
    return conv_out(x * alpha + y * (1 - alpha))


def up_to(x, hw):
    return F.interpolate(x, size=tuple(hw), mode="bilinear", align_corners=False)


def sppm_forward(bins, sizes, out, x):
    acc = 0
    for conv, b in zip(bins, sizes):
        acc = acc + up_to(conv(F.adaptive_avg_pool2d(x, b)), x.shape[-2:])
    return out(acc)


class IUAFM(nn.Module):
    def __init__(self, cx, cy, cout):
        super().__init__()
        self.conv_x = ConvAct(cx, cy, 3, act="relu")
        self.att_0 = ConvAct(4, 2, 3, act="relu")
        self.att_1 = ConvAct(2, 1, 3)
        self.conv_out = ConvAct(cy, cout, 3, act="relu")

    def forward(self, x, y):
        x = self.conv_x(x)
        return uafm_fuse(x, up_to(y, x.shape[-2:]), self.att_0, self.att_1, self.conv_out)


class ISPPM(nn.Module):
    def __init__(self, cin, cm, sizes):
        super().__init__()
        self.sizes = list(sizes)
        self.bins = nn.ModuleList([ConvAct(cin, cm, 1, act="relu") for _ in sizes])
        self.out = ConvAct(cm, cm, 3, act="relu")

    def forward(self, x):
        return sppm_forward(self.bins, self.sizes, self.out, x)


def res_arm_channels(cfg):
    """[(x_ch, y_ch, out_ch)] for arm 0 (x8, on P2), 1 (x16, P3), 2 (x32, P4)."""
    rh, xs = cfg["res_head"], pan_out_channels(cfg)[:3]
    arm = rh["arm_out_chs"]
    return [(xs[i], rh["cm_out_ch"] if i == 2 else arm[i + 1], arm[i]) for i in range(3)]


class ISegHead(nn.Module):
    def __init__(self, cin, mid, nc):
        super().__init__()
        self.conv = ConvAct(cin, mid, 3, act="relu")
        self.cls = ConvAct(mid, nc, 1)

    def forward(self, x):
        return self.cls(self.conv(x))


class IResHead(nn.Module):
    def __init__(self, cfg):
        super().__init__()
        rh = cfg["res_head"]
        self.sppm = ISPPM(pan_out_channels(cfg)[2], rh["cm_out_ch"], rh["cm_bins"])
        self.arm = nn.ModuleList([IUAFM(*c) for c in res_arm_channels(cfg)])
        self.head = ISegHead(rh["arm_out_chs"][0], rh["seg_head_inter_chs"][0], rh["num_classes"])

    def forward(self, feats, out_hw, debug=None):
        y = self.sppm(feats[2])
        if debug is not None:
            debug["res.sppm"] = y
        for i in (2, 1, 0):
            y = self.arm[i](feats[i], y)
            if debug is not None:
                debug[f"res.arm{i}"] = y
        s8 = self.head(y)
        if debug is not None:
            debug["res.seg8"] = s8
        return up_to(s8, out_hw)


# ---------------------------------------------------------------------------- whole model
class InferencePotamoi(nn.Module):
    def __init__(self, cfg):
        super().__init__()
        self.cfg = cfg
        ie, te, ms = cfg["image_encoder"], cfg["text_encoder"], cfg["mhsca"]
        self.img = IFastViT(ie)
        self.vision_only = cfg["vision_only"]
        if not self.vision_only:
            self.rad = IRadarEncoder(cfg["radar_encoder"])
            self.arw = nn.ModuleDict({str(i): ARW(ie["dims"][i], arw_scaled_softmax(cfg))
                                      for i in FUSED_STAGES})
        self.txt = AlbertEncoder(dict(te, type_vocab_size=0, pooler=False))
        self.mode = ms["mode"]
        fuse = {}
        for j, i in enumerate(FUSED_STAGES):
            d = ie["dims"][i]
            if self.mode == "mhsca":
                fuse[str(i)] = IMHSCA(d, te["hidden_size"], ms["heads"][j], ms["agent_size"],
                                      stage_hw(cfg, i), cfg["max_tokens"])
            else:
                fuse[str(i)] = IMHCA(d, te["hidden_size"], ms["heads"][j])
        setattr(self, self.mode, nn.ModuleDict(fuse))
        self.pan = IPAN(cfg)
        self.rec = nn.ModuleList([IRecHead(c, cfg["rec_head"]) for c in pan_out_channels(cfg)])
        self.res = IResHead(cfg)

    def fusion(self):
        return getattr(self, self.mode)

    def text_for_stage(self, h, i):
        return h  # the per-stage text projection is folded into the fusion's k/v

    def forward(self, image, rvp, input_ids, attention_mask):
        return run_potamoi(self, image, rvp, input_ids, attention_mask, None)

    def forward_debug(self, image, rvp, input_ids, attention_mask):
        debug = {}
        out = run_potamoi(self, image, rvp, input_ids, attention_mask, debug)
        return debug, out


def run_potamoi(m, image, rvp, input_ids, attention_mask, debug):
    """Shared forward of both forms; `m` provides img, rad, arw, text_features(), fusion(), pan,
    rec, res. Fills `debug` with module-boundary tensors when given."""
    def tap(name, x):
        if debug is not None:
            debug[name] = x
        return x

    imgs = m.img(image)
    for s, x in enumerate(imgs):
        tap(f"img.stage{s}", x)
    fused = {}
    if not m.vision_only:
        rads = m.rad(rvp)
        for s, x in enumerate(rads):
            tap(f"rad.stage{s}", x)
        for i in FUSED_STAGES:
            fused[i] = imgs[i] + tap(f"rad.arw{i}", m.arw[str(i)](rads[i]))
    else:
        fused = {i: imgs[i] for i in FUSED_STAGES}
    for i in FUSED_STAGES:
        tap(f"fused{i}", fused[i])
    h = tap("txt.hidden", m.txt(input_ids, attention_mask))
    fuse, ts = m.fusion(), []
    for i in FUSED_STAGES:
        tag = f"{m.mode}{i}"
        ts.append(tap(tag, fuse[str(i)](fused[i], m.text_for_stage(h, i), attention_mask, debug, tag)))
    ps = m.pan(*ts)
    for j, p in enumerate(ps):
        tap(f"pan.p{j + 2}", p)
    rec = [head(p) for head, p in zip(m.rec, ps)]
    for j, r in enumerate(rec):
        tap(f"rec{j}", r)
    out = {"rec": rec}
    hw = image.shape[-2:]
    if m.training and hasattr(m.res, "forward_train"):
        out["seg"], out["seg_aux"] = m.res.forward_train(ps, hw)
    else:
        out["seg"] = m.res(ps, hw, debug)
    tap("seg", out["seg"])
    return out

