"""The camera rig: pinhole cameras with OpenCV distortion, in a world frame of metres with Z up.

Conventions (everywhere in ringcap):
- ``R`` (3, 3) and ``t`` (3,) map world to camera: ``X_cam = R @ X_world + t``; ``t`` in metres.
- ``K`` (3, 3) in pixels; ``dist`` OpenCV order ``(k1, k2, p1, p2[, k3[, k4, k5, k6]])``.
- ``image_size`` is ``(width, height)`` in pixels.
- Pixel coordinates have their origin at the top-left pixel's centre, as OpenCV.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, Iterable, Iterator, Mapping

import cv2
import numpy as np

from ringcap.errors import CalibrationError

ORTHONORMAL_TOLERANCE = 1e-4
DIST_SIZES = (0, 4, 5, 8, 12, 14)  # the coefficient counts OpenCV accepts
MIN_DEPTH_M = 1e-9  # nearer than this to the focal plane a point has no meaningful projection


def _skew(v: np.ndarray) -> np.ndarray:
    return np.array([[0.0, -v[2], v[1]], [v[2], 0.0, -v[0]], [-v[1], v[0], 0.0]])


@dataclass(frozen=True, eq=False)
class Camera:
    """One calibrated camera. Arrays are float64 and read-only."""

    name: str
    K: np.ndarray
    dist: np.ndarray
    R: np.ndarray
    t: np.ndarray
    image_size: tuple[int, int]

    def __post_init__(self) -> None:
        for attr, shape in (("K", (3, 3)), ("R", (3, 3)), ("t", (3,))):
            value = np.array(getattr(self, attr), dtype=np.float64).reshape(shape)
            value.setflags(write=False)
            object.__setattr__(self, attr, value)
        dist = np.array(self.dist, dtype=np.float64).reshape(-1)
        dist.setflags(write=False)
        object.__setattr__(self, "dist", dist)
        object.__setattr__(self, "image_size", (int(self.image_size[0]), int(self.image_size[1])))

    # --- derived geometry -------------------------------------------------------------------------------------
    @property
    def P(self) -> np.ndarray:
        """(3, 4) projection matrix ``K [R | t]`` of the undistorted (ideal pinhole) image."""
        return self.K @ np.hstack([self.R, self.t[:, None]])

    @property
    def center(self) -> np.ndarray:
        """(3,) camera centre in world coordinates, metres."""
        return -self.R.T @ self.t

    @property
    def rvec(self) -> np.ndarray:
        """(3,) Rodrigues vector of ``R``."""
        return cv2.Rodrigues(self.R)[0].reshape(3)

    # --- projection -------------------------------------------------------------------------------------------
    def world_to_camera(self, points: np.ndarray) -> np.ndarray:
        """(..., 3) world points -> (..., 3) camera-frame points, metres."""
        points = np.asarray(points, dtype=np.float64)
        return points @ self.R.T + self.t

    def project(self, points: np.ndarray, distort: bool = True) -> np.ndarray:
        """(..., 3) world points -> (..., 2) pixels, with the lens distortion unless ``distort`` is False.

        Points behind the camera or on its focal plane (depth <= MIN_DEPTH_M, which absorbs rounding) give NaN.
        """
        pc = self.world_to_camera(points)
        z = pc[..., 2]
        with np.errstate(divide="ignore", invalid="ignore"):
            xn = pc[..., :2] / z[..., None]
        xn = np.where((z > MIN_DEPTH_M)[..., None], xn, np.nan)
        if distort and np.any(self.dist != 0):
            xn = self._distort_normalized(xn)
        return xn @ self.K[:2, :2].T + self.K[:2, 2]

    def _distort_normalized(self, xn: np.ndarray) -> np.ndarray:
        """(..., 2) ideal normalized coordinates -> (..., 2) distorted ones (OpenCV's model without the tilt)."""
        d = np.zeros(12)
        d[: min(12, self.dist.size)] = self.dist[:12]
        k1, k2, p1, p2, k3, k4, k5, k6, s1, s2, s3, s4 = d
        x, y = xn[..., 0], xn[..., 1]
        r2 = x * x + y * y
        r4 = r2 * r2
        radial = (1 + r2 * (k1 + r2 * (k2 + r2 * k3))) / (1 + r2 * (k4 + r2 * (k5 + r2 * k6)))
        xd = x * radial + 2 * p1 * x * y + p2 * (r2 + 2 * x * x) + s1 * r2 + s2 * r4
        yd = y * radial + p1 * (r2 + 2 * y * y) + 2 * p2 * x * y + s3 * r2 + s4 * r4
        return np.stack([xd, yd], axis=-1)

    def undistort_points(self, pixels: np.ndarray) -> np.ndarray:
        """(..., 2) distorted pixels -> (..., 2) pixels of the ideal pinhole image (same ``K``, no distortion).

        NaN in, NaN out. OpenCV's iterative inversion, run to convergence (OpenCV's default stops after 5 steps);
        it inverts :meth:`project`'s distortion to about 1e-10 px across the image for ordinary lenses.
        """
        pixels = np.asarray(pixels, dtype=np.float64)
        if not np.any(self.dist != 0):
            return pixels.copy()
        flat = pixels.reshape(-1, 2)
        out = np.full_like(flat, np.nan)
        ok = np.isfinite(flat).all(axis=1)
        if ok.any():
            criteria = (cv2.TERM_CRITERIA_COUNT | cv2.TERM_CRITERIA_EPS, 50, 1e-10)
            und = cv2.undistortPoints(flat[ok][:, None, :], self.K, self.dist, P=self.K, criteria=criteria)
            out[ok] = und.reshape(-1, 2)
        return out.reshape(pixels.shape)

    def rays(self, pixels: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(..., 2) distorted pixels -> (origins (..., 3), unit directions (..., 3)) in world coordinates."""
        und = self.undistort_points(pixels)
        homog = np.concatenate([und, np.ones(und.shape[:-1] + (1,))], axis=-1)
        d_cam = homog @ np.linalg.inv(self.K).T
        d_world = d_cam @ self.R  # R^T applied to row vectors
        d_world /= np.linalg.norm(d_world, axis=-1, keepdims=True)
        origins = np.broadcast_to(self.center, d_world.shape).copy()
        return origins, d_world

    # --- comparison and round trip ----------------------------------------------------------------------------
    def allclose(self, other: "Camera", atol: float = 1e-9, rtol: float = 1e-12) -> bool:
        """True when name and image size match and K, dist (zero-padded), R, t agree within ``atol`` + ``rtol``."""
        n = max(self.dist.size, other.dist.size)  # (k1, k2, p1, p2) equals (k1, k2, p1, p2, 0)
        dist_a, dist_b = np.pad(self.dist, (0, n - self.dist.size)), np.pad(other.dist, (0, n - other.dist.size))
        pairs = ((self.K, other.K), (dist_a, dist_b), (self.R, other.R), (self.t, other.t))
        return (self.name == other.name and self.image_size == other.image_size
                and all(np.allclose(a, b, atol=atol, rtol=rtol) for a, b in pairs))

    def to_dict(self) -> dict[str, Any]:
        """Plain-types dict (lists and numbers), the form every text format is written from."""
        return {
            "name": self.name,
            "image_size": list(self.image_size),
            "K": self.K.tolist(),
            "dist": self.dist.tolist(),
            "R": self.R.tolist(),
            "t": self.t.tolist(),
        }

    @classmethod
    def from_dict(cls, data: Mapping[str, Any]) -> "Camera":
        try:
            return cls(
                name=str(data["name"]),
                K=data["K"],
                dist=data.get("dist", np.zeros(5)),
                R=data["R"],
                t=data["t"],
                image_size=(int(data["image_size"][0]), int(data["image_size"][1])),
            )
        except KeyError as exc:
            raise CalibrationError(f"camera entry lacks key {exc.args[0]!r}") from exc

    def validate(self) -> None:
        """Raise :class:`CalibrationError` unless the camera is physically plausible."""
        where = f"camera {self.name!r}"
        for attr in ("K", "dist", "R", "t"):
            if not np.all(np.isfinite(getattr(self, attr))):
                raise CalibrationError(f"{where}: {attr} contains NaN or infinity")
        if self.dist.size not in DIST_SIZES:
            raise CalibrationError(f"{where}: dist has {self.dist.size} coefficients; OpenCV's model takes "
                                   f"{', '.join(map(str, DIST_SIZES[1:]))} (or none)")
        if self.dist.size == 14 and np.any(self.dist[12:] != 0):
            raise CalibrationError(f"{where}: the tilted-sensor terms (tauX, tauY) are not supported")
        if not np.allclose(self.R @ self.R.T, np.eye(3), atol=ORTHONORMAL_TOLERANCE):
            raise CalibrationError(f"{where}: R is not orthonormal (R Rᵀ deviates from I by "
                                   f"{np.abs(self.R @ self.R.T - np.eye(3)).max():.3g})")
        if np.linalg.det(self.R) < 0:
            raise CalibrationError(f"{where}: R has determinant -1 (a reflection, not a rotation)")
        if self.K[0, 0] <= 0 or self.K[1, 1] <= 0:
            raise CalibrationError(f"{where}: focal lengths must be positive, got fx={self.K[0, 0]}, fy={self.K[1, 1]}")
        if self.image_size[0] <= 0 or self.image_size[1] <= 0:
            raise CalibrationError(f"{where}: image size must be positive, got {self.image_size}")


@dataclass(frozen=True, eq=False)
class Rig:
    """An ordered set of cameras sharing one world frame (metres; any orientation: where the floor lies and which
    way is up come from the ground stage, not from z)."""

    cameras: tuple[Camera, ...]
    _index: dict[str, int] = field(init=False, repr=False)

    def __post_init__(self) -> None:
        cams = tuple(self.cameras)
        object.__setattr__(self, "cameras", cams)
        index: dict[str, int] = {}
        for i, cam in enumerate(cams):
            if cam.name in index:
                raise CalibrationError(f"camera name {cam.name!r} appears twice in the rig")
            index[cam.name] = i
        object.__setattr__(self, "_index", index)

    def __len__(self) -> int:
        return len(self.cameras)

    def __iter__(self) -> Iterator[Camera]:
        return iter(self.cameras)

    def __getitem__(self, name: str) -> Camera:
        try:
            return self.cameras[self._index[name]]
        except KeyError:
            raise CalibrationError(f"no camera named {name!r} in the rig (has {', '.join(self.names)})") from None

    @property
    def names(self) -> tuple[str, ...]:
        return tuple(c.name for c in self.cameras)

    def subset(self, names: Iterable[str]) -> "Rig":
        """A rig of the named cameras, in the order given."""
        return Rig(tuple(self[n] for n in names))

    def mean_image_up(self) -> np.ndarray:
        """(3,) the mean of the cameras' image "up" directions (their -y axes) in the world, not normalised: capture
        cameras stand upright, so it points up whatever the world frame; its length (<= 1) says how well they
        agree, and it tilts off the vertical by the cameras' mean downward tilt."""
        return -np.mean([c.R[1] for c in self.cameras], axis=0)

    def projection_matrices(self) -> np.ndarray:
        """(C, 3, 4) ideal-pinhole projection matrices, in rig order."""
        return np.stack([c.P for c in self.cameras])

    def project(self, points: np.ndarray, distort: bool = True) -> np.ndarray:
        """(..., 3) world points -> (C, ..., 2) pixels in every camera."""
        return np.stack([c.project(points, distort=distort) for c in self.cameras])

    def undistort_points(self, pixels: np.ndarray) -> np.ndarray:
        """(C, ..., 2) distorted pixels per camera -> (C, ..., 2) ideal-pinhole pixels."""
        return np.stack([c.undistort_points(p) for c, p in zip(self.cameras, pixels)])

    def fundamental(self, a: str, b: str) -> np.ndarray:
        """(3, 3) fundamental matrix F with ``x_b^T F x_a = 0`` for ideal-pinhole pixels of cameras a and b."""
        ca, cb = self[a], self[b]
        R_ab = cb.R @ ca.R.T  # camera a -> camera b
        t_ab = cb.t - R_ab @ ca.t
        E = _skew(t_ab) @ R_ab
        F = np.linalg.inv(cb.K).T @ E @ np.linalg.inv(ca.K)
        return F / np.linalg.norm(F)

    def epipolar_distance(self, a: str, b: str, xa: np.ndarray, xb: np.ndarray, undistort: bool = True) -> np.ndarray:
        """Symmetric epipolar distance in pixels between points of camera a and b.

        ``xa`` (..., 2) and ``xb`` (..., 2) broadcast against each other; returns (...) px, the mean of each point's
        distance to the other's epipolar line. Distorted pixels are undistorted first unless ``undistort`` is False.
        """
        if undistort:
            xa, xb = self[a].undistort_points(xa), self[b].undistort_points(xb)
        F = self.fundamental(a, b)
        ha = np.concatenate([xa, np.ones(np.shape(xa)[:-1] + (1,))], axis=-1)
        hb = np.concatenate([xb, np.ones(np.shape(xb)[:-1] + (1,))], axis=-1)
        line_b = ha @ F.T  # lines in image b
        line_a = hb @ F  # lines in image a
        num = np.abs(np.sum(hb * line_b, axis=-1))
        da = num / np.linalg.norm(line_a[..., :2], axis=-1)
        db = num / np.linalg.norm(line_b[..., :2], axis=-1)
        return 0.5 * (da + db)

    def validate(self) -> None:
        """Raise :class:`CalibrationError` for the first implausible camera."""
        if not self.cameras:
            raise CalibrationError("the rig has no cameras")
        for cam in self.cameras:
            cam.validate()

    def allclose(self, other: "Rig", atol: float = 1e-9, rtol: float = 1e-12) -> bool:
        """True when both rigs hold the same cameras in the same order, equal within tolerance."""
        return len(self) == len(other) and all(a.allclose(b, atol, rtol) for a, b in zip(self, other))

    def to_dict(self) -> dict[str, Any]:
        return {"cameras": [c.to_dict() for c in self.cameras]}

    @classmethod
    def from_dict(cls, data: Mapping[str, Any]) -> "Rig":
        return cls(tuple(Camera.from_dict(c) for c in data["cameras"]))
