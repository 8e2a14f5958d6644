"""Model configurations as data.

A configuration is a JSON object with a fixed set of keys (see SCHEMA). Files live in
tools/reference/configs/<name>.json and are chosen by name. Unknown keys, missing keys and
ill-typed values are rejected with a message naming the key.
"""

import copy
import json
import os

CONFIG_DIR = os.path.join(os.path.dirname(os.path.dirname(os.path.abspath(__file__))), "configs")

# Each entry: key -> type tag or nested schema. Type tags: "int", "float", "bool", "str",
# "list[int]", "list[float]", "list[str]", "list[bool]", or a tuple of allowed strings.
SCHEMA = {
    "name": "str",
    "input_size": "list[int]",            # [H, W]
    "resize": ("stretch", "letterbox"),
    "image_mean": "list[float]",
    "image_std": "list[float]",
    "rvp_norm": {
        "mode": ("none", "nonempty_standardize"),
        "mean": "list[float]",             # per channel (range, velocity, power)
        "std": "list[float]",
    },
    "max_tokens": "int",
    "vision_only": "bool",
    "image_encoder": {
        "layers": "list[int]",
        "dims": "list[int]",
        "mlp_ratio": "float",
        "mixers": "list[str]",             # "R" (RepMixer) or "A" (attention), per stage
        "repcpe": "list[bool]",            # RepCPE before the stage's blocks
        "down_patch_size": "int",
        "down_stride": "int",
        "repmixer_kernel": "int",
        "cpe_kernel": "int",
        "attn_head_dim": "int",
        "layer_scale_init": "float",
    },
    "radar_encoder": {
        "stem_dims": "list[int]",
        "dims": "list[int]",
        "strides": "list[int]",
    },
    "text_encoder": {
        "vocab_size": "int",
        "embedding_size": "int",
        "hidden_size": "int",
        "num_attention_heads": "int",
        "intermediate_size": "int",
        "num_hidden_layers": "int",
        "max_position_embeddings": "int",
        "type_vocab_size": "int",
        "layer_norm_eps": "float",
        "hidden_act": ("gelu_new",),
        "pooler": "bool",
    },
    "mhsca": {
        "mode": ("mhsca", "mhca"),
        "heads": "list[int]",              # per fused stage (image stages 2, 3, 4)
        "agent_size": "int",
    },
    "pan": {
        "option": ("A",),
        "r4": "int", "n3": "int", "r3": "int", "p2": "int", "down2": "int",
        "p3": "int", "down3": "int", "p4": "int", "down4": "int", "p5": "int",
        "repblock_n": "int",
    },
    "rec_head": {
        "reg_max": "int",
        "nc": "int",
        "c2": "int",
        "c3": "int",
        "box_bias_init": "float",
    },
    "res_head": {
        "cm_out_ch": "int",
        "cm_bins": "list[int]",
        "arm_out_chs": "list[int]",        # for x8, x16, x32
        "seg_head_inter_chs": "list[int]",
        "num_classes": "int",
    },
}


# Keys a config may leave out (older files, and the argmax default), with their types.
OPTIONAL = {
    "radar_encoder": {
        # ARW's channel weights: the paper's softmax over C (each ~1/C), or that softmax
        # times C (mean 1), which keeps the radar features' scale (docs/model-format.md).
        "arw_channel_weights": ("softmax", "scaled_softmax"),
    },
    "rec_head": {
        "nms_iou_threshold": "float",  # NMS drops a box whose IoU with a better one exceeds it
        "score_threshold": "float",    # boxes scoring above it answer a request that names none
        # The nested-box suppression after NMS (decode.suppress_nested; the engine's too).
        "nested_factor": "float",
        "nested_cover": "float",
        "nested_area_ratio": "float",
        "nested_score_ratio": "float",
        # The daemon's radar check (engine/post/radar_check.h; the reference does not run it).
        "radar_mismatch_factor": "float",
        "radar_velocity_tolerance_mps": "float",
        "radar_order_factor": "float",
        "radar_order_candidate_ratio": "float",
        "radar_slow_factor": "float",
        "radar_crossing_max_radial_mps": "float",
        # Its position check (engine/post/position_check.h).
        "position_mismatch_factor": "float",
        "position_order_factor": "float",
        "position_order_candidate_ratio": "float",
        # Its colour check (engine/post/color_check.h).
        "color_mismatch_factor": "float",
        "color_share_ratio": "float",
        "color_min_share": "float",
        "color_candidate_ratio": "float",
        # Its count check (engine/post/count_check.h).
        "count_beyond_factor": "float",
    },
    "res_head": {
        "mask_threshold": "float",     # foreground probability above which a pixel is fg
    },
}
MASK_THRESHOLD_DEFAULT = 0.5
NMS_IOU_THRESHOLD_DEFAULT = 0.7  # YOLOv8's
SCORE_THRESHOLD_DEFAULT = 0.25   # YOLOv8's deployment default
ARW_CHANNEL_WEIGHTS_DEFAULT = "softmax"
# The nested-box suppression after NMS (engine/post/box_decode.h; engine/model/config.h's
# defaults: on for every model unless its config says rec_head.nested_factor 1).
NESTED_DEFAULTS = {"factor": 0.6, "cover": 0.7, "area_ratio": 0.9, "score_ratio": 0.5}
# engine/post/radar_check.h's RadarCheckParams defaults, under their config names.
RADAR_CHECK_DEFAULTS = {"mismatch_factor": 0.1, "velocity_tolerance_mps": 0.3,
                        "order_factor": 0.3, "order_candidate_ratio": 0.1, "slow_factor": 0.3,
                        "crossing_max_radial_mps": 0.8}
# engine/post/position_check.h's PositionCheckParams defaults, likewise.
POSITION_CHECK_DEFAULTS = {"mismatch_factor": 0.1, "order_factor": 0.3,
                           "order_candidate_ratio": 0.1}
# engine/post/color_check.h's ColorCheckParams defaults, likewise.
COLOR_CHECK_DEFAULTS = {"mismatch_factor": 0.1, "share_ratio": 0.25, "min_share": 0.2,
                        "candidate_ratio": 0.1}
# engine/post/count_check.h's CountCheckParams default, likewise.
COUNT_CHECK_DEFAULTS = {"beyond_factor": 0.5}


def arw_scaled_softmax(cfg):
    """True when ARW's channel weights are C x softmax (config radar_encoder.arw_channel_weights)."""
    return cfg["radar_encoder"].get("arw_channel_weights", ARW_CHANNEL_WEIGHTS_DEFAULT) == "scaled_softmax"


def mask_threshold(cfg):
    """The model's foreground-probability threshold (0.5 = the argmax)."""
    return float(cfg["res_head"].get("mask_threshold", MASK_THRESHOLD_DEFAULT))


def nms_iou_threshold(cfg):
    """The model's NMS IoU threshold (requests that name none get it)."""
    return float(cfg["rec_head"].get("nms_iou_threshold", NMS_IOU_THRESHOLD_DEFAULT))


def nested_params(cfg):
    """The nested-box suppression's values of a model (decode.suppress_nested's keywords):
    config rec_head.nested_<key>, else NESTED_DEFAULTS (on)."""
    return _check_params(cfg, "nested_", NESTED_DEFAULTS)


def score_threshold(cfg):
    """The model's serving score threshold (requests that name none get it)."""
    return float(cfg["rec_head"].get("score_threshold", SCORE_THRESHOLD_DEFAULT))


def _check_params(cfg, prefix, defaults):
    """A prompt check's values of a model: config rec_head.<prefix><key>, else the default."""
    rec = cfg["rec_head"]
    return {k: float(rec.get(prefix + k, v)) for k, v in defaults.items()}


# Each as its mirror's factors() takes them (radar_check.py, position_check.py, ...).
def radar_check_params(cfg):
    return _check_params(cfg, "radar_", RADAR_CHECK_DEFAULTS)


def position_check_params(cfg):
    return _check_params(cfg, "position_", POSITION_CHECK_DEFAULTS)


def color_check_params(cfg):
    return _check_params(cfg, "color_", COLOR_CHECK_DEFAULTS)


def count_check_params(cfg):
    return _check_params(cfg, "count_", COUNT_CHECK_DEFAULTS)


class ConfigError(ValueError):
    pass


def _check_value(path, tag, value):
    if isinstance(tag, tuple):
        if value not in tag:
            raise ConfigError(f"config key '{path}': expected one of {list(tag)}, got {value!r}")
        return
    scalar = {"int": int, "float": (int, float), "bool": bool, "str": str}
    if tag.startswith("list["):
        inner = tag[5:-1]
        if not isinstance(value, list):
            raise ConfigError(f"config key '{path}': expected a list of {inner}, got {value!r}")
        for i, v in enumerate(value):
            _check_value(f"{path}[{i}]", inner, v)
        return
    ok = isinstance(value, scalar[tag])
    if tag in ("int", "float") and isinstance(value, bool):
        ok = False
    if not ok:
        raise ConfigError(f"config key '{path}': expected {tag}, got {value!r}")


def _validate(obj, schema, prefix="", optional=None):
    optional = optional or {}
    if not isinstance(obj, dict):
        raise ConfigError(f"config key '{prefix or '<root>'}': expected an object")
    unknown = sorted(set(obj) - set(schema) - set(optional))
    if unknown:
        raise ConfigError(f"unknown config key(s) {', '.join(repr(prefix + k) for k in unknown)}; "
                          f"allowed at this level: {sorted(set(schema) | set(optional))}")
    missing = sorted(set(schema) - set(obj))
    if missing:
        raise ConfigError(f"missing config key(s) {', '.join(repr(prefix + k) for k in missing)}")
    for k, tag in schema.items():
        if isinstance(tag, dict):
            _validate(obj[k], tag, prefix + k + ".", OPTIONAL.get(k) if not prefix else None)
        else:
            _check_value(prefix + k, tag, obj[k])
    for k, tag in optional.items():
        if k in obj:
            _check_value(prefix + k, tag, obj[k])


def _check_consistency(c):
    ie, re_, te, ms = c["image_encoder"], c["radar_encoder"], c["text_encoder"], c["mhsca"]
    def need(cond, msg):
        if not cond:
            raise ConfigError(msg)
    need(len(c["input_size"]) == 2, "config key 'input_size': expected [H, W]")
    h, w = c["input_size"]
    need(h % 64 == 0 and w % 64 == 0, f"config key 'input_size': H and W must be multiples of 64, got {h}x{w}")
    for k in ("layers", "dims", "mixers", "repcpe"):
        need(len(ie[k]) == 4, f"config key 'image_encoder.{k}': expected 4 entries")
    need(all(m in ("R", "A") for m in ie["mixers"]), "config key 'image_encoder.mixers': entries must be 'R' or 'A'")
    for i, m in enumerate(ie["mixers"]):
        if m == "A":
            need(ie["dims"][i] % ie["attn_head_dim"] == 0, "image_encoder dims must be multiples of attn_head_dim")
    need(ie["down_stride"] == 2, "config key 'image_encoder.down_stride': only 2 is supported")
    need(len(re_["stem_dims"]) == 2, "config key 'radar_encoder.stem_dims': expected 2 entries")
    need(re_["dims"] == ie["dims"], "config key 'radar_encoder.dims' must equal image_encoder.dims (fusion by add)")
    need(re_["strides"] == [1, 2, 2, 2], "config key 'radar_encoder.strides': only [1, 2, 2, 2] is supported")
    need(te["hidden_size"] % te["num_attention_heads"] == 0, "text_encoder.hidden_size must divide by heads")
    need(te["max_position_embeddings"] >= c["max_tokens"], "text_encoder.max_position_embeddings < max_tokens")
    need(len(ms["heads"]) == 3, "config key 'mhsca.heads': expected 3 entries")
    for i, hh in enumerate(ms["heads"]):
        need(ie["dims"][i + 1] % hh == 0, f"mhsca.heads[{i}] must divide image_encoder.dims[{i + 1}]")
    need(0 < nms_iou_threshold(c) <= 1, "config key 'rec_head.nms_iou_threshold' must be in (0, 1]")
    need(0 < score_threshold(c) < 1, "config key 'rec_head.score_threshold' must be in (0, 1)")
    for prefix, values in (("radar_", radar_check_params(c)), ("position_", position_check_params(c))):
        for key in ("mismatch_factor", "order_factor"):
            need(0 < values[key] <= 1, f"config key 'rec_head.{prefix}{key}' must be in (0, 1]")
        need(0 <= values["order_candidate_ratio"] <= 1,
             f"config key 'rec_head.{prefix}order_candidate_ratio' must be in [0, 1]")
    cc = color_check_params(c)
    need(0 < cc["mismatch_factor"] <= 1, "config key 'rec_head.color_mismatch_factor' must be in (0, 1]")
    for key in ("share_ratio", "min_share", "candidate_ratio"):
        need(0 <= cc[key] <= 1, f"config key 'rec_head.color_{key}' must be in [0, 1]")
    need(0 < count_check_params(c)["beyond_factor"] <= 1,
         "config key 'rec_head.count_beyond_factor' must be in (0, 1]")
    ns = nested_params(c)
    need(0 < ns["factor"] <= 1, "config key 'rec_head.nested_factor' must be in (0, 1]")
    for key in ("cover", "area_ratio", "score_ratio"):
        need(0 <= ns[key] <= 1, f"config key 'rec_head.nested_{key}' must be in [0, 1]")
    rc = radar_check_params(c)
    need(0 < rc["slow_factor"] <= 1, "config key 'rec_head.radar_slow_factor' must be in (0, 1]")
    for key in ("velocity_tolerance_mps", "crossing_max_radial_mps"):
        need(0 <= rc[key] <= 100, f"config key 'rec_head.radar_{key}' must be in [0, 100]")
    rh = c["res_head"]
    t = mask_threshold(c)
    need(0 < t < 1, "config key 'res_head.mask_threshold' must be in (0, 1)")
    need(1 <= rh["num_classes"] <= 255, "res_head.num_classes must be in [1, 255]")
    need(rh["num_classes"] == 2 or t == MASK_THRESHOLD_DEFAULT,
         "config key 'res_head.mask_threshold' needs res_head.num_classes 2 (else argmax)")
    need(len(rh["arm_out_chs"]) == 3 and len(rh["seg_head_inter_chs"]) == 3, "res_head lists need 3 entries")
    need(len(c["image_mean"]) == 3 and len(c["image_std"]) == 3, "image_mean/image_std need 3 entries")
    rn = c["rvp_norm"]
    need(len(rn["mean"]) == 3 and len(rn["std"]) == 3, "rvp_norm.mean/std need 3 entries")


def validate_config(cfg):
    """Returns a deep copy of cfg after checking it against SCHEMA; raises ConfigError."""
    cfg = copy.deepcopy(cfg)
    _validate(cfg, SCHEMA)
    _check_consistency(cfg)
    return cfg


def config_names():
    return sorted(f[:-5] for f in os.listdir(CONFIG_DIR) if f.endswith(".json"))


def load_config(name_or_path):
    """Loads a configuration by name (configs/<name>.json) or by file path."""
    path = name_or_path
    if not os.path.exists(path):
        path = os.path.join(CONFIG_DIR, name_or_path + ".json")
    if not os.path.exists(path):
        raise ConfigError(f"unknown config '{name_or_path}'; available: {config_names()}")
    with open(path) as f:
        return validate_config(json.load(f))


def config_from_json(text):
    return validate_config(json.loads(text))


def config_to_json(cfg):
    return json.dumps(cfg, sort_keys=True, separators=(",", ":"))


def stage_hw(cfg, stage, input_hw=None):
    """Feature size of image stage `stage` (0-based, stride 4 * 2**stage)."""
    h, w = input_hw or cfg["input_size"]
    s = 4 * 2 ** stage
    return h // s, w // s
