"""Settings of the SMPL fitting stage: loss weights, the staged LBFGS schedule (as data), windows and model paths.

Parsed from the config's ``fit`` section with :func:`ringcap.settings.parse_settings`; the ``stages`` list of
mappings becomes a tuple of :class:`FitStage` in :meth:`FitSettings.__post_init__`.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace
from typing import Any, Mapping

from ringcap.errors import ConfigError
from ringcap.settings import parse_settings

PARAMETER_GROUPS = ("global", "body_pose", "betas")  # global = global_orient + transl


@dataclass(frozen=True)
class LossWeights:
    """w1..w6 of the poster's objective (w3 split into pose and shape).

    data_2d: w1, per px^2 of Geman-McClure-robustified reprojection error, summed over views and joints.
    data_3d: w2, per m^2 of squared 3D joint distance, summed over joints.
    reg_pose: w3 on ||theta_body||^2, per rad^2.
    reg_shape: w3 on ||beta||^2 (beta in the model's unit-variance units).
    smooth: w4 on ||theta^t - theta^(t-1)||^2 (rad^2) + ||M^t - M^(t-1)||^2 (m^2, summed over the vertices).
    accel: on ||M^(t+1) - 2 M^t + M^(t-1)||^2 (m^2, summed over the vertices; :func:`~ringcap.fit.losses.loss_accel`),
        scaled by each stage's smooth_scale; 0 = off.
    gmm: w5 on the GMM negative log-likelihood of the body pose (nats).
    vposer: w6 on ||z(theta)||^2 of the VPoser latent.
    """

    data_2d: float = 0.05
    data_3d: float = 1000.0
    reg_pose: float = 0.001
    reg_shape: float = 0.01
    smooth: float = 1.0
    accel: float = 0.0
    gmm: float = 0.005
    vposer: float = 0.005

    def __post_init__(self) -> None:
        for name, value in vars(self).items():
            if not value >= 0:
                raise ConfigError(f"fit.weights.{name} must be >= 0, got {value}")


@dataclass(frozen=True)
class FitStage:
    """One LBFGS stage: the parameter groups it frees (of ``PARAMETER_GROUPS``), its iterations and weight scales.

    prior_scale multiplies reg_pose, reg_shape, gmm and vposer; smooth_scale the smoothness weights (smooth and
    accel); data_2d_scale the 2D weight. Frozen groups keep their current values.
    """

    name: str
    free: tuple[str, ...]
    iterations: int
    prior_scale: float = 1.0
    smooth_scale: float = 1.0
    data_2d_scale: float = 1.0

    def __post_init__(self) -> None:
        object.__setattr__(self, "free", tuple(self.free))
        unknown = sorted(set(self.free) - set(PARAMETER_GROUPS))
        if unknown or not self.free:
            raise ConfigError(f"fit stage {self.name!r}: free must name some of {PARAMETER_GROUPS}, got {self.free}")
        if self.iterations < 1:
            raise ConfigError(f"fit stage {self.name!r}: iterations must be >= 1, got {self.iterations}")
        for name in ("prior_scale", "smooth_scale", "data_2d_scale"):
            if not getattr(self, name) >= 0:
                raise ConfigError(f"fit stage {self.name!r}: {name} must be >= 0, got {getattr(self, name)}")


DEFAULT_STAGES: tuple[FitStage, ...] = (
    # Iterations: on a 20 s two-boxer bout (tests/benchmarks/bench_fit.py inputs, 256 smooth vertices), (20, 50, 50)
    # gave 14.6 mm at 36 person-frames per CPU second, these 15.7 mm at 71 (at 128 smooth vertices: 15.6 mm at 116),
    # (10, 15, 15) 18.3 mm at 101.
    FitStage("orient_transl", ("global",), 10, prior_scale=1.0, smooth_scale=1.0, data_2d_scale=0.0),
    FitStage("body_pose", ("global", "body_pose"), 25, prior_scale=4.0),
    FitStage("all", ("global", "body_pose", "betas"), 25, prior_scale=1.0),
)


@dataclass(frozen=True)
class FitSettings:
    """Knobs of :func:`ringcap.fit.fit_bout`.

    body_model_path: None for the shipped ringcap model, else an official SMPL file or directory.
    keypoint_regressor_path: None for the body model's own COCO17 regressor, else a ``.npy`` / ``.npz`` table of
        the 2D detector's keypoints as vertex combinations, (17, V) in COCO17 order or (25, V) in OpenPose BODY_25
        order (:func:`ringcap.body.keypoint_tables.load_keypoint_regressor`); every stage that loads the body
        model uses it.
    gender: ``neutral``, ``male`` or ``female`` (official SMPL files only).
    gmm_path / vposer_path: None for the priors shipped in ``ringcap/fit/assets`` (those of
        ``ringcap.fit.priors.DEFAULT_REPERTOIRE``: trained on the synthetic boxing repertoire, or on boxing and
        general motion, ``ringcap_*_mixed``), else SMPLify's ``gmm_08.pkl`` / a VPoser v2 checkpoint (``.ckpt`` or
        state-dict ``.pt``), or a shipped file by path (e.g. ``ringcap_gmm_mixed.npz``).
    num_betas: shape coefficients fitted (the first of the model's).
    weights: w1..w6 (:class:`LossWeights`).
    stages: the LBFGS schedule, run in order, each a :class:`FitStage` (as mappings in the config).
    gm_sigma_px: Geman-McClure scale sigma of the 2D term, px (reference px, see reference_px_per_m).
    gmm_saturation_nats / vposer_saturation: None (the default) = the priors as the poster has them; a number c =
        each frame's GMM negative log-likelihood above the mixture's floor (nats) / VPoser ||z||^2 passes through
        c x / (c + x) (:func:`ringcap.fit.losses.saturate`): the prior shapes the poses it knows and stops pulling
        a pose far outside them, which the evidence then decides.
    reference_px_per_m: the 2D term's weight and sigma are per px of a view that images 1 m at the person as
        this many px (the synthetic 640x480 ring rig's scale); each view's residuals are rescaled from its own
        f / depth, so that the 2D-3D balance does not depend on image resolution or distance. None: raw px.
    min_confidence_2d: 2D keypoints below this confidence are ignored.
    confidence_triangulated / confidence_spline / confidence_ekf: c_i of a 3D joint by its triangulation source.
    views_full_confidence: a joint triangulated from n views gets confidence_triangulated * min(1, (n - 1) /
        (views_full_confidence - 1)): a two-view point has no redundancy (its 2D term holds all its evidence) and
        a weak depth, so its 2D evidence decides more; 1 or 2 = all views alike (the default: on the Pose2Sim bout
        3 moved the four-view man 1.5 mm further from his triangulation and did not help the two-view bystander).
    chunk_frames / overlap_frames: long bouts are fitted in windows of this many frames, consecutive windows
        sharing ``overlap_frames`` (cross-faded), frames.
    shape_frames: frames (spread over the bout) on which beta is fitted first; beta is then held for the windows.
    smooth_vertices: mesh vertices (evenly spaced indices) whose displacement enters L_smooth, the sum scaled by
        V / smooth_vertices to stand for all V; 0 = all vertices.
    smooth_reference_fps: the frame rate at which ``weights.smooth`` applies as given, Hz; at f Hz it is scaled
        by (f / smooth_reference_fps)^2 so that the same velocity costs the same (differences are per frame), and
        ``weights.accel`` by (f / smooth_reference_fps)^4 so that the same acceleration costs the same.
    lbfgs_history: LBFGS memory (history_size).
    precondition: optimise each parameter in units that move the keypoints about equally
        (:func:`ringcap.fit.model.parameter_scales`); LBFGS then converges in far fewer iterations.
    double_precision: optimise in float64 (else float32).
    """

    body_model_path: str | None = None
    keypoint_regressor_path: str | None = None
    gender: str = "neutral"
    gmm_path: str | None = None
    vposer_path: str | None = None
    num_betas: int = 10
    weights: LossWeights = field(default_factory=LossWeights)
    stages: tuple[FitStage, ...] = DEFAULT_STAGES
    gm_sigma_px: float = 20.0
    gmm_saturation_nats: float | None = None
    vposer_saturation: float | None = None
    reference_px_per_m: float | None = 85.0
    min_confidence_2d: float = 0.2
    confidence_triangulated: float = 1.0
    views_full_confidence: int = 1
    confidence_spline: float = 0.5
    confidence_ekf: float = 0.3
    chunk_frames: int = 300
    overlap_frames: int = 30
    shape_frames: int = 48
    # 128 vs 256: the same accuracy, 1.5x the speed (the skinning of the kept vertices dominates the cost).
    smooth_vertices: int = 128
    smooth_reference_fps: float = 30.0
    lbfgs_history: int = 20
    precondition: bool = True
    double_precision: bool = False

    def __post_init__(self) -> None:
        stages = tuple(s if isinstance(s, FitStage) else _stage_from_mapping(s, i) for i, s in enumerate(self.stages))
        if not stages:
            raise ConfigError("fit.stages must hold at least one stage")
        object.__setattr__(self, "stages", stages)
        if self.num_betas < 0:
            raise ConfigError(f"fit.num_betas must be >= 0, got {self.num_betas}")
        if self.reference_px_per_m is not None and not self.reference_px_per_m > 0:
            raise ConfigError(f"fit.reference_px_per_m must be > 0 or null, got {self.reference_px_per_m}")
        for name in ("gmm_saturation_nats", "vposer_saturation"):
            value = getattr(self, name)
            if value is not None and not value > 0:
                raise ConfigError(f"fit.{name} must be > 0 or null, got {value}")
        if not self.gm_sigma_px > 0:
            raise ConfigError(f"fit.gm_sigma_px must be > 0, got {self.gm_sigma_px}")
        for name in ("min_confidence_2d", "confidence_triangulated", "confidence_spline", "confidence_ekf"):
            if not 0.0 <= getattr(self, name) <= 1.0:
                raise ConfigError(f"fit.{name} must lie in [0, 1], got {getattr(self, name)}")
        if self.chunk_frames < 2 or not 0 <= self.overlap_frames < self.chunk_frames:
            raise ConfigError(f"fit.chunk_frames must be >= 2 and 0 <= overlap_frames < chunk_frames, got "
                              f"{self.chunk_frames}, {self.overlap_frames}")
        if self.views_full_confidence < 1:
            raise ConfigError(f"fit.views_full_confidence must be >= 1, got {self.views_full_confidence}")
        if self.shape_frames < 1 or self.smooth_vertices < 0 or self.lbfgs_history < 1:
            raise ConfigError("fit.shape_frames and fit.lbfgs_history must be >= 1, fit.smooth_vertices >= 0")
        if not self.smooth_reference_fps > 0:
            raise ConfigError(f"fit.smooth_reference_fps must be > 0, got {self.smooth_reference_fps}")

    def at_frame_rate(self, scale: float) -> "FitSettings":
        """These settings with the smoothness weight multiplied by ``scale`` = (fps / reference)^2 and the
        acceleration weight by scale^2 (a per-frame second difference shrinks as 1 / fps^2)."""
        return replace(self, weights=replace(self.weights, smooth=self.weights.smooth * scale,
                                             accel=self.weights.accel * scale * scale))


def _stage_from_mapping(value: Any, index: int) -> FitStage:
    if not isinstance(value, Mapping):
        raise ConfigError(f"config section 'fit.stages[{index}]': expected a mapping, got {value!r}")
    return parse_settings(FitStage, value, f"fit.stages[{index}]")
