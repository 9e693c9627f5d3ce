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
    keep = np.ones(len(frame), bool)
    new_frame, new_id, new_box = [], [], []
    det_frames = frame[detected]
    det_order = np.argsort(det_frames, kind="stable")
    det_sorted = det_frames[det_order]
    det_boxes = box[detected][det_order]
    for k in np.unique(track_id):
        own = np.nonzero(detected & (track_id == k))[0]
        own = own[np.argsort(frame[own], kind="stable")]
        for a, b in zip(own[:-1], own[1:]):
            fa, fb = frame[a], frame[b]
            if not 1 < fb - fa <= max_gap_frames:
                continue
            keep[(track_id == k) & ~detected & (frame > fa) & (frame < fb)] = False
            for f in range(fa + 1, fb):
                u = (f - fa) / (fb - fa)
                guess = (1 - u) * box[a] + u * box[b]
                others = det_boxes[np.searchsorted(det_sorted, f, "left"):np.searchsorted(det_sorted, f, "right")]
                if len(others) and float(box_coverage(guess[None], others).max()) >= hidden_ioa:
                    new_frame.append(f)
                    new_id.append(k)
                    new_box.append(guess)
    out_frame = np.concatenate([frame[keep], np.asarray(new_frame, np.int64)])
    out_id = np.concatenate([track_id[keep], np.asarray(new_id, np.int64)])
    out_box = np.concatenate([box[keep], np.asarray(new_box, np.float64).reshape(-1, 4)])
    out_score = np.concatenate([score[keep], np.zeros(len(new_frame))])
    order = np.lexsort((out_id, out_frame))
    return out_frame[order], out_id[order], out_box[order], out_score[order]
