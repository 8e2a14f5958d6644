"""Text/sensor fusion, training form: MHSCA (paper eq. 3-7, spec §8.7) and the MHCA drop-in.

Both take the sensor feature F_S [B, D, H, W], the projected text feature F_T [B, L, D]
(Linear hidden->D applied by the model, one per stage) and the attention mask [B, L].
"""

import torch
import torch.nn as nn
import torch.nn.functional as F

from . import infer
from .layers import trunc_normal_


class MHSCA(nn.Module):
    """Q = DW1x1(F_S) + P_S; K = DW1d(F_T) + P_T; V = DW1d(F_T) + P_T; agents = AvgPool7x7(Q);
    V_A = softmax(A K^T / sqrt(d_h) + mask) V; F_TS = softmax(Q A^T / sqrt(d_h)) V_A;
    out = DW1x1(F_TS + F_S). Q/K/V hold 6D parameters; P_S, P_T and W are extra."""

    def __init__(self, d, heads, agent_size, pos_hw, max_tokens):
        super().__init__()
        self.d, self.heads, self.agent_size = d, heads, agent_size
        self.q = nn.Conv2d(d, d, 1, groups=d)
        self.k = nn.Conv1d(d, d, 1, groups=d)
        self.v = nn.Conv1d(d, d, 1, groups=d)
        self.pos_s = nn.Parameter(torch.zeros(1, d, *pos_hw))
        self.pos_t = nn.Parameter(torch.zeros(1, max_tokens, d))
        self.out = nn.Conv2d(d, d, 1, groups=d)
        trunc_normal_(self.pos_s)
        trunc_normal_(self.pos_t)

    def qkv_params(self):
        return sum(p.numel() for m in (self.q, self.k, self.v) for p in m.parameters())

    def forward(self, fs, ft, mask):
        q = self.q(fs) + infer.resize_pos(self.pos_s, fs.shape[-2:])
        pt = self.pos_t[:, : ft.shape[1]]
        k = self.k(ft.transpose(1, 2)).transpose(1, 2) + pt
        v = self.v(ft.transpose(1, 2)).transpose(1, 2) + pt
        o = infer.agent_attention(q, k, v, self.heads, self.agent_size, infer.mask_bias(mask, fs.dtype))
        return self.out(o + fs)

    def to_inference(self, proj):
        """proj: the stage's text projection nn.Linear(hidden, D), folded into k and v."""
        hidden = proj.in_features
        m = infer.IMHSCA(self.d, hidden, self.heads, self.agent_size, tuple(self.pos_s.shape[-2:]),
                         self.pos_t.shape[1])
        with torch.no_grad():
            m.q.weight.copy_(self.q.weight)
            m.q.bias.copy_(self.q.bias)
            m.pos_q.copy_(self.pos_s)
            m.pos_t.copy_(self.pos_t)
            for src, dst in ((self.k, m.k), (self.v, m.v)):
                s = src.weight.reshape(-1)
                dst.weight.copy_(proj.weight * s[:, None])
                dst.bias.copy_(proj.bias * s + src.bias)
            m.out.weight.copy_(self.out.weight)
            m.out.bias.copy_(self.out.bias)
        return m


class MHCA(nn.Module):
    """nn.MultiheadAttention-like cross attention (Q from F_S tokens, K/V from text),
    4D^2 + 4D parameters, plus a residual on F_S."""

    def __init__(self, d, heads):
        super().__init__()
        self.d, self.heads = d, heads
        self.q = nn.Linear(d, d)
        self.k = nn.Linear(d, d)
        self.v = nn.Linear(d, d)
        self.out = nn.Linear(d, d)
        for m in (self.q, self.k, self.v):
            nn.init.xavier_uniform_(m.weight)
            nn.init.zeros_(m.bias)
        nn.init.zeros_(self.out.bias)

    def forward(self, fs, ft, mask):
        b, d, h, w = fs.shape
        tok = fs.flatten(2).transpose(1, 2)
        o = infer.cross_attention(self.q(tok), self.k(ft), self.v(ft), self.heads, infer.mask_bias(mask, fs.dtype))
        return fs + self.out(o).transpose(1, 2).reshape(b, d, h, w)

    def to_inference(self, proj):
        m = infer.IMHCA(self.d, proj.in_features, self.heads)
        with torch.no_grad():
            for name in ("q", "out"):
                getattr(m, name).load_state_dict(getattr(self, name).state_dict())
            for src, dst in ((self.k, m.k), (self.v, m.v)):
                dst.weight.copy_(src.weight @ proj.weight)
                dst.bias.copy_(src.weight @ proj.bias + src.bias)
        return m
