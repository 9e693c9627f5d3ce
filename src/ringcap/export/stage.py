"""The export stage's door: one bout x camera set's motion -> USD, AMASS ``.npz`` and TRC files in one directory.

Files in ``out_dir`` (written beside, then renamed into place):

- ``<bout>_<camset>.usd`` (or ``.usda``): the USD stage (:mod:`.usd`), when SMPL motion is given;
- ``person<id>_poses.npz``: AMASS-style SMPL motion per person (:mod:`.amass`), when SMPL motion is given;
- ``person<id>_smpl24.trc``: the body model's SMPL24 joints per person (:mod:`.trc`), when SMPL motion is given;
- ``person<id>_coco17.trc``: the triangulated COCO17 joints per person, when 3D joints are given;
- ``<bout>_<camset>_physics.usd``, ``person<id>_physics_poses.npz``, ``person<id>_physics_smpl24.trc``: the same
  for the physics stage's motion (its humanoids' joint angles in the SMPL layout), when physics ran;
- ``export.json``: what was written, from which SMPL source, with which settings.
"""

from __future__ import annotations

import functools
import json
import os
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any, Mapping, Sequence

import numpy as np

import ringcap
from ringcap.body import BodyModelData
from ringcap.cameras import Rig
from ringcap.errors import ConfigError, StageError
from ringcap.export.amass import GENDERS, write_amass_npz
from ringcap.export.atomic_dir import atomic_directory
from ringcap.export.motion import JointTrack, SmplMotion, smpl24_joints
from ringcap.export.trc import UNIT_SCALE, UP_AXIS_ROTATION, write_trc
from ringcap.export.usd import write_bout_usd
from ringcap.joints import SMPL24

SMPL_SOURCES = ("auto", "fit", "ground_truth", "none")


@dataclass(frozen=True)
class ExportSettings:
    """Knobs of :func:`export_bout`.

    trc_units: ``"mm"`` or ``"m"`` (declared in each TRC header).
    trc_up_axis: ``"Y"`` (OpenSim's convention: world Z becomes Y) or ``"Z"`` (ringcap's world as is).
    usd_format: ``"usd"`` (binary crate) or ``"usda"`` (text, larger).
    smpl_source: SMPL motion for USD / AMASS / SMPL24 TRC: ``"auto"`` (the fit stage's when the workflow has one,
        else the synthetic ground truth when the bout has one, else none), ``"fit"``, ``"ground_truth"``,
        ``"none"``.
    amass_gender: gender written to the AMASS files; ``None`` takes the body model's.
    """

    trc_units: str = "mm"
    trc_up_axis: str = "Y"
    usd_format: str = "usd"
    smpl_source: str = "auto"
    amass_gender: str | None = None

    def __post_init__(self) -> None:
        if self.trc_units not in UNIT_SCALE:
            raise ConfigError(f"export.trc_units must be one of {sorted(UNIT_SCALE)}, got {self.trc_units!r}")
        if self.trc_up_axis not in UP_AXIS_ROTATION:
            raise ConfigError(f"export.trc_up_axis must be 'Y' or 'Z', got {self.trc_up_axis!r}")
        if self.usd_format not in ("usd", "usda"):
            raise ConfigError(f"export.usd_format must be 'usd' or 'usda', got {self.usd_format!r}")
        if self.smpl_source not in SMPL_SOURCES:
            raise ConfigError(f"export.smpl_source must be one of {SMPL_SOURCES}, got {self.smpl_source!r}")
        if self.amass_gender is not None and self.amass_gender not in GENDERS:
            raise ConfigError(f"export.amass_gender must be null or one of {GENDERS}, got {self.amass_gender!r}")


@dataclass(frozen=True)
class SmplChoice:
    """Where a bout x camera set's SMPL motion comes from: ``path`` of the table and ``source`` (``"fit"``,
    ``"ground_truth"``), both None when there is none."""

    path: str | None
    source: str | None

    @property
    def fit_inputs(self) -> list[str]:
        """The fit stage's table as a job input (ground-truth files are a bout's inputs already)."""
        return [self.path] if self.source == "fit" and self.path else []


def choose_smpl_source(mode: str, has_fit_stage: bool, ground_truth_dir: str | None, bout: str,
                       camset: str) -> SmplChoice:
    """Resolve ``export.smpl_source`` (see :class:`ExportSettings`) for one bout x camera set.

    The fit stage's table is ``results/fit/{bout}/{camset}.parquet``; a synthetic bout's ground truth is
    ``{ground_truth_dir}/smpl.parquet``.
    """
    if mode not in SMPL_SOURCES:
        raise ConfigError(f"export.smpl_source must be one of {SMPL_SOURCES}, got {mode!r}")
    if mode in ("auto", "fit") and has_fit_stage:
        return SmplChoice(f"results/fit/{bout}/{camset}.parquet", "fit")
    if mode == "fit":
        raise ConfigError("config export.smpl_source is 'fit' but the workflow has no fit stage")
    if mode in ("auto", "ground_truth") and ground_truth_dir:
        return SmplChoice(str(Path(ground_truth_dir) / "smpl.parquet"), "ground_truth")
    if mode == "ground_truth":
        raise ConfigError(f"config export.smpl_source is 'ground_truth' but bout {bout!r} has no ground truth")
    return SmplChoice(None, None)


def export_bout(out_dir: str | os.PathLike[str], *, bout: str, camset: str, fps_hz: float,
                joints: Sequence[JointTrack], motions: Sequence[SmplMotion] | None, smpl_source: str,
                body: BodyModelData, rig: Rig | None, settings: ExportSettings,
                metadata: Mapping[str, Any] | None = None,
                physics_motions: Sequence[SmplMotion] | None = None, world_to_floor: np.ndarray | None = None,
                floor_source: str | None = None) -> dict[str, Any]:
    """Write the per-bout exports (see the module docstring) into ``out_dir``; returns the ``export.json`` dict.

    ``joints``: per-person COCO17 tracks (the triangulation); ``motions``: per-person SMPL motion or None;
    ``smpl_source``: what the motion is (``"fit"``, ``"ground_truth"``), recorded in every file;
    ``physics_motions``: the physics stage's motion in the SMPL layout (:func:`~.motion.smpl_motions_from_physics`);
    ``world_to_floor``: (4, 4) the bout's world -> floor frame (the physics stage's ``floor_frame``), put in every
    USD stage as ``/Bout/Floor`` and in ``export.json``, None where the floor is not known; ``floor_source`` where
    it came from (the ground json's ``source``).
    """
    if not joints and not motions:
        raise StageError("nothing to export: no 3D joints and no SMPL motion", bout=bout)
    files: dict[str, list[str]] = {"usd": [], "amass": [], "trc": []}
    info = {"bout": bout, "camset": camset, "fps": fps_hz, "smpl_source": smpl_source if motions else None,
            "physics": bool(physics_motions),
            "body_model": body.name if motions else None, "ringcap_version": ringcap.__version__,
            **dict(metadata or {})}
    with atomic_directory(out_dir) as tmp:
        trc = functools.partial(write_trc, fps_hz=fps_hz, units=settings.trc_units, up_axis=settings.trc_up_axis)
        for track in joints:
            name = f"person{track.person_id}_coco17.trc"
            trc(tmp / name, track.points, track.frame, track.joint_names)
            files["trc"].append(name)
        gender = settings.amass_gender or body.gender
        for these, source, suffix in ((motions, smpl_source, ""), (physics_motions, "physics", "_physics")):
            if not these:
                continue
            usd_name = f"{bout}_{camset}{suffix}.{settings.usd_format}"
            write_bout_usd(tmp / usd_name, these, body, rig, fps_hz=fps_hz, metadata={**info, "smpl_source": source},
                           world_to_floor=world_to_floor, floor_source=floor_source)
            files["usd"].append(usd_name)
            for motion in these:
                name = f"person{motion.person_id}{suffix}_poses.npz"
                write_amass_npz(tmp / name, motion, fps_hz=fps_hz, gender=gender, body_model=body.name, source=source)
                files["amass"].append(name)
                name = f"person{motion.person_id}{suffix}_smpl24.trc"
                trc(tmp / name, smpl24_joints(body, motion), motion.frame, SMPL24)
                files["trc"].append(name)
        floor = (None if world_to_floor is None else
                 {"world_to_floor": np.asarray(world_to_floor, dtype=float).tolist(), "source": floor_source})
        summary = {**info, "settings": asdict(settings), "files": files,
                   "world_frame": "metres, Z up", "trc_frame": f"{settings.trc_up_axis} up", "floor": floor}
        Path(tmp / "export.json").write_text(json.dumps(summary, indent=1), encoding="utf-8")
    return summary
