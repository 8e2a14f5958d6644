#!/usr/bin/python3
"""Write parity fixtures for the C++ engine.

  /usr/bin/python3 tools/reference/fixtures.py --out DIR [--seed 0]

DIR receives: model.safetensors (the `tiny` config, random seeded weights, inference form,
F32), tokenizer.model, image0.png / image1.png, calib0.txt / calib1.txt, inputs.safetensors,
outputs.safetensors (every module-boundary tensor of docs/model-format.md §8, plus decoded
boxes and masks), tokenizer_golden.json and index.json describing all of it.
"""

import argparse
import json
import os
import sys

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))

import cv2  # noqa: E402
import numpy as np  # noqa: E402
import torch  # noqa: E402

from potamoi_ref import MODEL_FORMAT  # noqa: E402
from potamoi_ref.checkpoint import export_inference, load_inference  # noqa: E402
from potamoi_ref.config import load_config, nested_params  # noqa: E402
from potamoi_ref.decode import decode_boxes, decode_level_outputs, decode_mask  # noqa: E402
from potamoi_ref.model import Potamoi, randomize_for_testing_  # noqa: E402
from potamoi_ref.preprocess import build_rvp, preprocess_image  # noqa: E402
from potamoi_ref.reparam import reparameterize  # noqa: E402
from potamoi_ref.safetensors_io import save_safetensors  # noqa: E402
from potamoi_ref.tokenizer import Tokenizer, default_tokenizer_bytes  # noqa: E402

PROMPTS = ["the red buoy on the left",
           "find the two small white boats moving towards us at about 25 m, near the pier under the bridge"]
GOLDEN_TEXTS = PROMPTS + ["", "  The  ``Big''  SHIP   ", "a kayak 10, 20, 30 meters away", "naïve café buoy",
                          "[MASK] boat", " ".join(["the red buoy"] * 30)]
IMAGE_SIZES = [(108, 192), (120, 160)]  # (H0, W0): 16:9 and 4:3, so the stretch is anisotropic
# Over twice the tiny config's 128 x 128 input both ways: box-averaged by 2 before the resize.
LARGE_IMAGE_SIZE = (300, 520)


def synthetic_image(h, w, seed):
    rng = np.random.default_rng(seed)
    yy, xx = np.mgrid[0:h, 0:w]
    img = np.stack([(xx * 255 // max(w - 1, 1)), (yy * 255 // max(h - 1, 1)), ((xx + yy) * 3) % 256], -1)
    img = img.astype(np.float64)
    for _ in range(4):
        cy, cx, r = rng.integers(0, h), rng.integers(0, w), rng.integers(5, 20)
        img[(yy - cy) ** 2 + (xx - cx) ** 2 < r * r] = rng.integers(0, 256, 3)
    img += rng.normal(0, 8, img.shape)
    return np.clip(img, 0, 255).astype(np.uint8)


def calibration(h0, w0):
    """Radar frame x forward, y left, z up -> camera x right, y down, z forward."""
    t = np.array([[0, -1, 0, 0.1], [0, 0, -1, 0.3], [1, 0, 0, -0.2], [0, 0, 0, 1]], np.float64)
    f = 0.45 * w0
    p = np.array([[f, 0, w0 / 2, 0], [0, f, h0 / 2, 0], [0, 0, 1, 0]], np.float64)
    return t, p


def radar_points(seed, n=80):
    rng = np.random.default_rng(seed)
    pts = np.stack([rng.uniform(-5, 80, n), rng.uniform(-40, 40, n), rng.uniform(-3, 6, n),
                    rng.normal(0, 2, n), rng.uniform(0, 30, n)], 1)
    # Collisions: the same ray at a longer range (loses) and at a shorter range (wins).
    extra = []
    for k in range(4):
        for s in (1.5, 0.8):
            q = pts[k].copy()
            q[:3] = (q[:3] - [-0.2, 0.1, 0.3]) * s + [-0.2, 0.1, 0.3]
            q[3:] = rng.normal(0, 2), rng.uniform(0, 30)
            extra.append(q)
    return np.concatenate([pts, np.array(extra)], 0).astype(np.float32)


def calib_text(t, p):
    return ("t_camera_radar: " + " ".join(f"{v:.10g}" for v in t.reshape(-1)) + "\n"
            "projection: " + " ".join(f"{v:.10g}" for v in p.reshape(-1)) + "\n")


def pick_threshold(scores, lo=10, hi=40):
    """Midpoint of the widest gap between sorted scores at ranks lo..hi (robust to tiny drifts)."""
    s = np.sort(scores)[::-1]
    hi = min(hi, len(s) - 1)
    k = max(range(lo, hi), key=lambda i: s[i - 1] - s[i])
    return float((s[k - 1] + s[k]) / 2)


def describe(tensors):
    return {k: {"dtype": str(v.dtype).replace("torch.", ""), "shape": list(v.shape)} for k, v in tensors.items()}


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--out", required=True)
    ap.add_argument("--seed", type=int, default=0)
    a = ap.parse_args(argv)
    torch.set_num_threads(1)
    os.makedirs(a.out, exist_ok=True)
    cfg = load_config("tiny")

    torch.manual_seed(a.seed)
    model = randomize_for_testing_(Potamoi(cfg), a.seed).eval()
    tok_bytes = default_tokenizer_bytes(cfg["text_encoder"]["vocab_size"])
    export_inference(model, os.path.join(a.out, "model.safetensors"), tok_bytes, f"fixture-seed{a.seed}")
    with open(os.path.join(a.out, "tokenizer.model"), "wb") as f:
        f.write(tok_bytes)
    imodel, _, _ = load_inference(os.path.join(a.out, "model.safetensors"))
    tok = Tokenizer(tok_bytes, cfg["max_tokens"])

    images, rvps, raw, geoms = [], [], {}, []
    for b, (h0, w0) in enumerate(IMAGE_SIZES):
        rgb = synthetic_image(h0, w0, a.seed * 10 + b)
        cv2.imwrite(os.path.join(a.out, f"image{b}.png"), cv2.cvtColor(rgb, cv2.COLOR_RGB2BGR))
        x, g = preprocess_image(rgb, cfg)
        t, p = calibration(h0, w0)
        with open(os.path.join(a.out, f"calib{b}.txt"), "w") as f:
            f.write(calib_text(t, p))
        pts = radar_points(a.seed * 10 + b)
        images.append(x)
        rvps.append(build_rvp(pts, t, p, (h0, w0), cfg))
        geoms.append(g)
        raw[f"radar{b}.points"] = torch.from_numpy(pts)
        raw[f"radar{b}.t_camera_radar"] = torch.from_numpy(t)
        raw[f"radar{b}.projection"] = torch.from_numpy(p)
        raw[f"image{b}.rgb"] = torch.from_numpy(rgb)
    large = synthetic_image(*LARGE_IMAGE_SIZE, a.seed * 10 + 9)
    cv2.imwrite(os.path.join(a.out, "image_large.png"), cv2.cvtColor(large, cv2.COLOR_RGB2BGR))
    raw["input.image_large"] = torch.from_numpy(preprocess_image(large, cfg)[0])
    ids, mask, truncated = tok.encode_batch(PROMPTS)
    inputs = dict(raw)
    inputs.update({"input.image": torch.from_numpy(np.stack(images)), "input.rvp": torch.from_numpy(np.stack(rvps)),
                   "input.ids": ids, "input.mask": mask})

    with torch.no_grad():
        debug, out = imodel.forward_debug(inputs["input.image"], inputs["input.rvp"], ids, mask)
        tdebug, _ = model.forward_debug(inputs["input.image"], inputs["input.rvp"], ids, mask)
    worst = max(float((debug[k] - tdebug[k]).abs().max() / (tdebug[k].abs().max() + 1e-12)) for k in debug)
    if worst > 1e-4:
        raise SystemExit(f"training and inference forms disagree (max rel err {worst:.2e})")

    outputs = {k: v.contiguous() for k, v in debug.items()}
    decode_params = []
    reg_max = cfg["rec_head"]["reg_max"]
    for b, g in enumerate(geoms):
        rec_b = [r[b] for r in out["rec"]]
        _, scores = decode_level_outputs(rec_b, reg_max, cfg["input_size"])
        thr = pick_threshold(scores.numpy())
        boxes, sc = decode_boxes(rec_b, g, reg_max, score_thr=thr, iou_thr=0.7, max_det=300,
                                 nested=nested_params(cfg))
        outputs[f"decode{b}.boxes"] = torch.from_numpy(boxes)
        outputs[f"decode{b}.scores"] = torch.from_numpy(sc)
        outputs[f"decode{b}.mask"] = torch.from_numpy(decode_mask(out["seg"][b], g))
        decode_params.append({"score_thr": thr, "iou_thr": 0.7, "max_det": 300,
                              "nested": nested_params(cfg), "orig_hw": list(IMAGE_SIZES[b])})
    save_safetensors(os.path.join(a.out, "inputs.safetensors"), inputs)
    save_safetensors(os.path.join(a.out, "outputs.safetensors"), outputs)

    golden = []
    for t in GOLDEN_TEXTS:
        i, m, tr = tok.encode(t, pad=False)
        golden.append({"text": t, "pieces": tok.pieces(t), "ids": i, "truncated": tr})
    with open(os.path.join(a.out, "tokenizer_golden.json"), "w") as f:
        json.dump({"max_tokens": cfg["max_tokens"], "cases": golden}, f, indent=1, ensure_ascii=False)

    index = {
        "format": MODEL_FORMAT, "config": "tiny", "seed": a.seed, "batch": len(PROMPTS),
        "files": {
            "model.safetensors": "inference-form weights + tokenizer.model (docs/model-format.md)",
            "tokenizer.model": "SentencePiece model (same bytes as in model.safetensors)",
            "image{b}.png": "RGB test images of original size orig_hw (b = batch index)",
            "image_large.png": "an RGB image over twice the input size (input.image_large: its tensor)",
            "calib{b}.txt": "WaterScenes-format calibration for image b",
            "inputs.safetensors": "raw inputs and model input tensors",
            "outputs.safetensors": "module-boundary tensors (batch-first) and decoded results",
            "tokenizer_golden.json": "text -> pieces/ids ([CLS] ... [SEP], unpadded) with truncation flags",
        },
        "prompts": PROMPTS, "truncated": truncated,
        "notes": ["input.image is built from the PNG with cv2.resize INTER_LINEAR (stretch) and config mean/std",
                  "input.rvp is built from radar{b}.points (x, y, z, comp_velocity, power) in float64",
                  "input.ids/mask are padded to max_tokens (50); real-token outputs do not depend on padding",
                  "decode{b}.boxes are xyxy in original-image pixels, sorted by score; mask is uint8 [H0, W0]",
                  "score_thr is chosen at a wide gap between sorted scores so small numeric drift keeps the set",
                  "recommended tolerance for float tensors: max|a-b| <= 1e-4 * max|ref| + 1e-5"],
        "decode": decode_params,
        "inputs": describe(inputs), "outputs": describe(outputs),
    }
    with open(os.path.join(a.out, "index.json"), "w") as f:
        json.dump(index, f, indent=1)
    total = sum(os.path.getsize(os.path.join(a.out, n)) for n in os.listdir(a.out))
    print(f"wrote fixtures to {a.out} ({total} bytes); train/inference max rel err {worst:.2e}")


if __name__ == "__main__":
    main()
