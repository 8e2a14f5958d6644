"""WaterVG-format dataset reader for training and evaluation (docs/dataset.md).

Pieces:
  * COCO RLE (compressed string and list forms, column-major runs starting with zeros):
    `rle_decode`, `rle_encode`, `compress_counts`, `decompress_counts`, `rle_area`.
  * Dataset files: `read_dataset_info`, `read_split`, `read_annotation`, `read_radar_csv`
    (calibration files are parsed by preprocess.parse_calib).
  * `WaterVGDataset`: a torch Dataset that turns a sample into model inputs and targets at
    the model's input size (stretch resize, no letterbox, no flip), and `collate`.

Model-side preprocessing (resize + normalisation, RVP map, tokenization) comes from the
reference's preprocess.py / tokenizer.py, so training sees what the C++ engine sees.
"""

import json
import os

import numpy as np

FORMAT = "watervg-1"
SENTENCE_PATTERNS = ("statement_egocentric", "statement_imperative", "question", "exclamation")
QUERY_TYPES = ("exact_features", "partial_features", "number", "category")
WATERWAYS = ("canal", "river", "lake", "moat")
LIGHTINGS = ("day", "dusk", "night", "fog")
CATEGORIES = ("pier", "buoy", "sailor", "ship", "boat", "pleasure_boat", "kayak", "rubbish")


class DatasetError(ValueError):
    pass


# ---------------------------------------------------------------------------------------
# COCO RLE
# ---------------------------------------------------------------------------------------

def compress_counts(counts):
    """Run lengths -> pycocotools' compressed string (LEB128-like, 5 bits per char, +48).

    From the third run on, each value is stored as the difference to the run two places
    before it (same colour); values are signed, chunks little-endian, bit 0x20 = "more".
    """
    out = []
    for i, x in enumerate(counts):
        x = int(x)
        if i > 2:
            x -= int(counts[i - 2])
        more = True
        while more:
            c = x & 0x1F
            x >>= 5  # arithmetic shift (Python ints are signed)
            more = (x != -1) if (c & 0x10) else (x != 0)
            if more:
                c |= 0x20
            out.append(chr(c + 48))
    return "".join(out)


def decompress_counts(s):
    """pycocotools' compressed string -> list of run lengths. Raises DatasetError."""
    if isinstance(s, bytes):
        s = s.decode("ascii")
    counts = []
    p, n = 0, len(s)
    while p < n:
        x, k, more = 0, 0, True
        while more:
            if p >= n:
                raise DatasetError("RLE string ends inside a value")
            c = ord(s[p]) - 48
            if c < 0 or c > 63:
                raise DatasetError(f"RLE string has an invalid character {s[p]!r}")
            x |= (c & 0x1F) << (5 * k)
            more = bool(c & 0x20)
            p += 1
            k += 1
            if not more and (c & 0x10):
                x |= -1 << (5 * k)
        if len(counts) > 2:
            x += counts[-2]
        if x < 0:
            raise DatasetError("RLE string decodes to a negative run")
        counts.append(x)
    return counts


def rle_counts(rle):
    """The run-length list of an RLE dict (either counts form)."""
    c = rle["counts"]
    if isinstance(c, (str, bytes)):
        return decompress_counts(c)
    return [int(v) for v in c]


def rle_decode(rle):
    """RLE dict {'size': [h, w], 'counts': str | list} -> uint8 mask [h, w] of 0/1."""
    h, w = int(rle["size"][0]), int(rle["size"][1])
    counts = rle_counts(rle)
    if sum(counts) != h * w:
        raise DatasetError(f"RLE counts sum to {sum(counts)}, expected {h}*{w}={h * w}")
    vals = np.zeros(len(counts), dtype=np.uint8)
    vals[1::2] = 1
    flat = np.repeat(vals, np.asarray(counts, dtype=np.int64))
    return flat.reshape(w, h).T.copy()  # column-major flattening


def rle_encode(mask, compressed=True):
    """Binary mask [h, w] (nonzero = foreground) -> RLE dict (compressed string by default)."""
    m = np.asarray(mask)
    h, w = m.shape
    flat = (m.T.reshape(-1) != 0).astype(np.int8)
    if flat.size == 0:
        counts = [0]
    else:
        change = np.flatnonzero(np.diff(flat)) + 1
        bounds = np.concatenate([[0], change, [flat.size]])
        counts = np.diff(bounds).tolist()
        if flat[0] == 1:
            counts = [0] + counts
    return {"size": [int(h), int(w)], "counts": compress_counts(counts) if compressed else counts}


def rle_area(rle):
    return int(sum(rle_counts(rle)[1::2]))


def empty_rle(h, w):
    return {"size": [int(h), int(w)], "counts": compress_counts([int(h) * int(w)])}


# ---------------------------------------------------------------------------------------
# Files
# ---------------------------------------------------------------------------------------

def read_dataset_info(root):
    path = os.path.join(root, "dataset.json")
    try:
        with open(path) as f:
            info = json.load(f)
    except FileNotFoundError:
        raise DatasetError(f"{path}: not found (is '{root}' a WaterVG-format dataset?)") from None
    if info.get("format") != FORMAT:
        raise DatasetError(f"{path}: format {info.get('format')!r}, expected {FORMAT!r}")
    return info


def read_split(root, split):
    path = os.path.join(root, "splits", f"{split}.txt")
    if not os.path.exists(path):
        raise DatasetError(f"{path}: split '{split}' not found")
    with open(path) as f:
        return [ln.strip() for ln in f if ln.strip()]


def read_annotation(root, sample_id):
    path = os.path.join(root, "annotations", f"{sample_id}.json")
    with open(path) as f:
        ann = json.load(f)
    for k in ("id", "frame", "prompt", "image_size", "targets"):
        if k not in ann:
            raise DatasetError(f"{path}: missing key '{k}'")
    return ann


def union_mask_rle(ann):
    """The annotation's union mask RLE (built from the targets when absent)."""
    if ann.get("mask") is not None:
        return ann["mask"]
    h, w = ann["image_size"]
    m = np.zeros((h, w), np.uint8)
    for t in ann["targets"]:
        if t.get("mask") is not None:
            m |= rle_decode(t["mask"])
    return rle_encode(m)


def gt_boxes(ann):
    """Target boxes [N, 4] float64, x1 y1 x2 y2 in original pixels."""
    b = [t["box"] for t in ann["targets"]]
    return np.asarray(b, dtype=np.float64).reshape(-1, 4)


# The columns read, as data/radar_csv.cc reads them: the required ones, and the optional
# ones with their defaults when absent. Others (a text column, say) are not read.
_RADAR_REQUIRED = ("range", "doppler", "azimuth", "elevation", "power", "x", "y", "z")
_RADAR_OPTIONAL = {"timestamp": 0.0, "comp_height": 0.0, "comp_velocity": 0.0, "u": -1.0,
                   "v": -1.0, "label": -1.0, "instance": -1.0}


def read_radar_csv(path):
    """Radar CSV -> dict column name -> float64 array, columns looked up by name as the C++
    reader does: a UTF-8 byte-order mark skipped, "rcs" read as "power" only without one,
    other columns ignored, absent optional ones filled with their defaults."""
    with open(path, encoding="utf-8-sig") as f:
        lines = [ln.strip() for ln in f if ln.strip()]
    if not lines:
        raise DatasetError(f"{path}: no header")
    header = [h.strip() for h in lines[0].split(",")]
    rows = [[v.strip() for v in ln.split(",")] for ln in lines[1:]]
    for i, r in enumerate(rows):
        if len(r) != len(header):
            raise DatasetError(f"{path}: row {i + 1} has {len(r)} fields, the header {len(header)}")
    index = {h: i for i, h in reversed(list(enumerate(header)))}  # the first of a name
    if "power" not in index and "rcs" in index:
        index["power"] = index["rcs"]
    miss = [k for k in _RADAR_REQUIRED if k not in index]
    if miss:
        raise DatasetError(f"{path}: header lacks column(s) {miss}")
    cols = {}
    for name in _RADAR_REQUIRED + tuple(_RADAR_OPTIONAL):
        if name in index:
            try:
                cols[name] = np.asarray([float(r[index[name]]) for r in rows], np.float64)
            except ValueError as e:
                raise DatasetError(f"{path}: column '{name}': {e}")
        else:
            cols[name] = np.full(len(rows), _RADAR_OPTIONAL[name], np.float64)
    return cols


def group_keys(ann):
    """Per-sample grouping attributes used by the per-group metric tables."""
    return {
        "sentence_pattern": ann.get("sentence_pattern", "unknown"),
        "query_type": ann.get("query_type", "unknown"),
        "waterway": ann.get("waterway", "unknown"),
    }


# ---------------------------------------------------------------------------------------
# Model-side preprocessing (delegated to the reference's preprocess.py)
# ---------------------------------------------------------------------------------------

def load_image_rgb(path):
    import cv2
    # EXIF orientation ignored: the calibration and the annotations refer to the stored
    # pixel grid (data/image_read.h says why; the engine decodes the same way).
    img = cv2.imread(path, cv2.IMREAD_COLOR | cv2.IMREAD_IGNORE_ORIENTATION)
    if img is None:
        raise DatasetError(f"{path}: cannot read image")
    return cv2.cvtColor(img, cv2.COLOR_BGR2RGB)


def mask_to_input(mask, geometry):
    """Original-size 0/1 mask -> input-size mask (nearest; zero padding for letterbox)."""
    import cv2
    g = geometry
    out = np.zeros((g.h, g.w), np.uint8)
    out[g.top:g.top + g.nh, g.left:g.left + g.nw] = cv2.resize(
        np.ascontiguousarray(mask, dtype=np.uint8), (g.nw, g.nh), interpolation=cv2.INTER_NEAREST)
    return out


def boxes_to_input(boxes, geometry):
    """xyxy boxes in original pixels -> input pixels (stretch: scaled per axis)."""
    b = np.asarray(boxes, dtype=np.float64).reshape(-1, 4)
    x1, y1 = geometry.to_input(b[:, 0], b[:, 1])
    x2, y2 = geometry.to_input(b[:, 2], b[:, 3])
    return np.stack([x1, y1, x2, y2], 1).reshape(-1, 4)


def radar_points(cols):
    """CSV columns -> [N, 6] (x, y, z, comp_velocity, power, range) for preprocess.build_rvp."""
    need = ("x", "y", "z", "comp_velocity", "power")
    miss = [k for k in need if k not in cols]
    if miss:
        raise DatasetError(f"radar CSV lacks column(s) {miss}")
    n = len(cols["x"])
    rng = cols["range"] if "range" in cols else np.sqrt(cols["x"] ** 2 + cols["y"] ** 2 + cols["z"] ** 2)
    return np.stack([cols[k] for k in need] + [rng], 1).reshape(n, 6)


def load_rvp(root, frame, orig_hw, cfg):
    from . import preprocess
    with open(os.path.join(root, "calib", f"{frame}.txt")) as f:
        t, p = preprocess.parse_calib(f.read())
    pts = radar_points(read_radar_csv(os.path.join(root, "radar", f"{frame}.csv")))
    return preprocess.build_rvp(pts, t, p, orig_hw, cfg)


# ---------------------------------------------------------------------------------------
# torch Dataset
# ---------------------------------------------------------------------------------------

class WaterVGDataset:
    """Samples of one split as model inputs/targets at cfg["input_size"] (cfg["resize"],
    stretch for every shipped config; never flipped).

    Item (dict):
      image [3, H, W] float32 (normalised), rvp [3, H, W] float32 (zeros if vision_only),
      input_ids [L] int64, attention_mask [L] int64, truncated (bool),
      boxes [N, 4] float32 (input pixels, xyxy), mask [H, W] int64 (0/1 union),
      id, frame, prompt, orig_hw (H0, W0), orig_boxes [N, 4] float64, geometry
      (preprocess.Geometry), and the group keys sentence_pattern, query_type, waterway.
    """

    def __init__(self, root, split, cfg, tokenizer, ids=None):
        self.root = root
        self.info = read_dataset_info(root)
        self.split = split
        self.cfg = cfg
        self.input_hw = tuple(cfg["input_size"])
        self.ids = list(ids) if ids is not None else read_split(root, split)
        self.tokenizer = tokenizer
        self.vision_only = bool(cfg.get("vision_only", False))

    def __len__(self):
        return len(self.ids)

    def annotation(self, i):
        return read_annotation(self.root, self.ids[i])

    def __getitem__(self, i):
        import torch
        from . import preprocess
        ann = self.annotation(i)
        h0, w0 = int(ann["image_size"][0]), int(ann["image_size"][1])
        frame = ann["frame"]
        rgb = load_image_rgb(os.path.join(self.root, "image", f"{frame}.jpg"))
        if rgb.shape[:2] != (h0, w0):
            raise DatasetError(f"{ann['id']}: image is {rgb.shape[1]}x{rgb.shape[0]}, annotation says {w0}x{h0}")
        image, geom = preprocess.preprocess_image(rgb, self.cfg)
        if self.vision_only:
            rvp = np.zeros((3, *self.input_hw), np.float32)
        else:
            rvp = load_rvp(self.root, frame, (h0, w0), self.cfg)
        ids, attn, truncated = self.tokenizer.encode(ann["prompt"])
        boxes0 = gt_boxes(ann)
        mask = mask_to_input(rle_decode(union_mask_rle(ann)), geom)
        item = {
            "image": torch.from_numpy(np.ascontiguousarray(image, dtype=np.float32)),
            "rvp": torch.from_numpy(np.ascontiguousarray(rvp, dtype=np.float32)),
            "input_ids": torch.as_tensor(ids, dtype=torch.int64),
            "attention_mask": torch.as_tensor(attn, dtype=torch.int64),
            "truncated": bool(truncated),
            "boxes": torch.as_tensor(boxes_to_input(boxes0, geom), dtype=torch.float32),
            "mask": torch.from_numpy(mask.astype(np.int64)),
            "id": ann["id"],
            "frame": frame,
            "prompt": ann["prompt"],
            "orig_hw": (h0, w0),
            "orig_boxes": boxes0,
            "geometry": geom,
        }
        item.update(group_keys(ann))
        return item


TENSOR_KEYS = ("image", "rvp", "input_ids", "attention_mask", "mask")


def collate(items):
    """Stacks the tensors; pads boxes to [B, M, 4] with a validity mask gt_valid [B, M]."""
    import torch
    out = {k: torch.stack([it[k] for it in items]) for k in TENSOR_KEYS}
    m = max([len(it["boxes"]) for it in items] + [1])
    boxes = torch.zeros(len(items), m, 4)
    valid = torch.zeros(len(items), m, dtype=torch.bool)
    for b, it in enumerate(items):
        n = len(it["boxes"])
        boxes[b, :n] = it["boxes"]
        valid[b, :n] = True
    out["boxes"] = boxes
    out["gt_valid"] = valid
    for k in items[0]:
        if k not in out and k != "boxes":
            out[k] = [it[k] for it in items]
    return out
