"""Pre-processing mirror of the engine (docs/model-format.md §7): image normalisation, resize
(stretch or letterbox), RVP map construction from radar points, calibration file parsing."""

import math

import cv2
import numpy as np

LETTERBOX_PAD = 114


class Geometry:
    """Maps original-image pixel coordinates to model-input coordinates and back."""

    def __init__(self, orig_hw, input_hw, mode):
        self.h0, self.w0 = orig_hw
        self.h, self.w = input_hw
        self.mode = mode
        if mode == "stretch":
            self.sx, self.sy = self.w / self.w0, self.h / self.h0
            self.left = self.top = 0
            self.nw, self.nh = self.w, self.h
        elif mode == "letterbox":
            r = min(self.h / self.h0, self.w / self.w0)
            self.sx = self.sy = r
            self.nw, self.nh = int(round(self.w0 * r)), int(round(self.h0 * r))
            self.left, self.top = (self.w - self.nw) // 2, (self.h - self.nh) // 2
        else:
            raise ValueError(f"unknown resize mode '{mode}'")

    def to_input(self, u, v):
        return u * self.sx + self.left, v * self.sy + self.top

    def to_orig(self, x, y):
        return (x - self.left) / self.sx, (y - self.top) / self.sy


def shrink_factor(h0, w0, nh, nw):
    """Whole factor k by which a frame is box-averaged (INTER_AREA) before the bilinear
    resize to the content size nh x nw: the largest that keeps it at least that size, when
    it is 2 or more. INTER_LINEAR alone reads only the 2 x 2 source pixels around each
    output pixel, so a frame several times the input size is sampled, not averaged, and
    aliases; the model was trained on 640 x 360 frames, which take no shrink at 256 x 448."""
    k = min(w0 // nw, h0 // nh)
    return k if k >= 2 else 1


def resize_content(rgb, nh, nw):
    """rgb uint8 [H0, W0, 3] -> uint8 [nh, nw, 3]: shrink_factor's box average, then bilinear."""
    h0, w0 = rgb.shape[:2]
    k = shrink_factor(h0, w0, nh, nw)
    if k > 1:
        rgb = cv2.resize(rgb, (w0 // k, h0 // k), interpolation=cv2.INTER_AREA)
    return cv2.resize(rgb, (nw, nh), interpolation=cv2.INTER_LINEAR)


def resize_image(rgb, input_hw, mode):
    """rgb uint8 [H0, W0, 3] -> uint8 [H, W, 3] and its Geometry."""
    g = Geometry(rgb.shape[:2], input_hw, mode)
    if mode == "stretch":
        return resize_content(rgb, g.h, g.w), g
    out = np.full((g.h, g.w, 3), LETTERBOX_PAD, dtype=np.uint8)
    out[g.top:g.top + g.nh, g.left:g.left + g.nw] = resize_content(rgb, g.nh, g.nw)
    return out, g


def normalize_image(rgb_resized, mean, std):
    """uint8 [H, W, 3] RGB -> float32 [3, H, W] with (x/255 - mean)/std."""
    x = rgb_resized.astype(np.float32) / np.float32(255.0)
    x = (x - np.asarray(mean, np.float32)) / np.asarray(std, np.float32)
    return np.ascontiguousarray(x.transpose(2, 0, 1))


def preprocess_image(rgb, cfg):
    """Returns (float32 [3, H, W], Geometry)."""
    img, g = resize_image(rgb, cfg["input_size"], cfg["resize"])
    return normalize_image(img, cfg["image_mean"], cfg["image_std"]), g


def project_points(points, t_camera_radar, projection):
    """points [N, >=3] (x, y, z, ...) -> (u, v, depth) arrays in original-image pixels."""
    p = np.asarray(points, np.float64)
    xyz1 = np.concatenate([p[:, :3], np.ones((len(p), 1))], 1)
    xc = xyz1 @ np.asarray(t_camera_radar, np.float64).T
    uvw = xc @ np.asarray(projection, np.float64).T
    with np.errstate(divide="ignore", invalid="ignore"):
        u, v = uvw[:, 0] / uvw[:, 2], uvw[:, 1] / uvw[:, 2]
    return u, v, xc[:, 2]


def build_rvp(points, t_camera_radar, projection, orig_hw, cfg):
    """RVP map float32 [3, H, W] (range, comp_velocity, power) from radar points.

    points: [N, 5] (x, y, z, comp_velocity, power) or [N, 6] with range last. One pixel per
    point; the smallest range wins a collision (the first point on ties); empty pixels 0.
    """
    h, w = cfg["input_size"]
    g = Geometry(orig_hw, (h, w), cfg["resize"])
    out = np.zeros((3, h, w), np.float32)
    filled = np.zeros((h, w), bool)
    p = np.asarray(points, np.float64).reshape(-1, np.asarray(points).shape[-1] if len(points) else 5)
    if len(p) == 0:
        return out
    rng = p[:, 5] if p.shape[1] > 5 else np.sqrt((p[:, :3] ** 2).sum(1))
    u, v, depth = project_points(p, t_camera_radar, projection)
    best = np.full((h, w), np.inf)
    for k in range(len(p)):
        if not (depth[k] > 0 and 0 <= u[k] < g.w0 and 0 <= v[k] < g.h0):
            continue
        x, y = g.to_input(u[k], v[k])
        col, row = min(int(math.floor(x)), w - 1), min(int(math.floor(y)), h - 1)
        if rng[k] < best[row, col]:
            best[row, col] = rng[k]
            out[:, row, col] = (rng[k], p[k, 3], p[k, 4])
            filled[row, col] = True
    rn = cfg["rvp_norm"]
    if rn["mode"] == "nonempty_standardize":
        mean, std = np.asarray(rn["mean"], np.float32), np.asarray(rn["std"], np.float32)
        out = np.where(filled[None], (out - mean[:, None, None]) / std[:, None, None], 0).astype(np.float32)
    return out


def _is_number(token):
    try:
        float(token)
        return True
    except ValueError:
        return False


def parse_calib(text):
    """WaterScenes calib file, as data/calibration.cc reads it: exactly two non-blank lines,
    each an optional name token (one that is not a number) and then exactly 16 floats
    (t_camera_radar, row-major) and 12 (the 3x4 projection). Returns (4x4, 3x4) float64
    arrays; ValueError saying what is wrong otherwise."""
    lines = [ln.split() for ln in text.splitlines() if ln.strip()]
    if len(lines) != 2:
        raise ValueError(f"calibration: expected 2 lines (t_camera_radar, camera_projection), "
                         f"got {len(lines)}")
    out = []
    for tokens, n, what in ((lines[0], 16, "t_camera_radar (4x4)"),
                            (lines[1], 12, "camera_projection (3x4)")):
        if tokens and not _is_number(tokens[0]):
            tokens = tokens[1:]
        if len(tokens) != n:
            raise ValueError(f"calibration: {what}: expected {n} numbers, got {len(tokens)}")
        out.append(np.array([float(x) for x in tokens], np.float64))
    return out[0].reshape(4, 4), out[1].reshape(3, 4)
