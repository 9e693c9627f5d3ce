"""Settings of the physics stage: the humanoid generator and the multi-person iLQR tracker (frozen dataclasses).

Defaults here are the single source; the config schema's ``physics`` section repeats them with units.
"""

from __future__ import annotations

from dataclasses import dataclass, field

from ringcap.errors import ConfigError


@dataclass(frozen=True)
class HumanoidSettings:
    """How each person's MuJoCo humanoid is generated from the body mesh."""

    density_kg_m3: float = 1000.0
    radius_percentile: float = 80.0  # of the vertices' distances from a segment's axis: the capsule radius
    armature_kg_m2: float = 0.02
    joint_damping_nm_s: float = 2.0
    kp_legs_nm_rad: float = 1500.0
    kp_spine_nm_rad: float = 1500.0
    kp_neck_nm_rad: float = 150.0
    kp_arms_nm_rad: float = 250.0
    kp_ankles_nm_rad: float = 600.0
    kp_wrists_nm_rad: float = 40.0
    damping_ratio: float = 1.0
    friction: float = 1.0
    residual_force_max_frac: float = 0.3  # bound of each root residual force component, fraction of body weight
    residual_torque_max_nm: float = 250.0
    # 300 Hz with the stiffest stable contact (2 steps): landings no longer sink the feet (floor penetration 0 on
    # the demo bouts and an 8 s bout, from up to 9 mm at 150 Hz), better tracking, at ~0.7x the speed.
    timestep_s: float = 1.0 / 300.0
    contact_timeconst_s: float = 2.0 / 300.0  # >= 2 steps; stiffer lets feet sink less on impact
    contact_dmax: float = 0.99  # contact impedance at depth (MuJoCo solimp[1]); closer to 1 is harder

    def validate(self) -> None:
        if not 0 < self.radius_percentile <= 100:
            raise ConfigError(f"physics.humanoid.radius_percentile must be in (0, 100], got {self.radius_percentile}")
        if self.density_kg_m3 <= 0 or self.timestep_s <= 0:
            raise ConfigError("physics.humanoid: density_kg_m3 and timestep_s must be positive")
        if not 0.0 < self.contact_dmax < 1.0:
            raise ConfigError(f"physics.humanoid.contact_dmax must be in (0, 1), got {self.contact_dmax}")
        if self.contact_timeconst_s < 2 * self.timestep_s:
            raise ConfigError(f"physics.humanoid.contact_timeconst_s {self.contact_timeconst_s} must be >= 2 "
                              f"timesteps ({2 * self.timestep_s:.4f} s) for a stable contact")


@dataclass(frozen=True)
class TrackingSettings:
    """The receding-horizon iLQR tracker: cost weights, horizon, derivative skipping, iterations."""

    flat_toes: bool = True  # reference toe hinges set to zero (COCO-17 does not observe the toes)
    level_feet: bool = True  # reference soles turned level near the floor (the fit does not observe foot pitch)
    bend_legs: bool = True  # a foot below the floor raised by bending its leg; the body lifted only for both feet
    reference_smoothing_frames: float = 1.0  # Gaussian sigma of the low-pass on the fit's qpos over time, frames
    # 0.2 s and derivatives on the mocap frames (10 steps at 30 fps and 300 Hz) without the windows' ends: against
    # 0.25 s / 8 / ends, 1.4-1.6x less CPU at the same error on bench_physics (seeds 0-2, perturbed and fitted input)
    horizon_s: float = 0.2
    derivative_skip: int = 10  # transition derivatives every this many knots, linearly interpolated between
    # derivatives on the simulation steps that are multiples of derivative_skip, reused by later iterations and
    # re-plans while the state there moved at most derivative_reuse_tolerance (m or rad) with the same contacts
    derivative_reuse: bool = True
    derivative_reuse_tolerance: float = 0.05
    # with derivative_reuse, also take Jacobians at each window's first and last knot (never reused: the window's
    # start is rarely on the grid); False holds the nearest grid knot's Jacobians there instead
    derivative_window_ends: bool = False
    # B (the controls' Jacobian) in closed form from the constraint solver's Hessian (physics/jacobians.py), A alone
    # by finite differences; False, or a model it does not cover, takes both by finite differences
    analytic_control_jacobian: bool = True
    backward_float32: bool = False  # the Riccati backward pass in float32 (gains handed back in float64)
    iterations: int = 1  # iLQR iterations per mocap frame (warm-started)
    first_iterations: int = 3  # iterations at the first frame (cold start)
    replan_every: int = 2  # iLQR iterations every this many mocap frames; between, the shifted plan with feedback
    threads: int = 2  # persons optimised in parallel (block updates), at most this many at once
    # "processes": forked workers, each owning its persons (mpc._PersonProcesses; no interpreter lock between them,
    # the same motion); "threads": Python threads in this process (where fork is unavailable, always)
    parallel: str = "processes"
    w_position: float = 100.0  # joint positions relative to the root joint, per m^2
    world_offsets: bool = True  # those offsets in world axes (a tilted trunk costs) instead of the root's frame
    w_root_position: float = 2000.0  # root position, per m^2
    w_root_orientation: float = 30.0  # root orientation, per rad^2
    w_velocity: float = 0.01  # joint velocities, per (rad/s)^2 or (m/s)^2
    w_control: float = 4.0  # L_reg ||u - u_ref||^2, u_ref = q_ref + (kv + damping) / kp qdot_ref; per rad^2
    w_residual: float = 0.5  # ||root residual||^2, per (fraction of its bound)^2
    w_collision: float = 3.0e4  # (max(0, eps - dist))^2 between geoms of different persons, per m^2
    collision_margin_m: float = 0.01  # eps of the collision term
    w_floor: float = 3.0e4  # (max(0, -dist))^2 of own geoms penetrating the floor, per m^2
    control_deviation_max_rad: float = 0.5  # servo targets stay within this of the reference angles
    regularization: float = 1e-4  # Levenberg-Marquardt term added to Quu
    lost_position_error_m: float = 0.35  # mean joint error to the reference beyond which tracking is lost
    fall_height_frac: float = 0.6  # root below this fraction of its reference height is a fall

    def validate(self) -> None:
        if self.horizon_s <= 0 or self.derivative_skip < 1 or self.iterations < 1 or self.first_iterations < 1:
            raise ConfigError("physics.tracking: horizon_s > 0, derivative_skip, iterations, first_iterations >= 1")
        if self.replan_every < 1:
            raise ConfigError(f"physics.tracking.replan_every must be >= 1, got {self.replan_every}")
        if self.reference_smoothing_frames < 0:
            raise ConfigError(f"physics.tracking.reference_smoothing_frames must be >= 0, got "
                              f"{self.reference_smoothing_frames}")
        if self.derivative_reuse_tolerance < 0:
            raise ConfigError(f"physics.tracking.derivative_reuse_tolerance must be >= 0, got "
                              f"{self.derivative_reuse_tolerance}")
        if self.threads < 1:
            raise ConfigError(f"physics.tracking.threads must be >= 1, got {self.threads}")
        if self.parallel not in ("processes", "threads"):
            raise ConfigError(f"physics.tracking.parallel must be 'processes' or 'threads', got {self.parallel!r}")


@dataclass(frozen=True)
class PhysicsSettings:
    """The physics stage: humanoid generator and tracker."""

    humanoid: HumanoidSettings = field(default_factory=HumanoidSettings)
    tracking: TrackingSettings = field(default_factory=TrackingSettings)
    floor_z_m: float | None = None  # set: the floor is z = floor_z_m of the world, not the ground stage's plane

    def __post_init__(self) -> None:
        self.humanoid.validate()
        self.tracking.validate()
