"""Reading the physics stage's inputs (the SMPL fit table, ground-truth SMPL-24 joints) and its segments' results."""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np
import pyarrow.parquet as pq

from ringcap.errors import StageError
from ringcap.io.atomic import atomic_path
from ringcap.io.ground_truth import (IN_RING, KIND_JOINTS3D, ROLE_BOXER, fixed_list_to_numpy, read_ground_truth,
                                    roles_of)
from ringcap.io.tables import ROLE_COLUMN, role_map
from ringcap.physics.mpc import PhysicsResult
from ringcap.physics.reference import SmplSequence


def read_fit(path: str | os.PathLike[str]) -> SmplSequence:
    """The fit stage's SMPL table (frame, person_id, betas, global_orient, body_pose, transl) -> SmplSequence."""
    if not Path(path).exists():
        raise StageError(f"SMPL fit table {path} does not exist")
    return SmplSequence.from_table(pq.read_table(path), where=str(path))


def read_fit_roles(path: str | os.PathLike[str]) -> dict[int, str] | None:
    """{person id: role} from the fit's SMPL table (its optional ``role`` column), None where it has none."""
    if ROLE_COLUMN.name not in pq.read_schema(path).names:
        return None
    return role_map(pq.read_table(path, columns=["person_id", ROLE_COLUMN.name]))


def read_ground_truth_smpl24(directory: str | os.PathLike[str], fit: SmplSequence,
                             roles: tuple[str, ...] = IN_RING
                             ) -> tuple[np.ndarray, tuple[str, ...]] | None:
    """True SMPL-24 joints (G, T, 24, 3) m on the fit's frames of every true person whose role is in ``roles`` (the
    boxers and the referee: people outside the ropes are not reconstructed), in the truth's person order, and each
    one's role (G,) (``joints3d.parquet`` of ringcap.synth); None when the truth lacks one of the fit's frames for
    a boxer. The fit's persons are matched to these by :func:`ringcap.eval.person_mapping` where they are scored
    (the pipeline's person ids need not be the truth's indices). A referee the truth has on only some of the fit's
    frames is NaN on the others."""
    table = read_ground_truth(Path(directory) / "joints3d.parquet", KIND_JOINTS3D, roles=roles)
    frames = table["frame"].to_numpy().astype(np.int64)
    persons = table["person"].to_numpy().astype(np.int64)
    role_of_row = roles_of(table)
    joints = fixed_list_to_numpy(table["smpl24_m"], (24, 3))
    true_ids, first = np.unique(persons, return_index=True)
    lookup = {(int(p), int(f)): i for i, (p, f) in enumerate(zip(persons, frames))}
    out = np.full((len(true_ids), fit.n_frames, 24, 3), np.nan)
    for g, pid in enumerate(true_ids):
        for t, f in enumerate(fit.frames):
            i = lookup.get((int(pid), int(f)))
            if i is None:
                if role_of_row[first[g]] == ROLE_BOXER:
                    return None
                continue
            out[g, t] = joints[i]
    return out, tuple(str(role_of_row[i]) for i in first)


_SEGMENT_ARRAYS = ("frames", "person_ids", "qpos", "qvel", "ctrl", "joints", "capsules", "radii", "residual_force_n",
                   "residual_torque_nm", "body_weight_n", "penetration_mm", "floor_penetration_mm", "n_contacts",
                   "lost", "reference_joints", "world_to_floor", "present")


def write_segment_result(path: str | os.PathLike[str], result: PhysicsResult) -> None:
    """A segment's :class:`PhysicsResult` (world frame, as :func:`ringcap.physics.track_bout` returns it) -> an
    ``.npz`` beside the bout's, written atomically; the per-frame before/after columns are not kept (the join
    recomputes them on the joined motion)."""
    arrays = {name: getattr(result, name) for name in _SEGMENT_ARRAYS if getattr(result, name) is not None}
    arrays["fps"] = np.array(result.fps)
    arrays["timing_names"] = np.array(sorted(result.timings_s))
    arrays["timing_values"] = np.array([result.timings_s[k] for k in sorted(result.timings_s)], dtype=np.float64)
    with atomic_path(path) as tmp:
        with open(tmp, "wb") as fh:
            np.savez(fh, **arrays)


def read_segment_result(path: str | os.PathLike[str]) -> PhysicsResult:
    """Inverse of :func:`write_segment_result`; :class:`StageError` naming the file when it is not one."""
    try:
        with np.load(path, allow_pickle=False) as data:
            arrays = {name: data[name] for name in data.files}
    except (OSError, ValueError) as exc:
        raise StageError(f"cannot read the physics segment {os.fspath(path)!r}: {exc}") from exc
    missing = [n for n in _SEGMENT_ARRAYS if n not in arrays and n not in ("reference_joints", "world_to_floor",
                                                                          "present")]
    if missing:
        raise StageError(f"{os.fspath(path)!r} is not a physics segment: it lacks {missing}")
    timings = dict(zip(arrays.pop("timing_names").tolist(), arrays.pop("timing_values").tolist()))
    fps = float(arrays.pop("fps"))
    return PhysicsResult(fps=fps, timings_s=timings, **arrays)
