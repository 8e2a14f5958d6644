"""Weight files and checkpoints.

- export_inference(model, path, ...): reparameterise and write one potamoi-1 safetensors file.
- load_inference(path) -> (InferencePotamoi, metadata, tokenizer bytes).
- save_checkpoint / load_checkpoint: checkpoints ({"config", "model", ...}; training form,
  or inference form where "form" is "inference").
- load_hf_albert(text_encoder, state_dict): Hugging Face AlbertModel / AlbertForMaskedLM names.
"""

import torch

from . import MODEL_FORMAT
from .albert import HF_IGNORED_PREFIXES, HF_NAME_MAP
from .config import config_from_json, config_to_json, validate_config
from .infer import InferencePotamoi
from .model import Potamoi
from .reparam import reparameterize
from .safetensors_io import SafetensorsError, load_safetensors, save_safetensors

TOKENIZER_TENSOR = "tokenizer.model"


def inference_state(imodel, fp16=False):
    sd = {k: v.detach().float().contiguous() for k, v in imodel.state_dict().items()}
    if fp16:
        sd = {k: v.half() for k, v in sd.items()}
    return sd


def export_inference(model, path, tokenizer_bytes, version, fp16=False):
    """model: training-form Potamoi (reparameterised here) or an InferencePotamoi."""
    imodel = model if isinstance(model, InferencePotamoi) else reparameterize(model)
    cfg = imodel.cfg
    tensors = inference_state(imodel, fp16)
    tensors[TOKENIZER_TENSOR] = torch.frombuffer(bytearray(tokenizer_bytes), dtype=torch.uint8)
    meta = {"format": MODEL_FORMAT, "config": config_to_json(cfg), "version": str(version), "name": cfg["name"]}
    save_safetensors(path, tensors, meta)
    return imodel


def load_inference(path):
    tensors, meta = load_safetensors(path)
    if meta.get("format") != MODEL_FORMAT:
        raise SafetensorsError(f"{path}: expected format '{MODEL_FORMAT}', got {meta.get('format')!r}")
    cfg = config_from_json(meta["config"])
    tok = tensors.pop(TOKENIZER_TENSOR, None)
    m = InferencePotamoi(cfg)
    expected = m.state_dict()
    missing = sorted(set(expected) - set(tensors))
    extra = sorted(set(tensors) - set(expected))
    if missing or extra:
        raise SafetensorsError(f"{path}: missing tensors {missing[:5]}, unexpected {extra[:5]}")
    for k, v in expected.items():
        if tuple(tensors[k].shape) != tuple(v.shape):
            raise SafetensorsError(f"{path}: tensor '{k}': expected {list(v.shape)}, got {list(tensors[k].shape)}")
    m.load_state_dict({k: v.float() for k, v in tensors.items()})
    return m.eval(), meta, (bytes(tok.numpy().tobytes()) if tok is not None else None)


def save_checkpoint(model, path, **extra):
    torch.save(dict(extra, config=model.cfg, model=model.state_dict()), path)


def model_for_form(cfg, form):
    """An empty model of a checkpoint's form: "training" (Potamoi) or "inference"."""
    if form == "inference":
        return InferencePotamoi(cfg)
    if form == "training":
        return Potamoi(cfg)
    raise ValueError(f"unknown model form '{form}'")


def load_checkpoint(path, map_location="cpu"):
    """Returns (model, checkpoint dict). Accepts {"config","model"} dicts written by
    save_checkpoint (or the training code): a training-form Potamoi, or an InferencePotamoi
    where "form" is "inference" (a run that fine-tuned an export)."""
    ck = torch.load(path, map_location=map_location)
    cfg = validate_config(ck["config"])
    m = model_for_form(cfg, ck.get("form", "training"))
    m.load_state_dict(ck["model"])
    return m, ck


def hf_albert_to_ours(state_dict):
    """Maps HF AlbertModel names (with or without 'albert.'; predictions.* ignored) to
    AlbertEncoder names. Raises KeyError for names it does not know."""
    out = {}
    for k, v in state_dict.items():
        name = k[len("albert."):] if k.startswith("albert.") else k
        if name.startswith(HF_IGNORED_PREFIXES):
            continue
        if name not in HF_NAME_MAP:
            raise KeyError(f"unknown Hugging Face ALBERT tensor '{k}'")
        out[HF_NAME_MAP[name]] = v
    return out


def load_hf_albert(text_encoder, state_dict, strict=True):
    """Loads HF ALBERT weights into an AlbertEncoder. A pooler in the file is dropped when the
    encoder has none. Returns the list of our names that were loaded."""
    ours = hf_albert_to_ours(state_dict)
    own = text_encoder.state_dict()
    ours = {k: v for k, v in ours.items() if k in own or not k.startswith("pooler.")}
    for k, v in ours.items():
        if k not in own:
            raise KeyError(f"tensor '{k}' has no place in this text encoder")
        if tuple(own[k].shape) != tuple(v.shape):
            raise ValueError(f"tensor '{k}': expected {list(own[k].shape)}, got {list(v.shape)}")
    missing = sorted(set(own) - set(ours))
    if strict and missing:
        raise KeyError(f"missing ALBERT tensors: {missing}")
    text_encoder.load_state_dict(ours, strict=False)
    return sorted(ours)
