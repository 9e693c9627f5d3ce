"""Offline gap filling of one camera's tracks: a boxer hidden behind his opponent gets the box interpolated
between where he was last seen and where he re-emerges.

The online tracker can only carry a hidden boxer on its damped prediction (it does not know where he will come
out), and stops reporting that box once it collapses onto the boxer in front. Offline, both ends of the gap are
known: the box is interpolated linearly between the two detections around it (as ByteTrack's and most offline
MOT pipelines' interpolation), for gaps up to ``max_gap_frames``, in the frames where the interpolated box lies
mostly (``hidden_ioa``) inside a detected box -- a boxer merely undetected in the open is left without a box.
Filled and carried rows keep score 0 (a box without a detection).
"""

from __future__ import annotations

import numpy as np

from ringcap.eval.tracking import box_coverage


def fill_hidden_gaps(frame: np.ndarray, track_id: np.ndarray, box: np.ndarray, score: np.ndarray,
                     max_gap_frames: int, hidden_ioa: float) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Rows (R,) frames, (R,) ids, (R, 4) px boxes, (R,) scores (0: carried, no detection) -> the same columns with
    each track's carried rows inside a gap of at most ``max_gap_frames`` between two of its detections replaced by
    interpolated boxes (where hidden), sorted by frame then id."""
    frame = np.asarray(frame, np.int64)
    track_id = np.asarray(track_id, np.int64)
    box = np.asarray(box, np.float64).reshape(-1, 4)
    score = np.asarray(score, np.float64)
    detected = score > 0
    det_order = np.flatnonzero(detected)[np.argsort(frame[detected], kind="stable")]
    det_frame = frame[det_order]  # all detections, by frame: the boxes a hidden person may lie behind
    keep = np.ones(len(frame), bool)
    new_frame, new_id, new_box = [], [], []
    for k in np.unique(track_id):
        own = det_order[track_id[det_order] == k]  # this track's detections, by frame
        ends = np.flatnonzero((np.diff(frame[own]) > 1) & (np.diff(frame[own]) <= max_gap_frames))
        carried = np.flatnonzero((track_id == k) & ~detected)
        in_gap = np.searchsorted(frame[own], frame[carried])  # index of the detection after each carried row
        keep[carried[np.isin(in_gap - 1, ends)]] = False
        for a, b in zip(own[ends], own[ends + 1]):
            f = np.arange(frame[a] + 1, frame[b])
            u = ((f - frame[a]) / (frame[b] - frame[a]))[:, None]
            guess = (1 - u) * box[a] + u * box[b]  # (G, 4)
            others = det_order[np.searchsorted(det_frame, f[0], "left"):np.searchsorted(det_frame, f[-1], "right")]
            inside = np.where(frame[others][None] == f[:, None], box_coverage(guess, box[others]), 0.0)  # (G, M)
            hidden = inside.max(axis=1, initial=0.0) >= hidden_ioa
            new_frame.append(f[hidden])
            new_id.append(np.full(int(hidden.sum()), k))
            new_box.append(guess[hidden])
    out_frame = np.concatenate([frame[keep], *new_frame])
    out_id = np.concatenate([track_id[keep], *new_id])
    out_box = np.concatenate([box[keep], *new_box]).reshape(-1, 4)
    out_score = np.concatenate([score[keep], np.zeros(len(out_frame) - int(keep.sum()))])
    order = np.lexsort((out_id, out_frame))
    return out_frame[order], out_id[order], out_box[order], out_score[order]
