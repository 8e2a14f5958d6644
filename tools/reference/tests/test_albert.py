import math
import unittest

import torch
import torch.nn.functional as F

from potamoi_ref.albert import AlbertEncoder
from potamoi_ref.checkpoint import hf_albert_to_ours, load_hf_albert
from potamoi_ref.config import load_config

SMALL = dict(vocab_size=50, embedding_size=8, hidden_size=16, num_attention_heads=2, intermediate_size=24,
             num_hidden_layers=3, max_position_embeddings=20, type_vocab_size=2, layer_norm_eps=1e-12,
             hidden_act="gelu_new", pooler=True)
L0 = "encoder.albert_layer_groups.0.albert_layers.0."


def hf_state_dict(te, prefix="albert.", seed=0):
    """Random state dict with Hugging Face AlbertForMaskedLM names and shapes."""
    g = torch.Generator().manual_seed(seed)
    v, e, h, i, p = (te[k] for k in ("vocab_size", "embedding_size", "hidden_size", "intermediate_size",
                                     "max_position_embeddings"))
    shapes = {
        "embeddings.word_embeddings.weight": (v, e), "embeddings.position_embeddings.weight": (p, e),
        "embeddings.token_type_embeddings.weight": (2, e), "embeddings.LayerNorm.weight": (e,),
        "embeddings.LayerNorm.bias": (e,), "encoder.embedding_hidden_mapping_in.weight": (h, e),
        "encoder.embedding_hidden_mapping_in.bias": (h,), "pooler.weight": (h, h), "pooler.bias": (h,),
    }
    for n in ("query", "key", "value", "dense"):
        shapes[f"{L0}attention.{n}.weight"], shapes[f"{L0}attention.{n}.bias"] = (h, h), (h,)
    shapes.update({f"{L0}attention.LayerNorm.weight": (h,), f"{L0}attention.LayerNorm.bias": (h,),
                   f"{L0}ffn.weight": (i, h), f"{L0}ffn.bias": (i,), f"{L0}ffn_output.weight": (h, i),
                   f"{L0}ffn_output.bias": (h,), f"{L0}full_layer_layer_norm.weight": (h,),
                   f"{L0}full_layer_layer_norm.bias": (h,)})
    sd = {prefix + k: 0.3 * torch.randn(s, generator=g) for k, s in shapes.items()}
    sd[prefix + "embeddings.position_ids"] = torch.arange(p)[None]
    sd["predictions.bias"] = torch.zeros(v)
    sd["predictions.dense.weight"] = torch.zeros(e, h)
    return sd


def hf_forward(sd, te, ids, mask):
    """Independent re-statement of HF AlbertModel's forward, straight from the HF names."""
    def w(k):
        return sd["albert." + k]
    eps, nh = te["layer_norm_eps"], te["num_attention_heads"]
    l = ids.shape[1]
    e = w("embeddings.word_embeddings.weight")[ids] + w("embeddings.position_embeddings.weight")[:l] \
        + w("embeddings.token_type_embeddings.weight")[0]
    e = F.layer_norm(e, e.shape[-1:], w("embeddings.LayerNorm.weight"), w("embeddings.LayerNorm.bias"), eps)
    h = F.linear(e, w("encoder.embedding_hidden_mapping_in.weight"), w("encoder.embedding_hidden_mapping_in.bias"))
    ext = (1.0 - mask[:, None, None, :].float()) * torch.finfo(torch.float32).min
    b, _, d = h.shape
    for _ in range(te["num_hidden_layers"]):
        def lin(n, x):
            return F.linear(x, w(f"{L0}{n}.weight"), w(f"{L0}{n}.bias"))
        q, k, v = (lin(f"attention.{n}", h).view(b, l, nh, d // nh).transpose(1, 2) for n in ("query", "key", "value"))
        s = q @ k.transpose(-1, -2) / math.sqrt(d // nh) + ext
        ctx = (s.softmax(-1) @ v).transpose(1, 2).reshape(b, l, d)
        a = F.layer_norm(h + lin("attention.dense", ctx), (d,), w(f"{L0}attention.LayerNorm.weight"),
                         w(f"{L0}attention.LayerNorm.bias"), eps)
        f = lin("ffn", a)
        f = 0.5 * f * (1 + torch.tanh(math.sqrt(2 / math.pi) * (f + 0.044715 * f ** 3)))
        h = F.layer_norm(lin("ffn_output", f) + a, (d,), w(f"{L0}full_layer_layer_norm.weight"),
                         w(f"{L0}full_layer_layer_norm.bias"), eps)
    return h, torch.tanh(F.linear(h[:, 0], w("pooler.weight"), w("pooler.bias")))


class AlbertImportTest(unittest.TestCase):
    def test_hf_import_matches_hf_forward(self):
        sd = hf_state_dict(SMALL)
        enc = AlbertEncoder(SMALL)
        loaded = load_hf_albert(enc, sd)
        self.assertIn("pooler.weight", loaded)
        ids = torch.randint(0, 50, (2, 9))
        mask = torch.ones(2, 9, dtype=torch.int64)
        mask[1, 5:] = 0
        with torch.no_grad():
            h = enc(ids, mask)
            ref_h, ref_pool = hf_forward(sd, SMALL, ids, mask)
            self.assertLess(float((h[0] - ref_h[0]).abs().max()), 1e-5)
            self.assertLess(float((h[1, :5] - ref_h[1, :5]).abs().max()), 1e-5)  # real tokens
            self.assertLess(float((enc.pooled(h)[0] - ref_pool[0]).abs().max()), 1e-5)

    def test_without_prefix_and_without_pooler(self):
        sd = {k[len("albert."):]: v for k, v in hf_state_dict(SMALL).items() if k.startswith("albert.")}
        enc = AlbertEncoder(dict(SMALL, pooler=False))
        load_hf_albert(enc, sd)
        self.assertTrue(torch.equal(enc.tok_embd.weight, sd["embeddings.word_embeddings.weight"]))
        self.assertTrue(torch.equal(enc.layer.ffn_down.weight, sd[L0 + "ffn_output.weight"]))

    def test_unknown_name_and_bad_shape(self):
        sd = hf_state_dict(SMALL)
        sd["albert.encoder.mystery.weight"] = torch.zeros(1)
        with self.assertRaisesRegex(KeyError, "mystery"):
            hf_albert_to_ours(sd)
        sd = hf_state_dict(dict(SMALL, hidden_size=32, intermediate_size=24))
        with self.assertRaisesRegex(ValueError, "expected"):
            load_hf_albert(AlbertEncoder(SMALL), sd)

    def test_albert_base_param_count(self):
        te = dict(load_config("sa24")["text_encoder"], pooler=True)
        enc = AlbertEncoder(te)
        self.assertEqual(sum(p.numel() for p in enc.parameters()), 11_683_584)
        self.assertEqual(sum(p.numel() for n, p in enc.named_parameters() if not n.startswith("pooler.")),
                         11_092_992)


if __name__ == "__main__":
    unittest.main()
