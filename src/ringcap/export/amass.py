"""AMASS-style ``.npz`` motion files, one per person.

Keys (as AMASS's SMPL files, readable with ``numpy.load``): ``poses`` (T, 72) rad axis-angle, root orientation
first then the 23 body joints; ``trans`` (T, 3) m; ``betas`` (B,); ``mocap_framerate`` (Hz, scalar); ``gender``
(string scalar); ``surface_model_type`` (``"smpl"``). ringcap adds ``frames`` (T,) bout frame indices (rows may
skip frames where the person was not reconstructed), ``person_id``, ``up_axis`` (``"Z"``), ``body_model`` (the
body model's name: the shipped ringcap model unless official SMPL files were used) and ``source``.

Like AMASS, ringcap's world is Z up and the canonical-to-world frame change sits in the root orientation, so the
files drop into AMASS tooling (e.g. ``body-models`` / ``human_body_prior`` forward passes) unchanged.
"""

from __future__ import annotations

import os

import numpy as np

from ringcap.errors import StageError
from ringcap.export.motion import SmplMotion
from ringcap.io.atomic import atomic_path

GENDERS = ("neutral", "male", "female")


def amass_arrays(motion: SmplMotion, *, fps_hz: float, gender: str, body_model: str,
                 source: str) -> dict[str, np.ndarray]:
    """The arrays of one person's AMASS-style file (see the module docstring)."""
    if gender not in GENDERS:
        raise StageError(f"AMASS gender must be one of {GENDERS}, got {gender!r}")
    if not fps_hz > 0:
        raise StageError(f"fps must be > 0, got {fps_hz}")
    return {
        "poses": motion.poses.astype(np.float64),
        "trans": motion.transl.astype(np.float64),
        "betas": motion.betas.astype(np.float64),
        "mocap_framerate": np.array(float(fps_hz)),
        "gender": np.array(gender),
        "surface_model_type": np.array("smpl"),
        "frames": motion.frame.astype(np.int64),
        "person_id": np.array(int(motion.person_id)),
        "up_axis": np.array("Z"),
        "body_model": np.array(body_model),
        "source": np.array(source),
    }


def write_amass_npz(path: str | os.PathLike[str], motion: SmplMotion, *, fps_hz: float, gender: str,
                    body_model: str, source: str) -> None:
    """Write one person's AMASS-style ``.npz`` to ``path`` atomically (uncompressed, no pickled objects)."""
    arrays = amass_arrays(motion, fps_hz=fps_hz, gender=gender, body_model=body_model, source=source)
    with atomic_path(path) as tmp:
        with open(tmp, "wb") as fh:
            np.savez(fh, allow_pickle=False, **arrays)
