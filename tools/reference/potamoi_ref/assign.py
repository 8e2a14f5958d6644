"""Anchor generation and the task-aligned assigner (TAL) of the YOLOv8 REC loss.

Written from the description in docs/potamoi-spec.md §3 (the ultralytics v8 behaviour):
anchors are cell centres in grid units, levels concatenated in head order; a GT's
candidates are the anchors whose centres lie strictly inside it; the alignment metric is
s^alpha * CIoU^beta over those candidates; each GT keeps its top-k candidates; an anchor
claimed by several GTs goes to the one with the highest IoU; target scores are the
alignment metric normalised per GT so that the GT's best anchor gets that GT's best IoU.
"""

import torch


def level_strides(cfg):
    """REC head strides, P2..P5, from the model config (option A: 8, 16, 32, 64).

    Prefers the model code's list (model.LEVEL_STRIDES) or one in the config; otherwise
    derives it from the PAN option. RecLoss also checks it against the feature sizes.
    """
    try:
        from .model import LEVEL_STRIDES
        if cfg.get("pan", {}).get("option", "A") == "A":
            return [int(s) for s in LEVEL_STRIDES]
    except ImportError:
        pass
    for key in ("strides", "rec_strides"):
        v = cfg.get("rec_head", {}).get(key) if isinstance(cfg.get("rec_head"), dict) else None
        if v:
            return [int(s) for s in v]
    opt = cfg.get("pan", {}).get("option", "A")
    if opt == "A":
        return [8, 16, 32, 64]
    if opt == "B":
        return [4, 8, 16, 32]
    raise ValueError(f"unknown pan option {opt!r}")


def make_anchors(feat_hw, strides, offset=0.5, device=None, dtype=torch.float32):
    """Anchor centres per level, concatenated.

    feat_hw: list of (H_i, W_i) (or feature tensors [B, C, H_i, W_i]).
    Returns (points [A, 2] as (x, y) in grid units of their level, stride [A, 1]).
    Row-major within a level (y outer, x inner).
    """
    pts, strs = [], []
    for hw, s in zip(feat_hw, strides):
        if torch.is_tensor(hw):
            device = device or hw.device
            hw = hw.shape[-2:]
        h, w = int(hw[0]), int(hw[1])
        sy = torch.arange(h, device=device, dtype=dtype) + offset
        sx = torch.arange(w, device=device, dtype=dtype) + offset
        yy, xx = torch.meshgrid(sy, sx, indexing="ij")
        pts.append(torch.stack([xx, yy], -1).reshape(-1, 2))
        strs.append(torch.full((h * w, 1), float(s), device=device, dtype=dtype))
    return torch.cat(pts), torch.cat(strs)


def bbox_iou_pairs(b1, b2, ciou=False, eps=1e-7):
    """IoU (or CIoU) of broadcastable xyxy boxes [..., 4] -> [...]."""
    x1, y1, x2, y2 = b1.unbind(-1)
    X1, Y1, X2, Y2 = b2.unbind(-1)
    w1, h1 = x2 - x1, y2 - y1 + eps
    w2, h2 = X2 - X1, Y2 - Y1 + eps
    inter = (torch.min(x2, X2) - torch.max(x1, X1)).clamp(min=0) * \
            (torch.min(y2, Y2) - torch.max(y1, Y1)).clamp(min=0)
    union = w1 * h1 + w2 * h2 - inter + eps
    iou = inter / union
    if not ciou:
        return iou
    cw = torch.max(x2, X2) - torch.min(x1, X1)
    ch = torch.max(y2, Y2) - torch.min(y1, Y1)
    c2 = cw ** 2 + ch ** 2 + eps
    rho2 = ((X1 + X2 - x1 - x2) ** 2 + (Y1 + Y2 - y1 - y2) ** 2) / 4
    v = (4 / torch.pi ** 2) * (torch.atan(w2 / h2) - torch.atan(w1 / h1)) ** 2
    with torch.no_grad():
        alpha = v / (v - iou + (1 + eps))
    return iou - (rho2 / c2 + v * alpha)


def anchors_in_boxes(points, boxes, eps=1e-9, min_size=None):
    """points [A, 2], boxes [B, M, 4] -> bool [B, M, A]: centre strictly inside the box.

    min_size [A] (optional, 0 = as is): each anchor tests the box grown about its centre
    to at least that width and height, so that a box smaller than a cell still has an
    anchor (see TaskAlignedAssigner's small_gt_growth)."""
    p = points[None, None]  # 1 1 A 2
    if min_size is None:
        lt = p - boxes[:, :, None, :2]
        rb = boxes[:, :, None, 2:] - p
        return torch.cat([lt, rb], -1).amin(-1) > eps
    centre = (boxes[..., :2] + boxes[..., 2:])[:, :, None, :] / 2  # B M 1 2
    half = (boxes[..., 2:] - boxes[..., :2])[:, :, None, :] / 2
    half = torch.maximum(half, min_size.to(half.dtype)[None, None, :, None] / 2)  # B M A 2
    return (half - (p - centre).abs()).amin(-1) > eps


class TaskAlignedAssigner(torch.nn.Module):
    """small_gt_growth g > 0 departs from ultralytics: at the finest level a GT's candidate
    region is grown about its centre to at least g strides wide and high. Without it a GT
    smaller than a cell holds no anchor centre about half of the time (a 5 px box at stride
    8: 61 %), gets no positive anchor and is learned as background (docs/training.md)."""

    def __init__(self, topk=10, num_classes=1, alpha=0.5, beta=6.0, eps=1e-9, small_gt_growth=0.0):
        super().__init__()
        self.topk, self.nc, self.alpha, self.beta, self.eps = topk, num_classes, alpha, beta, eps
        self.small_gt_growth = float(small_gt_growth)

    @torch.no_grad()
    def forward(self, pd_scores, pd_boxes, anc_points, gt_labels, gt_boxes, gt_valid,
                anc_strides=None):
        """
        pd_scores [B, A, C] (probabilities), pd_boxes [B, A, 4] xyxy, anc_points [A, 2]
        (same units as the boxes), gt_labels [B, M] int64, gt_boxes [B, M, 4] xyxy,
        gt_valid [B, M] bool, anc_strides [A] or [A, 1] (in the boxes' units; needed
        with small_gt_growth).
        Returns target_labels [B, A], target_boxes [B, A, 4], target_scores [B, A, C],
        fg_mask [B, A] bool, target_gt_idx [B, A].
        """
        b, a, c = pd_scores.shape
        m = gt_boxes.shape[1]
        dev = pd_scores.device
        if m == 0 or not bool(gt_valid.any()):
            return (torch.full((b, a), self.nc, dtype=torch.int64, device=dev),
                    torch.zeros(b, a, 4, device=dev), torch.zeros_like(pd_scores),
                    torch.zeros(b, a, dtype=torch.bool, device=dev),
                    torch.zeros(b, a, dtype=torch.int64, device=dev))
        gt_labels = gt_labels.long().clamp(0, c - 1)
        valid = gt_valid.bool()
        min_size = None
        if self.small_gt_growth > 0:
            if anc_strides is None:
                raise ValueError("small_gt_growth needs the anchors' strides")
            st = anc_strides.reshape(-1)
            min_size = torch.where(st == st.min(), st * self.small_gt_growth, torch.zeros_like(st))
        in_gt = anchors_in_boxes(anc_points, gt_boxes, min_size=min_size) & valid[:, :, None]  # B M A

        # Alignment metric over candidate anchors.
        overlaps = torch.zeros(b, m, a, dtype=pd_boxes.dtype, device=dev)
        scores = torch.zeros(b, m, a, dtype=pd_scores.dtype, device=dev)
        bi, mi, ai = in_gt.nonzero(as_tuple=True)
        overlaps[bi, mi, ai] = bbox_iou_pairs(gt_boxes[bi, mi], pd_boxes[bi, ai], ciou=True).clamp(min=0).to(overlaps.dtype)
        scores[bi, mi, ai] = pd_scores[bi, ai, gt_labels[bi, mi]]
        align = scores.pow(self.alpha) * overlaps.pow(self.beta)  # zero off-candidates

        # Top-k candidates per GT (ties broken by torch.topk; zero-metric picks are dropped
        # by the candidate mask below, as in the reference behaviour).
        k = min(self.topk, a)
        topk_idx = align.topk(k, dim=-1, largest=True).indices  # B M k
        is_topk = torch.zeros_like(align, dtype=torch.bool)
        is_topk.scatter_(-1, topk_idx, True)
        # Candidates with a zero metric (CIoU <= 0 or score 0) are dropped: they would get a
        # zero target score anyway, and keeping them would make the result depend on how
        # topk breaks ties among zeros.
        mask_pos = is_topk & in_gt & (align > 0)  # B M A

        # One GT per anchor: the highest IoU among the GTs that claim it.
        fg_count = mask_pos.sum(1)  # B A
        if bool((fg_count > 1).any()):
            multi = (fg_count > 1)[:, None, :].expand(-1, m, -1)
            best = overlaps.argmax(1)  # B A
            only_best = torch.zeros_like(mask_pos)
            only_best.scatter_(1, best[:, None, :], True)
            mask_pos = torch.where(multi, only_best, mask_pos)
            fg_count = mask_pos.sum(1)
        fg_mask = fg_count > 0
        target_gt_idx = mask_pos.to(torch.int8).argmax(1)  # B A

        bidx = torch.arange(b, device=dev)[:, None]
        target_labels = gt_labels[bidx, target_gt_idx]  # B A
        target_boxes = gt_boxes[bidx, target_gt_idx]  # B A 4
        target_scores = torch.nn.functional.one_hot(target_labels, c).to(pd_scores.dtype)
        target_scores = target_scores * fg_mask[..., None]

        # Normalise: per GT, scale its anchors' metric so the max equals its max IoU.
        align = align * mask_pos
        pos_align_max = align.amax(-1, keepdim=True)  # B M 1
        pos_iou_max = (overlaps * mask_pos).amax(-1, keepdim=True)
        norm = (align * pos_iou_max / (pos_align_max + self.eps)).amax(1)  # B A
        target_scores = target_scores * norm[..., None]
        target_labels = torch.where(fg_mask, target_labels, torch.full_like(target_labels, self.nc))
        return target_labels, target_boxes, target_scores, fg_mask, target_gt_idx
