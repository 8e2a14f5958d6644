"""WaterVG metrics: COCO-style box AP/AR (one category) and dataset-level mIoU.

REC follows pycocotools' COCOeval for iouType "bbox" with one category, area range "all"
and maxDets 100, treating every (image, prompt) sample as one COCO "image":
  * per sample, detections are sorted by score (descending, stable) and cut to 100;
  * per IoU threshold t in 0.50:0.05:0.95, detections are matched greedily in that order,
    each to the not-yet-matched GT of highest IoU with IoU >= t (on equal IoU the later
    GT in annotation order wins, as in COCOeval's `<` test);
  * all samples' kept detections are pooled and sorted by score (stable, samples in
    split-file order), cumulative TP/FP give recall = TP/nGT and precision = TP/(TP+FP+eps),
    precision is made non-increasing from the right and sampled at the 101 recall points
    0:0.01:1 (first index with recall >= r; 0 past the last recall);
  * AP = mean over thresholds and recall points, AP50 = that at t = 0.5,
    AR = mean over thresholds of the final recall.
  Samples with neither GT nor detections are skipped; a set with no GT has AP = AR
  undefined (pycocotools' -1; None / JSON null here).
RES: a 2x2 confusion matrix accumulated over all pixels of all samples (at the original
image resolution); IoU_c = cm[c,c] / (sum_row_c + sum_col_c - cm[c,c]); mIoU = mean of
the background and foreground IoU (classes with an empty union are left out: nanmean).
Also mean_sample_iou: the mean over samples of each one's foreground IoU (RefCOCO's
per-prompt mIoU; 1 for a sample whose ground truth and prediction are both empty).

Predictions file (JSON lines, docs/training.md; the C++ client's client/eval/predictions.h
reads and writes the same): one record per sample, no header:
{"id": ..., "targets": [{"box": [x1, y1, x2, y2], "score": s}, ...], "mask": RLE or null}
with boxes in original-image pixels. Result JSON uses the client's ReportToJson keys.
"""

import json
import math

import numpy as np

from . import data as D

IOU_THRS = np.linspace(0.5, 0.95, int(np.round((0.95 - 0.5) / 0.05)) + 1)
REC_THRS = np.linspace(0.0, 1.0, int(np.round((1.0 - 0.0) / 0.01)) + 1)
MAX_DETS = 100
GROUPS = {"sentence_pattern": D.SENTENCE_PATTERNS, "query_type": D.QUERY_TYPES,
          "waterway": D.WATERWAYS}


# ---------------------------------------------------------------------------------------
# Box AP/AR
# ---------------------------------------------------------------------------------------

def box_iou_matrix(dt, gt):
    """IoU [D, G] of xyxy boxes (float64, no +1 pixel convention)."""
    dt = np.asarray(dt, np.float64).reshape(-1, 4)
    gt = np.asarray(gt, np.float64).reshape(-1, 4)
    if len(dt) == 0 or len(gt) == 0:
        return np.zeros((len(dt), len(gt)))
    iw = np.minimum(dt[:, None, 2], gt[None, :, 2]) - np.maximum(dt[:, None, 0], gt[None, :, 0])
    ih = np.minimum(dt[:, None, 3], gt[None, :, 3]) - np.maximum(dt[:, None, 1], gt[None, :, 1])
    inter = np.where((iw > 0) & (ih > 0), iw * ih, 0.0)
    ad = (dt[:, 2] - dt[:, 0]) * (dt[:, 3] - dt[:, 1])
    ag = (gt[:, 2] - gt[:, 0]) * (gt[:, 3] - gt[:, 1])
    union = ad[:, None] + ag[None, :] - inter
    with np.errstate(invalid="ignore", divide="ignore"):
        iou = np.where(union > 0, inter / union, 0.0)
    return iou


def evaluate_sample(dt_boxes, dt_scores, gt_boxes, iou_thrs=IOU_THRS, max_dets=MAX_DETS):
    """Greedy COCO matching of one sample. Returns None when it has neither GT nor
    detections, else {'scores': [D] kept, 'matched': [T, D] bool (detection matched a GT),
    'gt_matched': [T, G] bool (GT matched by a detection), 'n_gt': G}."""
    dt_boxes = np.asarray(dt_boxes, np.float64).reshape(-1, 4)
    dt_scores = np.asarray(dt_scores, np.float64).reshape(-1)
    gt_boxes = np.asarray(gt_boxes, np.float64).reshape(-1, 4)
    if len(dt_boxes) == 0 and len(gt_boxes) == 0:
        return None
    order = np.argsort(-dt_scores, kind="mergesort")[:max_dets]
    dt_boxes, dt_scores = dt_boxes[order], dt_scores[order]
    ious = box_iou_matrix(dt_boxes, gt_boxes)
    t_n, d_n, g_n = len(iou_thrs), len(dt_boxes), len(gt_boxes)
    matched = np.zeros((t_n, d_n), bool)
    gt_matched = np.zeros((t_n, g_n), bool)
    for ti, t in enumerate(iou_thrs):
        gt_taken = gt_matched[ti]
        for di in range(d_n):
            best, m = min(t, 1 - 1e-10), -1
            for gi in range(g_n):
                if gt_taken[gi]:
                    continue
                if ious[di, gi] < best:
                    continue
                best, m = ious[di, gi], gi
            if m >= 0:
                gt_taken[m] = True
                matched[ti, di] = True
    return {"scores": dt_scores, "matched": matched, "gt_matched": gt_matched, "n_gt": g_n}


def accumulate(evals, iou_thrs=IOU_THRS, rec_thrs=REC_THRS):
    """Pools per-sample evaluations (in the given order). Returns precision [T, R]
    (-1 when there is no GT) and recall [T] (-1 likewise)."""
    evals = [e for e in evals if e is not None]
    t_n, r_n = len(iou_thrs), len(rec_thrs)
    precision = -np.ones((t_n, r_n))
    recall = -np.ones(t_n)
    n_gt = sum(e["n_gt"] for e in evals)
    if n_gt == 0:
        return precision, recall
    scores = np.concatenate([e["scores"] for e in evals]) if evals else np.zeros(0)
    matched = np.concatenate([e["matched"] for e in evals], axis=1) if evals else np.zeros((t_n, 0), bool)
    order = np.argsort(-scores, kind="mergesort")
    matched = matched[:, order]
    tp_sum = np.cumsum(matched, axis=1).astype(np.float64)
    fp_sum = np.cumsum(~matched, axis=1).astype(np.float64)
    for ti in range(t_n):
        tp, fp = tp_sum[ti], fp_sum[ti]
        nd = len(tp)
        rc = tp / n_gt
        pr = tp / (fp + tp + np.spacing(1))
        recall[ti] = rc[-1] if nd else 0.0
        q = np.zeros(r_n)
        pr = pr.tolist()
        for i in range(nd - 1, 0, -1):
            if pr[i] > pr[i - 1]:
                pr[i - 1] = pr[i]
        inds = np.searchsorted(rc, rec_thrs, side="left")
        for ri, pi in enumerate(inds):
            if pi >= nd:
                break
            q[ri] = pr[pi]
        precision[ti] = q
    return precision, recall


def _undef(v):
    return None if v is None or v < 0 or math.isnan(v) else float(v)


def summarize(precision, recall, iou_thrs=IOU_THRS):
    """-> ap50_95, ap50, ap75, ar50_95, ap_per_iou, recall_per_iou; None where undefined
    (pycocotools' -1). ap50/ap75 are the rows whose threshold equals 0.5/0.75 exactly."""
    def mean_valid(a):
        a = a[a > -1]
        return float(a.mean()) if a.size else -1.0
    out = {"ap50_95": _undef(mean_valid(precision)), "ap50": None, "ap75": None,
           "ar50_95": _undef(mean_valid(recall)),
           "ap_per_iou": [_undef(mean_valid(precision[t])) for t in range(len(iou_thrs))],
           "recall_per_iou": [_undef(float(r)) for r in recall]}
    for t, thr in enumerate(iou_thrs):
        if thr == 0.5:
            out["ap50"] = out["ap_per_iou"][t]
        if thr == 0.75:
            out["ap75"] = out["ap_per_iou"][t]
    return out


def rec_metrics(samples):
    """samples: iterable of (dt_boxes, dt_scores, gt_boxes). Returns the summary dict."""
    evals = [evaluate_sample(d, s, g) for d, s, g in samples]
    return summarize(*accumulate(evals))


# ---------------------------------------------------------------------------------------
# Mask mIoU
# ---------------------------------------------------------------------------------------

def confusion(gt_mask, pred_mask):
    """2x2 confusion matrix cm[gt, pred] (int64) of two binary masks of one size."""
    g = np.asarray(gt_mask).astype(bool).reshape(-1)
    p = np.asarray(pred_mask).astype(bool).reshape(-1)
    if g.shape != p.shape:
        raise ValueError(f"mask sizes differ: {np.shape(gt_mask)} vs {np.shape(pred_mask)}")
    tp = int(np.count_nonzero(g & p))
    ng, np_ = int(np.count_nonzero(g)), int(np.count_nonzero(p))
    n = g.size
    return np.array([[n - ng - np_ + tp, np_ - tp], [ng - tp, tp]], dtype=np.int64)


def miou_from_confusion(cm):
    cm = np.asarray(cm, np.float64)
    inter = np.diag(cm)
    union = cm.sum(0) + cm.sum(1) - inter
    ious = [float(i / u) if u > 0 else float("nan") for i, u in zip(inter, union)]
    valid = [v for v in ious if not math.isnan(v)]
    return {"miou": float(np.mean(valid)) if valid else None,
            "iou_background": None if math.isnan(ious[0]) else ious[0],
            "iou_foreground": None if math.isnan(ious[1]) else ious[1]}


def sample_foreground_iou(cm):
    """One sample's foreground IoU from its confusion matrix; 1 when its ground truth and
    prediction are both empty (gRefCOCO)."""
    cm = np.asarray(cm, np.int64)
    union = int(cm[1, 1] + cm[0, 1] + cm[1, 0])
    return float(cm[1, 1]) / union if union > 0 else 1.0


def mean_sample_iou(cms):
    """Mean over samples of each one's foreground IoU (RefCOCO's per-prompt figure)."""
    return float(np.mean([sample_foreground_iou(cm) for cm in cms])) if cms else None


# ---------------------------------------------------------------------------------------
# Predictions files and scoring
# ---------------------------------------------------------------------------------------

def prediction_record(sample_id, boxes, scores, mask_rle):
    return {"id": sample_id,
            "targets": [{"box": [float(v) for v in b], "score": float(s)} for b, s in zip(boxes, scores)],
            "mask": mask_rle}


def write_predictions(path, records):
    """One JSON object per line, no header (the C++ client reads the same file)."""
    with open(path, "w") as f:
        for r in records:
            f.write(json.dumps(r, separators=(",", ":")) + "\n")


def read_predictions(path):
    """-> dict id -> record. Blank lines are skipped; errors name the file and line."""
    preds = {}
    with open(path) as f:
        for ln_no, ln in enumerate(f, 1):
            ln = ln.strip()
            if not ln:
                continue
            where = f"{path}:{ln_no}"
            try:
                rec = json.loads(ln)
            except json.JSONDecodeError as e:
                raise ValueError(f"{where}: not valid JSON ({e})") from None
            if not isinstance(rec, dict) or not isinstance(rec.get("id"), str):
                raise ValueError(f"{where}: id: expected a string")
            if rec["id"] in preds:
                raise ValueError(f"{where}: id '{rec['id']}' repeated")
            targets = rec.get("targets") or []
            if not isinstance(targets, list):
                raise ValueError(f"{where}: targets: expected an array")
            for i, t in enumerate(targets):
                box = t.get("box") if isinstance(t, dict) else None
                if not isinstance(box, list) or len(box) != 4 or not all(isinstance(v, (int, float)) for v in box):
                    raise ValueError(f"{where}: targets[{i}].box: expected [x1, y1, x2, y2]")
                # client/eval/predictions.cc's rule: a box with a negative side is no box.
                if not (all(math.isfinite(v) for v in box) and box[2] >= box[0] and box[3] >= box[1]):
                    raise ValueError(f"{where}: targets[{i}].box: expected finite x1 <= x2 and y1 <= y2")
                if not isinstance(t.get("score"), (int, float)):
                    raise ValueError(f"{where}: targets[{i}].score: expected a number")
            rec["targets"] = targets
            preds[rec["id"]] = rec
    return preds


def _metrics_for(evals, cms):
    """One group's metrics (the C++ client's ReportToJson group keys, plus ap75/waterway)."""
    box = summarize(*accumulate(evals))
    valid = [e for e in evals if e is not None]
    out = {"samples": len(evals),
           "ground_truth": int(sum(e["n_gt"] for e in valid)),
           "detections": int(sum(len(e["scores"]) for e in valid)),
           "ap50": box["ap50"], "ap50_95": box["ap50_95"], "ap75": box["ap75"],
           "ar50_95": box["ar50_95"], "ap_per_iou": box["ap_per_iou"],
           "recall_per_iou": box["recall_per_iou"]}
    cm = sum(cms) if cms else np.zeros((2, 2), np.int64)
    out.update(miou_from_confusion(cm))
    out["mean_sample_iou"] = mean_sample_iou(cms)
    out["confusion"] = np.asarray(cm).tolist()
    return out


def score_samples(entries):
    """entries: list of dicts with keys id, gt_boxes, dt_boxes, dt_scores, cm (2x2) and the
    group keys, in COCO image-id order (the split file's order). Returns
    {"overall": group, "<group key>": {value: group}} with groups for the values present,
    in the documented order (unknown values last, sorted)."""
    evals = [evaluate_sample(e["dt_boxes"], e["dt_scores"], e["gt_boxes"]) for e in entries]
    cms = [e["cm"] for e in entries]
    res = {"overall": _metrics_for(evals, cms)}
    for key, values in GROUPS.items():
        present = set(e.get(key, "unknown") for e in entries)
        order = [v for v in values if v in present] + sorted(present - set(values))
        res[key] = {}
        for v in order:
            idx = [i for i, e in enumerate(entries) if e.get(key, "unknown") == v]
            res[key][v] = _metrics_for([evals[i] for i in idx], [cms[i] for i in idx])
    return res


def sample_entries(pred_path_or_dict, root, split, strict=False, ids=None):
    """The score_samples entries of a predictions file (or a dict id -> record) on a
    dataset split, or the subset `ids` of it, in the split file's order. Like the C++
    client: a sample without a prediction counts as no detections and an all-background
    mask (an error with strict=True); predictions for other ids are ignored.
    Returns (entries, missing ids, extra ids, warnings)."""
    preds = (pred_path_or_dict if isinstance(pred_path_or_dict, dict)
             else read_predictions(pred_path_or_dict))
    ids = list(ids if ids is not None else D.read_split(root, split))
    known = set(ids)
    extra = sorted(set(preds) - known)
    missing = [i for i in ids if i not in preds]
    warnings = []
    if missing:
        msg = f"{len(missing)} sample(s) of split '{split}' have no prediction, e.g. {missing[0]!r}"
        if strict:
            raise ValueError(msg)
        warnings.append(msg)
    if extra:
        warnings.append(f"{len(extra)} prediction(s) for ids not in split '{split}' ignored, e.g. {extra[0]!r}")
    entries = []
    for sid in ids:
        ann = D.read_annotation(root, sid)
        rec = preds.get(sid, {"targets": [], "mask": None})
        gt_mask = D.rle_decode(D.union_mask_rle(ann))
        if rec.get("mask") is not None:
            pm = D.rle_decode(rec["mask"])
            if pm.shape != gt_mask.shape:
                raise ValueError(f"sample '{sid}': predicted mask is {pm.shape[1]}x{pm.shape[0]}, "
                                 f"ground truth is {gt_mask.shape[1]}x{gt_mask.shape[0]}")
        else:
            pm = np.zeros_like(gt_mask)
        targets = rec.get("targets") or []
        e = {"id": sid, "gt_boxes": D.gt_boxes(ann),
             "dt_boxes": [t["box"] for t in targets], "dt_scores": [t["score"] for t in targets],
             "cm": confusion(gt_mask, pm)}
        e.update(D.group_keys(ann))
        entries.append(e)
    return entries, missing, extra, warnings


def score_predictions(pred_path_or_dict, root, split, strict=False, ids=None):
    """Scores a predictions file (or a dict id -> record) against a dataset split, or the
    subset `ids` of it (sample_entries). Samples without a prediction and predictions for
    other ids are counted in the result ("missing_predictions", "extra_predictions") and
    reported in the warnings. Returns (results, warnings)."""
    entries, missing, extra, warnings = sample_entries(pred_path_or_dict, root, split, strict, ids)
    res = score_samples(entries)
    res["missing_predictions"] = len(missing)
    res["extra_predictions"] = len(extra)
    return res, warnings


def _pct(v):
    return "n/a" if v is None else f"{100 * v:.2f}"


def format_tables(res):
    """Plain-text tables in percent: overall, then one table per group key."""
    cols = ("ap50", "ap50_95", "ar50_95", "miou", "mean_sample_iou")
    heads = ("samples", "targets", "AP50", "AP50-95", "AR50-95", "mIoU", "IoU/sample")
    lines = []

    def table(title, rows):
        lines.append(f"{title:<24}" + "".join(f"{h:>11}" for h in heads))
        for name, m in rows:
            vals = [str(m["samples"]), str(m["ground_truth"])] + [_pct(m[c]) for c in cols]
            lines.append(f"{name:<24}" + "".join(f"{v:>11}" for v in vals))
        lines.append("")
    table("set", [("all", res["overall"])])
    for key in GROUPS:
        table(key.replace("_", " "), list(res[key].items()))
    if res.get("missing_predictions") or res.get("extra_predictions"):
        lines.append(f"{res.get('missing_predictions', 0)} sample(s) without a prediction, "
                     f"{res.get('extra_predictions', 0)} prediction(s) without a sample")
    return "\n".join(lines).rstrip() + "\n"


def to_json(res):
    """JSON text (undefined metrics are null; NaN never appears)."""
    def fix(o):
        if isinstance(o, dict):
            return {k: fix(v) for k, v in o.items()}
        if isinstance(o, list):
            return [fix(v) for v in o]
        if isinstance(o, float) and math.isnan(o):
            return None
        return o
    return json.dumps(fix(res), indent=1)
