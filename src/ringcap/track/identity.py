"""Offline identity smoothing of one camera's tracks: undo the online tracker's swaps with the whole video in view.

The online tracker decides each frame with what it has seen so far; in a clinch two overlapping boxes look alike
frame by frame, and a boxer who vanishes behind his opponent can leave his id to him. Offline, a camera's whole
track table is known, so the identities can be chosen for the whole video at once:

* state: per frame, a permutation pi of the K track ids (tracker id k is identity pi[k]); K! states, K <= 4;
* evidence: each row's appearance (hue histogram, :mod:`ringcap.track.appearance`, without what all boxers share)
  against each identity's appearance memory, weighted by how much of the box the row has to itself;
* transitions: changing pi between frames costs ``switch_cost``; every frame pair costs the motion of each
  identity's box centre (in box heights), so a tracker flip between two boxes is undone where the motion says so,
  and a swap is cheap only where boxes overlap;
* Viterbi picks the cheapest sequence; memories are re-estimated from the relabelled rows (a few rounds).

Rows without a histogram (boxes carried through an occlusion) carry no appearance evidence.
"""

from __future__ import annotations

import itertools
from dataclasses import dataclass

import numpy as np

from ringcap.errors import ConfigError
from ringcap.eval.tracking import box_coverage
from ringcap.track.appearance import bhattacharyya, without_shared

MAX_IDS = 4  # 4! = 24 permutation states; more ids are left as the online tracker gave them


@dataclass(frozen=True)
class IdentitySettings:
    """The ``tracking.identity`` section: offline relabelling of the online tracks."""

    enabled: bool = True
    # On the demo bouts (8 cameras): mean IDF1 0.904 -> 0.914, id switches 25 -> 14 (sweep 0.25..3 x 1..30).
    switch_cost: float = 0.5  # per change of the id permutation (in units of appearance distance x rows)
    motion_weight: float = 10.0  # per box height that an identity's box centre moves between frames
    rounds: int = 3  # Viterbi / memory re-estimation rounds
    seed_frames: int = 30  # each id's first memory: its first rows of this many frames

    def __post_init__(self) -> None:
        if self.switch_cost < 0 or self.motion_weight < 0 or self.rounds < 1 or self.seed_frames < 1:
            raise ConfigError("tracking.identity: switch_cost and motion_weight must be >= 0, rounds and "
                              "seed_frames >= 1")


def _memories(label: np.ndarray, frame: np.ndarray, hist: np.ndarray, weight: np.ndarray, k: int,
              seed_frames: int | None) -> np.ndarray:
    """(R,) identity per row, (R,) frames, (R, D) histograms (NaN rows: none), (R,) weights -> (K, D) memories."""
    mem = np.zeros((k, hist.shape[1]))
    for i in range(k):
        sel = (label == i) & np.isfinite(hist).all(axis=1) & (weight > 0)
        if seed_frames is not None and sel.any():
            sel &= frame < frame[sel].min() + seed_frames
        if sel.any():
            mem[i] = np.average(hist[sel], axis=0, weights=weight[sel])
        else:
            mem[i] = 1.0 / hist.shape[1]
    return mem / mem.sum(axis=1, keepdims=True)


def _rows_by_frame(frame: np.ndarray) -> list[np.ndarray]:
    """(R,) frames -> per distinct frame, in frame order, the indices of its rows."""
    order = np.argsort(frame, kind="stable")
    starts = np.unique(frame[order], return_index=True)[1]
    return np.split(order, starts[1:])


def _exclusive_fraction(groups: list[np.ndarray], box: np.ndarray, observed: np.ndarray) -> np.ndarray:
    """Rows grouped by frame, (R, 4) boxes, (R,) bool rows with a detection -> (R,) fraction of each box outside
    the most-covering other detected box of its frame (a carried box is a guess behind the detection: it takes
    nothing from the detection's view)."""
    out = np.ones(len(box))
    for rows in groups:
        rows = rows[observed[rows]]
        if len(rows) > 1:
            inside = box_coverage(box[rows], box[rows])
            np.fill_diagonal(inside, 0.0)
            out[rows] = 1.0 - inside.max(axis=1)
    return out


def smooth_identities(frame: np.ndarray, track_id: np.ndarray, box: np.ndarray, hist: np.ndarray,
                      settings: IdentitySettings) -> np.ndarray:
    """Relabel one camera's track rows -> (R,) new track ids (the same set of ids).

    frame (R,) video frames; track_id (R,) ids unique per frame; box (R, 4) px; hist (R, D) appearance histograms
    (rows of NaN where no detection was seen).
    """
    frame = np.asarray(frame, np.int64)
    track_id = np.asarray(track_id, np.int64)
    ids = np.unique(track_id)
    k = len(ids)
    if not settings.enabled or k < 2 or k > MAX_IDS:
        return track_id.copy()
    tracker_label = np.searchsorted(ids, track_id)
    perms = np.array(list(itertools.permutations(range(k))))  # (S, K): tracker label -> identity
    n_states = len(perms)
    row_of = _rows_by_frame(frame)
    n_frames = len(row_of)
    frame_index = np.unique(frame, return_inverse=True)[1].reshape(-1)  # (R,) each row's frame, 0..F-1
    has_hist = np.isfinite(hist).all(axis=1)
    weight = np.clip(_exclusive_fraction(row_of, box, has_hist), 0.0, 1.0) ** 2
    centre = 0.5 * (box[:, :2] + box[:, 2:])
    height = np.maximum(box[:, 3] - box[:, 1], 1.0)

    # Transition costs between consecutive frames (F-1, S, S): they do not depend on the memories.
    trans = np.full((max(n_frames - 1, 0), n_states, n_states), settings.switch_cost)
    trans[:, np.arange(n_states), np.arange(n_states)] = 0.0
    for t in range(1, n_frames):
        trans[t - 1] += settings.motion_weight * _motion_cost(row_of[t - 1], row_of[t], tracker_label, perms, centre,
                                                              height)

    label = tracker_label.copy()
    for round_index in range(settings.rounds):
        mem = _memories(label, frame, hist, weight, k, settings.seed_frames if round_index == 0 else None)
        own = without_shared(np.where(has_hist[:, None], hist, 1.0 / hist.shape[1]), mem)
        dist = bhattacharyya(own, without_shared(mem, mem))  # (R, K): row vs identity
        dist[~has_hist] = 0.0
        # Unary cost of each state per frame (rows' weighted distances to the identity the state gives them),
        # then Viterbi over the frames.
        row_cost = weight[:, None] * np.take_along_axis(dist, perms[:, tracker_label].T, axis=1)  # (R, S)
        unary = np.zeros((n_frames, n_states))
        np.add.at(unary, frame_index, row_cost)
        back = np.zeros((n_frames, n_states), np.int64)
        total = unary[0].copy()
        for t in range(1, n_frames):
            cand = total[:, None] + trans[t - 1]  # (from, to)
            back[t] = np.argmin(cand, axis=0)
            total = cand[back[t], np.arange(n_states)] + unary[t]
        state = np.zeros(n_frames, np.int64)
        state[-1] = int(np.argmin(total))
        for t in range(n_frames - 1, 0, -1):
            state[t - 1] = back[t, state[t]]
        new_label = perms[state[frame_index], tracker_label]
        if np.array_equal(new_label, label) and round_index > 0:
            break
        label = new_label
    return ids[label]


def _motion_cost(prev_rows: np.ndarray, rows: np.ndarray, tracker_label: np.ndarray, perms: np.ndarray,
                 centre: np.ndarray, height: np.ndarray) -> np.ndarray:
    """(S, S) motion of going from state a to state b: per identity present in both frames, the jump of its box
    centre in box heights (so a flip of the tracker's labels between two boxes is costly unless undone)."""
    n_states, k = perms.shape
    prev_pos = np.full((k, 2), np.nan)
    pos = np.full((k, 2), np.nan)
    scale = np.full(k, np.nan)
    prev_pos[tracker_label[prev_rows]] = centre[prev_rows]
    pos[tracker_label[rows]] = centre[rows]
    scale[tracker_label[rows]] = height[rows]
    # inv[s, i]: the tracker label that identity i is under state s.
    inv = np.argsort(perms, axis=1)
    a_lab = inv[:, None, :]  # (S, 1, K) from-state labels per identity
    b_lab = inv[None, :, :]  # (1, S, K)
    jump = np.linalg.norm(pos[b_lab] - prev_pos[a_lab], axis=-1) / scale[b_lab]  # (S, S, K)
    return np.where(np.isfinite(jump), jump, 0.0).sum(axis=-1)
