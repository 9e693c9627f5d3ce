"""SimCC decoding (RTMPose): per keypoint two 1D classification vectors, ``simcc_x`` (N, K, Wx) over the input's
width and ``simcc_y`` (N, K, Hy) over its height, at ``split_ratio`` bins per input px.

Follows mmpose's / rtmlib's ``get_simcc_maximum``: the argmax of each vector is the location (bins), the score the
smaller of the two maxima (or their mean), and a keypoint whose score is <= 0 gets location -1.
"""

from __future__ import annotations

import numpy as np


def simcc_maximum(simcc_x: np.ndarray, simcc_y: np.ndarray, score: str = "min") -> tuple[np.ndarray, np.ndarray]:
    """(N, K, Wx), (N, K, Hy) -> locations (N, K, 2) bins (x, y) as float, scores (N, K): ``min`` (mmpose, rtmlib)
    or ``mean`` of the x and y maxima; locations -1 where the score is <= 0."""
    x_locs = simcc_x.argmax(axis=-1)
    y_locs = simcc_y.argmax(axis=-1)
    locs = np.stack([x_locs, y_locs], axis=-1).astype(np.float64)
    max_x = simcc_x.max(axis=-1)
    max_y = simcc_y.max(axis=-1)
    if score == "min":
        vals = np.minimum(max_x, max_y)
    elif score == "mean":
        vals = 0.5 * (max_x + max_y)
    else:
        raise ValueError(f"unknown SimCC score {score!r} (min, mean)")
    locs[vals <= 0] = -1
    return locs, vals


def decode_simcc(simcc_x: np.ndarray, simcc_y: np.ndarray, split_ratio: float = 2.0, score: str = "min"
                 ) -> tuple[np.ndarray, np.ndarray]:
    """(N, K, Wx), (N, K, Hy) -> keypoints (N, K, 2) input px (x, y), scores (N, K) clipped to [0, 1] (a keypoint
    of score 0 sits at -1 / split_ratio, as in rtmlib)."""
    locs, vals = simcc_maximum(simcc_x, simcc_y, score)
    return locs / split_ratio, np.clip(vals, 0.0, 1.0)


def flip_back_simcc(simcc_x_flipped: np.ndarray, simcc_y_flipped: np.ndarray, flip_index: tuple[int, ...]
                    ) -> tuple[np.ndarray, np.ndarray]:
    """SimCC vectors of horizontally flipped crops -> vectors in the unflipped frame, left/right swapped (mmpose's
    ``flip_vectors``: the x vectors reversed, no shift)."""
    idx = list(flip_index)
    return simcc_x_flipped[:, idx, ::-1].copy(), simcc_y_flipped[:, idx].copy()
