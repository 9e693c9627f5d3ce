"""Tracking and identity metrics through py-motmetrics: CLEAR MOT (MOTA, ID switches) and IDF1 (Ristani et al. 2016).

Detections are given as flat arrays, one row per (frame, id): integer frame indices ``(N,)``, ids ``(N,)`` (any
hashable values, unique within a frame) and geometry -- boxes ``(N, 4)`` px as ``(x0, y0, x1, y1)``, or points
``(N, D)`` / ``(N, J, D)`` (a position, or a pose compared by its mean joint distance). Rows whose geometry is
entirely non-finite are dropped (a NaN box is no detection). Per frame, motmetrics matches ground truth to
predictions with the CLEAR MOT rule: keep last frame's pairs while they stay within the threshold, then Hungarian
assignment for the rest.
"""

from __future__ import annotations

from typing import Any, Callable, Literal, overload

import motmetrics as mm
import numpy as np
from scipy.optimize import linear_sum_assignment

_SUMMARY = ("idf1", "idp", "idr", "mota", "motp", "precision", "recall", "num_switches", "num_frames",
            "num_matches", "num_misses", "num_false_positives", "num_objects")

ROLE_BOXER, ROLE_REFEREE = "boxer", "referee"  # the ground truth's role names (ringcap.io.ground_truth)

DistanceFn = Callable[[np.ndarray, np.ndarray], np.ndarray]


def _detections(frames: np.ndarray, ids: np.ndarray, geometry: np.ndarray, name: str,
                keep: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Validate one detection table and keep the rows selected by ``keep`` (N,) bool."""
    frames = np.asarray(frames)
    ids = np.asarray(ids)
    if frames.ndim != 1 or ids.shape != frames.shape or geometry.shape[0] != frames.shape[0]:
        raise ValueError(f"{name}: frames {frames.shape}, ids {ids.shape} and geometry {geometry.shape} must have "
                         "one row per detection")
    if frames.size and not np.issubdtype(frames.dtype, np.integer) and np.any(np.mod(frames, 1) != 0):
        raise ValueError(f"{name}: frame indices must be integers")
    frames = frames.astype(np.int64)[keep]
    ids = ids[keep]
    if frames.size:
        pairs = np.unique(np.stack([frames, np.unique(ids, return_inverse=True)[1].reshape(-1)]), axis=1)
        if pairs.shape[1] != frames.size:
            raise ValueError(f"{name}: an id occurs more than once in one frame")
    return frames, ids, geometry[keep]


def _accumulate(gt_frames: np.ndarray, gt_codes: np.ndarray, pred_frames: np.ndarray, pred_codes: np.ndarray,
                distance: DistanceFn) -> mm.MOTAccumulator:
    """Feed motmetrics frame by frame; ``distance(gt_rows, pred_rows)`` gives the (n, m) matrix, NaN = no pair."""
    acc = mm.MOTAccumulator(auto_id=False)
    gt_order = np.argsort(gt_frames, kind="stable")
    pred_order = np.argsort(pred_frames, kind="stable")
    gt_sorted, pred_sorted = gt_frames[gt_order], pred_frames[pred_order]
    for frame in np.union1d(gt_frames, pred_frames):
        g = gt_order[np.searchsorted(gt_sorted, frame, "left"):np.searchsorted(gt_sorted, frame, "right")]
        p = pred_order[np.searchsorted(pred_sorted, frame, "left"):np.searchsorted(pred_sorted, frame, "right")]
        acc.update(gt_codes[g], pred_codes[p], distance(g, p), frameid=int(frame))
    return acc


def _summary(acc: mm.MOTAccumulator, frames: np.ndarray, fps: float, num_frames: int | None) -> dict[str, float]:
    if fps <= 0:
        raise ValueError(f"fps must be positive, got {fps}")
    row = mm.metrics.create().compute(acc, metrics=list(_SUMMARY), name="all").iloc[0]
    out = {key: float(row[key]) for key in _SUMMARY}
    out["id_switches"] = out.pop("num_switches")
    if num_frames is None:
        num_frames = int(frames.max() - frames.min() + 1) if frames.size else 0
    minutes = num_frames / fps / 60.0
    out["duration_s"] = minutes * 60.0
    out["id_switches_per_min"] = out["id_switches"] / minutes if minutes > 0 else float("nan")
    return out


def _codes(gt_ids: np.ndarray, pred_ids: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Integer codes for both id sets (motmetrics stores ids as floats); returns codes and the id tables."""
    gt_table, gt_codes = np.unique(gt_ids, return_inverse=True)
    pred_table, pred_codes = np.unique(pred_ids, return_inverse=True)
    return gt_codes.reshape(-1), pred_codes.reshape(-1), gt_table, pred_table


def _xywh(xyxy: np.ndarray) -> np.ndarray:
    """``(n, 4)`` corners -> ``(n, 4)`` (x, y, width, height), the layout motmetrics expects."""
    return np.concatenate([xyxy[:, :2], xyxy[:, 2:] - xyxy[:, :2]], axis=1)


def _has_point(points: np.ndarray) -> np.ndarray:
    """``(N, J, D) -> (N,)``: True where at least one point is finite."""
    return np.isfinite(points).all(axis=-1).any(axis=-1)


def box_iou(a_xyxy: np.ndarray, b_xyxy: np.ndarray) -> np.ndarray:
    """Pairwise IoU, ``(n, 4) px, (m, 4) px -> (n, m)``; boxes are ``(x0, y0, x1, y1)``."""
    a = _xywh(np.asarray(a_xyxy, dtype=np.float64).reshape(-1, 4))
    b = _xywh(np.asarray(b_xyxy, dtype=np.float64).reshape(-1, 4))
    return mm.distances.boxiou(a[:, None, :], b[None, :, :])


def box_coverage(a_xyxy: np.ndarray, b_xyxy: np.ndarray) -> np.ndarray:
    """Pairwise intersection over the first box's area, ``(n, 4) px, (m, 4) px -> (n, m)`` in [0, 1]: how much of
    each ``a`` box lies inside each ``b`` box (IoU's asymmetric sibling, for occlusion)."""
    a = np.asarray(a_xyxy, dtype=np.float64).reshape(-1, 4)
    b = np.asarray(b_xyxy, dtype=np.float64).reshape(-1, 4)
    width = np.minimum(a[:, None, 2], b[None, :, 2]) - np.maximum(a[:, None, 0], b[None, :, 0])
    height = np.minimum(a[:, None, 3], b[None, :, 3]) - np.maximum(a[:, None, 1], b[None, :, 1])
    area = np.maximum((a[:, 2] - a[:, 0]) * (a[:, 3] - a[:, 1]), 1e-9)
    return np.clip(width, 0.0, None) * np.clip(height, 0.0, None) / area[:, None]


def _role_of_id(ids: np.ndarray, roles: np.ndarray) -> dict[Any, str]:
    """Per-row ids (N,) and roles (N,) str -> {id: role}; an id with two roles is an error."""
    roles = np.asarray(roles).astype(str)
    if roles.shape != ids.shape:
        raise ValueError(f"gt_roles {roles.shape} must have one role per gt row {ids.shape}")
    out: dict[Any, str] = {}
    for i, r in zip(ids.tolist(), roles.tolist()):
        if out.setdefault(i, r) != r:
            raise ValueError(f"gt person {i!r} has two roles: {out[i]!r} and {r!r}")
    return out


def _identity_mapping(acc: mm.MOTAccumulator) -> tuple[dict[int, int], dict, dict, dict]:
    """The IDF1 global one-to-one id assignment of motmetrics -> ({gt code: pred code}, gt frame counts,
    pred frame counts, {(gt, pred): frames within the threshold}); codes as fed to the accumulator."""
    df_map = mm.metrics.events_to_df_map(acc.events)
    ocs, hcs, tps = mm.metrics.extract_counts_from_df_map(df_map)
    oids, hids = sorted(ocs), sorted(hcs)
    if not oids or not hids:
        return {}, ocs, hcs, tps
    assignment = mm.metrics.id_global_assignment(df_map)
    mapping = {int(oids[r]): int(hids[c]) for r, c in zip(assignment["rids"], assignment["cids"])
               if r < len(oids) and c < len(hids)}
    return mapping, ocs, hcs, tps


def role_metrics(acc: mm.MOTAccumulator, role_of_code: dict[int, str]) -> dict[str, Any]:
    """Identity metrics per role from an accumulator whose truth ids are the codes of ``role_of_code``.

    The id mapping is IDF1's (one-to-one over all persons, whatever their role). ``per_role[role]``: ``idf1, idp,
    idr`` of that role's persons (identity true positives, misses and false positives of the persons of that role and
    of the predicted ids mapped to them: predicted ids mapped to nobody count for no role), ``recall`` (CLEAR MOT
    matched share of their frames), ``id_switches``, ``num_objects``, ``num_persons``. ``role_confusion_frac``: of
    the CLEAR MOT matched frames of the boxers and the referee, the share in which a boxer was matched to a predicted
    id mapped to another person, or the referee to an id mapped to a boxer (NaN without such frames);
    ``role_confusion_frames`` the count.
    """
    mapping, ocs, hcs, tps = _identity_mapping(acc)
    owner = {h: g for g, h in mapping.items()}  # predicted id -> the true person it stands for
    events = acc.mot_events
    matched = events[events["Type"].isin(["MATCH", "SWITCH"])]
    m_gt = matched["OId"].to_numpy(dtype=np.int64)
    m_pred = matched["HId"].to_numpy(dtype=np.int64)
    truth = events[events["Type"].isin(["MATCH", "SWITCH", "MISS"])]["OId"].to_numpy(dtype=np.int64)
    switches = events[events["Type"] == "SWITCH"]["OId"].to_numpy(dtype=np.int64)
    per_role: dict[str, dict[str, float]] = {}
    for role in sorted(set(role_of_code.values())):
        codes = [g for g, r in role_of_code.items() if r == role]
        idtp = idfn = idfp = 0.0
        for g in codes:
            tp = float(tps.get((g, mapping[g]), 0)) if g in mapping else 0.0
            idtp += tp
            idfn += float(ocs.get(g, 0)) - tp
            idfp += float(hcs[mapping[g]]) - tp if g in mapping else 0.0
        n_objects = int(np.isin(truth, codes).sum())
        per_role[role] = {
            "idf1": 2 * idtp / (2 * idtp + idfp + idfn) if idtp + idfp + idfn else float("nan"),
            "idp": idtp / (idtp + idfp) if idtp + idfp else float("nan"),
            "idr": idtp / (idtp + idfn) if idtp + idfn else float("nan"),
            "recall": int(np.isin(m_gt, codes).sum()) / n_objects if n_objects else float("nan"),
            "id_switches": float(np.isin(switches, codes).sum()), "num_objects": float(n_objects),
            "num_persons": float(len(codes))}
    in_ring = np.array([role_of_code.get(int(g)) in (ROLE_BOXER, ROLE_REFEREE) for g in m_gt], bool)
    stands_for = np.array([owner.get(int(h), -1) for h in m_pred], np.int64)
    boxer = np.array([role_of_code.get(int(g)) == ROLE_BOXER for g in m_gt], bool)
    owner_is_boxer = np.array([role_of_code.get(int(o)) == ROLE_BOXER for o in stands_for], bool)
    confused = (boxer & (stands_for >= 0) & (stands_for != m_gt)) | (
        (in_ring & ~boxer) & owner_is_boxer)
    n = int(in_ring.sum())
    return {"per_role": per_role, "role_confusion_frames": int(confused.sum()),
            "role_confusion_frac": int(confused.sum()) / n if n else float("nan")}


def tracking_metrics(gt_frames: np.ndarray, gt_ids: np.ndarray, gt_boxes: np.ndarray,
                     pred_frames: np.ndarray, pred_ids: np.ndarray, pred_boxes: np.ndarray,
                     iou_threshold: float = 0.5, *, fps: float, num_frames: int | None = None,
                     gt_roles: np.ndarray | None = None) -> dict[str, Any]:
    """CLEAR MOT and IDF1 of box tracks in one view; a pair may match when IoU >= ``iou_threshold``.

    Returns ``idf1, idp, idr`` (global one-to-one id mapping maximising identity true positives), ``mota``,
    ``motp`` (mean 1 - IoU of matches), ``precision, recall``, ``id_switches`` (CLEAR MOT: a true person matched to a
    different id than at its last match -- two persons exchanging ids count 2), ``id_switches_per_min`` over
    ``duration_s = num_frames / fps`` (num_frames defaults to the frame span, max - min + 1, of all rows), and the
    counts ``num_frames`` (frames with any row), ``num_matches, num_misses, num_false_positives, num_objects``.
    With ``gt_roles`` (N,) str ('boxer', 'referee', 'other'; one per gt row, constant per person) it adds
    :func:`role_metrics`' ``per_role`` (only the roles present), ``role_confusion_frac`` and
    ``role_confusion_frames``.
    """
    gt_boxes = np.asarray(gt_boxes, dtype=np.float64).reshape(-1, 4)
    pred_boxes = np.asarray(pred_boxes, dtype=np.float64).reshape(-1, 4)
    role_of_id = _role_of_id(np.asarray(gt_ids), gt_roles) if gt_roles is not None else None
    gf, gi, gb = _detections(gt_frames, gt_ids, gt_boxes, "gt", np.all(np.isfinite(gt_boxes), axis=1))
    pf, pi, pb = _detections(pred_frames, pred_ids, pred_boxes, "pred", np.all(np.isfinite(pred_boxes), axis=1))
    gc, pc, gt_table, _ = _codes(gi, pi)

    def distance(g: np.ndarray, p: np.ndarray) -> np.ndarray:
        d = 1.0 - box_iou(gb[g], pb[p])
        d[d > 1.0 - iou_threshold] = np.nan
        return d

    acc = _accumulate(gf, gc, pf, pc, distance)
    out: dict[str, Any] = dict(_summary(acc, np.concatenate([gf, pf]), fps, num_frames))
    if role_of_id is not None:
        out.update(role_metrics(acc, {code: role_of_id[i] for code, i in enumerate(gt_table.tolist())}))
    return out


def _point_distance_fn(gp: np.ndarray, pp: np.ndarray, threshold: float) -> DistanceFn:
    """Distances between rows of ``gp`` (N, J, D) and ``pp`` (M, J, D): mean over joints finite in both."""
    def distance(g: np.ndarray, p: np.ndarray) -> np.ndarray:
        per_joint = np.linalg.norm(gp[g][:, None] - pp[p][None], axis=-1)  # (n, m, J)
        finite = np.isfinite(per_joint)
        count = finite.sum(axis=-1)
        d = np.where(finite, per_joint, 0.0).sum(axis=-1) / np.maximum(count, 1)
        d[(count == 0) | (d > threshold)] = np.nan
        return d
    return distance


def _points_accumulator(gt_frames: np.ndarray, gt_ids: np.ndarray, gt_points: np.ndarray, pred_frames: np.ndarray,
                        pred_ids: np.ndarray, pred_points: np.ndarray, distance_threshold: float
                        ) -> tuple[mm.MOTAccumulator, np.ndarray, int, int]:
    gp = np.asarray(gt_points, dtype=np.float64)
    pp = np.asarray(pred_points, dtype=np.float64)
    if gp.shape[1:] != pp.shape[1:] or gp.ndim not in (2, 3):
        raise ValueError(f"points must be (N, D) or (N, J, D) alike, got gt {gp.shape} and pred {pp.shape}")
    if gp.ndim == 2:  # one position per detection: a pose of one joint
        gp, pp = gp[:, None], pp[:, None]
    gf, gi, gp = _detections(gt_frames, gt_ids, gp, "gt", _has_point(gp))
    pf, pi, pp = _detections(pred_frames, pred_ids, pp, "pred", _has_point(pp))
    gc, pc, gt_table, pred_table = _codes(gi, pi)
    acc = _accumulate(gf, gc, pf, pc, _point_distance_fn(gp, pp, distance_threshold))
    return acc, np.concatenate([gf, pf]), len(gt_table), len(pred_table)


def tracking_metrics_points(gt_frames: np.ndarray, gt_ids: np.ndarray, gt_points: np.ndarray,
                            pred_frames: np.ndarray, pred_ids: np.ndarray, pred_points: np.ndarray,
                            distance_threshold: float, *, fps: float,
                            num_frames: int | None = None) -> dict[str, float]:
    """As :func:`tracking_metrics`, on points: a pair may match when its distance <= ``distance_threshold``.

    Points are ``(N, D)`` positions or ``(N, J, D)`` poses (distance: mean over joints finite in both), in any one
    unit, e.g. metres for triangulated persons; ``motp`` is then the mean matched distance in that unit. Adds
    ``identity_accuracy`` (see :func:`identity_accuracy`, optimal mapping).
    """
    acc, frames, n_gt, n_pred = _points_accumulator(gt_frames, gt_ids, gt_points, pred_frames, pred_ids,
                                                    pred_points, distance_threshold)
    out = _summary(acc, frames, fps, num_frames)
    out["identity_accuracy"] = _identity_accuracy(acc, n_gt, n_pred, "optimal")[0]
    return out


def _identity_accuracy(acc: mm.MOTAccumulator, n_gt: int, n_pred: int,
                       mapping: Literal["optimal", "majority"]) -> tuple[float, float]:
    if mapping not in ("optimal", "majority"):
        raise ValueError(f"mapping must be 'optimal' or 'majority', got {mapping!r}")
    events = acc.mot_events
    n_true = int(np.count_nonzero(events["Type"].isin(["MATCH", "SWITCH", "MISS"]).to_numpy()))
    matched = events[events["Type"].isin(["MATCH", "SWITCH"])]
    counts = np.zeros((n_gt, n_pred), dtype=np.int64)
    np.add.at(counts, (matched["OId"].to_numpy(dtype=np.int64), matched["HId"].to_numpy(dtype=np.int64)), 1)
    if mapping == "optimal":
        rows, cols = linear_sum_assignment(counts, maximize=True)
        correct = int(counts[rows, cols].sum())
    else:
        correct = int(counts.max(axis=1).sum()) if counts.size else 0
    if n_true == 0:
        return float("nan"), float("nan")
    return correct / n_true, len(matched) / n_true


@overload
def identity_accuracy(gt_frames: np.ndarray, gt_ids: np.ndarray, gt_points: np.ndarray, pred_frames: np.ndarray,
                      pred_ids: np.ndarray, pred_points: np.ndarray, distance_threshold: float,
                      mapping: Literal["optimal", "majority"] = ...,
                      *, return_coverage: Literal[False] = ...) -> float: ...
@overload
def identity_accuracy(gt_frames: np.ndarray, gt_ids: np.ndarray, gt_points: np.ndarray, pred_frames: np.ndarray,
                      pred_ids: np.ndarray, pred_points: np.ndarray, distance_threshold: float,
                      mapping: Literal["optimal", "majority"] = ...,
                      *, return_coverage: Literal[True]) -> tuple[float, float]: ...
def identity_accuracy(gt_frames: np.ndarray, gt_ids: np.ndarray, gt_points: np.ndarray, pred_frames: np.ndarray,
                      pred_ids: np.ndarray, pred_points: np.ndarray, distance_threshold: float,
                      mapping: Literal["optimal", "majority"] = "optimal",
                      *, return_coverage: bool = False) -> float | tuple[float, float]:
    """Fraction of true person-frames whose matched estimate carries the id mapped to that true person, in [0, 1].

    1. Per frame, true persons are matched to estimates by motmetrics' CLEAR MOT rule with
       ``distance <= distance_threshold`` (points as in :func:`tracking_metrics_points`).
    2. ``counts[g, h]`` = frames in which true person g was matched to estimate id h.
    3. The id mapping: ``"optimal"`` -- one-to-one, maximising the total of mapped counts (Hungarian; the mapping
       behind IDF1); ``"majority"`` -- each true person takes the id it was matched to most often (several may take
       the same id).
    4. Accuracy = sum of counts over mapped pairs / all true person-frames (unmatched ones count as wrong).

    ``return_coverage`` adds the fraction of true person-frames matched to any estimate.
    """
    acc, _, n_gt, n_pred = _points_accumulator(gt_frames, gt_ids, gt_points, pred_frames, pred_ids, pred_points,
                                               distance_threshold)
    result = _identity_accuracy(acc, n_gt, n_pred, mapping)
    return result if return_coverage else result[0]
