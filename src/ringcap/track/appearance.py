"""Appearance of a person box: a hue histogram of its saturated pixels (trunks, gloves) plus a neutral share.

Pixels of the box that fall inside another detection's box are left out, so that in a clinch each box's histogram
holds mostly its own boxer's colours. Compared by Bhattacharyya distance in [0, 1] (0 = identical), optionally after
removing what all known persons share (skin, floor): :func:`without_shared`.
"""

from __future__ import annotations

import cv2
import numpy as np

HUE_BINS = 18
SAT_MIN, VAL_MIN = 90, 40  # of 255: below this a pixel is neutral (skin, floor, ropes)
MIN_OWN_SHARE = 0.15  # a box with less of its area outside the other boxes is histogrammed whole
MIN_DISTINCT_MASS = 0.1  # a histogram with less than this left after removing the shared part is kept whole


def box_histograms(frame_bgr: np.ndarray, boxes: np.ndarray) -> np.ndarray:
    """(H, W, 3) uint8 BGR, (M, 4) px -> (M, HUE_BINS + 1) float32 histograms summing to 1 (last bin: neutral)."""
    h, w = frame_bgr.shape[:2]
    out = np.zeros((len(boxes), HUE_BINS + 1), np.float32)
    if len(boxes) == 0:
        return out
    ib = np.round(np.asarray(boxes, np.float64)).astype(np.int64)
    ib[:, [0, 2]] = ib[:, [0, 2]].clip(0, w)
    ib[:, [1, 3]] = ib[:, [1, 3]].clip(0, h)
    for i, (x0, y0, x1, y1) in enumerate(ib):
        if x1 - x0 < 2 or y1 - y0 < 2:
            out[i, -1] = 1.0
            continue
        hsv = cv2.cvtColor(frame_bgr[y0:y1, x0:x1], cv2.COLOR_BGR2HSV)
        keep = np.ones(hsv.shape[:2], bool)
        for j, (a0, b0, a1, b1) in enumerate(ib):
            if j != i:
                keep[max(b0 - y0, 0):max(b1 - y0, 0), max(a0 - x0, 0):max(a1 - x0, 0)] = False
        if keep.sum() < MIN_OWN_SHARE * keep.size:  # almost fully covered: use the whole box, not nothing
            keep[:] = True
        px = hsv[keep]
        coloured = (px[:, 1] >= SAT_MIN) & (px[:, 2] >= VAL_MIN)
        hue = (px[coloured, 0].astype(np.int64) + 10) % 180  # keep red (hue ~0 and ~175) in one bin
        hist = np.bincount(hue * HUE_BINS // 180, minlength=HUE_BINS)
        out[i, :HUE_BINS] = hist
        out[i, -1] = 0.25 * (~coloured).sum()  # neutral pixels count less: every boxer has skin and floor
        out[i] /= max(out[i].sum(), 1e-9)
    return out


def bhattacharyya(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """(M, D), (T, D) histograms summing to 1 -> (M, T) distances in [0, 1]."""
    bc = np.sqrt(np.clip(a, 0, None))[:, None, :] * np.sqrt(np.clip(b, 0, None))[None, :, :]
    return np.sqrt(np.clip(1.0 - bc.sum(axis=-1), 0.0, 1.0))


def without_shared(hists: np.ndarray, identities: np.ndarray) -> np.ndarray:
    """(M, D) histograms minus the part every one of the (K, D) identity histograms holds (their elementwise
    minimum), renormalised -> (M, D). With K < 2 nothing is shared and ``hists`` come back unchanged; a row with
    less than ``MIN_DISTINCT_MASS`` left (a box showing no trunks or gloves) is kept whole: its remainder is noise.

    Every boxer shows skin and floor; only trunks and gloves tell them apart. Comparing what is left after the
    shared part makes the distance between the persons' own memories near 1 instead of ~0.6.
    """
    if len(identities) < 2:
        return hists
    rest = np.clip(hists - identities.min(axis=0), 0.0, None)
    total = rest.sum(axis=-1, keepdims=True)
    return np.where(total > MIN_DISTINCT_MASS, rest / np.maximum(total, 1e-12), hists)
