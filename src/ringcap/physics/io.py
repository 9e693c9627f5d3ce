"""Reading the physics stage's inputs: the SMPL fit table and ground-truth SMPL-24 joints."""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np
import pyarrow.parquet as pq

from ringcap.errors import StageError
from ringcap.io.ground_truth import KIND_JOINTS3D, fixed_list_to_numpy, read_ground_truth
from ringcap.physics.reference import SmplSequence


def read_fit(path: str | os.PathLike[str]) -> SmplSequence:
    """The fit stage's SMPL table (frame, person_id, betas, global_orient, body_pose, transl) -> SmplSequence."""
    if not Path(path).exists():
        raise StageError(f"SMPL fit table {path} does not exist")
    return SmplSequence.from_table(pq.read_table(path), where=str(path))


def read_ground_truth_smpl24(directory: str | os.PathLike[str], fit: SmplSequence) -> np.ndarray | None:
    """True SMPL-24 joints (G, T, 24, 3) m of every true person on the fit's frames, in the truth's person order
    (``joints3d.parquet`` of ringcap.synth), or None when the truth lacks one of the fit's frames. The fit's persons
    are matched to these by :func:`ringcap.eval.person_mapping` where they are scored (the pipeline's person ids
    need not be the truth's boxer indices)."""
    table = read_ground_truth(Path(directory) / "joints3d.parquet", KIND_JOINTS3D)
    frames = table["frame"].to_numpy().astype(np.int64)
    persons = table["person"].to_numpy().astype(np.int64)
    joints = fixed_list_to_numpy(table["smpl24_m"], (24, 3))
    true_ids = np.unique(persons)
    lookup = {(int(p), int(f)): i for i, (p, f) in enumerate(zip(persons, frames))}
    out = np.full((len(true_ids), fit.n_frames, 24, 3), np.nan)
    for g, pid in enumerate(true_ids):
        for t, f in enumerate(fit.frames):
            i = lookup.get((int(pid), int(f)))
            if i is None:
                return None
            out[g, t] = joints[i]
    return out
