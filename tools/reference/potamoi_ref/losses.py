"""Training losses (docs/potamoi-spec.md §3, §6.6, §8.9-8.11).

  L_REC = (7.5 * sum_fg (1 - CIoU) * w + 1.5 * sum_fg DFL * w + 0.5 * sum BCE) / sum(target scores)
          with w = an anchor's target score, boxes in grid units of the anchor's level.
  L_RES = sum over the x8, x16, x32 seg heads (coefficients 1, 1, 1) of Dice + Focal on the
          softmax of 2-class logits (class 0 = background).
  L     = 1/2 e^-s1 L_REC + 1/2 e^-s2 L_RES + 1/2 (s1 + s2), s = log sigma^2 learnable, init 0.

Unlike ultralytics, L_REC is not multiplied by the batch size (the spec's formula); the
uncertainty weights absorb any constant scale anyway.
"""


import torch
import torch.nn as nn
import torch.nn.functional as F

from .assign import TaskAlignedAssigner, bbox_iou_pairs, make_anchors


def ciou(box1, box2, eps=1e-7):
    """CIoU of xyxy boxes [..., 4] (broadcast): IoU - rho^2/c^2 - alpha v, alpha without grad."""
    return bbox_iou_pairs(box1, box2, ciou=True, eps=eps)


def dist2bbox(dist, points):
    """ltrb distances [..., 4] around points [..., 2] -> xyxy."""
    lt, rb = dist.split(2, -1)
    return torch.cat([points - lt, points + rb], -1)


def bbox2dist(points, boxes, max_dist):
    """xyxy boxes around points -> ltrb distances clamped to [0, max_dist]."""
    x1y1, x2y2 = boxes.split(2, -1)
    return torch.cat([points - x1y1, x2y2 - points], -1).clamp(0, max_dist)


def dfl_decode(pred_dist, reg_max):
    """[..., 4 * reg_max] logits (sides l, t, r, b, bins inner) -> expected distances [..., 4]."""
    p = pred_dist.reshape(*pred_dist.shape[:-1], 4, reg_max).softmax(-1)
    bins = torch.arange(reg_max, dtype=p.dtype, device=p.device)
    return (p * bins).sum(-1)


def dfl_loss(pred_dist, target):
    """Distribution focal loss. pred_dist [N, 4, reg_max] logits, target [N, 4] in
    [0, reg_max - 1 - 0.01] -> [N] (mean over the 4 sides)."""
    n, s, r = pred_dist.shape
    tl = target.floor().long()
    tr = tl + 1
    wl = tr.to(target.dtype) - target
    wr = 1 - wl
    logits = pred_dist.reshape(-1, r)
    ce_l = F.cross_entropy(logits, tl.reshape(-1), reduction="none").reshape(n, s)
    ce_r = F.cross_entropy(logits, tr.reshape(-1), reduction="none").reshape(n, s)
    return (ce_l * wl + ce_r * wr).mean(-1)


def dice_loss(logits, target, beta=1.0, smooth=1e-5):
    """Dice/F-beta loss on softmax probabilities. logits [B, C, H, W], target [B, H, W] long.
    Per class c: score = ((1+b^2) tp + s) / ((1+b^2) tp + b^2 fn + fp + s), with tp, fp, fn
    summed over the batch and pixels; loss = 1 - mean_c score."""
    c = logits.shape[1]
    p = logits.softmax(1)
    onehot = F.one_hot(target.long(), c).permute(0, 3, 1, 2).to(p.dtype)
    dims = (0, 2, 3)
    tp = (p * onehot).sum(dims)
    fp = p.sum(dims) - tp
    fn = onehot.sum(dims) - tp
    b2 = beta * beta
    score = ((1 + b2) * tp + smooth) / ((1 + b2) * tp + b2 * fn + fp + smooth)
    return 1 - score.mean()


def focal_loss(logits, target, alpha=0.5, gamma=2.0):
    """Softmax focal loss averaged over pixels: mean(-alpha (1 - pt)^gamma log pt)."""
    logpt = -F.cross_entropy(logits, target.long(), reduction="none")
    pt = logpt.exp()
    return (-(1 - pt) ** gamma * alpha * logpt).mean()


class RecLoss(nn.Module):
    """YOLOv8-style detection loss for one class over any number of levels."""

    def __init__(self, reg_max=16, nc=1, topk=10, alpha=0.5, beta=6.0,
                 box_gain=7.5, dfl_gain=1.5, cls_gain=0.5, small_gt_growth=0.0):
        super().__init__()
        self.reg_max, self.nc = reg_max, nc
        self.gains = (box_gain, dfl_gain, cls_gain)
        self.assigner = TaskAlignedAssigner(topk=topk, num_classes=nc, alpha=alpha, beta=beta,
                                            small_gt_growth=small_gt_growth)

    def forward(self, feats, gt_boxes, gt_valid, input_hw, strides=None, gt_labels=None):
        """feats: list of [B, 4*reg_max + nc, H_i, W_i] (channels [box | conf]);
        gt_boxes [B, M, 4] xyxy in input pixels; gt_valid [B, M] bool.
        strides: per level; derived from input_hw / H_i when None (and checked if given).
        Returns (loss, parts dict of floats)."""
        b = feats[0].shape[0]
        no = 4 * self.reg_max + self.nc
        derived = [input_hw[0] / f.shape[-2] for f in feats]
        if strides is None:
            strides = derived
        elif any(abs(float(s) - d) > 1e-6 for s, d in zip(strides, derived)):
            raise ValueError(f"head strides {list(strides)} do not match feature sizes ({derived})")
        x = torch.cat([f.reshape(b, no, -1) for f in feats], -1).permute(0, 2, 1)  # B A no
        pred_dist, pred_logit = x[..., :4 * self.reg_max], x[..., 4 * self.reg_max:]
        points, stride = make_anchors([f.shape[-2:] for f in feats], strides,
                                      device=x.device, dtype=x.dtype)
        pred_box = dist2bbox(dfl_decode(pred_dist, self.reg_max), points)  # grid units
        if gt_labels is None:
            gt_labels = torch.zeros(gt_boxes.shape[:2], dtype=torch.int64, device=x.device)
        _, t_boxes, t_scores, fg, _ = self.assigner(
            pred_logit.detach().sigmoid(), (pred_box.detach() * stride).to(gt_boxes.dtype),
            points * stride, gt_labels, gt_boxes, gt_valid, anc_strides=stride)
        tss = t_scores.sum().clamp(min=1)
        l_cls = F.binary_cross_entropy_with_logits(pred_logit, t_scores.to(pred_logit.dtype),
                                                   reduction="sum") / tss
        l_box = pred_logit.new_zeros(())
        l_dfl = pred_logit.new_zeros(())
        if bool(fg.any()):
            w = t_scores.sum(-1)[fg]
            tb = t_boxes / stride[None]  # grid units
            iou = ciou(pred_box[fg], tb[fg])
            l_box = ((1 - iou) * w).sum() / tss
            tdist = bbox2dist(points[None].expand(b, -1, -1)[fg], tb[fg], self.reg_max - 1 - 0.01)
            l_dfl = (dfl_loss(pred_dist[fg].reshape(-1, 4, self.reg_max), tdist) * w).sum() / tss
        gb, gd, gc = self.gains
        loss = gb * l_box + gd * l_dfl + gc * l_cls
        return loss, {"box": float(l_box), "dfl": float(l_dfl), "cls": float(l_cls),
                      "num_fg": int(fg.sum())}


class ResLoss(nn.Module):
    def __init__(self, coefs=(1.0, 1.0, 1.0), beta=1.0, smooth=1e-5, alpha=0.5, gamma=2.0):
        super().__init__()
        self.coefs = tuple(coefs)
        self.beta, self.smooth, self.alpha, self.gamma = beta, smooth, alpha, gamma

    def forward(self, logits_list, target):
        """logits_list: [B, 2, h, w] per seg head (x8 first); resized bilinearly to the
        target's size when they differ. target [B, H, W] long."""
        if torch.is_tensor(logits_list):
            logits_list = [logits_list]
        total = target.new_zeros((), dtype=torch.float32)
        parts = {}
        for i, (lg, c) in enumerate(zip(logits_list, self.coefs)):
            if lg.shape[-2:] != target.shape[-2:]:
                lg = F.interpolate(lg, size=target.shape[-2:], mode="bilinear", align_corners=False)
            d = dice_loss(lg, target, self.beta, self.smooth)
            f = focal_loss(lg, target, self.alpha, self.gamma)
            total = total + c * (d + f)
            parts[f"dice{i}"], parts[f"focal{i}"] = float(d), float(f)
        return total, parts


class UncertaintyWeighting(nn.Module):
    """L = 1/2 e^-s1 L1 + 1/2 e^-s2 L2 + 1/2 (s1 + s2), s_k = log sigma_k^2 (init 0)."""

    def __init__(self, n=2):
        super().__init__()
        self.log_vars = nn.Parameter(torch.zeros(n))

    def forward(self, *losses):
        s = self.log_vars
        total = 0.0
        for k, l in enumerate(losses):
            total = total + 0.5 * torch.exp(-s[k]) * l + 0.5 * s[k]
        return total


class PotamoiLoss(nn.Module):
    """Joint loss. Holds the learnable uncertainty weights (put its parameters in the
    optimizer, without weight decay, and save its state_dict with the checkpoint)."""

    def __init__(self, cfg, small_gt_growth=0.0):
        super().__init__()
        rh = cfg["rec_head"]
        self.rec = RecLoss(reg_max=rh["reg_max"], nc=rh["nc"], small_gt_growth=small_gt_growth)
        self.res = ResLoss()
        self.weighting = UncertaintyWeighting(2)

    def forward(self, rec_feats, seg_logits, batch, input_hw, strides=None):
        l_rec, pr = self.rec(rec_feats, batch["boxes"], batch["gt_valid"], input_hw, strides)
        l_res, ps = self.res(seg_logits, batch["mask"])
        total = self.weighting(l_rec, l_res)
        parts = {"loss": float(total), "rec": float(l_rec), "res": float(l_res),
                 "s1": float(self.weighting.log_vars[0]), "s2": float(self.weighting.log_vars[1])}
        parts.update(pr)
        parts.update(ps)
        return total, parts
