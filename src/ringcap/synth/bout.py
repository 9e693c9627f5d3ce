"""The door: ``synthesize_bout`` renders one synthetic bout with its calibration and ground truth.

Layout of ``out_dir`` (written into a temporary sibling directory, then renamed into place, so a killed run leaves
nothing partial): ``videos/{cam}.mp4``, ``calibration.toml``, ``ground_truth/{smpl,joints3d,keypoints2d}.parquet``,
``bout.json``. The video of camera c starts ``frame_offsets[c]`` bout frames late: its frame i shows bout frame
i + offset (ground-truth 2D rows carry both numbers).

Opt-in people besides the boxers (``referee``, ``n_outside``) take the person ids after the boxers' (referee
first), draw from their own random stream (the boxers' bodies, motion and looks are those of the same seed without
them) and give the ground-truth tables a ``role`` column; a bout without them is written exactly as before.
"""

from __future__ import annotations

import json
import os
import shutil
import tempfile
from dataclasses import asdict, dataclass
from pathlib import Path

import cv2
import numpy as np

from ringcap.body import BodyModelData, forward_numpy, load_body_model
from ringcap.cameras import Rig
from ringcap.errors import ConfigError, VideoError
from ringcap.io import ground_truth as gt
from ringcap.io.calibration import write_calibration
from ringcap.synth import kinematics as kin
from ringcap.synth.bodies import make_boxers, make_people
from ringcap.synth.crowd import MAX_OUTSIDE, outside_motion
from ringcap.synth.general import general_bout_motion
from ringcap.synth.motion import BoutMotion, BoxerMotion, generate_motion
from ringcap.synth.referee import referee_motion
from ringcap.synth.render import RingRenderer, Views
from ringcap.synth.rig import ring_rig
from ringcap.synth.scene import HALL_FLOOR_Z_M, RING_HALF_M

DEPTH_TOLERANCE_M = 0.03  # a keypoint this close behind the rendered surface still counts as in front
SELF_OCCLUSION_M = 0.20  # own body this far in front of a keypoint hides it (keypoints sit ~0.1 m inside the skin)
PEOPLE_STREAM = 20  # the referee's and outside people's random stream: default_rng([seed, PEOPLE_STREAM])
# settings left out of bout.json when at these values
OPT_IN_DEFAULTS = {"referee": False, "n_outside": 0, "repertoire": "boxing", "videos": "rendered"}
VIDEO_MODES = ("rendered", "blank")
FORWARD_CHUNK_FRAMES = 512  # body-model frames per batch (bounds memory on long bouts)
BLANK_GREY = 128  # the value of every pixel of a blank video


@dataclass(frozen=True)
class SynthSettings:
    """What to synthesize. ``frame_offsets`` (one per camera, bout frames, >= 0) or None for synchronized
    videos; ``referee``: a referee in the ring; ``n_outside``: people standing or walking outside the ropes;
    ``repertoire``: ``boxing`` or ``general`` (the two people stand, walk, bend, squat, ... instead of boxing:
    :func:`ringcap.synth.general.general_bout_motion`); ``videos``: ``rendered`` or ``blank`` (flat grey frames of
    the cameras' size and count: a bout for the ``ground_truth`` 2D source alone, whose visibility, boxes and masks
    still come from the person-id and depth renders; about 3x less synthesis, for the cost sheet's long bouts)."""

    bout_id: str
    seed: int
    seconds: float
    fps: float = 30.0
    n_cameras: int = 4
    width: int = 640
    height: int = 480
    distortion: bool = True
    frame_offsets: tuple[int, ...] | None = None
    n_boxers: int = 2
    referee: bool = False
    n_outside: int = 0
    repertoire: str = "boxing"
    videos: str = "rendered"

    def validate(self) -> None:
        where = f"synth bout {self.bout_id!r}"
        if not self.bout_id or "/" in self.bout_id:
            raise ConfigError(f"{where}: bout_id must be a non-empty name without '/'")
        if self.seconds <= 0 or self.fps <= 0:
            raise ConfigError(f"{where}: seconds and fps must be positive, got {self.seconds}, {self.fps}")
        if self.n_boxers not in (1, 2):
            raise ConfigError(f"{where}: n_boxers must be 1 or 2, got {self.n_boxers}")
        if not isinstance(self.referee, bool):
            raise ConfigError(f"{where}: referee must be true or false, got {self.referee!r}")
        if not 0 <= self.n_outside <= MAX_OUTSIDE:
            raise ConfigError(f"{where}: n_outside must be 0..{MAX_OUTSIDE}, got {self.n_outside}")
        if self.repertoire not in ("boxing", "general"):
            raise ConfigError(f"{where}: repertoire must be 'boxing' or 'general', got {self.repertoire!r}")
        if self.videos not in VIDEO_MODES:
            raise ConfigError(f"{where}: videos must be one of {VIDEO_MODES}, got {self.videos!r}")
        if self.frame_offsets is not None:
            if len(self.frame_offsets) != self.n_cameras:
                raise ConfigError(f"{where}: {len(self.frame_offsets)} frame_offsets for {self.n_cameras} cameras")
            n_frames = int(round(self.seconds * self.fps))
            if any(o < 0 or o >= n_frames - 1 for o in self.frame_offsets):
                raise ConfigError(f"{where}: frame_offsets {self.frame_offsets} must lie in [0, {n_frames - 1})")


@dataclass(frozen=True)
class BoutFiles:
    """Paths written by :func:`synthesize_bout` (final locations)."""

    root: Path
    videos: dict[str, Path]
    calibration: Path
    smpl: Path
    joints3d: Path
    keypoints2d: Path
    manifest: Path


def _bout_files(root: Path, cameras: tuple[str, ...]) -> BoutFiles:
    g = root / "ground_truth"
    return BoutFiles(root, {c: root / "videos" / f"{c}.mp4" for c in cameras}, root / "calibration.toml",
                     g / "smpl.parquet", g / "joints3d.parquet", g / "keypoints2d.parquet", root / "bout.json")


def keypoint_visibility(uv: np.ndarray, depth_m: np.ndarray, person: int, views: Views
                        ) -> tuple[np.ndarray, np.ndarray]:
    """(K, 2) px distorted keypoints and (K,) m depths of one person -> (visible (K,) bool, occluded_by (K,) int8).

    Looks up the rendered person id and depth at each keypoint's pixel (see :mod:`ringcap.io.ground_truth`).
    """
    h, w = views.person.shape
    px = np.rint(np.clip(np.nan_to_num(uv, nan=-1.0), -1.0, max(h, w) + 1.0)).astype(np.int64)
    inside = np.isfinite(uv).all(axis=1) & (px[:, 0] >= 0) & (px[:, 0] < w) & (px[:, 1] >= 0) & (px[:, 1] < h)
    occ = np.full(len(uv), gt.OCCLUDED_OUTSIDE, dtype=np.int8)
    x, y = np.clip(px[:, 0], 0, w - 1), np.clip(px[:, 1], 0, h - 1)
    who, surface = views.person[y, x], views.depth_m[y, x]
    in_front = depth_m <= surface + DEPTH_TOLERANCE_M
    own = who == person
    self_hidden = own & (depth_m > surface + SELF_OCCLUSION_M)
    visible = inside & ((own & ~self_hidden) | in_front)
    occ[inside] = np.where(who[inside] >= 0, who[inside], gt.OCCLUDED_SCENERY).astype(np.int8)
    occ[visible] = gt.VISIBLE
    return visible, occ


def _global_rotations(people: tuple[BoxerMotion, ...]) -> tuple[np.ndarray, np.ndarray]:
    """Posed joints (P, T, 24, 3) m and global joint rotations (P, T, 24, 3, 3) for the skins."""
    pos, rot = [], []
    for b in people:
        local = kin.matrix_from_rotvec(np.concatenate([b.global_orient[:, None], b.body_pose], axis=1))
        p, g = kin.forward_kinematics(b.shape.rest_joints, local, b.transl)
        pos.append(p)
        rot.append(g)
    return np.stack(pos), np.stack(rot)


def _render_videos(tmp: Path, rig: Rig, people: tuple[BoxerMotion, ...], looks: tuple, coco17: np.ndarray,
                   offsets: tuple[int, ...], settings: SynthSettings) -> dict[str, list]:
    joints, rotations = _global_rotations(people)
    rows: dict[str, list] = {k: [] for k in ("frame", "bout_frame", "camera", "person", "x_px", "y_px", "depth_m",
                                             "visible", "occluded_by", *gt.BOX_COLUMNS, "mask_area_px", "mask_rle")}
    writers = []
    rendered = settings.videos == "rendered"
    blank = np.full((rig.cameras[0].image_size[1], rig.cameras[0].image_size[0], 3), BLANK_GREY, dtype=np.uint8)
    try:
        for cam in rig:
            path = tmp / "videos" / f"{cam.name}.mp4"
            writer = cv2.VideoWriter(str(path), cv2.VideoWriter.fourcc(*"mp4v"), float(settings.fps), cam.image_size)
            if not writer.isOpened():
                raise VideoError(f"synth bout {settings.bout_id!r}: cannot open an mp4v writer for {path}")
            writers.append(writer)
        with RingRenderer(rig, looks) as renderer:
            for f in range(joints.shape[1]):
                renderer.set_pose(joints[:, f], rotations[:, f])
                for c, cam in enumerate(rig):
                    if f < offsets[c]:
                        continue
                    views = renderer.render(c, rgb=rendered)
                    writers[c].write(blank if views.rgb is None else np.ascontiguousarray(views.rgb[..., ::-1]))
                    for p in range(len(people)):
                        uv = cam.project(coco17[p, f])
                        depth = cam.world_to_camera(coco17[p, f])[:, 2]
                        visible, occ = keypoint_visibility(uv, depth, p, views)
                        mask = views.person == p
                        for key, value in zip(gt.BOX_COLUMNS, gt.mask_box(mask)):
                            rows[key].append(value)
                        rows["frame"].append(f - offsets[c])
                        rows["bout_frame"].append(f)
                        rows["camera"].append(cam.name)
                        rows["person"].append(p)
                        rows["x_px"].append(uv[:, 0])
                        rows["y_px"].append(uv[:, 1])
                        rows["depth_m"].append(depth)
                        rows["visible"].append(visible)
                        rows["occluded_by"].append(occ)
                        rows["mask_area_px"].append(int(mask.sum()))
                        rows["mask_rle"].append(gt.encode_mask(mask))
    finally:
        for writer in writers:
            writer.release()
    return rows


def synthesize_bout(settings: SynthSettings, out_dir: Path, body: BodyModelData | None = None) -> BoutFiles:
    """Render a seeded synthetic bout into ``out_dir`` (replaced if present) and return the paths written."""
    settings.validate()
    out_dir = Path(out_dir)
    data = body if body is not None else load_body_model()
    rng = np.random.default_rng(settings.seed)
    shapes, looks = make_boxers(data, settings.n_boxers, rng)
    motion = (general_bout_motion if settings.repertoire == "general" else generate_motion)(
        shapes, settings.seconds, settings.fps, settings.seed)
    others, other_looks, roles = _other_people(data, motion, settings)
    people, looks = motion.boxers + others, looks + other_looks
    rig = ring_rig(settings.n_cameras, settings.width, settings.height, settings.seed, settings.distortion)
    offsets = settings.frame_offsets or (0,) * settings.n_cameras
    T, P = motion.n_frames, len(people)
    smpl24, coco17 = np.zeros((P, T, 24, 3)), np.zeros((P, T, 17, 3))
    for p, b in enumerate(people):  # in chunks of frames: the whole bout's skinning at once held 8.8 GB at 180 s
        for start in range(0, T, FORWARD_CHUNK_FRAMES):
            sl = slice(start, start + FORWARD_CHUNK_FRAMES)
            _, smpl24[p, sl], coco17[p, sl] = forward_numpy(data, b.shape.betas, b.global_orient[sl],
                                                            b.body_pose[sl], b.transl[sl])

    out_dir.parent.mkdir(parents=True, exist_ok=True)
    tmp = Path(tempfile.mkdtemp(prefix=f".{out_dir.name}.", suffix=".tmp", dir=out_dir.parent))
    try:
        (tmp / "videos").mkdir()
        (tmp / "ground_truth").mkdir()
        rows = _render_videos(tmp, rig, people, looks, coco17, offsets, settings)
        files = _bout_files(tmp, rig.names)
        extra = {"bout": settings.bout_id, "fps": settings.fps, "units": "m, rad, px", "seed": settings.seed}
        frames = np.tile(np.arange(T), P)
        persons = np.repeat(np.arange(P), T)
        cat = lambda name: np.concatenate([getattr(b, name) for b in people])  # noqa: E731
        # a role column only where someone is not a boxer: bouts without them keep their tables byte for byte
        role = np.repeat(np.asarray(roles, dtype=object), T) if others else None
        gt.write_ground_truth(gt.smpl_table(
            frames, persons, cat("global_orient"), cat("body_pose"), cat("transl"),
            np.repeat(np.stack([b.shape.betas for b in people]), T, axis=0), cat("action"), cat("planted"),
            np.tile(motion.clinch, P), role=role), files.smpl, gt.KIND_SMPL, extra)
        gt.write_ground_truth(gt.joints3d_table(frames, persons, smpl24.reshape(-1, 24, 3),
                                                coco17.reshape(-1, 17, 3), role=role),
                              files.joints3d, gt.KIND_JOINTS3D, extra)
        if others:
            rows["role"] = [roles[p] for p in rows["person"]]
        gt.write_ground_truth(gt.keypoints2d_table(rows), files.keypoints2d, gt.KIND_KEYPOINTS2D,
                              {**extra, "cameras": list(rig.names)})
        write_calibration(rig, files.calibration, "toml")
        manifest = {
            "bout_id": settings.bout_id, "seed": settings.seed, "fps": settings.fps, "frames": T,
            "seconds": T / settings.fps,
            "cameras": [{"name": c, "video": f"videos/{c}.mp4", "frame_offset": int(o), "frames": T - int(o)}
                        for c, o in zip(rig.names, offsets)],
            "boxers": [{"person": p, "corner": "red" if p == 0 else "blue",
                        "stance": "southpaw" if s.southpaw else "orthodox"} for p, s in enumerate(shapes)],
            "settings": {k: (list(v) if isinstance(v, tuple) else v) for k, v in asdict(settings).items()
                         if k not in OPT_IN_DEFAULTS or v != OPT_IN_DEFAULTS[k]},
        }
        if others:
            manifest["people"] = [{"person": p, "role": r} for p, r in enumerate(roles) if r != gt.ROLE_BOXER]
        (tmp / "bout.json").write_text(json.dumps(manifest, indent=2), encoding="utf-8")
        _move_into_place(tmp, out_dir)
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise
    return _bout_files(out_dir, rig.names)


def _other_people(data: BodyModelData, motion: BoutMotion, settings: SynthSettings
                  ) -> tuple[tuple[BoxerMotion, ...], tuple, tuple[str, ...]]:
    """The referee's and outside people's motions and looks (person ids after the boxers', referee first), and
    every person's role (boxers' included), from the people's own random stream."""
    extra = (gt.ROLE_REFEREE,) * int(settings.referee) + (gt.ROLE_OTHER,) * settings.n_outside
    roles = (gt.ROLE_BOXER,) * len(motion.boxers) + extra
    if not extra:
        return (), (), roles
    rng = np.random.default_rng([settings.seed, PEOPLE_STREAM])
    shapes, looks = make_people(data, extra, rng)
    people: list[BoxerMotion] = []
    if settings.referee:
        people.append(referee_motion(shapes[0], motion.boxers, motion.clinch, settings.fps, rng, RING_HALF_M))
    people += outside_motion(shapes[int(settings.referee):], motion.n_frames, settings.fps, rng, RING_HALF_M,
                             HALL_FLOOR_Z_M)
    return tuple(people), looks, roles


def _move_into_place(tmp: Path, out_dir: Path) -> None:
    """Rename ``tmp`` onto ``out_dir``; an existing ``out_dir`` is moved aside first and removed after."""
    old = None
    if out_dir.exists():
        old = Path(tempfile.mkdtemp(prefix=f".{out_dir.name}.", suffix=".old", dir=out_dir.parent))
        os.replace(out_dir, old / "bout")
    tmp.chmod(0o755)  # mkdtemp makes it private
    os.replace(tmp, out_dir)
    if old is not None:
        shutil.rmtree(old, ignore_errors=True)
