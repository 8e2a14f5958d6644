"""Post-processing mirror of the engine (docs/model-format.md §5): anchors, DFL decode,
sigmoid confidence, score threshold, NMS, rescaling to the original image, mask."""

import math

import cv2

import numpy as np
import torch

LEVEL_STRIDES = (8, 16, 32, 64)


def make_anchors(feat_hws, strides):
    """Returns anchor centres [A, 2] (x, y in grid units) and strides [A], levels concatenated."""
    pts, st = [], []
    for (h, w), s in zip(feat_hws, strides):
        ys, xs = torch.meshgrid(torch.arange(h, dtype=torch.float32) + 0.5,
                                torch.arange(w, dtype=torch.float32) + 0.5, indexing="ij")
        pts.append(torch.stack([xs.reshape(-1), ys.reshape(-1)], 1))
        st.append(torch.full((h * w,), float(s)))
    return torch.cat(pts), torch.cat(st)


def dfl(box, reg_max):
    """box [A, 4*reg_max] -> distances [A, 4] (l, t, r, b) in grid units."""
    p = torch.softmax(box.reshape(-1, 4, reg_max), dim=-1)
    return (p * torch.arange(reg_max, dtype=p.dtype)).sum(-1)


def decode_level_outputs(rec, reg_max, input_hw):
    """rec: list of 4 tensors [C, Hl, Wl] for one image -> boxes xyxy [A, 4] (input pixels), scores [A]."""
    h = input_hw[0]
    hws = [tuple(r.shape[-2:]) for r in rec]
    strides = [h / hw[0] for hw in hws]
    flat = torch.cat([r.reshape(r.shape[0], -1).t() for r in rec], 0)
    anchors, st = make_anchors(hws, strides)
    d = dfl(flat[:, : 4 * reg_max], reg_max)
    x1y1 = (anchors - d[:, :2]) * st[:, None]
    x2y2 = (anchors + d[:, 2:]) * st[:, None]
    scores = torch.sigmoid(flat[:, 4 * reg_max:]).amax(1)
    return torch.cat([x1y1, x2y2], 1), scores


def box_iou(a, b):
    lt = torch.maximum(a[:, None, :2], b[None, :, :2])
    rb = torch.minimum(a[:, None, 2:], b[None, :, 2:])
    inter = (rb - lt).clamp(min=0).prod(-1)
    area_a = (a[:, 2:] - a[:, :2]).clamp(min=0).prod(-1)
    area_b = (b[:, 2:] - b[:, :2]).clamp(min=0).prod(-1)
    return inter / (area_a[:, None] + area_b[None] - inter).clamp(min=1e-12)


def nms(boxes, scores, iou_thr, max_keep=None):
    """Greedy NMS; scores sorted descending (stable). Returns kept indices in that order
    (at most max_keep: the same as cutting the full result)."""
    order = torch.sort(scores, descending=True, stable=True).indices
    keep = greedy_keep(boxes[order], iou_thr, max_keep)
    return order[torch.tensor(keep, dtype=torch.long)] if keep else order[:0]


# engine/api/engine.cc's kCheckedCandidates: the NMS survivors decoded before the cut to max_det.
CHECKED_CANDIDATES = 300


def greedy_keep(sorted_boxes, iou_thr, max_keep=None):
    """Boxes [N, 4] in descending score order -> the positions greedy NMS keeps: a box goes
    when its IoU with a kept, better box exceeds iou_thr. Only kept boxes' IoU rows are
    computed, so the cost is O(kept * N), not an N x N matrix."""
    keep, removed = [], torch.zeros(len(sorted_boxes), dtype=torch.bool)
    for i in range(len(sorted_boxes)):
        if removed[i]:
            continue
        keep.append(i)
        if max_keep is not None and len(keep) >= max_keep:
            break
        removed |= box_iou(sorted_boxes[i:i + 1], sorted_boxes)[0] > iou_thr
    return keep


def candidate_boxes(rec, geometry, reg_max, score_thr=0.25):
    """rec: 4 tensors [C, Hl, Wl] (one image) -> the boxes above the score threshold, before
    NMS: (boxes [N, 4] xyxy in input pixels, scores [N]) as tensors."""
    boxes, scores = decode_level_outputs(rec, reg_max, (geometry.h, geometry.w))
    sel = scores > score_thr
    return boxes[sel], scores[sel]


def decode_boxes(rec, geometry, reg_max, score_thr=0.25, iou_thr=0.7, max_det=300, nested=None):
    """rec: 4 tensors [C, Hl, Wl] (one image). Returns (boxes [K, 4] xyxy in original pixels,
    scores [K]) as float32 numpy arrays, sorted by score. nested: suppress_nested's values
    (config.nested_params; None: off). As the engine does, NMS keeps a pool of at least
    CHECKED_CANDIDATES boxes and the answer is cut to max_det last, so a smaller max_det
    gives the first boxes of the same answer."""
    boxes, scores = candidate_boxes(rec, geometry, reg_max, score_thr)
    keep = nms(boxes, scores, iou_thr, max_keep=max(max_det, CHECKED_CANDIDATES))
    boxes, scores = to_original(boxes[keep], scores[keep], geometry)
    if nested is not None:
        boxes, scores = suppress_nested(boxes, scores, score_thr, **nested)
    return boxes[:max_det], scores[:max_det]


def suppress_nested(boxes, scores, score_thr, factor, cover, area_ratio, score_ratio):
    """engine/post/box_decode.h's SuppressNested, in float32: a box with at least `cover`
    of its area inside a box it is under `area_ratio` of in area, scoring at least
    `score_ratio` x its own (scores as NMS left them), gets x `factor` (a part of that
    object, which IoU-based NMS keeps); then a stable sort and the cut at score_thr."""
    if factor >= 1 or len(scores) < 2:
        return boxes, scores
    b = boxes.astype(np.float32)
    s0 = scores.astype(np.float32)
    out = s0.copy()
    f32 = np.float32
    area = np.maximum(b[:, 2] - b[:, 0], f32(0)) * np.maximum(b[:, 3] - b[:, 1], f32(0))
    for i in range(len(b)):
        for j in range(len(b)):
            if j == i or s0[j] < f32(score_ratio) * s0[i] or not area[i] < f32(area_ratio) * area[j]:
                continue
            iw = max(min(b[i, 2], b[j, 2]) - max(b[i, 0], b[j, 0]), f32(0))
            ih = max(min(b[i, 3], b[j, 3]) - max(b[i, 1], b[j, 1]), f32(0))
            if f32(iw * ih) >= f32(cover) * area[i]:
                out[i] = s0[i] * f32(factor)
                break
    if np.array_equal(out, s0):
        return boxes, scores
    order = np.argsort(-out, kind="stable")
    keep = order[out[order] > score_thr]
    return boxes[keep], out[keep]


def to_original_clipped(boxes, geometry):
    """Boxes [K, 4] in input pixels -> float32 numpy [K, 4] in original pixels, clipped to
    the frame (none dropped: one per input box)."""
    boxes = boxes.double().numpy()
    x1, y1 = geometry.to_orig(boxes[:, 0], boxes[:, 1])
    x2, y2 = geometry.to_orig(boxes[:, 2], boxes[:, 3])
    out = np.stack([np.clip(x1, 0, geometry.w0), np.clip(y1, 0, geometry.h0),
                    np.clip(x2, 0, geometry.w0), np.clip(y2, 0, geometry.h0)], 1)
    return out.astype(np.float32).reshape(-1, 4)


def has_area(boxes):
    """Rows of float32 boxes [K, 4] with a pixel of the frame (not a box in the letterbox's
    bar, not a degenerate one)."""
    return (boxes[:, 2] > boxes[:, 0]) & (boxes[:, 3] > boxes[:, 1])


def to_original(boxes, scores, geometry):
    """Boxes [K, 4] in input pixels -> float32 numpy (boxes in original pixels, clipped,
    those left without area dropped: no answer; scores)."""
    out = to_original_clipped(boxes, geometry)
    inside = has_area(out)
    return out[inside], scores.numpy().astype(np.float32)[inside]


def decode_mask(seg, geometry, threshold=0.5):
    """seg [C, H, W] logits -> uint8 mask [H0, W0] (1 = referred foreground). Two classes:
    foreground where softmax(seg)[1] > threshold, computed as l1 - l0 > log(t / (1 - t)) in
    float32 (t = 0.5: l1 > l0, the argmax with ties to background); else the argmax."""
    if seg.shape[0] == 2:
        t = float(np.float32(threshold))  # the engine reads the threshold as float32
        margin = np.float32(math.log(t / (1.0 - t)))
        m = ((seg[1].float() - seg[0].float()).numpy() > margin).astype(np.uint8)
    else:
        m = torch.argmax(seg, dim=0).to(torch.uint8).numpy()
    g = geometry
    m = m[g.top:g.top + g.nh, g.left:g.left + g.nw]
    return cv2.resize(m, (g.w0, g.h0), interpolation=cv2.INTER_NEAREST)
