"""Long bouts in time segments (issue #19 part 3): the plan, the seamless joins of fit and physics, the fit's
independence of the segmentation beyond the seams, and the workflow's one job per segment."""

from __future__ import annotations

import json
import sys
from dataclasses import replace
from pathlib import Path

import numpy as np
import pyarrow.parquet as pq
import pytest
from scipy.spatial.transform import Rotation

from ringcap.body import load_body_model
from ringcap.errors import ConfigError, StageError
from ringcap.fit import FitSettings, load_priors
from ringcap.fit.join import join_fits, read_segment_fit, segment_metadata, shape_from_json, shape_to_json
from ringcap.fit.stage import ShapeFit, fit_poses, fit_shape
from ringcap.io.parquet import write_table
from ringcap.physics import PhysicsSettings, SmplSequence, build_bout_model
from ringcap.physics.io import read_segment_result, write_segment_result
from ringcap.physics.join import blend_qpos, forward_bodies, join_results, slerp_quaternions, slice_sequence
from ringcap.physics.mpc import PhysicsResult
from ringcap.physics.reference import person_qpos
from ringcap.segments import SegmentPlan, SegmentSettings, crossfade_weights, plan_segments
from ringcap.synth.bodies import make_boxers
from ringcap.synth.motion import generate_motion

sys.path.insert(0, str(Path(__file__).parent / "benchmarks"))
from bench_fit import synthetic_inputs  # noqa: E402


def _cores(plan: SegmentPlan) -> list[tuple[int, int]]:
    return [(s.start, s.stop) for s in plan.segments]


# --- the plan -------------------------------------------------------------------------------------------------------
def test_plan_tiles_the_bout_with_overlapping_contexts():
    plan = plan_segments(100, 90, 30.0, SegmentSettings(1.0, 0.2))  # 30-frame segments, 6 frames of overlap
    assert _cores(plan) == [(100, 130), (130, 160), (160, 190)]
    assert [(s.context_start, s.context_stop) for s in plan.segments] == [(100, 136), (124, 166), (154, 190)]
    assert plan.overlap_frames == 6 and [s.index for s in plan.segments] == [0, 1, 2]
    assert SegmentPlan.from_json(json.loads(json.dumps(plan.to_json()))) == plan


def test_a_bout_shorter_than_a_segment_is_one_segment_without_context():
    plan = plan_segments(0, 25, 30.0, SegmentSettings(1.0, 0.2))
    assert _cores(plan) == [(0, 25)] and (plan.segments[0].context_start, plan.segments[0].context_stop) == (0, 25)
    assert _cores(plan_segments(0, 1, 30.0, SegmentSettings(1.0, 0.2))) == [(0, 1)]
    assert len(plan_segments(0, 20 * 60 * 50, 50.0, SegmentSettings())) == 60  # 20 min at 50 fps, 20 s segments


def test_a_short_remainder_joins_the_last_segment_a_long_one_is_its_own():
    settings = SegmentSettings(1.0, 0.2)
    assert _cores(plan_segments(0, 60, 30.0, settings)) == [(0, 30), (30, 60)]  # exact multiple
    assert _cores(plan_segments(0, 74, 30.0, settings)) == [(0, 30), (30, 74)]  # 14 frames < half: merged
    assert _cores(plan_segments(0, 75, 30.0, settings)) == [(0, 30), (30, 60), (60, 75)]  # half: its own
    # a remainder shorter than the two overlaps its seam needs is merged even when it is half a segment
    wide = SegmentSettings(1.0, 0.4)
    assert _cores(plan_segments(0, 75, 30.0, wide)) == [(0, 30), (30, 75)]
    for n in range(1, 200):  # every frame is in one core and in at most two contexts
        plan = plan_segments(0, n, 30.0, wide)
        owned = np.concatenate([np.arange(a, b) for a, b in _cores(plan)])
        assert np.array_equal(owned, np.arange(n))
        cover = np.zeros(n, int)
        for s in plan.segments:
            cover[s.context_start:s.context_stop] += 1
        assert cover.max() <= 2


def test_bad_segment_settings_are_config_errors():
    for length, overlap in ((0.0, 0.0), (1.0, 0.5), (1.0, -0.1)):
        with pytest.raises(ConfigError, match="segments"):
            SegmentSettings(length, overlap)


def test_crossfade_weights_ramp_strictly_inside_the_overlap():
    w = crossfade_weights(6, 3)
    np.testing.assert_allclose(w, [0.25, 0.5, 0.75, 1, 1, 1])
    np.testing.assert_array_equal(crossfade_weights(4, 0), np.ones(4))


# --- the fit join ---------------------------------------------------------------------------------------------------
@pytest.fixture(scope="module")
def body():
    return load_body_model()


@pytest.fixture(scope="module")
def motion(body):
    shapes, _ = make_boxers(body, 2, np.random.default_rng(5))
    return generate_motion(shapes, 1.5, 30.0, 5)


def _params(motion):
    stack = lambda name: np.stack([getattr(b, name) for b in motion.boxers])  # noqa: E731  (P, T, ...)
    return (np.stack([b.shape.betas for b in motion.boxers]), stack("global_orient"), stack("body_pose"),
            stack("transl"))


def test_a_trajectory_cut_into_segments_and_joined_is_itself(body, motion, tmp_path):
    from ringcap.fit.model import reduced_body
    from ringcap.fit.optimise import WindowParams
    from ringcap.fit.stage import fit_from_params

    betas, go, bp, tr = _params(motion)
    n_t = go.shape[1]
    settings = FitSettings()
    fit_body = reduced_body(body, settings.smooth_vertices)
    present = np.ones((2, n_t), bool)
    present[1, :5] = False  # a person who arrives late
    whole = fit_from_params(fit_body, np.arange(n_t), np.array([3, 7]), WindowParams(betas, go, bp, tr), present,
                            settings.chunk_frames, {})
    plan = plan_segments(0, n_t, 30.0, SegmentSettings(0.5, 0.1))
    assert len(plan) == 3
    shape = shape_from_json(shape_to_json(ShapeFit(whole.person_id, betas, {"all": np.ones((2, 3))})))
    pieces = []
    for seg in plan.segments:  # through the segment file, as the workflow passes them
        sl = slice(seg.context_start, seg.context_stop)
        piece = replace(whole, frame=whole.frame[sl], global_orient=whole.global_orient[sl],
                        body_pose=whole.body_pose[sl], transl=whole.transl[sl], joints_smpl24=whole.joints_smpl24[sl],
                        joints_coco17=whole.joints_coco17[sl], loss_terms={"pose": {"all": np.full((2, 3), 2.0)}})
        path = tmp_path / f"{seg.index}.parquet"
        write_table(piece.to_table(), path, kind="smpl_fit", extra=segment_metadata(piece))
        pieces.append(read_segment_fit(path))
    joined = join_fits(pieces, plan, shape, body, settings)
    assert np.array_equal(joined.present, whole.present) and np.array_equal(joined.person_id, whole.person_id)
    np.testing.assert_allclose(joined.joints_smpl24[joined.present], whole.joints_smpl24[whole.present], atol=2e-6)
    np.testing.assert_allclose(joined.transl[joined.present], whole.transl[whole.present], atol=1e-9)
    same = Rotation.from_rotvec(joined.global_orient[joined.present]).inv() * Rotation.from_rotvec(
        whole.global_orient[whole.present])
    assert same.magnitude().max() < 1e-6
    np.testing.assert_allclose(joined.loss_terms["pose"]["all"], 2.0)  # frame-weighted mean of the segments'
    with pytest.raises(StageError, match="segment fits for a plan"):
        join_fits(pieces[:2], plan, shape, body, settings)
    with pytest.raises(StageError, match="other betas"):
        join_fits(pieces, plan, replace(shape, betas=shape.betas + 0.1), body, settings)


# --- the fit does not depend on the segmentation beyond the seams ----------------------------------------------------
def _seam_frames(frames: np.ndarray, *plans: SegmentPlan) -> np.ndarray:
    """(T,) bool: the frames two segments of any of the plans share."""
    out = np.zeros(len(frames), bool)
    for plan in plans:
        for a, b in zip(plan.segments[:-1], plan.segments[1:]):
            out |= (frames >= b.context_start) & (frames < a.context_stop)
    return out


def test_two_segment_lengths_give_the_same_fit_outside_the_seams(body, capsys):
    """The issue's must-show: a 3 s two-boxer bout fitted in 1.0 s and in 1.5 s segments (0.3 s overlap; windows of
    the fit's own 30 frames, as a 20 s segment holds several of its default windows) agrees within 2 mm outside the
    seams and within 5 mm at them (per frame, the mean SMPL-24 joint distance between the two fits)."""
    _, joints, kp, assoc, rig, _ = synthetic_inputs(3.0, 3, 0.02, 3.0, seed=3)
    priors, settings = load_priors(), FitSettings(chunk_frames=30, overlap_frames=6)
    shape = fit_shape(joints, kp, assoc, rig, body, priors, settings, 30.0)
    fits, plans = [], []
    for length in (1.0, 1.5):
        plan = plan_segments(int(joints.frame[0]), len(joints.frame), 30.0, SegmentSettings(length, 0.3))
        pieces = [fit_poses(joints, kp, assoc, rig, body, priors, settings, 30.0, shape,
                            (s.context_start, s.context_stop)) for s in plan.segments]
        fits.append(join_fits(pieces, plan, shape, body, settings))
        plans.append(plan)
    assert [len(p) for p in plans] == [3, 2]
    gap_mm = np.linalg.norm(fits[0].joints_smpl24 - fits[1].joints_smpl24, axis=-1).mean(axis=(1, 2)) * 1000.0
    seam = _seam_frames(joints.frame, *plans)
    with capsys.disabled():
        print(f"\nsegment lengths 1.0 s vs 1.5 s: {gap_mm[~seam].max():.2f} mm outside the seams (max over frames), "
              f"{gap_mm[seam].max():.2f} mm at them")
    assert gap_mm[~seam].max() < 2.0 and gap_mm[seam].max() < 5.0


# --- the physics join -----------------------------------------------------------------------------------------------
def test_slerp_stays_on_the_unit_sphere_and_takes_the_short_way():
    rng = np.random.default_rng(0)
    a, b = Rotation.random(50, random_state=1), Rotation.random(50, random_state=2)
    qa, qb = a.as_quat(scalar_first=True), -b.as_quat(scalar_first=True)  # b's sign flipped: the same rotations
    w = rng.uniform(0, 1, 50)
    out = slerp_quaternions(qa, qb, w)
    np.testing.assert_allclose(np.linalg.norm(out, axis=-1), 1.0, atol=1e-12)
    expect = [(ai * Rotation.from_rotvec((ai.inv() * bi).as_rotvec() * wi)) for ai, bi, wi in zip(a, b, w)]
    got = Rotation.from_quat(out, scalar_first=True)
    assert max((g.inv() * e).magnitude() for g, e in zip(got, expect)) < 1e-9
    np.testing.assert_allclose(slerp_quaternions(qa, qa, w), qa, atol=1e-12)


def _result_from_qpos(model, qpos: np.ndarray, frames: np.ndarray) -> PhysicsResult:
    K, T = qpos.shape[:2]
    joints, caps = forward_bodies(model, qpos)
    z = np.zeros((K, T))
    return PhysicsResult(frames, np.arange(K), 30.0, qpos, np.zeros((K, T, 69)), np.zeros((K, T, 69)), joints, caps,
                         np.full((K, 24), 0.05), z, z.copy(), np.full(K, 700.0), z.copy(), z.copy(),
                         np.zeros((K, T), np.int64), np.zeros((K, T), bool), {"derivatives_s": 1.0},
                         joints.copy(), present=np.ones((K, T), bool))


def test_physics_segments_joined_reproduce_the_motion_and_blend_the_overlap(body, motion, tmp_path):
    betas, go, bp, tr = _params(motion)
    n_t = go.shape[1]
    fit = SmplSequence(np.arange(n_t), np.arange(2), betas, go, bp, tr)
    model = build_bout_model(body, fit, PhysicsSettings())
    qpos = np.stack([person_qpos(fit, k, p) for k, p in enumerate(model.persons)])
    plan = plan_segments(0, n_t, 30.0, SegmentSettings(0.5, 0.1))
    pieces = []
    for seg in plan.segments:
        part = slice_sequence(fit, seg)
        assert np.array_equal(part.frames, np.arange(seg.context_start, seg.context_stop))
        piece = _result_from_qpos(model, qpos[:, seg.context_start:seg.context_stop], part.frames)
        piece.world_to_floor = np.eye(4)
        path = tmp_path / f"{seg.index}.npz"
        write_segment_result(path, piece)
        pieces.append(read_segment_result(path))
    joined = join_results(pieces, plan, model, fit, np.eye(4))
    np.testing.assert_allclose(joined.qpos, qpos, atol=1e-12)
    np.testing.assert_allclose(joined.joints, forward_bodies(model, qpos)[0], atol=1e-12)
    assert joined.timings_s["derivatives_s"] == 3.0 and joined.plausibility is not None
    # a second segment displaced by 10 mm along x: the seam ramps from the first to the second, unit quaternions
    shifted = [read_segment_result(tmp_path / f"{s.index}.npz") for s in plan.segments]
    shifted[1].qpos[..., 0] += 0.01
    shifted[1].qpos[..., 3:7] = -shifted[1].qpos[..., 3:7]  # the same rotations in the other hemisphere
    blended = join_results(shifted, plan, model, fit, np.eye(4))
    seg0, seg1 = plan.segments[:2]
    shared = np.arange(seg1.context_start, seg0.context_stop)
    ramp = crossfade_weights(len(shared), len(shared))
    np.testing.assert_allclose(blended.qpos[0, shared, 0] - qpos[0, shared, 0], 0.01 * ramp, atol=1e-12)
    alone = slice(seg0.context_stop, plan.segments[2].context_start)  # the second segment's frames alone
    np.testing.assert_allclose(blended.qpos[0, alone, 0] - qpos[0, alone, 0], 0.01, atol=1e-12)
    np.testing.assert_allclose(np.linalg.norm(blended.qpos[..., 3:7], axis=-1), 1.0, atol=1e-12)
    same = np.abs((blended.qpos[..., 3:7] * qpos[..., 3:7]).sum(-1))
    np.testing.assert_allclose(same, 1.0, atol=1e-9)
    with pytest.raises(StageError, match="covers frames"):
        join_results(pieces[::-1], plan, model, fit, np.eye(4))


def test_blend_qpos_is_linear_in_position_and_hinges():
    old, new = np.zeros((3, 70)), np.zeros((3, 70))
    old[:, 3] = new[:, 3] = 1.0
    new[:, :3], new[:, 7:] = 1.0, 2.0
    out = blend_qpos(old, new, np.array([0.0, 0.5, 1.0]))
    np.testing.assert_allclose(out[:, 0], [0.0, 0.5, 1.0])
    np.testing.assert_allclose(out[:, 10], [0.0, 1.0, 2.0])


# --- the workflow: one fit and one physics job per segment ----------------------------------------------------------
@pytest.mark.slow
def test_a_bout_of_three_segments_runs_three_segment_jobs_per_stage(tmp_path, tiny_synthetic_bout, snakemake_run):
    from support import synthetic_bout_row, write_config, write_sheet

    write_sheet(tmp_path / "bouts.tsv", [synthetic_bout_row(tiny_synthetic_bout, "b1")])
    write_config(tmp_path / "config.yaml", Path("bouts.tsv"), physics_camsets=["all"],
                 segments={"length_s": 0.5, "overlap_s": 0.1})  # the 1.5 s bout: three segments
    snakemake_run(tmp_path)
    plan = SegmentPlan.from_json(json.loads((tmp_path / "results/segments/b1/all/plan.json").read_text()))
    assert len(plan) == 3
    for rule in ("fit_segment", "physics_segment"):
        assert sorted(p.name for p in (tmp_path / "benchmarks" / rule / "b1" / "all").glob("*.tsv")) == [
            "0.tsv", "1.tsv", "2.tsv"]
    fit = pq.read_table(tmp_path / "results/fit/b1/all.parquet")
    physics = pq.read_table(tmp_path / "results/physics/b1/all.parquet")
    frames = np.arange(plan.first_frame, plan.first_frame + plan.n_frames)
    for table in (fit, physics):
        assert np.array_equal(np.unique(table["frame"].to_numpy()), frames)
    metrics = json.loads((tmp_path / "results/physics/b1/all.metrics.json").read_text())
    assert metrics["segments"]["count"] == 3 and metrics["falls"] == 0
    qa = json.loads((tmp_path / "results/qa/b1/all/metrics.json").read_text())
    assert qa["stages"]["physics"]["mpjpe_ref_mm"] == pytest.approx(metrics["mpjpe_ref_mm"])


def test_a_segment_may_miss_a_person_throughout(body, motion):
    """A person who is away for a whole segment waits parked there; for a whole bout that is still an error."""
    from ringcap.physics import TrackingSettings, track_bout

    betas, go, bp, tr = _params(motion)
    present = np.ones((2, 4), bool)
    present[1] = False
    seq = SmplSequence(np.arange(4), np.arange(2), betas, go[:, :4], bp[:, :4], tr[:, :4], present)
    settings = PhysicsSettings(tracking=TrackingSettings(horizon_s=0.05, first_iterations=1, threads=1))
    model = build_bout_model(body, seq, settings)
    result = track_bout(model, seq, 30.0, settings, bout="t", segment=True)
    assert np.isfinite(result.joints).all() and not result.lost.any()
    assert np.array_equal(result.present, present)
    with pytest.raises(StageError, match="present in no frame"):
        track_bout(model, seq, 30.0, settings, bout="t")
    with pytest.raises(StageError, match="nobody is present"):
        track_bout(model, replace(seq, present_mask=np.zeros((2, 4), bool)), 30.0, settings, bout="t", segment=True)
