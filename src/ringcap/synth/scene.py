"""The MuJoCo scene: a boxing ring (canvas, apron, posts, ropes) on a raised platform, lights, and skinned people
on mocap bodies.

Each person is 24 mocap bodies (one per SMPL joint) carrying MuJoCo skins, split by body part so each part takes
its own material (skins have one material each). Boxers wear trunks, shoes and glove geoms on the hand bodies; a
person with an :class:`Outfit` (the referee, people outside the ropes) wears a shirt, trousers and shoes, no gloves.
A body's bind pose is its rest joint with identity rotation, so setting mocap pos/quat to the posed joint position
and global rotation reproduces linear-blend skinning exactly.
"""

from __future__ import annotations

import os
from dataclasses import dataclass

if "MUJOCO_GL" not in os.environ:  # CPU offscreen rendering; must be set before mujoco is imported
    os.environ["MUJOCO_GL"] = "egl"

import mujoco
import numpy as np

from ringcap.joints import SMPL24

RING_HALF_M = 3.0
PLATFORM_HALF_M = RING_HALF_M + 0.5  # the canvas's edge: the ring stands on a platform this wide (half-size)
HALL_FLOOR_Z_M = -1.0  # the hall's floor, below the canvas (z = 0): where people outside the ring stand
ROPE_HEIGHTS_M = (0.45, 0.85, 1.25)
GLOVE_RADIUS_M = 0.065
PART_JOINTS = {  # skin part -> SMPL joints whose dominant-weight faces it takes
    "trunks": ("pelvis", "left_hip", "right_hip"),
    "shoes": ("left_ankle", "right_ankle", "left_foot", "right_foot"),
    "hands": ("left_wrist", "right_wrist", "left_hand", "right_hand"),
}
OUTFIT_PART_JOINTS = {  # clothed person: skin part -> SMPL joints (short sleeves: the forearms are skin)
    "shirt": ("spine1", "spine2", "spine3", "left_collar", "right_collar", "left_shoulder", "right_shoulder"),
    "trousers": ("pelvis", "left_hip", "right_hip", "left_knee", "right_knee"),
    "shoes": ("left_ankle", "right_ankle", "left_foot", "right_foot"),
}
CORNER_COLOURS = ((0.75, 0.1, 0.1, 1.0), (0.1, 0.2, 0.75, 1.0))
SKIN_TONES = ((0.86, 0.67, 0.52, 1.0), (0.45, 0.30, 0.20, 1.0), (0.70, 0.52, 0.38, 1.0), (0.93, 0.76, 0.62, 1.0))


@dataclass(frozen=True)
class Outfit:
    """Clothes of a person who is not a boxer: RGBA colours of shirt, trousers and shoes (parts by
    :data:`OUTFIT_PART_JOINTS`; the rest is skin)."""

    shirt: tuple[float, float, float, float]
    trousers: tuple[float, float, float, float]
    shoes: tuple[float, float, float, float]


@dataclass(frozen=True)
class BoxerLook:
    """Rest mesh of one person: ``vertices`` (V, 3) m canonical, ``faces`` (F, 3), ``weights`` (V, 24),
    ``rest_joints`` (24, 3) m; ``corner`` 0 red / 1 blue (boxers); ``skin_tone`` index; ``outfit`` the clothes of
    a person who is not a boxer (None: a boxer in corner colours, with gloves)."""

    vertices: np.ndarray
    faces: np.ndarray
    weights: np.ndarray
    rest_joints: np.ndarray
    corner: int
    skin_tone: int
    outfit: Outfit | None = None


def _part_of_faces(faces: np.ndarray, weights: np.ndarray, part_joints: dict[str, tuple[str, ...]] = PART_JOINTS,
                   default: str = "body") -> np.ndarray:
    dominant = np.argmax(weights, axis=1)
    face_dom = dominant[faces]  # (F, 3)
    names = np.array([default] * len(SMPL24), dtype=object)
    for part, joints in part_joints.items():
        for j in joints:
            names[SMPL24.index(j)] = part
    labels = names[face_dom]
    # a face belongs to a part when at least two of its corners do (smooth part borders)
    out = np.full(len(faces), default, dtype=object)
    for part in part_joints:
        out[(labels == part).sum(axis=1) >= 2] = part
    return out


def _add_boxer(spec: mujoco.MjSpec, person: int, look: BoxerLook) -> None:
    prefix = f"p{person}_"
    for j, name in enumerate(SMPL24):
        body = spec.worldbody.add_body(name=prefix + name, mocap=True, pos=look.rest_joints[j])
        if name in ("left_hand", "right_hand") and look.outfit is None:
            side = 1.0 if name.startswith("left") else -1.0
            body.add_geom(name=f"{prefix}glove_{name[0]}", type=mujoco.mjtGeom.mjGEOM_ELLIPSOID,
                          size=[GLOVE_RADIUS_M * 1.1, GLOVE_RADIUS_M * 0.9, GLOVE_RADIUS_M],
                          pos=[side * 0.03, 0.0, 0.0], material=f"{prefix}gloves", contype=0, conaffinity=0)
    skin = SKIN_TONES[look.skin_tone % len(SKIN_TONES)]
    if look.outfit is None:
        colour = CORNER_COLOURS[look.corner % 2]
        materials = {"body": skin, "trunks": colour,
                     "shoes": (0.08, 0.08, 0.08, 1.0) if look.corner % 2 == 0 else (0.9, 0.9, 0.9, 1.0),
                     "hands": colour}
        for part, rgba in materials.items():
            spec.add_material(name=f"{prefix}{part}", rgba=rgba, specular=0.2, shininess=0.3)
        spec.add_material(name=f"{prefix}gloves", rgba=colour, specular=0.5, shininess=0.6)
        part_of = _part_of_faces(look.faces, look.weights)
    else:
        o = look.outfit
        materials = {"skin": skin, "shirt": o.shirt, "trousers": o.trousers, "shoes": o.shoes}
        for part, rgba in materials.items():
            spec.add_material(name=f"{prefix}{part}", rgba=rgba, specular=0.15, shininess=0.2)
        part_of = _part_of_faces(look.faces, look.weights, OUTFIT_PART_JOINTS, "skin")
    for part in materials:
        faces = look.faces[part_of == part]
        if len(faces) == 0:
            continue
        used = np.unique(faces)
        remap = np.full(len(look.vertices), -1)
        remap[used] = np.arange(len(used))
        w = look.weights[used]
        vertid, vertweight, bodies = [], [], []
        for j, name in enumerate(SMPL24):
            nz = np.nonzero(w[:, j] > 1e-6)[0]
            if len(nz) == 0:
                continue
            bodies.append(j)
            vertid.append(nz.astype(int).tolist())
            vertweight.append((w[nz, j] / w.sum(axis=1)[nz]).tolist())
        spec.add_skin(name=f"{prefix}skin_{part}", material=f"{prefix}{part}",
                      vert=look.vertices[used].reshape(-1).tolist(), face=remap[faces].reshape(-1).tolist(),
                      bodyname=[prefix + SMPL24[j] for j in bodies],
                      bindpos=look.rest_joints[bodies].reshape(-1).tolist(),
                      bindquat=np.tile([1.0, 0.0, 0.0, 0.0], len(bodies)).tolist(),
                      vertid=vertid, vertweight=vertweight)


def _add_ring(spec: mujoco.MjSpec) -> None:
    wb = spec.worldbody
    tex = spec.add_texture(name="canvas_tex", type=mujoco.mjtTexture.mjTEXTURE_2D,
                           builtin=mujoco.mjtBuiltin.mjBUILTIN_CHECKER, width=256, height=256,
                           rgb1=[0.78, 0.80, 0.84], rgb2=[0.72, 0.74, 0.79])
    del tex
    spec.add_material(name="canvas", textures=["", "canvas_tex"], texrepeat=[4, 4], rgba=[1, 1, 1, 1])
    spec.add_material(name="apron", rgba=[0.1, 0.12, 0.3, 1])
    spec.add_material(name="hall", rgba=[0.16, 0.16, 0.18, 1])
    spec.add_material(name="post", rgba=[0.85, 0.85, 0.85, 1])
    spec.add_material(name="rope", rgba=[0.9, 0.9, 0.92, 1], specular=0.3)
    spec.add_material(name="pad_red", rgba=list(CORNER_COLOURS[0]))
    spec.add_material(name="pad_blue", rgba=list(CORNER_COLOURS[1]))
    half = PLATFORM_HALF_M
    wb.add_geom(name="canvas", type=mujoco.mjtGeom.mjGEOM_BOX, size=[half, half, 0.5], pos=[0, 0, -0.5],
                material="canvas")
    wb.add_geom(name="hall_floor", type=mujoco.mjtGeom.mjGEOM_PLANE, size=[20, 20, 0.1], pos=[0, 0, HALL_FLOOR_Z_M],
                material="hall")
    for i, (x, y) in enumerate(((1, 1), (-1, 1), (-1, -1), (1, -1))):
        r = RING_HALF_M + 0.15
        mat = "pad_red" if i == 0 else ("pad_blue" if i == 2 else "post")
        wb.add_geom(name=f"post{i}", type=mujoco.mjtGeom.mjGEOM_CYLINDER, size=[0.07, 0.75],
                    pos=[x * r, y * r, 0.75], material=mat)
    r = RING_HALF_M + 0.15
    corners = np.array([[1, 1], [-1, 1], [-1, -1], [1, -1]]) * r
    for i in range(4):
        a, b = corners[i], corners[(i + 1) % 4]
        for k, h in enumerate(ROPE_HEIGHTS_M):
            wb.add_geom(name=f"rope{i}_{k}", type=mujoco.mjtGeom.mjGEOM_CAPSULE, size=[0.02, 0, 0],
                        fromto=[a[0], a[1], h, b[0], b[1], h], material="rope")
    wb.add_light(name="key", pos=[1.0, -1.5, 6.0], dir=[-0.15, 0.25, -1.0], castshadow=True,
                 diffuse=[0.7, 0.7, 0.7], specular=[0.2, 0.2, 0.2])
    wb.add_light(name="fill", pos=[-2.0, 2.0, 5.0], dir=[0.3, -0.3, -1.0], castshadow=False,
                 diffuse=[0.35, 0.35, 0.35])


@dataclass(frozen=True)
class SceneCamera:
    """A fixed MuJoCo camera: ``center_m`` (3,) world, ``cam_to_world`` (3, 3) in MuJoCo's camera axes (looks
    along -Z, image up +Y), vertical field of view ``fovy_deg``."""

    name: str
    center_m: np.ndarray
    cam_to_world: np.ndarray
    fovy_deg: float


def opencv_to_mujoco(R_world_to_cam: np.ndarray) -> np.ndarray:
    """(3, 3) OpenCV world->camera rotation -> (3, 3) MuJoCo camera->world rotation (flip of Y and Z)."""
    return R_world_to_cam.T @ np.diag([1.0, -1.0, -1.0])


def build_scene(looks: tuple[BoxerLook, ...], cameras: tuple[SceneCamera, ...],
                offscreen_size: tuple[int, int]) -> mujoco.MjModel:
    """Compile the ring with the people (``looks``, person index = position) and cameras; ``offscreen_size``
    (w, h) px bounds the rendered images."""
    spec = mujoco.MjSpec()
    spec.visual.global_.offwidth = int(offscreen_size[0])
    spec.visual.global_.offheight = int(offscreen_size[1])
    spec.visual.quality.shadowsize = 1024
    spec.visual.quality.offsamples = 0
    spec.visual.headlight.ambient = [0.35, 0.35, 0.35]
    spec.visual.headlight.diffuse = [0.25, 0.25, 0.25]
    spec.visual.map.znear = 0.05
    spec.visual.map.zfar = 60.0
    _add_ring(spec)
    for person, look in enumerate(looks):
        _add_boxer(spec, person, look)
    for cam in cameras:
        quat = np.zeros(4)
        mujoco.mju_mat2Quat(quat, np.ascontiguousarray(cam.cam_to_world, dtype=np.float64).reshape(-1))
        spec.worldbody.add_camera(name=cam.name, pos=np.asarray(cam.center_m, dtype=float), quat=quat,
                                  fovy=float(cam.fovy_deg))
    return spec.compile()


def person_of_geom(model: mujoco.MjModel) -> dict[tuple[int, int], int]:
    """(objtype, objid) of every rendered object that belongs to a person -> person index."""
    out: dict[tuple[int, int], int] = {}
    for g in range(model.ngeom):
        name = mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_GEOM, g) or ""
        if name.startswith("p") and "_" in name and name[1:name.index("_")].isdigit():
            out[(int(mujoco.mjtObj.mjOBJ_GEOM), g)] = int(name[1:name.index("_")])
    for s in range(model.nskin):
        name = mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_SKIN, s) or ""
        out[(int(mujoco.mjtObj.mjOBJ_SKIN), s)] = int(name[1:name.index("_")])
    return out
