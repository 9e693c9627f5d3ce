"""Joining a bout's segment fits (:func:`ringcap.fit.stage.fit_poses` over each segment's context, all with the
betas of one :func:`ringcap.fit.stage.fit_shape`) into the bout's fit.

Consecutive segments share the frames around their seam (:mod:`ringcap.segments`); there they are cross-faded by
the fit's own window blend (:func:`ringcap.fit.stage._blend_into`: root along the rotation between the two, body
pose and translation linearly), and the joints come from the body model on the joined parameters. Segment files
are ``smpl_fit`` tables whose metadata carry the segment and its pose-pass loss terms.
"""

from __future__ import annotations

import os
from collections.abc import Sequence
from typing import Any

import numpy as np
import torch

from ringcap.body import BodyModelData
from ringcap.errors import StageError
from ringcap.fit.model import continuous_rotvec, reduced_body
from ringcap.fit.optimise import WindowParams
from ringcap.fit.result import KIND, SMPLFit
from ringcap.fit.settings import FitSettings
from ringcap.fit.stage import ShapeFit, _blend_into, fit_from_params
from ringcap.io import tables
from ringcap.segments import SegmentPlan, shared_frames


def _on_grid(fit: SMPLFit, frames: np.ndarray, person_id: np.ndarray, where: str) -> tuple[WindowParams, np.ndarray]:
    """A fit placed on ``frames`` (T,) x ``person_id`` (P,) -> parameters (P, T) (0 where absent) and presence
    (P, T)."""
    unknown = sorted(set(fit.person_id.tolist()) - set(person_id.tolist()))
    if unknown:
        raise StageError(f"{where}: persons {unknown} are not in the shape fit")
    if fit.frame.size and (fit.frame[0] < frames[0] or fit.frame[-1] > frames[-1]):
        raise StageError(f"{where}: frames {fit.frame[0]}..{fit.frame[-1]} outside {frames[0]}..{frames[-1]}")
    ti, pi = fit.frame - frames[0], np.searchsorted(person_id, fit.person_id)
    n_t, n_p = len(frames), len(person_id)

    def grid(values: np.ndarray) -> np.ndarray:  # (T_fit, P_fit, ...) -> (P, T, ...)
        out = np.zeros((n_p, n_t) + values.shape[2:])
        out[np.ix_(pi, ti)] = np.nan_to_num(values.swapaxes(0, 1))
        return out

    present = np.zeros((n_p, n_t), dtype=bool)
    present[np.ix_(pi, ti)] = fit.present.T
    return WindowParams(np.zeros(0), grid(fit.global_orient), grid(fit.body_pose), grid(fit.transl)), present


def join_fits(pieces: Sequence[SMPLFit], plan: SegmentPlan, shape: ShapeFit, body: BodyModelData,
              settings: FitSettings, *, bout: str | None = None) -> SMPLFit:
    """Segment fits (one per segment of ``plan``, in order, each on its context's frames) -> the bout's fit on the
    plan's frames, cross-faded over the shared frames, joints from the body model. ``loss_terms["pose"]``: the
    segments' pose terms weighted by the frames each owns."""
    where = f"bout {bout!r}" if bout else "fit join"
    frames = np.arange(plan.first_frame, plan.first_frame + plan.n_frames)
    person_id = shape.person_id
    n_p = len(person_id)
    full = WindowParams(shape.betas, np.zeros((n_p, len(frames), 3)), np.zeros((n_p, len(frames), 23, 3)),
                        np.zeros((n_p, len(frames), 3)))
    present = np.zeros((n_p, len(frames)), dtype=bool)
    if len(pieces) != len(plan):
        raise StageError(f"{where}: {len(pieces)} segment fits for a plan of {len(plan)} segments")
    pose_terms: dict[str, np.ndarray] = {}
    previous = None
    for seg, piece in zip(plan.segments, pieces):
        context = np.arange(seg.context_start, seg.context_stop)
        part, seen = _on_grid(piece, context, person_id, f"{where}, segment {seg.index}")
        if not np.allclose(piece.betas, shape.betas[np.searchsorted(person_id, piece.person_id)], atol=1e-5):
            raise StageError(f"{where}, segment {seg.index}: fitted with other betas than the shape fit's "
                             f"(persons {piece.person_id.tolist()})")  # (the table holds them in float32)
        _blend_into(full, part, seg.context_start - plan.first_frame, shared_frames(previous, seg))
        present[:, seg.context_start - plan.first_frame:seg.context_stop - plan.first_frame] |= seen
        for name, terms in piece.loss_terms.get("pose", {}).items():
            pose_terms[name] = pose_terms.get(name, 0.0) + np.asarray(terms) * (seg.stop - seg.start) / plan.n_frames
        previous = seg
    for p in range(n_p):  # one axis-angle representative along the whole bout (the segments chose their own)
        have = np.flatnonzero(present[p])
        full.global_orient[p, have] = continuous_rotvec(full.global_orient[p, have])
    dtype = torch.float64 if settings.double_precision else torch.float32
    fit_body = reduced_body(body, settings.smooth_vertices, dtype)
    return fit_from_params(fit_body, frames, person_id, full, present, settings.chunk_frames,
                           {"shape": shape.loss_terms, "pose": pose_terms})


def _terms_json(terms: dict[str, np.ndarray]) -> dict[str, Any]:
    return {name: np.asarray(v, dtype=np.float64).tolist() for name, v in terms.items()}


def segment_metadata(fit: SMPLFit) -> dict[str, Any]:
    """Metadata keys of a segment or shape file carrying the fit's loss terms (JSON-ready)."""
    return {"loss_terms": {name: _terms_json(terms) for name, terms in fit.loss_terms.items()}}


def read_segment_fit(path: str | os.PathLike[str], *, bout: str | None = None) -> SMPLFit:
    """A segment's ``smpl_fit`` table (metadata ``loss_terms``) -> :class:`SMPLFit` with its loss terms."""
    table, meta = tables.read(path, KIND, bout=bout)
    if table.num_rows == 0:  # nobody in the segment's frames (a gap in the bout): nothing to blend in
        n_betas = table.schema.field("betas").type.list_size
        empty = lambda *shape: np.zeros((0, 0) + shape)  # noqa: E731
        return SMPLFit(np.zeros(0, np.int64), np.zeros(0, np.int64), np.zeros((0, n_betas)), empty(3), empty(23, 3),
                       empty(3), empty(24, 3), empty(17, 3))
    fit = SMPLFit.from_table(table)
    terms = {name: {stage: np.asarray(v) for stage, v in stages.items()}
             for name, stages in meta.get("loss_terms", {}).items()}
    return SMPLFit(fit.frame, fit.person_id, fit.betas, fit.global_orient, fit.body_pose, fit.transl,
                   fit.joints_smpl24, fit.joints_coco17, loss_terms=terms)


def shape_to_json(shape: ShapeFit) -> dict[str, Any]:
    """The shape pass's result as JSON data (betas full precision)."""
    return {"person_id": shape.person_id.tolist(), "betas": shape.betas.tolist(),
            "loss_terms": _terms_json(shape.loss_terms)}


def shape_from_json(data: dict[str, Any], where: str = "shape fit") -> ShapeFit:
    try:
        return ShapeFit(np.asarray(data["person_id"], dtype=np.int64), np.asarray(data["betas"], dtype=np.float64),
                        {k: np.asarray(v) for k, v in data["loss_terms"].items()})
    except (KeyError, TypeError, ValueError) as exc:
        raise StageError(f"{where}: not a shape fit ({exc})") from exc
