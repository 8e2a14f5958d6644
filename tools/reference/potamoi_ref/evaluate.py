"""Evaluation: run a model on a split, decode like the engine (decode.py), write a
predictions file (metrics.py / docs/training.md) and score it.

Models: a training checkpoint (.pt, checkpoint.load_checkpoint) or an exported potamoi-1
weight file (.safetensors, checkpoint.load_inference, tokenizer taken from the file).
Or no model: `--predictions FILE` scores an existing predictions file (e.g. the C++
client's), which is how the two implementations are cross-checked.
"""

import argparse
import os
import sys
import time

import torch

from . import data as D
from . import metrics as M

# mAP-protocol decoding, as `potamoi-client eval`: score threshold 0.001, the model's NMS IoU
# threshold (rec_head.nms_iou_threshold, 0.7 when the config has none), at most 100 boxes
# (COCO maxDets; the scorer would cut to 100 anyway).
EVAL_SCORE_THR = 0.001
EVAL_MAX_DET = 100


@torch.no_grad()
def predict(model, dataset, batch_size=8, score_thr=EVAL_SCORE_THR, iou_thr=None,
            max_det=EVAL_MAX_DET, log=None):
    """Returns prediction records (metrics.prediction_record) in dataset order. iou_thr None:
    the model's NMS IoU threshold."""
    from .config import mask_threshold, nested_params, nms_iou_threshold
    from .decode import decode_boxes, decode_mask
    if iou_thr is None:
        iou_thr = nms_iou_threshold(model.cfg)
    was_training = model.training
    model.eval()
    reg_max = model.cfg["rec_head"]["reg_max"]
    records, n = [], len(dataset)
    t0 = time.time()
    try:
        for start in range(0, n, batch_size):
            items = [dataset[i] for i in range(start, min(n, start + batch_size))]
            b = D.collate(items)
            out = model(b["image"], b["rvp"], b["input_ids"], b["attention_mask"])
            for j, it in enumerate(items):
                boxes, scores = decode_boxes([r[j] for r in out["rec"]], it["geometry"], reg_max,
                                             score_thr=score_thr, iou_thr=iou_thr, max_det=max_det,
                                             nested=nested_params(model.cfg))
                mask = decode_mask(out["seg"][j], it["geometry"], mask_threshold(model.cfg))
                records.append(M.prediction_record(it["id"], boxes.tolist(), scores.tolist(), D.rle_encode(mask)))
            if log:
                done = min(n, start + batch_size)
                log(f"predict {done}/{n} ({done / max(time.time() - t0, 1e-9):.2f} samples/s)")
    finally:
        model.train(was_training)
    return records


def evaluate_model(model, dataset, batch_size=8, pred_path=None, log=None,
                   score_thr=EVAL_SCORE_THR, iou_thr=None, max_det=EVAL_MAX_DET):
    """Predicts and scores `dataset` (its ids only). iou_thr None: the model's NMS IoU
    threshold. Returns {"metrics" (with the "decode" settings used), "records", "warnings"}."""
    from .config import nms_iou_threshold
    if iou_thr is None:
        iou_thr = nms_iou_threshold(model.cfg)
    records = predict(model, dataset, batch_size, score_thr, iou_thr, max_det, log=log)
    if pred_path:
        M.write_predictions(pred_path, records)
    res, warns = M.score_predictions({r["id"]: r for r in records}, dataset.root, dataset.split,
                                     ids=dataset.ids)
    res["decode"] = {"score_threshold": score_thr, "nms_iou_threshold": iou_thr, "max_det": max_det}
    return {"metrics": res, "records": records, "warnings": warns}


def load_model_any(path):
    """-> (model, tokenizer). .safetensors: inference form; otherwise a training checkpoint,
    tokenizer from the checkpoint's "tokenizer" bytes or tokenizer.model beside it."""
    from .tokenizer import Tokenizer
    if path.endswith(".safetensors"):
        from .checkpoint import load_inference
        model, _, tok = load_inference(path)
        if tok is None:
            raise ValueError(f"{path}: no tokenizer in the weight file")
    else:
        from .checkpoint import load_checkpoint
        model, ck = load_checkpoint(path)
        tok = ck.get("tokenizer")
        if tok is None:
            side = os.path.join(os.path.dirname(os.path.abspath(path)), "tokenizer.model")
            if not os.path.exists(side):
                raise ValueError(f"{path}: checkpoint has no tokenizer and {side} does not exist")
            with open(side, "rb") as f:
                tok = f.read()
    return model.eval(), Tokenizer(tok, model.cfg["max_tokens"])


def build_parser():
    p = argparse.ArgumentParser(description="Evaluate a Potamoi model (or a predictions file) on a dataset split.")
    src = p.add_mutually_exclusive_group(required=True)
    src.add_argument("--checkpoint", help="training checkpoint (.pt) or exported .safetensors")
    src.add_argument("--predictions", help="score this predictions file instead of running a model")
    p.add_argument("--data", required=True, help="dataset root")
    p.add_argument("--split", default="val")
    p.add_argument("--out", help="directory for predictions_<split>.jsonl and metrics_<split>.json")
    p.add_argument("--batch", type=int, default=8)
    p.add_argument("--conf", type=float, default=EVAL_SCORE_THR, help="score threshold before NMS")
    p.add_argument("--iou", type=float, help="NMS IoU threshold (default: the model's)")
    p.add_argument("--max-det", type=int, default=EVAL_MAX_DET)
    p.add_argument("--threads", type=int, default=1)
    p.add_argument("--limit", type=int, default=0, help="evaluate only the first N samples of the split")
    p.add_argument("--strict", action="store_true", help="--predictions: a missing sample is an error")
    p.add_argument("--json", action="store_true", help="print the metrics as JSON instead of tables")
    return p


def run(args, log=print):
    torch.set_num_threads(max(1, args.threads))
    if args.predictions:
        # A file's boxes were decoded when it was written: these would change nothing.
        parser = build_parser()
        ignored = ["--" + k.replace("_", "-") for k in ("conf", "iou", "max_det", "batch")
                   if getattr(args, k) != parser.get_default(k)]
        if ignored:
            raise ValueError(f"{', '.join(ignored)} decode a model's outputs and do nothing with "
                             "--predictions (its boxes are already decoded)")
        ids = D.read_split(args.data, args.split)
        res, warns = M.score_predictions(args.predictions, args.data, args.split, strict=args.strict,
                                         ids=ids[:args.limit] if args.limit else ids)
    else:
        model, tok = load_model_any(args.checkpoint)
        ids = D.read_split(args.data, args.split)
        if args.limit:
            ids = ids[:args.limit]
        ds = D.WaterVGDataset(args.data, args.split, model.cfg, tok, ids=ids)
        pred_path = None
        if args.out:
            os.makedirs(args.out, exist_ok=True)
            pred_path = os.path.join(args.out, f"predictions_{args.split}.jsonl")
        r = evaluate_model(model, ds, args.batch, pred_path=pred_path,
                           log=lambda s: print(s, file=sys.stderr, flush=True),
                           score_thr=args.conf, iou_thr=args.iou, max_det=args.max_det)
        res, warns = r["metrics"], r["warnings"]
    for w in warns:
        print(f"evaluate: warning: {w}", file=sys.stderr)
    text = M.to_json(res)
    if args.out:
        os.makedirs(args.out, exist_ok=True)
        with open(os.path.join(args.out, f"metrics_{args.split}.json"), "w") as f:
            f.write(text)
    log(text if args.json else M.format_tables(res))
    return res


def main(argv=None):
    args = build_parser().parse_args(argv)
    try:
        run(args)
    except (D.DatasetError, ValueError, FileNotFoundError, KeyError) as e:
        print(f"evaluate: error: {e}", file=sys.stderr)
        return 1
    return 0
