"""Per-person SMPL motion and 3D joint tracks, read from the stage tables, as the exporters consume them.

SMPL parameters come from a ``smpl_fit`` table (column ``person_id``) or a synthetic bout's ``gt_smpl`` table
(column ``person``); both carry ``global_orient`` (3), ``body_pose`` (69), ``transl`` (3) and ``betas`` (B) per
row. The physics stage's motion comes back to the same layout from its humanoids' ``qpos``
(:func:`smpl_motions_from_physics`). ringcap's world is metres, Z up; the frame change from the body's canonical
Y-up frame sits in ``global_orient`` (as in AMASS).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pyarrow as pa

from ringcap.body import BodyModelData, forward_numpy, rest_joints
from ringcap.errors import StageError
from ringcap.io.ground_truth import fixed_list_to_numpy
from ringcap.io.tables import role_map
from ringcap.joints import COCO17
from ringcap.physics.reference import N_HINGES, ROOT_Q, smpl_from_qpos

BETAS_TOLERANCE = 1e-4  # a person's betas may differ by this much between frames (float32 storage noise)
PHYSICS_JOINT_TOLERANCE_M = 1e-3  # simulated vs re-posed joints of a physics result (exact up to rounding)
FORWARD_CHUNK_FRAMES = 512  # body-model frames per batch (bounds memory on long bouts)


@dataclass(frozen=True, eq=False)
class SmplMotion:
    """One person's SMPL-layout motion on the bout timeline.

    person_id: global person id; frame: (T,) int64 sorted bout frames (gaps allowed); betas: (B,) shared shape;
    global_orient: (T, 3) rad axis-angle (canonical body -> Z-up world); body_pose: (T, 23, 3) rad;
    transl: (T, 3) m.
    """

    person_id: int
    frame: np.ndarray
    betas: np.ndarray
    global_orient: np.ndarray
    body_pose: np.ndarray
    transl: np.ndarray

    @property
    def n_frames(self) -> int:
        return int(self.frame.shape[0])

    @property
    def poses(self) -> np.ndarray:
        """(T, 72) rad: root orientation then the 23 body joints, axis-angle (AMASS ``poses`` for SMPL)."""
        return np.concatenate([self.global_orient, self.body_pose.reshape(-1, 69)], axis=1)


@dataclass(frozen=True, eq=False)
class JointTrack:
    """One person's 3D joints: frame (T,) int64 sorted; points (T, J, 3) m, world, Z up, NaN = missing."""

    person_id: int
    frame: np.ndarray
    joint_names: tuple[str, ...]
    points: np.ndarray


def _person_column(table: pa.Table, where: str) -> str:
    for name in ("person_id", "person"):
        if name in table.column_names:
            return name
    raise StageError(f"{where}: SMPL table has neither a 'person_id' nor a 'person' column")


def smpl_motions_from_table(table: pa.Table, where: str = "smpl table") -> list[SmplMotion]:
    """A ``smpl_fit`` or ``gt_smpl`` table -> one :class:`SmplMotion` per person, sorted by id.

    Raises :class:`StageError` (prefixed with ``where``, e.g. the file) when columns are missing, a person has a
    frame twice, or a person's betas change over time (the exports carry one shape per person).
    """
    missing = [c for c in ("frame", "global_orient", "body_pose", "transl", "betas") if c not in table.column_names]
    if missing:
        raise StageError(f"{where}: SMPL table lacks columns {missing}")
    person = table.column(_person_column(table, where)).to_numpy().astype(np.int64)
    frame = table.column("frame").to_numpy().astype(np.int64)
    n_betas = table.schema.field("betas").type.list_size
    arrays = {
        "global_orient": fixed_list_to_numpy(table.column("global_orient"), (3,)),
        "body_pose": fixed_list_to_numpy(table.column("body_pose"), (23, 3)),
        "transl": fixed_list_to_numpy(table.column("transl"), (3,)),
        "betas": fixed_list_to_numpy(table.column("betas"), (n_betas,)),
    }
    motions = []
    for pid in np.unique(person):
        rows = np.flatnonzero(person == pid)
        rows = rows[np.argsort(frame[rows], kind="stable")]
        frames = frame[rows]
        if np.any(np.diff(frames) == 0):
            raise StageError(f"{where}: person {pid} has more than one row for a frame")
        betas = arrays["betas"][rows].astype(np.float64)
        spread = float(np.max(np.abs(betas - betas[0]))) if len(rows) else 0.0
        if spread > BETAS_TOLERANCE:
            raise StageError(f"{where}: person {pid}'s betas change over time (by up to {spread:.3g}); the exports "
                             "need one shape per person")
        motions.append(SmplMotion(int(pid), frames, betas[0], arrays["global_orient"][rows].astype(np.float64),
                                  arrays["body_pose"][rows].astype(np.float64),
                                  arrays["transl"][rows].astype(np.float64)))
    return motions


def joint_tracks_from_joints3d(table: pa.Table, where: str = "joints3d table") -> list[JointTrack]:
    """A ``joints3d`` table (x_m, y_m, z_m per COCO17 joint) -> one COCO17 :class:`JointTrack` per person."""
    missing = [c for c in ("frame", "person_id", "x_m", "y_m", "z_m") if c not in table.column_names]
    if missing:
        raise StageError(f"{where}: joints3d table lacks columns {missing}")
    person = table.column("person_id").to_numpy().astype(np.int64)
    frame = table.column("frame").to_numpy().astype(np.int64)
    xyz = np.stack([fixed_list_to_numpy(table.column(c), (len(COCO17),)) for c in ("x_m", "y_m", "z_m")], axis=-1)
    tracks = []
    for pid in np.unique(person):
        rows = np.flatnonzero(person == pid)
        rows = rows[np.argsort(frame[rows], kind="stable")]
        tracks.append(JointTrack(int(pid), frame[rows], COCO17, xyz[rows].astype(np.float64)))
    return tracks


def roles_from_joints3d(table: pa.Table) -> dict[str, str]:
    """A ``joints3d`` table -> {person id (str): role} from its ``role`` column ({} where it has none)."""
    return {str(p): r for p, r in (role_map(table) or {}).items()}


def smpl24_joints(body: BodyModelData, motion: SmplMotion) -> np.ndarray:
    """(T, 24, 3) m posed SMPL24 joints of ``motion`` from the body model (in chunks of frames: bounded memory)."""
    parts = []
    for start in range(0, motion.n_frames, FORWARD_CHUNK_FRAMES):
        sl = slice(start, start + FORWARD_CHUNK_FRAMES)
        parts.append(forward_numpy(body, motion.betas, motion.global_orient[sl], motion.body_pose[sl],
                                   motion.transl[sl])[1])
    return np.concatenate(parts) if parts else np.zeros((0, 24, 3))


def smpl_motions_from_physics(table: pa.Table, fit_motions: list[SmplMotion], body: BodyModelData,
                              where: str = "physics table") -> list[SmplMotion]:
    """A ``physics`` table (``qpos`` per frame and person) -> one :class:`SmplMotion` per person of
    ``fit_motions`` (whose shapes the humanoids were built from), sorted by id.

    The body model posed with the result must reproduce the table's simulated ``smpl24_m`` joints (within
    ``PHYSICS_JOINT_TOLERANCE_M``); otherwise the physics result was made from other shapes than this fit's (a
    stale file) and :class:`StageError` says so.
    """
    missing = [c for c in ("frame", "person_id", "qpos") if c not in table.column_names]
    if missing:
        raise StageError(f"{where}: physics table lacks columns {missing}")
    person = table.column("person_id").to_numpy().astype(np.int64)
    frame = table.column("frame").to_numpy().astype(np.int64)
    qpos = fixed_list_to_numpy(table.column("qpos"), (ROOT_Q + N_HINGES,))
    motions = []
    for fit in sorted(fit_motions, key=lambda m: m.person_id):
        rows = np.flatnonzero(person == fit.person_id)
        if len(rows) == 0:
            raise StageError(f"{where}: no rows for person {fit.person_id} of the fit")
        rows = rows[np.argsort(frame[rows], kind="stable")]
        go, bp, tr = smpl_from_qpos(qpos[rows], rest_joints(body, fit.betas)[0])
        motion = SmplMotion(fit.person_id, frame[rows], fit.betas, go, bp, tr)
        if "smpl24_m" in table.column_names:
            simulated = fixed_list_to_numpy(table.column("smpl24_m"), (24, 3))[rows]
            error = float(np.max(np.linalg.norm(smpl24_joints(body, motion) - simulated, axis=-1)))
            if error > PHYSICS_JOINT_TOLERANCE_M:
                raise StageError(f"{where}: person {fit.person_id}'s simulated joints differ by up to "
                                 f"{error * 1000:.1f} mm from the body model posed with its joint angles: the "
                                 "physics result was made from other shapes than the fit's (rerun physics)")
        motions.append(motion)
    return motions
