"""Heatmaps -> sub-pixel keypoints: argmax, then DARK (Zhang et al. 2020) or the classic quarter-pixel shift.

Both follow mmpose (``get_heatmap_maximum``, ``refine_keypoints_dark``, ``refine_keypoints``) on (N, K, h, w)
float32 maps; coordinates are heatmap px (x, y), scores the map maxima.
"""

from __future__ import annotations

import numpy as np


def heatmap_maximum(heatmaps: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(N, K, h, w) -> locations (N, K, 2) heatmap px (x, y) as float, values (N, K)."""
    n, k, h, w = heatmaps.shape
    flat = heatmaps.reshape(n, k, -1)
    idx = flat.argmax(axis=-1)
    vals = np.take_along_axis(flat, idx[..., None], axis=-1)[..., 0]
    locs = np.stack([idx % w, idx // w], axis=-1).astype(np.float64)
    return locs, vals


def refine_quarter(locs: np.ndarray, heatmaps: np.ndarray) -> np.ndarray:
    """Shift each maximum a quarter pixel towards the higher neighbour (SimpleBaseline's decoding)."""
    n, k, h, w = heatmaps.shape
    x = locs[..., 0].astype(np.int64)
    y = locs[..., 1].astype(np.int64)
    ni, ki = np.meshgrid(np.arange(n), np.arange(k), indexing="ij")
    out = locs.copy()
    inner_x = (x > 0) & (x < w - 1)
    inner_y = (y > 0) & (y < h - 1)
    dx = heatmaps[ni, ki, y, np.clip(x + 1, 0, w - 1)] - heatmaps[ni, ki, y, np.clip(x - 1, 0, w - 1)]
    dy = heatmaps[ni, ki, np.clip(y + 1, 0, h - 1), x] - heatmaps[ni, ki, np.clip(y - 1, 0, h - 1), x]
    out[..., 0] += np.where(inner_x, 0.25 * np.sign(dx), 0.0)
    out[..., 1] += np.where(inner_y, 0.25 * np.sign(dy), 0.0)
    return out


def _gaussian_kernel(size: int) -> np.ndarray:
    sigma = 0.3 * ((size - 1) * 0.5 - 1) + 0.8  # OpenCV's sigma for a kernel size (as mmpose's blur)
    g = np.exp(-0.5 * ((np.arange(size) - size // 2) / sigma) ** 2)
    return g / g.sum()


def refine_dark(locs: np.ndarray, heatmaps: np.ndarray, blur_kernel: int = 11) -> np.ndarray:
    """DARK: Gaussian-blur each map, take logs, one Newton step of the 2D Taylor expansion at the maximum.

    As mmpose's ``refine_keypoints_dark`` (``tests/test_model_families.py`` holds it as the reference): the blur
    sees zeros beyond the map's edges, logs of values floored at 1e-10, central differences with a spacing of two
    px for the second derivatives, and maxima within 2 px of an edge are not refined. Only the 5x5 neighbourhood
    of each maximum is needed, so the blur is evaluated there alone; mmpose's rescaling of the blurred map to the
    original maximum is a constant under the logarithm and is left out. One deviation: a Newton step beyond a
    pixel (the log-map not locally Gaussian) is not taken.
    """
    n, k, h, w = heatmaps.shape
    r = blur_kernel // 2
    pad = r + 2
    maps = heatmaps.reshape(n * k, h, w)
    offsets = np.arange(-pad, pad + 1)
    x = locs[..., 0].reshape(-1).astype(np.int64)
    y = locs[..., 1].reshape(-1).astype(np.int64)
    rows = (y[:, None] + offsets)[:, :, None]
    cols = (x[:, None] + offsets)[:, None, :]
    inside = (rows >= 0) & (rows < h) & (cols >= 0) & (cols < w)
    patches = np.where(inside, maps[np.arange(n * k)[:, None, None], np.clip(rows, 0, h - 1),
                                    np.clip(cols, 0, w - 1)], 0.0).astype(np.float64)  # (NK, 2 pad + 1) ** 2
    g = _gaussian_kernel(blur_kernel)
    G = np.zeros((5, 2 * pad + 1))
    for i in range(5):
        G[i, i:i + blur_kernel] = g
    L = np.log(np.maximum(np.einsum("ia,nab,jb->nij", G, patches, G), 1e-10))  # (NK, 5, 5), centre [2, 2]
    c = L[:, 2, 2]
    gx = 0.5 * (L[:, 2, 3] - L[:, 2, 1])
    gy = 0.5 * (L[:, 3, 2] - L[:, 1, 2])
    dxx = 0.25 * (L[:, 2, 4] - 2 * c + L[:, 2, 0])
    dyy = 0.25 * (L[:, 4, 2] - 2 * c + L[:, 0, 2])
    dxy = 0.25 * (L[:, 3, 3] - L[:, 1, 3] - L[:, 3, 1] + L[:, 1, 1])
    det = dxx * dyy - dxy ** 2
    ok = (np.abs(det) > 1e-12) & (x > 1) & (x < w - 2) & (y > 1) & (y < h - 2)
    safe = np.where(ok, det, 1.0)
    step_x = np.where(ok, -(dyy * gx - dxy * gy) / safe, 0.0)
    step_y = np.where(ok, -(dxx * gy - dxy * gx) / safe, 0.0)
    big = (np.abs(step_x) > 1.0) | (np.abs(step_y) > 1.0)
    step = np.stack([np.where(big, 0, step_x), np.where(big, 0, step_y)], axis=-1)
    return locs + step.reshape(n, k, 2)


def decode_heatmaps(heatmaps: np.ndarray, method: str = "dark", blur_kernel: int = 11
                    ) -> tuple[np.ndarray, np.ndarray]:
    """(N, K, h, w) -> keypoints (N, K, 2) heatmap px (x, y), scores (N, K) clipped to [0, 1]."""
    locs, vals = heatmap_maximum(heatmaps)
    if method == "dark":
        locs = refine_dark(locs, heatmaps, blur_kernel)
    elif method == "quarter":
        locs = refine_quarter(locs, heatmaps)
    elif method != "argmax":
        raise ValueError(f"unknown heatmap decoding {method!r} (dark, quarter, argmax)")
    return locs, np.clip(vals, 0.0, 1.0)


def flip_back(heatmaps_flipped: np.ndarray, flip_index: tuple[int, ...], shift: bool = True) -> np.ndarray:
    """Heatmaps of horizontally flipped crops (N, K, h, w) -> heatmaps in the unflipped frame, left/right swapped.

    ``shift`` moves the flipped maps one heatmap pixel right, undoing the non-UDP flip misalignment (mmpose 0.x).
    """
    back = heatmaps_flipped[:, list(flip_index), :, ::-1].copy()
    if shift:
        back[..., 1:] = back[..., :-1].copy()
    return back
