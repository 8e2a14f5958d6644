"""ALBERT text encoder (factorised embedding, one shared layer applied N times).

Same module in the training and inference forms. The inference form is built with
type_vocab_size 0 (token type 0 folded into pos_embd) and without the pooler.
"""

import torch
import torch.nn as nn

from .layers import gelu_new


class AlbertLayer(nn.Module):
    def __init__(self, hidden, heads, inter, eps):
        super().__init__()
        self.heads = heads
        self.attn_q = nn.Linear(hidden, hidden)
        self.attn_k = nn.Linear(hidden, hidden)
        self.attn_v = nn.Linear(hidden, hidden)
        self.attn_out = nn.Linear(hidden, hidden)
        self.attn_norm = nn.LayerNorm(hidden, eps=eps)
        self.ffn_up = nn.Linear(hidden, inter)
        self.ffn_down = nn.Linear(inter, hidden)
        self.ffn_norm = nn.LayerNorm(hidden, eps=eps)

    def forward(self, h, bias):
        b, l, d = h.shape
        dh = d // self.heads

        def split(x):
            return x.reshape(b, l, self.heads, dh).transpose(1, 2)

        q, k, v = split(self.attn_q(h)), split(self.attn_k(h)), split(self.attn_v(h))
        p = torch.softmax(q @ k.transpose(-2, -1) * dh ** -0.5 + bias, dim=-1)
        ctx = (p @ v).transpose(1, 2).reshape(b, l, d)
        a = self.attn_norm(h + self.attn_out(ctx))
        return self.ffn_norm(a + self.ffn_down(gelu_new(self.ffn_up(a))))


class AlbertEncoder(nn.Module):
    """input_ids [B, L] int64, attention_mask [B, L] (1 real, 0 pad) -> [B, L, hidden]."""

    def __init__(self, te):
        super().__init__()
        self.n_layer = te["num_hidden_layers"]
        e, h = te["embedding_size"], te["hidden_size"]
        self.tok_embd = nn.Embedding(te["vocab_size"], e)
        self.pos_embd = nn.Embedding(te["max_position_embeddings"], e)
        self.type_embd = nn.Embedding(te["type_vocab_size"], e) if te["type_vocab_size"] > 0 else None
        self.embd_norm = nn.LayerNorm(e, eps=te["layer_norm_eps"])
        self.embd_proj = nn.Linear(e, h)
        self.layer = AlbertLayer(h, te["num_attention_heads"], te["intermediate_size"], te["layer_norm_eps"])
        self.pooler = nn.Linear(h, h) if te["pooler"] else None
        self.reset_parameters()

    def reset_parameters(self, std=0.02):
        for m in self.modules():
            if isinstance(m, (nn.Linear, nn.Embedding)):
                nn.init.normal_(m.weight, std=std)
                if isinstance(m, nn.Linear):
                    nn.init.zeros_(m.bias)

    def forward(self, input_ids, attention_mask):
        l = input_ids.shape[1]
        e = self.tok_embd(input_ids) + self.pos_embd.weight[:l][None]
        if self.type_embd is not None:
            e = e + self.type_embd.weight[0]
        h = self.embd_proj(self.embd_norm(e))
        bias = ((1.0 - attention_mask.to(h.dtype)) * -10000.0)[:, None, None, :]
        for _ in range(self.n_layer):
            h = self.layer(h, bias)
        return h

    def pooled(self, h):
        return torch.tanh(self.pooler(h[:, 0]))

    def folded_state(self):
        """State dict of the inference form: type embedding 0 folded into pos_embd, no pooler."""
        sd = {k: v.detach().clone() for k, v in self.state_dict().items()
              if not k.startswith(("type_embd.", "pooler."))}
        if self.type_embd is not None:
            sd["pos_embd.weight"] = sd["pos_embd.weight"] + self.type_embd.weight.detach()[0]
        return sd


# Hugging Face AlbertModel names (without the "albert." prefix) -> AlbertEncoder names.
HF_LAYER = "encoder.albert_layer_groups.0.albert_layers.0."
HF_NAME_MAP = {
    "embeddings.word_embeddings.weight": "tok_embd.weight",
    "embeddings.position_embeddings.weight": "pos_embd.weight",
    "embeddings.token_type_embeddings.weight": "type_embd.weight",
    "embeddings.LayerNorm.weight": "embd_norm.weight",
    "embeddings.LayerNorm.bias": "embd_norm.bias",
    "encoder.embedding_hidden_mapping_in.weight": "embd_proj.weight",
    "encoder.embedding_hidden_mapping_in.bias": "embd_proj.bias",
    "pooler.weight": "pooler.weight",
    "pooler.bias": "pooler.bias",
}
for _hf, _ours in (("attention.query", "attn_q"), ("attention.key", "attn_k"), ("attention.value", "attn_v"),
                   ("attention.dense", "attn_out"), ("attention.LayerNorm", "attn_norm"), ("ffn", "ffn_up"),
                   ("ffn_output", "ffn_down"), ("full_layer_layer_norm", "ffn_norm")):
    for _p in ("weight", "bias"):
        HF_NAME_MAP[f"{HF_LAYER}{_hf}.{_p}"] = f"layer.{_ours}.{_p}"
HF_IGNORED_PREFIXES = ("predictions.", "embeddings.position_ids", "sop_classifier.")
