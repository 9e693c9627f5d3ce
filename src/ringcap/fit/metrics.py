"""What the fitting stage reports into qa/metrics.json: accuracy against ground truth (joints, mesh, acceleration)
beside the triangulated trajectory's, and the fit's distance to the triangulation it was fitted to."""

from __future__ import annotations

import json
from typing import Any

import numpy as np
import pyarrow as pa
import torch

from ringcap.body import BodyModel, BodyModelData
from ringcap.errors import StageError
from ringcap.eval import accel_error_mm_s2, mpjpe_mm, person_mapping
from ringcap.io.ground_truth import ROLE_BOXER, fixed_list_to_numpy, roles_of
from ringcap.io.parquet import METADATA_KEY
from ringcap.fit.result import SMPLFit
from ringcap.triangulate.stage import Joints3D

MESH_CHUNK_FRAMES = 256  # frames per no-grad full-mesh forward pass (bounds memory)


def _grid(frame: np.ndarray, person: np.ndarray, values: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Rows (R,), (R,), (R, ...) -> frames (T,), persons (P,), (T, P, ...) NaN where no row."""
    frames, persons = np.unique(frame), np.unique(person)
    out = np.full((len(frames), len(persons)) + values.shape[1:], np.nan)
    out[np.searchsorted(frames, frame), np.searchsorted(persons, person)] = values
    return frames, persons, out


def _on_frames(frames: np.ndarray, values: np.ndarray, target_frames: np.ndarray) -> np.ndarray:
    """(T, ...) on ``frames`` -> (T', ...) on ``target_frames``, NaN where absent."""
    out = np.full((len(target_frames),) + values.shape[1:], np.nan)
    idx = np.searchsorted(frames, target_frames)
    ok = (idx < len(frames)) & (frames[np.minimum(idx, len(frames) - 1)] == target_frames)
    out[ok] = values[idx[ok]]
    return out


def _matched(points: np.ndarray, gt: np.ndarray) -> np.ndarray:
    """Estimates (T, P_est, J, 3) re-indexed to the true persons (T, P_gt, J, 3) by the triangulation's matching."""
    out = np.full(gt.shape, np.nan)
    for e, g in person_mapping(points[..., :17, :], gt[..., :17, :]).items():
        out[:, g] = points[:, e]
    return out


def _mean_vertex_distance_mm(model: BodyModel, a: tuple[np.ndarray, ...], b: tuple[np.ndarray, ...]) -> float:
    """Two parameter sets, each rows (N, S), (N, 3), (N, 23, 3), (N, 3) -> mean vertex distance, mm (chunked)."""
    total, count = 0.0, 0
    with torch.no_grad():
        for s in range(0, len(a[1]), MESH_CHUNK_FRAMES):
            mesh = [model(*(torch.as_tensor(x[s:s + MESH_CHUNK_FRAMES], dtype=torch.float64) for x in p)).vertices
                    for p in (a, b)]
            dist = torch.linalg.vector_norm(mesh[0] - mesh[1], dim=-1)
            total, count = total + float(dist.sum()), count + dist.numel()
    return total / count * 1000.0


def _fps(table: pa.Table) -> float | None:
    meta = (table.schema.metadata or {}).get(METADATA_KEY)
    return float(json.loads(meta)["fps"]) if meta and "fps" in json.loads(meta) else None


def fit_metrics(fit: SMPLFit, gt_smpl_table: pa.Table | None, gt_joints_table: pa.Table | None,
                body: BodyModelData, triangulated: Joints3D, *, fps_hz: float | None = None) -> dict[str, Any]:
    """Metrics of one bout x camera set; keys carry units.

    Always: persons, frames, ``residual_to_triangulated_mm`` (fitted vs triangulated COCO17). With the ground
    truth (``gt_smpl`` and ``gt_joints3d`` tables of :mod:`ringcap.io.ground_truth`): ``mpjpe_mm`` (fitted COCO17
    vs true COCO17), ``mpjpe_smpl24_mm``, ``pve_mm`` (mean vertex distance to the true mesh, i.e. the true SMPL
    parameters through ``body``), ``accel_error_mm_s2``, and the triangulation's ``triangulated_mpjpe_mm`` and
    ``triangulated_accel_error_mm_s2``. Persons are matched to the truth as the triangulation's metrics do. These
    are the boxers'; where the truth's tables hold other roles too (the referee: read them with
    ``roles=IN_RING``), ``per_role`` holds the same figures per role. ``fps_hz`` defaults to the ``fps`` in the
    ground-truth table's metadata.
    """
    tri = _on_frames(triangulated.frame, triangulated.points, fit.frame)
    p_tri = {int(p): i for i, p in enumerate(triangulated.person_id)}
    tri_aligned = np.full(fit.joints_coco17.shape, np.nan)
    for i, pid in enumerate(fit.person_id):
        if int(pid) in p_tri:
            tri_aligned[:, i] = tri[:, p_tri[int(pid)]]
    out: dict[str, Any] = {"persons": int(len(fit.person_id)), "frames": int(len(fit.frame)),
                           "residual_to_triangulated_mm": mpjpe_mm(fit.joints_coco17, tri_aligned)}
    if gt_smpl_table is None or gt_joints_table is None:
        return out
    fps = fps_hz if fps_hz is not None else _fps(gt_joints_table) or _fps(gt_smpl_table)
    if not fps or fps <= 0:
        raise StageError("fit metrics: no fps given and none in the ground-truth tables' metadata")
    rows = gt_joints_table
    g_frame, g_person = rows["frame"].to_numpy().astype(np.int64), rows["person"].to_numpy().astype(np.int64)
    frames, persons, gt24 = _grid(g_frame, g_person, fixed_list_to_numpy(rows["smpl24_m"], (24, 3)))
    _, _, gt17 = _grid(g_frame, g_person, fixed_list_to_numpy(rows["coco17_m"], (17, 3)))

    fit17 = _on_frames(fit.frame, fit.joints_coco17, frames)
    fit24 = _on_frames(fit.frame, fit.joints_smpl24, frames)
    tri17 = _on_frames(triangulated.frame, triangulated.points, frames)
    role = np.full(len(persons), ROLE_BOXER, dtype=object)  # each true person's role
    role[np.searchsorted(persons, g_person)] = roles_of(rows)
    mapping = person_mapping(fit17, gt17)
    m17, m24 = np.full(gt17.shape, np.nan), np.full(gt24.shape, np.nan)
    for e, g in mapping.items():
        m17[:, g], m24[:, g] = fit17[:, e], fit24[:, e]
    mt17 = _matched(tri17, gt17)

    def scores(of_role: str) -> dict[str, Any]:
        g = role == of_role
        return {"mpjpe_mm": mpjpe_mm(m17[:, g], gt17[:, g]),
                "mpjpe_smpl24_mm": mpjpe_mm(m24[:, g], gt24[:, g]),
                "accel_error_mm_s2": accel_error_mm_s2(m17[:, g], gt17[:, g], fps),
                "triangulated_mpjpe_mm": mpjpe_mm(mt17[:, g], gt17[:, g]),
                "triangulated_accel_error_mm_s2": accel_error_mm_s2(mt17[:, g], gt17[:, g], fps),
                "pve_mm": _pve_mm(fit, gt_smpl_table, body, {e: k for e, k in mapping.items() if g[k]}, persons)}

    # The overall figures are the boxers'; where the truth has more (a referee), each role has its own.
    out.update(scores(ROLE_BOXER))
    if (role != ROLE_BOXER).any():
        out["per_role"] = {r: {**_finite(scores(r)), "true_persons": int((role == r).sum())}
                           for r in dict.fromkeys(role.tolist())}
    return _finite(out)


def _finite(figures: dict[str, Any]) -> dict[str, Any]:
    """NaN figures (nothing to measure) as None, for the JSON."""
    return {k: (None if isinstance(v, float) and not np.isfinite(v) else v) for k, v in figures.items()}


def _pve_mm(fit: SMPLFit, gt_smpl_table: pa.Table, body: BodyModelData, mapping: dict[int, int],
            gt_persons: np.ndarray) -> float | None:
    """Mean per-vertex distance, mm, between fitted and true meshes over the person-frames both have."""
    t = gt_smpl_table
    frame, person = t["frame"].to_numpy().astype(np.int64), t["person"].to_numpy().astype(np.int64)
    n_betas = t.schema.field("betas").type.list_size
    fit_rows = {int(f): i for i, f in enumerate(fit.frame)}
    true_of_fit = {int(gt_persons[g]): e for e, g in mapping.items()}
    sel = [(r, fit_rows[int(f)], true_of_fit[int(p)]) for r, (f, p) in enumerate(zip(frame, person))
           if int(f) in fit_rows and int(p) in true_of_fit]
    sel = [(r, ti, pi) for r, ti, pi in sel if fit.present[ti, pi]]
    if not sel:
        return None
    r, ti, pi = (np.array(c) for c in zip(*sel))
    true = (fixed_list_to_numpy(t["betas"], (n_betas,))[r], fixed_list_to_numpy(t["global_orient"], (3,))[r],
            fixed_list_to_numpy(t["body_pose"], (23, 3))[r], fixed_list_to_numpy(t["transl"], (3,))[r])
    fitted = (fit.betas[pi], fit.global_orient[ti, pi], fit.body_pose[ti, pi], fit.transl[ti, pi])
    return _mean_vertex_distance_mm(BodyModel(body, dtype=torch.float64), fitted, true)
