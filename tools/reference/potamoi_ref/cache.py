"""Preprocessed-input cache for training on a slow CPU (a helper beside data.py).

`data.WaterVGDataset` decodes the JPEG, builds the RVP map point by point (Python loop),
decodes the RLE union mask and resizes everything on every access. On a 2-core machine that
is a large share of an iteration, so this module does it once per sample, at one input size,
and stores the *pre-normalisation* results:

  image.u8    [N, H, W, 3] uint8   preprocess.resize_image(rgb, input_size, resize)  (RGB)
  mask.u8     [N, H, W]    uint8   data.mask_to_input(union mask, geometry)
  rvp_*.npy   sparse RVP:  for sample i, pixels rvp_off[i]:rvp_off[i+1] of
              rvp_idx (int32 row*W+col) and rvp_val (float32 [K, 3]) = the nonzero pixels of
              preprocess.build_rvp(...) with rvp_norm mode "none" (raw physical units)
  index.json  ids, frames, prompts, orig_hw, group keys, original boxes, input size, resize

`CachedWaterVGDataset` returns exactly the items of `data.WaterVGDataset` (same keys, same
values: the image is normalised with preprocess.normalize_image at load time, the RVP map
is rebuilt densely from its exact float32 nonzero pixels, boxes/geometry are recomputed,
tokens come from the live tokenizer). `check_cache` compares the two bit for bit.

Build (parallel over a slice of the samples, then merge):
  cd tools/reference
  /usr/bin/python3 -m potamoi_ref.cache build --data DIR --cache DIR/cache_128x256 --size 128 256
  /usr/bin/python3 -m potamoi_ref.cache check --data DIR --cache DIR/cache_128x256 --n 20
Training with it: tools/reference/train_cached.py (train.py's CLI plus --cache DIR).
"""

import argparse
import json
import os
import sys
import time

import numpy as np

from . import data as D
from . import preprocess

VERSION = 1
SPLITS = ("train", "val", "test")


def _all_ids(root):
    ids = []
    for s in SPLITS:
        p = os.path.join(root, "splits", f"{s}.txt")
        if os.path.exists(p):
            ids += D.read_split(root, s)
    return ids


def _cfg_for(input_hw, resize="stretch"):
    return {"input_size": [int(input_hw[0]), int(input_hw[1])], "resize": resize,
            "rvp_norm": {"mode": "none", "mean": [0, 0, 0], "std": [1, 1, 1]}}


def build_part(root, cache_dir, input_hw, resize, part, nparts, log=print):
    """Preprocesses samples part::nparts of all split ids into cache_dir/part<k>.npz."""
    ids = _all_ids(root)
    mine = list(range(part, len(ids), nparts))
    h, w = input_hw
    cfg = _cfg_for(input_hw, resize)
    imgs = np.zeros((len(mine), h, w, 3), np.uint8)
    masks = np.zeros((len(mine), h, w), np.uint8)
    rvp_idx, rvp_val, rvp_cnt, meta = [], [], [], []
    t0 = time.time()
    for j, i in enumerate(mine):
        ann = D.read_annotation(root, ids[i])
        h0, w0 = int(ann["image_size"][0]), int(ann["image_size"][1])
        frame = ann["frame"]
        rgb = D.load_image_rgb(os.path.join(root, "image", f"{frame}.jpg"))
        if rgb.shape[:2] != (h0, w0):
            raise D.DatasetError(f"{ann['id']}: image is {rgb.shape[1]}x{rgb.shape[0]}, annotation says {w0}x{h0}")
        img, geom = preprocess.resize_image(rgb, (h, w), resize)
        imgs[j] = img
        masks[j] = D.mask_to_input(D.rle_decode(D.union_mask_rle(ann)), geom)
        rvp = D.load_rvp(root, frame, (h0, w0), cfg)
        nz = np.flatnonzero((rvp != 0).any(0).reshape(-1))
        rvp_idx.append(nz.astype(np.int32))
        rvp_val.append(rvp.reshape(3, -1)[:, nz].T.astype(np.float32))
        rvp_cnt.append(len(nz))
        meta.append({"id": ann["id"], "frame": frame, "prompt": ann["prompt"], "orig_hw": [h0, w0],
                     "boxes": D.gt_boxes(ann).tolist(), **D.group_keys(ann)})
        if (j + 1) % 500 == 0:
            log(f"part {part}/{nparts}: {j + 1}/{len(mine)} ({(j + 1) / (time.time() - t0):.1f} samples/s)")
    os.makedirs(cache_dir, exist_ok=True)
    np.savez(os.path.join(cache_dir, f"part{part}.npz"), pos=np.asarray(mine, np.int64), imgs=imgs, masks=masks,
             rvp_idx=np.concatenate(rvp_idx) if rvp_idx else np.zeros(0, np.int32),
             rvp_val=np.concatenate(rvp_val) if rvp_val else np.zeros((0, 3), np.float32),
             rvp_cnt=np.asarray(rvp_cnt, np.int64))
    with open(os.path.join(cache_dir, f"part{part}.json"), "w") as f:
        json.dump(meta, f)
    log(f"part {part}/{nparts}: done, {len(mine)} samples in {time.time() - t0:.0f} s")


def merge(root, cache_dir, input_hw, resize, nparts):
    """Merges part*.npz into the memmaps + index.json (sample order = train, val, test ids)."""
    ids = _all_ids(root)
    n = len(ids)
    h, w = input_hw
    imgs = np.lib.format.open_memmap(os.path.join(cache_dir, "image.npy"), "w+", np.uint8, (n, h, w, 3))
    masks = np.lib.format.open_memmap(os.path.join(cache_dir, "mask.npy"), "w+", np.uint8, (n, h, w))
    meta = [None] * n
    idx_parts, val_parts, cnt = [None] * n, [None] * n, np.zeros(n, np.int64)
    for k in range(nparts):
        with open(os.path.join(cache_dir, f"part{k}.json")) as f:
            m = json.load(f)
        # One array of one part in memory at a time (NpzFile re-reads an array on every
        # access, so each is read once): a part's images alone are ~10 GB at 448 x 768.
        with np.load(os.path.join(cache_dir, f"part{k}.npz")) as zf:
            pos = zf["pos"]
            imgs[pos] = zf["imgs"]
            masks[pos] = zf["masks"]
            rvp_idx, rvp_val = zf["rvp_idx"], zf["rvp_val"]
            off = np.concatenate([[0], np.cumsum(zf["rvp_cnt"])])
        for j, i in enumerate(pos.tolist()):
            idx_parts[i] = rvp_idx[off[j]:off[j + 1]]
            val_parts[i] = rvp_val[off[j]:off[j + 1]]
            cnt[i] = off[j + 1] - off[j]
            meta[i] = m[j]
        del rvp_idx, rvp_val
        # Each part goes once it is in the memmaps (flushed): the disk peak is the cache plus
        # one part, not twice the cache (27 GB at 640 x 1152). A merge cut short leaves no
        # index.json, so the cache is built again.
        imgs.flush()
        masks.flush()
        os.remove(os.path.join(cache_dir, f"part{k}.npz"))
    if any(x is None for x in meta):
        raise ValueError("cache merge: some samples are missing from the parts")
    np.save(os.path.join(cache_dir, "rvp_idx.npy"), np.concatenate(idx_parts))
    np.save(os.path.join(cache_dir, "rvp_val.npy"), np.concatenate(val_parts))
    np.save(os.path.join(cache_dir, "rvp_off.npy"), np.concatenate([[0], np.cumsum(cnt)]).astype(np.int64))
    info = D.read_dataset_info(root)
    with open(os.path.join(cache_dir, "index.json"), "w") as f:
        json.dump({"version": VERSION, "root": os.path.abspath(root), "dataset": info,
                   "input_size": [h, w], "resize": resize, "samples": meta}, f)
    for k in range(nparts):
        os.remove(os.path.join(cache_dir, f"part{k}.json"))


class Cache:
    def __init__(self, cache_dir):
        with open(os.path.join(cache_dir, "index.json")) as f:
            self.index = json.load(f)
        self.input_hw = tuple(self.index["input_size"])
        self.resize = self.index["resize"]
        self.images = np.load(os.path.join(cache_dir, "image.npy"), mmap_mode="r")
        self.masks = np.load(os.path.join(cache_dir, "mask.npy"), mmap_mode="r")
        self.rvp_idx = np.load(os.path.join(cache_dir, "rvp_idx.npy"))
        self.rvp_val = np.load(os.path.join(cache_dir, "rvp_val.npy"))
        self.rvp_off = np.load(os.path.join(cache_dir, "rvp_off.npy"))
        self.pos = {m["id"]: i for i, m in enumerate(self.index["samples"])}

    def usable_for(self, cfg):
        return (tuple(cfg["input_size"]) == self.input_hw and cfg["resize"] == self.resize
                and cfg["rvp_norm"]["mode"] == "none")

    def rvp(self, i):
        h, w = self.input_hw
        out = np.zeros((3, h * w), np.float32)
        a, b = self.rvp_off[i], self.rvp_off[i + 1]
        out[:, self.rvp_idx[a:b]] = self.rvp_val[a:b].T
        return out.reshape(3, h, w)


class CachedWaterVGDataset(D.WaterVGDataset):
    """data.WaterVGDataset reading the preprocessed cache (same items, bit for bit)."""

    def __init__(self, root, split, cfg, tokenizer, ids=None, cache=None):
        super().__init__(root, split, cfg, tokenizer, ids=ids)
        if cache is None or not cache.usable_for(cfg):
            raise ValueError("cache does not match the config (input_size / resize / rvp_norm)")
        self.cache = cache
        missing = [s for s in self.ids if s not in cache.pos]
        if missing:
            raise ValueError(f"{len(missing)} sample(s) of split '{split}' not in the cache, e.g. {missing[0]}")

    def __getitem__(self, i):
        import torch
        c = self.cache
        k = c.pos[self.ids[i]]
        m = c.index["samples"][k]
        h0, w0 = m["orig_hw"]
        geom = preprocess.Geometry((h0, w0), self.input_hw, self.cfg["resize"])
        image = preprocess.normalize_image(np.asarray(c.images[k]), self.cfg["image_mean"], self.cfg["image_std"])
        rvp = np.zeros((3, *self.input_hw), np.float32) if self.vision_only else c.rvp(k)
        ids, attn, truncated = self.tokenizer.encode(m["prompt"])
        boxes0 = np.asarray(m["boxes"], dtype=np.float64).reshape(-1, 4)
        item = {
            "image": torch.from_numpy(np.ascontiguousarray(image, dtype=np.float32)),
            "rvp": torch.from_numpy(np.ascontiguousarray(rvp, dtype=np.float32)),
            "input_ids": torch.as_tensor(ids, dtype=torch.int64),
            "attention_mask": torch.as_tensor(attn, dtype=torch.int64),
            "truncated": bool(truncated),
            "boxes": torch.as_tensor(D.boxes_to_input(boxes0, geom), dtype=torch.float32),
            "mask": torch.from_numpy(np.asarray(c.masks[k]).astype(np.int64)),
            "id": m["id"],
            "frame": m["frame"],
            "prompt": m["prompt"],
            "orig_hw": (h0, w0),
            "orig_boxes": boxes0,
            "geometry": geom,
        }
        for key in ("sentence_pattern", "query_type", "waterway"):
            item[key] = m[key]
        return item


def install(cache_dir, log=print):
    """Makes data.WaterVGDataset read from the cache when the config matches it (train.py
    constructs D.WaterVGDataset by name); other configs fall back to the original reader."""
    cache = Cache(cache_dir)
    orig = D.WaterVGDataset

    def factory(root, split, cfg, tokenizer, ids=None):
        # The same folder is not enough: a set regenerated there (another seed) keeps the
        # ids, and the cache would feed the old scenes against the new annotations.
        if (cache.usable_for(cfg) and os.path.abspath(root) == cache.index["root"]
                and cache.index.get("dataset") == D.read_dataset_info(root)):
            return CachedWaterVGDataset(root, split, cfg, tokenizer, ids=ids, cache=cache)
        log(f"cache {cache_dir} does not match this config/dataset; reading the dataset files")
        return orig(root, split, cfg, tokenizer, ids=ids)

    D.WaterVGDataset = factory
    return cache


def check_cache(root, cache_dir, n=20, vision_only=False):
    """Compares n samples per split of the cached and original datasets; returns mismatches."""
    from .config import load_config, validate_config
    from .tokenizer import Tokenizer, train_sentencepiece
    import torch
    cache = Cache(cache_dir)
    cfg = load_config("nano")
    cfg["input_size"] = list(cache.input_hw)
    cfg["vision_only"] = vision_only
    cfg = validate_config(cfg)
    prompts = [D.read_annotation(root, s)["prompt"] for s in D.read_split(root, "train")[:200]]
    tok = Tokenizer(train_sentencepiece(prompts, 200), cfg["max_tokens"])
    bad = []
    for split in SPLITS:
        ids = D.read_split(root, split)
        sel = ids[:n // 2] + ids[-(n - n // 2):]
        a = D.WaterVGDataset(root, split, cfg, tok, ids=sel)
        b = CachedWaterVGDataset(root, split, cfg, tok, ids=sel, cache=cache)
        for i in range(len(sel)):
            x, y = a[i], b[i]
            for k in x:
                if k not in y:
                    bad.append((sel[i], k, "missing"))
                elif isinstance(x[k], torch.Tensor):
                    if x[k].dtype != y[k].dtype or x[k].shape != y[k].shape or not torch.equal(x[k], y[k]):
                        bad.append((sel[i], k, "tensor differs"))
                elif isinstance(x[k], np.ndarray):
                    if not np.array_equal(x[k], y[k]):
                        bad.append((sel[i], k, "array differs"))
                elif isinstance(x[k], preprocess.Geometry):
                    if vars(x[k]) != vars(y[k]):
                        bad.append((sel[i], k, "geometry differs"))
                elif x[k] != y[k]:
                    bad.append((sel[i], k, f"{x[k]!r} != {y[k]!r}"))
    return bad


def main(argv=None):
    p = argparse.ArgumentParser(description="Build or check the preprocessed-input cache.")
    p.add_argument("cmd", choices=["part", "merge", "build", "check"])
    p.add_argument("--data", required=True)
    p.add_argument("--cache", required=True)
    p.add_argument("--size", type=int, nargs=2, metavar=("H", "W"), default=[128, 256])
    p.add_argument("--resize", default="stretch")
    p.add_argument("--part", type=int, default=0)
    p.add_argument("--nparts", type=int, default=1)
    p.add_argument("--n", type=int, default=20)
    p.add_argument("--vision-only", action="store_true")
    a = p.parse_args(argv)
    log = lambda s: print(s, flush=True)  # noqa: E731
    if a.cmd in ("part", "build"):
        parts = range(a.nparts) if a.cmd == "build" else [a.part]
        for k in parts:
            build_part(a.data, a.cache, tuple(a.size), a.resize, k, a.nparts, log)
    if a.cmd in ("merge", "build"):
        merge(a.data, a.cache, tuple(a.size), a.resize, a.nparts)
        log(f"merged into {a.cache}")
    if a.cmd == "check":
        bad = check_cache(a.data, a.cache, a.n, a.vision_only)
        for b in bad[:20]:
            log(f"MISMATCH {b}")
        log(f"check: {len(bad)} mismatch(es)")
        return 1 if bad else 0
    return 0


if __name__ == "__main__":
    sys.exit(main())
