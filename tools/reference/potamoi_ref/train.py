"""Training loop for the reference Potamoi (docs/training.md).

SGD (momentum 0.937, Nesterov), weight decay 5e-4 on conv/linear weights only, per-iteration
cosine learning rate from --lr to --lr-min with linear warm-up over the first 3 epochs,
joint loss with uncertainty weighting (losses.py), a checkpoint after every epoch
(`last.pt`; `best.pt` when the validation fitness improves; `--checkpoint-every N` also
every N iterations), a stop at the end of the iteration on SIGTERM/SIGINT/SIGHUP with
`last.pt` written, exact resume from any of these, fine-tuning
from another run's checkpoint (`--init`, also at another input size), and a final
validation evaluation with the best weights.

`--init` also takes an exported potamoi-1 `.safetensors` file (the shipped model): its
inference form has every BatchNorm and branch folded into plain convolutions, so the run
trains that form, i.e. frozen-BN fine-tuning (as detectors fine-tune with frozen BN).
Its checkpoints say `"form": "inference"`; everything that reads checkpoints follows.

Checkpoints are the reference's training-form format (checkpoint.load_checkpoint reads them:
{"config", "model"}) plus the training state: "loss" (uncertainty weights), "optimizer",
"epoch" (epoch in progress), "epoch_iter" (batches of it done), "iteration", "rng",
"tokenizer" (SentencePiece model bytes), "args", "best_fitness", "history", "form"
("training", or "inference" for a run fine-tuning an export).
"""

import argparse
import json
import math
import os
import random
import shutil
import signal
import sys
import threading
import time

import numpy as np
import torch
import torch.nn as nn

from . import data as D
from .config import load_config, validate_config

TOKENIZER_FILE = "tokenizer.model"
DECAY_TYPES = (nn.Conv1d, nn.Conv2d, nn.ConvTranspose2d, nn.Linear)


def build_parser():
    p = argparse.ArgumentParser(description="Train the reference Potamoi on a WaterVG-format dataset.")
    p.add_argument("--config", default="nano", help="config name (tools/reference/configs) or JSON path")
    p.add_argument("--data", required=True, help="dataset root (docs/dataset.md)")
    p.add_argument("--out", required=True, help="run directory (checkpoints, tokenizer, logs)")
    p.add_argument("--epochs", type=int, default=80)
    p.add_argument("--batch", type=int, default=16)
    p.add_argument("--imgsz", type=int, default=None, help="square input size override (multiple of 64)")
    p.add_argument("--lr", type=float, default=1e-3, help="initial (peak) learning rate")
    p.add_argument("--lr-min", type=float, default=1e-5, help="final learning rate of the cosine")
    p.add_argument("--warmup-epochs", type=float, default=3.0)
    p.add_argument("--momentum", type=float, default=0.937)
    p.add_argument("--weight-decay", type=float, default=5e-4)
    p.add_argument("--clip-grad", type=float, default=10.0, help="max grad norm (0 = off)")
    p.add_argument("--loss-gain", type=float, default=1.0,
                   help="multiplies the joint loss before backward; the uncertainty weighting "
                   "makes each task's gradient about 1/2 grad(log L), independent of the loss's "
                   "scale, so this sets the step size like ultralytics' loss * batch")
    p.add_argument("--resume", action="store_true", help="continue from OUT/last.pt")
    p.add_argument("--init", metavar="CKPT",
                   help="fine-tune: start from this training checkpoint's weights, uncertainty "
                   "weights and tokenizer, with a fresh optimizer and schedule; --config may "
                   "change the input size (e.g. a higher resolution), not the layer sizes. "
                   "An exported .safetensors file is fine-tuned in its folded (frozen-BN) "
                   "form, its uncertainty weights set from the first batches' losses. With "
                   "--vision-only, a source with a radar branch gives all but that branch")
    p.add_argument("--reinit", action="append", default=[], metavar="PREFIX",
                   help="with --init: parameters whose names start with PREFIX (e.g. 'arw.') "
                   "keep this run's fresh initialisation instead of the source's weights; "
                   "repeatable")
    p.add_argument("--zero-init", action="append", default=[], metavar="PREFIX",
                   help="parameters whose names start with PREFIX start at zero (after --init), "
                   "e.g. a new branch's last layer so that it joins a trained model as a no-op "
                   "and grows only as far as it helps; repeatable")
    p.add_argument("--freeze", action="append", default=[], metavar="PREFIX",
                   help="parameters whose names start with PREFIX (e.g. 'img.') are not trained "
                   "and their modules stay in eval mode; repeatable")
    p.add_argument("--rec-boost", type=float, default=1.0, metavar="K",
                   help="fixed task weights: REC's uncertainty weight e^-s_rec times K at the start, "
                   "and both weights frozen for the run (learned ones would absorb the boost again); "
                   "1 = learned weights. With --init from a boosted run's checkpoint, K replaces "
                   "that run's boost")
    p.add_argument("--small-gt-growth", type=float, default=0.0, metavar="G",
                   help="assign a GT smaller than the finest stride the anchors within its box grown "
                        "to G strides (1 = the nearest cell's; 0 = ultralytics' rule, none)")
    p.add_argument("--vision-only", action="store_true", help="VVG benchmark: no radar branch")
    p.add_argument("--threads", type=int, default=1, help="torch intra-op threads")
    p.add_argument("--workers", type=int, default=0, help="DataLoader worker processes")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--max-iters", type=int, default=0, help="stop after this many iterations in total (smoke tests)")
    p.add_argument("--val-every", type=int, default=1, help="validate every N epochs (0 = only at the end)")
    p.add_argument("--val-split", default="val")
    p.add_argument("--train-split", default="train")
    p.add_argument("--log-every", type=int, default=10, help="progress line every N iterations")
    p.add_argument("--snapshot-every", type=int, default=0, metavar="N",
                   help="also save the weights every N iterations to OUT/snapshots/itNNNNNN.pt "
                        "(no optimizer state), to average later (average_checkpoints.py; 0 = off)")
    p.add_argument("--checkpoint-every", type=int, default=0, metavar="N",
                   help="also write the resumable OUT/last.pt every N iterations within an epoch, "
                        "so that a run killed without warning (SIGKILL, power) loses at most N "
                        "iterations (0 = only at epoch ends and stops)")
    p.add_argument("--no-final-eval", action="store_true")
    p.add_argument("--tokenizer", help="SentencePiece model to use instead of training one "
                   "(e.g. ALBERT's spiece.model, with --text-init)")
    p.add_argument("--text-init", help="initialise the text encoder from a PyTorch state dict "
                   "with Hugging Face AlbertModel names (pytorch_model.bin); the config's "
                   "text_encoder must have the same sizes")
    return p


# ---------------------------------------------------------------------------------------

def seed_everything(seed):
    random.seed(seed)
    np.random.seed(seed % (2 ** 32))
    torch.manual_seed(seed)


def rng_state():
    return {"python": random.getstate(), "numpy": np.random.get_state(), "torch": torch.get_rng_state()}


def set_rng_state(s):
    random.setstate(s["python"])
    np.random.set_state(s["numpy"])
    torch.set_rng_state(s["torch"])


def make_config(args, resumed_cfg=None):
    if resumed_cfg is not None:
        return validate_config(resumed_cfg)
    cfg = load_config(args.config)
    if args.imgsz:
        cfg["input_size"] = [int(args.imgsz), int(args.imgsz)]
    if args.vision_only:
        cfg["vision_only"] = True
    return validate_config(cfg)


def train_prompts(root, split):
    return [D.read_annotation(root, sid)["prompt"] for sid in D.read_split(root, split)]


def ensure_tokenizer(out_dir, root, split, cfg, log=print):
    """Loads OUT/tokenizer.model, or trains it on the split's prompts (vocab from config)."""
    from .tokenizer import Tokenizer, train_sentencepiece
    path = os.path.join(out_dir, TOKENIZER_FILE)
    if not os.path.exists(path):
        prompts = train_prompts(root, split)
        vocab = cfg["text_encoder"]["vocab_size"]
        log(f"training tokenizer on {len(prompts)} prompts (vocab <= {vocab})")
        model_bytes = train_sentencepiece(prompts, vocab)
        with open(path + ".tmp", "wb") as f:
            f.write(model_bytes)
        os.replace(path + ".tmp", path)
    tok = Tokenizer.from_file(path, cfg["max_tokens"])
    if tok.vocab_size > cfg["text_encoder"]["vocab_size"]:
        raise ValueError(f"{path}: {tok.vocab_size} pieces > config vocab_size {cfg['text_encoder']['vocab_size']}")
    return tok


SPATIAL_POSITION_SUFFIXES = ("pos_s", "pos_q")


def fit_spatial_positions(state, target):
    """MHSCA's spatial positional encodings (`*.pos_s` in the training form, `*.pos_q` in the
    folded form of an exported file; [1, D, h, w]) are sized to the feature maps of the
    training input; for another input size they are resized bilinearly, the same
    resize the model applies when it meets another size at run time, so the initialised model
    starts as the source model would run at the new size."""
    from .infer import resize_pos
    out = dict(state)
    for k, v in state.items():
        want = target.get(k)
        if (k.endswith(SPATIAL_POSITION_SUFFIXES) and want is not None and v.dim() == 4 and want.dim() == 4
                and v.shape[:2] == want.shape[:2] and v.shape != want.shape):
            out[k] = resize_pos(v, tuple(want.shape[-2:])).contiguous()
    return out


RADAR_BRANCH_PREFIXES = ("rad.", "arw.")


def init_state_for(source, fresh, vision_only, reinit=()):
    """The state --init loads into a fresh model (its state dict `fresh`): the source's
    tensors, less the radar branch when this run is vision-only (a VVG twin of an FVG run),
    with `reinit` prefixes taken from `fresh` (a part restarted, e.g. ARW under another
    channel weighting). Returns (state, names of source tensors left out)."""
    state, left_out = {}, []
    for k, v in source.items():
        if vision_only and k.startswith(RADAR_BRANCH_PREFIXES) and k not in fresh:
            left_out.append(k)
        else:
            state[k] = v
    for prefix in reinit:
        names = [k for k in fresh if k.startswith(prefix)]
        if not names:
            raise ValueError(f"--reinit {prefix}: no parameter of the model starts with it")
        for k in names:
            state[k] = fresh[k]
    return state, left_out


def parameters_under(model, prefix, flag):
    """The parameters whose names start with `prefix`; ValueError naming `flag` if none do."""
    params = [p for name, p in model.named_parameters() if name.startswith(prefix)]
    if not params:
        raise ValueError(f"{flag} {prefix}: no parameter of the model starts with it")
    return params


def zero_init_(model, prefixes):
    """Sets the parameters under `prefixes` to zero; returns how many tensors it set."""
    n = 0
    with torch.no_grad():
        for prefix in prefixes:
            for p in parameters_under(model, prefix, "--zero-init"):
                p.zero_()
                n += 1
    return n


def freeze_(model, prefixes):
    """Stops training the parameters under `prefixes` (requires_grad off, so autograd records
    nothing for a frozen encoder that only frozen inputs feed). Returns the modules under
    them, which `train` keeps in eval mode (BatchNorm statistics frozen too)."""
    for prefix in prefixes:
        for p in parameters_under(model, prefix, "--freeze"):
            p.requires_grad_(False)
    return [m for name, m in model.named_modules() if (name + ".").startswith(tuple(prefixes))]


def param_groups(model, extra_modules=(), weight_decay=5e-4):
    """Conv/linear weights get weight decay; everything else (BN, biases, embeddings,
    positional encodings, layer scales, uncertainty weights) none."""
    decay_ids = set()
    for m in model.modules():
        if isinstance(m, DECAY_TYPES):
            decay_ids.add(id(m.weight))
    decay, no_decay, seen = [], [], set()
    for mod in (model, *extra_modules):
        for p in mod.parameters():
            if not p.requires_grad or id(p) in seen:
                continue
            seen.add(id(p))
            (decay if id(p) in decay_ids else no_decay).append(p)
    return [{"params": decay, "weight_decay": weight_decay}, {"params": no_decay, "weight_decay": 0.0}]


def lr_at(it, total, warmup, lr0, lr_min):
    """Cosine from lr0 (it = 0) to lr_min (it = total), times a linear warm-up factor."""
    t = min(it, total) / max(total, 1)
    lr = lr_min + 0.5 * (lr0 - lr_min) * (1 + math.cos(math.pi * t))
    if warmup > 0 and it < warmup:
        lr *= (it + 1) / warmup
    return lr


def epoch_batches(n, batch, seed, epoch):
    """Deterministic shuffled batches of epoch `epoch`; a trailing batch of one sample is
    dropped (BatchNorm after global pooling needs two)."""
    g = torch.Generator().manual_seed(seed * 100003 + epoch)
    perm = torch.randperm(n, generator=g).tolist()
    out = [perm[i:i + batch] for i in range(0, n, batch)]
    if out and len(out[-1]) == 1 and n > 1:
        out.pop()
    return out


def model_inputs(batch, device):
    return (batch["image"].to(device), batch["rvp"].to(device), batch["input_ids"].to(device),
            batch["attention_mask"].to(device))


def fitness(metrics):
    """Model selection score: mean of AP50-95 and mIoU (undefined values count as 0)."""
    o = metrics["overall"]
    return 0.5 * (o["ap50_95"] or 0.0) + 0.5 * (o["miou"] or 0.0)


def load_state_dict_file(path):
    """A downloaded state dict (--text-init): Hugging Face's model.safetensors, or a PyTorch
    pickle (pytorch_model.bin) read with weights_only, so that the file can run no code."""
    if path.endswith(".safetensors"):
        from .safetensors_io import load_safetensors
        return load_safetensors(path)[0]
    return torch.load(path, map_location="cpu", weights_only=True)


def load_init_source(path):
    """--init: {"model", "loss" (None for an export), "tokenizer", "config", "origin", "form"}
    from a training checkpoint or an exported potamoi-1 .safetensors file."""
    if path.endswith(".safetensors"):
        from .checkpoint import load_inference
        imodel, meta, tok = load_inference(path)
        return {"model": imodel.state_dict(), "loss": None, "tokenizer": tok, "config": imodel.cfg,
                "origin": f"version {meta.get('version', '?')}", "form": "inference"}
    ck = torch.load(path, map_location="cpu")
    ck.setdefault("form", "training")
    ck["origin"] = f"iteration {ck.get('iteration', '?')}"
    return ck


def joint_loss(loss_fn, out, batch, input_hw, strides):
    """(loss, parts) of one forward's output; the RES loss also sees the auxiliary heads."""
    return loss_fn(out["rec"], [out["seg"]] + list(out.get("seg_aux", [])), batch, input_hw, strides)


def settle_uncertainty_weights(model, loss_fn, dataset, batches, input_hw, strides):
    """Sets each task's log-variance s_k to log L_k, the minimiser of its term
    1/2 e^-s L + 1/2 s, from the mean losses of `batches`, where training would drive it: an
    export carries no uncertainty weights, and s = 0 would weight REC ~5x more than a
    trained run (s_rec ~1.65)."""
    totals = torch.zeros(2)
    with torch.no_grad():
        for idx in batches:
            batch = D.collate([dataset[i] for i in idx])
            _, parts = joint_loss(loss_fn, model(*model_inputs(batch, "cpu")), batch, input_hw, strides)
            totals += torch.tensor([parts["rec"], parts["res"]])
        loss_fn.weighting.log_vars.copy_(torch.log(totals / len(batches)))
    return loss_fn.weighting.log_vars.tolist()


def run_version(cfg, out_dir, it):
    """The version string of a run's weights at iteration `it`."""
    return f"{cfg['name']}-{os.path.basename(os.path.normpath(out_dir))}-it{it}"


def _save_whole(path, model, loss_fn, tok, args, **extra):
    """Writes a checkpoint so that a partial file never replaces a whole one."""
    from .checkpoint import save_checkpoint
    tmp = path + ".tmp"
    save_checkpoint(model, tmp, loss=loss_fn.state_dict(), tokenizer=tok.model_bytes, args=vars(args), **extra)
    os.replace(tmp, path)


def save_training_checkpoint(path, model, loss_fn, optimizer, tok, args, **state):
    _save_whole(path, model, loss_fn, tok, args, optimizer=optimizer.state_dict(), rng=rng_state(), **state)


def save_snapshot(out_dir, model, loss_fn, tok, args, form, it):
    """Weights (and task weights) at iteration `it`, in the form average_checkpoints.py and
    --init read."""
    path = os.path.join(out_dir, "snapshots", f"it{it:06d}.pt")
    os.makedirs(os.path.dirname(path), exist_ok=True)
    _save_whole(path, model, loss_fn, tok, args, form=form, iteration=it,
                version=run_version(model.cfg, out_dir, it))
    return path


class StopOnSignal:
    """SIGTERM, SIGINT and SIGHUP ask the loop to stop after the iteration in progress (which
    then writes last.pt), instead of killing it with up to an epoch of work unsaved. A second
    signal of the same kind acts as before. Handlers only exist in the main thread, so a
    train() called from another thread runs without them."""

    SIGNALS = ("SIGTERM", "SIGINT", "SIGHUP")

    def __init__(self):
        self.received = None
        self._previous = {}

    def __enter__(self):
        if threading.current_thread() is threading.main_thread():
            for name in self.SIGNALS:
                sig = getattr(signal, name, None)
                if sig is not None:
                    self._previous[sig] = signal.signal(sig, self._handle)
        return self

    def _handle(self, sig, _frame):
        self.received = signal.Signals(sig).name
        signal.signal(sig, self._previous[sig])

    def __exit__(self, *_):
        for sig, handler in self._previous.items():
            signal.signal(sig, handler)


def _fmt_time(s):
    s = int(max(s, 0))
    return f"{s // 3600:d}:{s % 3600 // 60:02d}:{s % 60:02d}"


def train(args, log=print):
    from .checkpoint import model_for_form
    from .evaluate import evaluate_model
    from .losses import PotamoiLoss

    torch.set_num_threads(max(1, args.threads))
    os.makedirs(args.out, exist_ok=True)
    last_path = os.path.join(args.out, "last.pt")
    best_path = os.path.join(args.out, "best.pt")
    ck = None
    if args.resume:
        if not os.path.exists(last_path):
            raise FileNotFoundError(f"--resume: {last_path} not found")
        ck = torch.load(last_path, map_location="cpu")
        log(f"resuming from {last_path} (epoch {ck['epoch']}, iteration {ck['iteration']})")
        tok_path = os.path.join(args.out, TOKENIZER_FILE)
        if not os.path.exists(tok_path) and ck.get("tokenizer"):
            with open(tok_path, "wb") as f:
                f.write(ck["tokenizer"])
    else:
        seed_everything(args.seed)
    init = None
    if args.init and not ck:
        if args.tokenizer or args.text_init:
            raise ValueError("--init brings its checkpoint's tokenizer and text encoder; "
                             "drop --tokenizer/--text-init")
        init = load_init_source(args.init)
        if not init.get("tokenizer"):
            raise ValueError(f"--init: {args.init} carries no tokenizer")
        with open(os.path.join(args.out, TOKENIZER_FILE), "wb") as f:
            f.write(init["tokenizer"])
    cfg = make_config(args, ck["config"] if ck else None)
    if args.batch < 2:
        raise ValueError("--batch must be at least 2 (BatchNorm after global pooling)")
    if args.tokenizer and not ck:
        shutil.copyfile(args.tokenizer, os.path.join(args.out, TOKENIZER_FILE))
    tok = ensure_tokenizer(args.out, args.data, args.train_split, cfg, log)
    train_ds = D.WaterVGDataset(args.data, args.train_split, cfg, tok)
    if len(train_ds) < 2:
        raise ValueError(f"split '{args.train_split}' has {len(train_ds)} sample(s); need at least 2")
    val_ids = D.read_split(args.data, args.val_split) if os.path.exists(
        os.path.join(args.data, "splits", f"{args.val_split}.txt")) else []
    val_ds = D.WaterVGDataset(args.data, args.val_split, cfg, tok, ids=val_ids) if val_ids else None

    form = ck.get("form", "training") if ck else (init["form"] if init else "training")
    model = model_for_form(cfg, form)
    if args.text_init and not ck:
        from .checkpoint import load_hf_albert
        loaded = load_hf_albert(model.txt, load_state_dict_file(args.text_init))
        log(f"text encoder initialised from {args.text_init} ({len(loaded)} tensors)")
    if not (math.isfinite(args.small_gt_growth) and 0 <= args.small_gt_growth <= 4):
        raise ValueError(f"--small-gt-growth must be in [0, 4], got {args.small_gt_growth}")
    loss_fn = PotamoiLoss(cfg, small_gt_growth=args.small_gt_growth)
    if args.reinit and not args.init:
        raise ValueError("--reinit needs --init (and no --resume)")
    if init is not None:
        fresh = model.state_dict()
        state, left_out = init_state_for(init["model"], fresh, cfg["vision_only"], args.reinit)
        try:
            model.load_state_dict(fit_spatial_positions(state, fresh))
        except RuntimeError as e:
            raise ValueError(f"--init: {args.init} does not fit config {cfg['name']}: {e}") from None
        if left_out:
            log(f"--init: vision-only run, {len(left_out)} radar-branch tensors of the source left out")
        if args.reinit:
            log(f"--init: fresh initialisation kept for {', '.join(args.reinit)}")
        if init.get("loss") is not None:
            loss_fn.load_state_dict(init["loss"])
            # A boosted source's weights carry its boost: undo it, so that --rec-boost K is
            # K times the learned weighting here too, not K times the source's K.
            source_boost = float((init.get("args") or {}).get("rec_boost", 1.0))
            if source_boost != 1.0:
                with torch.no_grad():
                    loss_fn.weighting.log_vars[0] += math.log(source_boost)
                log(f"--init: the source's --rec-boost {source_boost:g} taken out of its task weights")
        log(f"initialised from {args.init} ({init['origin']}, "
            f"input {'x'.join(map(str, init['config']['input_size']))}, {form} form)")
    if args.zero_init and not ck:
        log(f"--zero-init {', '.join(args.zero_init)}: {zero_init_(model, args.zero_init)} tensors set to 0")
    for flag, n in (("--snapshot-every", args.snapshot_every), ("--checkpoint-every", args.checkpoint_every)):
        if n < 0:
            raise ValueError(f"{flag} must be 0 (off) or a positive number of iterations, got {n}")
    if not (math.isfinite(args.rec_boost) and args.rec_boost > 0):
        raise ValueError(f"--rec-boost must be a positive number, got {args.rec_boost}")
    fixed_task_weights = args.rec_boost != 1.0
    loss_fn.weighting.log_vars.requires_grad_(not fixed_task_weights)
    frozen_modules = freeze_(model, args.freeze)
    if args.freeze:
        n_train = sum(p.numel() for p in model.parameters() if p.requires_grad)
        n_all = sum(p.numel() for p in model.parameters())
        log(f"--freeze {', '.join(args.freeze)}: training {n_train} of {n_all} parameters")
    opt = torch.optim.SGD(param_groups(model, [loss_fn], args.weight_decay), lr=args.lr,
                          momentum=args.momentum, nesterov=True)
    start_epoch, start_iter, it, best, history = 0, 0, 0, -1.0, []
    if ck:
        model.load_state_dict(ck["model"])
        loss_fn.load_state_dict(ck["loss"])
        opt.load_state_dict(ck["optimizer"])
        start_epoch, start_iter, it = ck["epoch"], ck["epoch_iter"], ck["iteration"]
        best, history = ck.get("best_fitness", -1.0), ck.get("history", [])
        set_rng_state(ck["rng"])
        del ck
    with open(os.path.join(args.out, "config.json"), "w") as f:
        json.dump(cfg, f, indent=1)

    nb = len(epoch_batches(len(train_ds), args.batch, args.seed, 0))
    total = nb * args.epochs
    if args.max_iters:
        total_run = min(total, args.max_iters)
    else:
        total_run = total
    warmup = min(int(round(args.warmup_epochs * nb)), total)
    input_hw = tuple(cfg["input_size"])
    from .assign import level_strides
    strides = level_strides(cfg)
    log(f"config {cfg['name']} input {input_hw[0]}x{input_hw[1]} vision_only={cfg['vision_only']}; "
        f"train {len(train_ds)} samples, {nb} iterations/epoch, {args.epochs} epochs"
        + (f", stopping after {args.max_iters} iterations" if args.max_iters else ""))
    if init is not None and init.get("loss") is None:
        first = epoch_batches(len(train_ds), args.batch, args.seed, 0)[:4]
        s_init = settle_uncertainty_weights(model.eval(), loss_fn, train_ds, first, input_hw, strides)
        log(f"uncertainty weights from {len(first)} batches' losses: s_rec {s_init[0]:+.3f} "
            f"s_res {s_init[1]:+.3f}")
    if fixed_task_weights and not args.resume:  # a resumed run's weights carry the boost already
        with torch.no_grad():
            loss_fn.weighting.log_vars[0] -= math.log(args.rec_boost)
        s_rec, s_res = loss_fn.weighting.log_vars.tolist()
        log(f"--rec-boost {args.rec_boost:g}: task weights fixed at s_rec {s_rec:+.3f} s_res {s_res:+.3f}")
    del init

    def progress(epoch, ei, done_epoch):
        """Where the run is, as a checkpoint records it for --resume."""
        return {"form": form, "epoch": epoch + 1 if done_epoch else epoch, "epoch_iter": 0 if done_epoch else ei,
                "iteration": it, "best_fitness": best, "history": history,
                "version": run_version(cfg, args.out, it)}

    with StopOnSignal() as stop:
        stopped = False
        t_start, it_start = time.time(), it
        epoch = start_epoch
        for epoch in range(start_epoch, args.epochs):
            model.train()
            for m in frozen_modules:
                m.eval()
            loss_fn.train()
            batches = epoch_batches(len(train_ds), args.batch, args.seed, epoch)
            skip = start_iter if epoch == start_epoch else 0
            loader = torch.utils.data.DataLoader(train_ds, batch_sampler=batches[skip:], collate_fn=D.collate,
                                                 num_workers=args.workers)
            ei = skip
            run_loss, run_n = 0.0, 0
            history_item = None
            for batch in loader:
                lr = lr_at(it, total, warmup, args.lr, args.lr_min)
                for g in opt.param_groups:
                    g["lr"] = lr
                out = model(*model_inputs(batch, "cpu"))
                loss, parts = joint_loss(loss_fn, out, batch, input_hw, strides)
                if not torch.isfinite(loss):
                    raise FloatingPointError(f"non-finite loss at iteration {it}: {parts}")
                opt.zero_grad(set_to_none=True)
                (loss * args.loss_gain).backward()
                grad_norm = float("nan")
                if args.clip_grad > 0:
                    grad_norm = float(torch.nn.utils.clip_grad_norm_(
                        [p for g in opt.param_groups for p in g["params"]], args.clip_grad))
                opt.step()
                it += 1
                ei += 1
                run_loss += parts["loss"]
                run_n += 1
                history_item = {"iteration": it, "epoch": epoch, "lr": lr, **{k: parts[k] for k in
                                ("loss", "rec", "res", "box", "dfl", "cls", "s1", "s2")}}
                if it % max(1, args.log_every) == 0 or ei == len(batches) or it == total_run:
                    el = time.time() - t_start
                    rate = (it - it_start) / max(el, 1e-9)
                    eta = (total_run - it) / max(rate, 1e-9)
                    log(f"epoch {epoch + 1}/{args.epochs} iter {ei}/{len(batches)} (total {it}/{total_run}) "
                        f"loss {parts['loss']:.4f} rec {parts['rec']:.4f} "
                        f"(box {parts['box']:.3f} dfl {parts['dfl']:.3f} "
                        f"cls {parts['cls']:.3f}) res {parts['res']:.4f} s {parts['s1']:+.3f}/{parts['s2']:+.3f} "
                        f"grad {grad_norm:.2f} lr {lr:.2e} {rate:.2f} it/s ETA {_fmt_time(eta)}")
                if args.snapshot_every and it % args.snapshot_every == 0:
                    log(f"snapshot {save_snapshot(args.out, model, loss_fn, tok, args, form, it)}")
                if stop.received:
                    log(f"{stop.received}: stopping after iteration {it}")
                    stopped = True
                    break
                if args.max_iters and it >= args.max_iters:
                    stopped = True
                    break
                if args.checkpoint_every and it % args.checkpoint_every == 0 and ei < len(batches):
                    save_training_checkpoint(last_path, model, loss_fn, opt, tok, args,
                                             **progress(epoch, ei, done_epoch=False))
                    log(f"checkpoint {last_path} (iteration {it})")
            done_epoch = ei >= len(batches)
            if history_item is not None:
                history.append(dict(history_item, mean_loss=run_loss / max(run_n, 1)))
            state = progress(epoch, ei, done_epoch)
            val_now = val_ds is not None and done_epoch and args.val_every > 0 and (epoch + 1) % args.val_every == 0
            if val_now:
                metrics = evaluate_model(model, val_ds, batch_size=args.batch)["metrics"]
                f = fitness(metrics)
                o = metrics["overall"]
                pct = {k: ("n/a" if o[k] is None else f"{100 * o[k]:.2f}")
                       for k in ("ap50", "ap50_95", "ar50_95", "miou")}
                log(f"val epoch {epoch + 1}: AP50 {pct['ap50']} AP50-95 {pct['ap50_95']} "
                    f"AR50-95 {pct['ar50_95']} mIoU {pct['miou']} fitness {f:.4f}")
                if history:
                    history[-1]["val"] = {k: o[k] for k in ("ap50", "ap50_95", "ar50_95", "miou")}
                if f > best:
                    best = state["best_fitness"] = f
                    state["val_metrics"] = metrics["overall"]
                    save_training_checkpoint(best_path, model, loss_fn, opt, tok, args, **state)
            save_training_checkpoint(last_path, model, loss_fn, opt, tok, args, **state)
            log(f"saved {last_path}")
            if stopped:
                break
    summary = {"iterations": it, "epoch": epoch, "last": last_path, "stopped_early": stopped,
               "final_loss": history[-1]["loss"] if history else None}
    if stop.received:
        summary["signal"] = stop.received
    # No validation ever picked a best (best_fitness < 0): best.pt is the latest weights,
    # also after a --resume that continued a run whose best.pt was the earlier last.pt.
    if best < 0 and os.path.exists(last_path):
        shutil.copyfile(last_path, best_path)
    summary["best"] = best_path
    if val_ds is not None and not args.no_final_eval and not stop.received:
        from .checkpoint import load_checkpoint
        bm, _ = load_checkpoint(best_path)
        res = evaluate_model(bm, val_ds, batch_size=args.batch,
                             pred_path=os.path.join(args.out, f"predictions_{args.val_split}.jsonl"))
        from .metrics import format_tables, to_json
        with open(os.path.join(args.out, f"metrics_{args.val_split}.json"), "w") as f:
            f.write(to_json(res["metrics"]))
        log(f"final {args.val_split} evaluation ({best_path}):\n" + format_tables(res["metrics"]))
        summary["metrics"] = res["metrics"]["overall"]
    with open(os.path.join(args.out, "summary.json"), "w") as f:
        json.dump(summary, f, indent=1, default=str)
    return summary


def main(argv=None):
    args = build_parser().parse_args(argv)
    try:
        summary = train(args, log=lambda s: print(s, flush=True))
    except (D.DatasetError, ValueError, FileNotFoundError, FloatingPointError) as e:
        print(f"train: error: {e}", file=sys.stderr)
        return 1
    # A run stopped by a signal did not finish: the shell's status for that signal, so
    # that a calling script sees it as killed (and --resume continues it).
    return 128 + signal.Signals[summary["signal"]].value if "signal" in summary else 0
