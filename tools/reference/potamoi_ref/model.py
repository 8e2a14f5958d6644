"""Potamoi, training form.

forward(image [B,3,H,W] normalised, rvp [B,3,H,W] (ignored when vision_only), input_ids [B,L]
int64, attention_mask [B,L]) -> {"rec": [4 x B x (4*reg_max+nc) x Hi x Wi] for P2..P5,
"seg": B x 2 x H x W (x8 head), "seg_aux": [x16, x32] (training mode only)}.
forward_debug(...) -> (dict of named module-boundary tensors, outputs).
"""

import torch
import torch.nn as nn

from . import infer
from .albert import AlbertEncoder
from .config import arw_scaled_softmax, stage_hw
from .fastvit import FastViT
from .fusion import MHCA, MHSCA
from .heads import RecHead, ResHead
from .layers import randomize_bn_
from .pan import PAN
from .radar import RadarEncoder

FUSED_STAGES = infer.FUSED_STAGES
LEVEL_STRIDES = (8, 16, 32, 64)


class Potamoi(nn.Module):
    def __init__(self, cfg):
        super().__init__()
        self.cfg = cfg
        ie, te, ms = cfg["image_encoder"], cfg["text_encoder"], cfg["mhsca"]
        self.img = FastViT(ie)
        self.vision_only = cfg["vision_only"]
        if not self.vision_only:
            self.rad = RadarEncoder(cfg["radar_encoder"])
            self.arw = nn.ModuleDict({str(i): infer.ARW(ie["dims"][i], arw_scaled_softmax(cfg))
                                      for i in FUSED_STAGES})
        self.txt = AlbertEncoder(te)
        self.txt_proj = nn.ModuleDict({str(i): nn.Linear(te["hidden_size"], ie["dims"][i]) for i in FUSED_STAGES})
        self.mode = ms["mode"]
        fuse = {}
        for j, i in enumerate(FUSED_STAGES):
            d = ie["dims"][i]
            if self.mode == "mhsca":
                fuse[str(i)] = MHSCA(d, ms["heads"][j], ms["agent_size"], stage_hw(cfg, i), cfg["max_tokens"])
            else:
                fuse[str(i)] = MHCA(d, ms["heads"][j])
        setattr(self, self.mode, nn.ModuleDict(fuse))
        self.pan = PAN(cfg)
        self.rec = nn.ModuleList([RecHead(c, cfg["rec_head"], s, cfg["input_size"][0])
                                  for c, s in zip(infer.pan_out_channels(cfg), LEVEL_STRIDES)])
        self.res = ResHead(cfg)

    def fusion(self):
        return _FusionAdapter(getattr(self, self.mode))

    def text_for_stage(self, h, i):
        return self.txt_proj[str(i)](h)

    def forward(self, image, rvp, input_ids, attention_mask):
        return infer.run_potamoi(self, image, rvp, input_ids, attention_mask, None)

    def forward_debug(self, image, rvp, input_ids, attention_mask):
        debug = {}
        out = infer.run_potamoi(self, image, rvp, input_ids, attention_mask, debug)
        return debug, out

    def to_inference(self):
        m = infer.InferencePotamoi(self.cfg)
        m.img = self.img.to_inference()
        if not self.vision_only:
            m.rad = self.rad.to_inference()
            m.arw.load_state_dict(self.arw.state_dict())
        m.txt.load_state_dict(self.txt.folded_state())
        fuse = getattr(self, self.mode)
        setattr(m, self.mode, nn.ModuleDict({k: f.to_inference(self.txt_proj[k]) for k, f in fuse.items()}))
        m.pan = self.pan.to_inference()
        m.rec = nn.ModuleList([h.to_inference() for h in self.rec])
        m.res = self.res.to_inference()
        return m.eval()


class _FusionAdapter:
    """Gives training-form fusion modules the inference call signature used by run_potamoi,
    and records the stage's K/V (with P_T) in the debug dict like the inference form."""

    def __init__(self, modules):
        self.modules = modules

    def __getitem__(self, key):
        mod = self.modules[key]

        def call(fs, ft, mask, debug=None, tag=""):
            if debug is not None:
                if isinstance(mod, MHSCA):
                    pt = mod.pos_t[:, : ft.shape[1]]
                    debug[f"{tag}.k"] = mod.k(ft.transpose(1, 2)).transpose(1, 2) + pt
                    debug[f"{tag}.v"] = mod.v(ft.transpose(1, 2)).transpose(1, 2) + pt
                else:
                    debug[f"{tag}.k"], debug[f"{tag}.v"] = mod.k(ft), mod.v(ft)
            return mod(fs, ft, mask)
        return call


def build_model(cfg):
    return Potamoi(cfg)


def random_inputs(cfg, batch, hw, generator):
    """Random (image, rvp, ids, mask): image ~ N(0,1); sparse RVP in physical units; prompts
    of random lengths."""
    h, w = hw
    img = torch.randn(batch, 3, h, w, generator=generator)
    occ = (torch.rand(batch, 1, h, w, generator=generator) < 0.02).float()
    scale = torch.tensor([60.0, 3.0, 30.0]).reshape(1, 3, 1, 1)
    rvp = occ * torch.rand(batch, 3, h, w, generator=generator) * scale
    n_tok, vocab = cfg["max_tokens"], cfg["text_encoder"]["vocab_size"]
    ids = torch.randint(5, vocab, (batch, n_tok), generator=generator)
    mask = torch.zeros(batch, n_tok, dtype=torch.int64)
    for b in range(batch):
        n = int(torch.randint(4, n_tok + 1, (1,), generator=generator))
        mask[b, :n] = 1
    ids[:, 0] = 2
    return img, rvp, ids * mask, mask


def calibrate_bn_(model, inputs, var_floor=1e-3):
    """Sets every BN's running statistics to the batch statistics of `inputs` (one forward
    in training mode), so a random model has O(1) activations everywhere."""
    bns = [m for m in model.modules() if isinstance(m, nn.modules.batchnorm._BatchNorm)]
    saved = [m.momentum for m in bns]
    for m in bns:
        m.reset_running_stats()
        m.momentum = None  # cumulative average: after one batch, the batch statistics
    model.train()
    with torch.no_grad():
        model(*inputs)
        for m, mom in zip(bns, saved):
            m.momentum = mom
            m.running_var.clamp_(min=var_floor)
    model.eval()


def randomize_for_testing_(model, seed=0, layer_scale=(0.2, 0.6), calib_batch=4):
    """Makes a randomly initialised model non-degenerate for tests, exports and fixtures:
    random BN affines, BN statistics calibrated on a random batch (then perturbed), random
    layer scales, random biases where they were zero, peaky final head layers. Returns the
    model in eval mode."""
    g = torch.Generator().manual_seed(seed)
    randomize_bn_(model, g)
    with torch.no_grad():
        for name, p in model.named_parameters():
            if "layer_scale" in name:
                p.copy_(layer_scale[0] + (layer_scale[1] - layer_scale[0]) * torch.rand(p.shape, generator=g))
            elif name.endswith(".bias") and p.abs().max() == 0:
                p.copy_(0.05 * torch.randn(p.shape, generator=g))
            elif "pos_" in name:
                p.copy_(0.1 * torch.randn(p.shape, generator=g))
        if not model.vision_only:
            for arw in model.arw.values():  # W_CA ~ 1/C: scale the spatial conv so W_SA is O(1)
                c = arw.spatial.weight.shape[1]
                arw.spatial.weight.copy_(c ** 0.5 * torch.randn(arw.spatial.weight.shape, generator=g))
        # Peaky final layers so decoded boxes, scores and masks are varied, not all alike.
        finals = [(h.box[2], 3.0, 0.0) for h in model.rec] + [(h.cls[2], 3.0, -1.0) for h in model.rec]
        finals += [(h.cls, 3.0, 0.0) for h in model.res.heads]
        for conv, gain, shift in finals:
            fan_in = conv.weight[0].numel()
            conv.weight.copy_(gain / fan_in ** 0.5 * torch.randn(conv.weight.shape, generator=g))
            if conv.bias is not None:
                conv.bias.copy_(shift + 0.5 * torch.randn(conv.bias.shape, generator=g))
    hw = [min(x, 256) for x in model.cfg["input_size"]]
    calibrate_bn_(model, random_inputs(model.cfg, calib_batch, hw, g))
    with torch.no_grad():
        for m in model.modules():
            if isinstance(m, nn.modules.batchnorm._BatchNorm):
                m.running_var.mul_(0.8 + 0.4 * torch.rand(m.num_features, generator=g))
                m.running_mean.add_(0.05 * torch.randn(m.num_features, generator=g) * m.running_var.sqrt())
    return model.eval()
