"""Offscreen rendering of the ring on the CPU: per camera an RGB image, a person-id map and a depth map, all in
the distorted image of the calibrated camera.

MuJoCo renders an ideal pinhole with the camera's K (on a padded canvas, so barrel distortion has content at the
corners); the image is then warped with the lens distortion by ``cv2.remap`` on a map built from
``Camera.undistort_points``, so video pixels agree with ``Camera.project``.
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

from ringcap.cameras import Camera, Rig
from ringcap.synth.scene import BoxerLook, SceneCamera, build_scene, mujoco, opencv_to_mujoco, person_of_geom


@dataclass(frozen=True)
class Views:
    """One frame of one camera: ``rgb`` (H, W, 3) uint8 (None when not rendered), ``person`` (H, W) int8 person id
    or -1, ``depth_m`` (H, W) float32 distance along the optical axis (m; inf where nothing was drawn)."""

    rgb: np.ndarray | None
    person: np.ndarray
    depth_m: np.ndarray


def _distortion_map(cam: Camera, pad: tuple[int, int]) -> tuple[np.ndarray, np.ndarray]:
    w, h = cam.image_size
    u, v = np.meshgrid(np.arange(w, dtype=np.float64), np.arange(h, dtype=np.float64))
    und = cam.undistort_points(np.stack([u, v], axis=-1))
    return (und[..., 0] + pad[0]).astype(np.float32), (und[..., 1] + pad[1]).astype(np.float32)


def _padding(rig: Rig) -> tuple[int, int]:
    """Pixels to add on each side so the pinhole canvas covers the undistorted image of every distorted pixel."""
    pad_x = pad_y = 0.0
    for cam in rig:
        w, h = cam.image_size
        edge = np.concatenate([np.stack([np.arange(w), np.zeros(w)], 1),  # top, bottom, left, right border pixels
                               np.stack([np.arange(w), np.full(w, h - 1)], 1),
                               np.stack([np.zeros(h), np.arange(h)], 1),
                               np.stack([np.full(h, w - 1), np.arange(h)], 1)])
        und = cam.undistort_points(edge.astype(np.float64))
        pad_x = max(pad_x, -und[:, 0].min(), und[:, 0].max() - (w - 1))
        pad_y = max(pad_y, -und[:, 1].min(), und[:, 1].max() - (h - 1))
    return int(np.ceil(max(pad_x, 0))) + 2, int(np.ceil(max(pad_y, 0))) + 2


class RingRenderer:
    """Renders posed people (boxers and others, person index = position in ``looks``) through every camera of a
    rig. Use as a context manager (frees the GL context)."""

    def __init__(self, rig: Rig, looks: tuple[BoxerLook, ...]) -> None:
        sizes = {cam.image_size for cam in rig}
        if len(sizes) != 1:
            raise ValueError(f"synth renderer needs one image size for all cameras, got {sorted(sizes)}")
        (w, h), = sizes
        self.rig = rig
        self.pad = _padding(rig)
        self.canvas = (w + 2 * self.pad[0], h + 2 * self.pad[1])
        scene_cams = []
        for cam in rig:
            fovy = np.rad2deg(2 * np.arctan((self.canvas[1] / 2) / cam.K[1, 1]))
            scene_cams.append(SceneCamera(cam.name, cam.center, opencv_to_mujoco(cam.R), float(fovy)))
        self.model = build_scene(looks, tuple(scene_cams), self.canvas)
        self.data = mujoco.MjData(self.model)
        self.maps = [_distortion_map(cam, self.pad) for cam in rig]
        self._renderer = mujoco.Renderer(self.model, height=self.canvas[1], width=self.canvas[0])
        lut = person_of_geom(self.model)
        self._lut_geom = np.full(self.model.ngeom + 1, -1, dtype=np.int8)
        self._lut_skin = np.full(self.model.nskin + 1, -1, dtype=np.int8)
        for (objtype, objid), person in lut.items():
            table = self._lut_geom if objtype == int(mujoco.mjtObj.mjOBJ_GEOM) else self._lut_skin
            table[objid] = person
        self._n_people = len(looks)

    def __enter__(self) -> "RingRenderer":
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def close(self) -> None:
        self._renderer.close()

    def set_pose(self, joints_m: np.ndarray, rotations: np.ndarray) -> None:
        """Pose the people: joint positions (P, 24, 3) m and global joint rotations (P, 24, 3, 3) (canonical ->
        world, as SMPL's skinning transforms)."""
        quats = np.zeros(rotations.shape[:2] + (4,))
        for p in range(rotations.shape[0]):
            for j in range(24):
                mujoco.mju_mat2Quat(quats[p, j], np.ascontiguousarray(rotations[p, j]).reshape(-1))
        self.data.mocap_pos[:] = joints_m.reshape(-1, 3)
        self.data.mocap_quat[:] = quats.reshape(-1, 4)
        mujoco.mj_kinematics(self.model, self.data)
        mujoco.mj_camlight(self.model, self.data)

    def render(self, camera_index: int, rgb: bool = True) -> Views:
        """Render the current pose through camera ``camera_index`` of the rig (distorted image); ``rgb=False``
        renders the person ids and depth alone (the colour image is most of the cost: about 3x the other two)."""
        r, name = self._renderer, self.rig.cameras[camera_index].name
        mx, my = self.maps[camera_index]
        r.update_scene(self.data, camera=name)
        colour = r.render() if rgb else None
        r.enable_segmentation_rendering()
        seg = r.render()
        r.disable_segmentation_rendering()
        r.enable_depth_rendering()
        depth = r.render()
        r.disable_depth_rendering()
        objid, objtype = seg[..., 0], seg[..., 1]
        person = np.full(objid.shape, -1, dtype=np.int8)
        is_geom = objtype == int(mujoco.mjtObj.mjOBJ_GEOM)
        is_skin = objtype == int(mujoco.mjtObj.mjOBJ_SKIN)
        person[is_geom] = self._lut_geom[objid[is_geom]]
        person[is_skin] = self._lut_skin[objid[is_skin]]
        depth = np.where(objid >= 0, depth, np.inf).astype(np.float32)
        rgb_d = (None if colour is None else
                 cv2.remap(colour, mx, my, cv2.INTER_LINEAR, borderMode=cv2.BORDER_REPLICATE))
        person_d = cv2.remap(person, mx, my, cv2.INTER_NEAREST, borderMode=cv2.BORDER_CONSTANT, borderValue=-1)
        depth_d = cv2.remap(depth, mx, my, cv2.INTER_NEAREST, borderMode=cv2.BORDER_CONSTANT, borderValue=np.inf)
        return Views(rgb_d, person_d, depth_d)
