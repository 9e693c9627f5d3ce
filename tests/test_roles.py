"""Roles in the ring (#20): the boxers, the referee and the people outside the ropes, told apart by how they move
(ringcap.triangulate.roles), carried in the joints3d table, scored per role against the truth and judged in QA."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from ringcap.body import forward_numpy, load_body_model
from ringcap.qa.check_settings import CheckSettings
from ringcap.qa.checks import run_checks
from ringcap.qa.evidence_types import BoutEvidence, PersonSeries
from ringcap.synth.bodies import make_boxers, make_people
from ringcap.synth.crowd import outside_motion
from ringcap.synth.motion import generate_motion
from ringcap.synth.referee import referee_motion
from ringcap.synth.scene import HALL_FLOOR_Z_M, RING_HALF_M
from ringcap.triangulate.metrics import GroundTruthJoints, triangulation_metrics
from ringcap.triangulate.roles import assign_roles, with_roles
from ringcap.triangulate.stage import Joints3D, Source
from ringcap.triangulate.table import joints3d_from_table

FPS = 30.0


# an 8 s bout whose referee steps between the boxers at the break (see test_synth_referee.CLINCH_SEEDS: seed 3,
# this test's until the boxers shifted their weight, now ends beside them)
CLINCH_SEED = 18


@pytest.fixture(scope="module")
def ring():
    """COCO17 joints (T, 6, 17, 3) m of an 8 s bout with a clinch (seed 18): boxers 0-1, referee 2, outside 3-5."""
    body = load_body_model()
    shapes, _ = make_boxers(body, 2, np.random.default_rng(CLINCH_SEED))
    motion = generate_motion(shapes, 8.0, FPS, CLINCH_SEED)
    rng = np.random.default_rng([CLINCH_SEED, 20])  # the referee of test_synth_referee's seed 18
    (ref_shape,), _ = make_people(body, ("referee",), rng)
    referee = referee_motion(ref_shape, motion.boxers, motion.clinch, FPS, rng, RING_HALF_M)
    rng = np.random.default_rng([CLINCH_SEED, 21])
    crowd_shapes, _ = make_people(body, ("other",) * 3, rng)
    crowd = outside_motion(tuple(crowd_shapes), motion.n_frames, FPS, rng, RING_HALF_M, HALL_FLOOR_Z_M)
    people = (*motion.boxers, referee, *crowd)
    coco = [forward_numpy(body, p.shape.betas, p.global_orient, p.body_pose, p.transl)[2] for p in people]
    return np.stack(coco, axis=1)


def _joints(points: np.ndarray, role: tuple[str, ...] | None = None) -> Joints3D:
    t, p = points.shape[:2]
    return Joints3D(np.arange(t), np.arange(p) * 10, ("cam01", "cam02"), points, np.ones((t, p, 17)),
                    np.ones((t, p, 17, 2), bool), np.full((t, p, 17), Source.TRIANGULATED, np.int8), role)


def test_the_boxers_are_the_pair_that_fights_whatever_the_order_and_the_world_frame(ring):
    in_ring = ring[:, :3]  # the association keeps boxers + referees
    for order in ((0, 1, 2), (2, 0, 1), (1, 2, 0)):
        got = assign_roles(in_ring[:, list(order)], n_boxers=2, n_referees=1)
        truth = {0: "boxer", 1: "boxer", 2: "referee"}
        assert got.roles == tuple(truth[o] for o in order)
    # a calibration world tilted 10 deg, turned 40 deg and with z along the floor: the same roles
    turn = Rotation.from_euler("xzx", [10.0, 40.0, 90.0], degrees=True).as_matrix()
    moved = in_ring @ turn.T + np.array([3.0, -1.3, 7.0])
    assert assign_roles(moved, 2, 1).roles == ("boxer", "boxer", "referee")
    # the boxers stay closer to each other than either to the referee, and face each other more squarely
    a = assign_roles(in_ring, 2, 1)
    assert a.pair_distance_m[0, 1] < min(a.pair_distance_m[0, 2], a.pair_distance_m[1, 2])
    assert a.pair_facing[0, 1] > max(a.pair_facing[0, 2], a.pair_facing[1, 2])


def test_people_beyond_the_sheets_count_are_other_and_few_persons_are_all_boxers(ring):
    got = assign_roles(ring, n_boxers=2, n_referees=1)
    assert got.roles[:3] == ("boxer", "boxer", "referee") and got.roles[3:] == ("other",) * 3
    assert assign_roles(ring[:, :3], 2, 0).roles == ("boxer", "boxer", "other")
    assert assign_roles(ring[:, :2], 2, 1).roles == ("boxer", "boxer")
    # one boxer with a referee: the boxer is the person seen longest
    partial = ring[:, [2, 0]].copy()
    partial[: len(partial) // 2, 0] = np.nan
    assert assign_roles(partial, 1, 1).roles == ("referee", "boxer")
    with pytest.raises(ValueError, match="points must be"):
        assign_roles(ring[:, :, :5], 2, 1)


def test_facing_tells_the_boxers_apart_when_distance_cannot():
    """Three persons on a line 1 m apart, A and B face each other, C stands behind B looking away: the pairs A-B
    and B-C are equally far apart, and only facing names A-B the boxers."""
    t = 20
    base = np.zeros((17, 3))
    base[[11, 12], 2] = 1.0   # hips
    base[[5, 6], 2] = 1.5     # shoulders
    def person(x: float, facing_plus_x: bool) -> np.ndarray:
        p = base.copy()
        # facing +x: the left shoulder/hip at +y (left of the chest), the right at -y
        side = 0.2 if facing_plus_x else -0.2
        p[[5, 11], 1], p[[6, 12], 1] = side, -side
        p[:, 0] += x
        return np.repeat(p[None], t, axis=0)
    points = np.stack([person(0.0, True), person(1.0, False), person(2.0, True)], axis=1)
    got = assign_roles(points, 2, 1)
    assert got.pair_distance_m[0, 1] == pytest.approx(got.pair_distance_m[1, 2])
    assert got.pair_facing[0, 1] == pytest.approx(1.0) and got.pair_facing[1, 2] == pytest.approx(-1.0)
    assert got.roles == ("boxer", "boxer", "referee")


def test_roles_travel_in_the_joints3d_table(ring):
    joints, _ = with_roles(_joints(ring[:12, :3]), 2, 1)
    table = joints.to_table()
    assert set(zip(table.column("person_id").to_pylist(), table.column("role").to_pylist())) == {
        (0, "boxer"), (10, "boxer"), (20, "referee")}
    back = joints3d_from_table(table, joints.table_metadata())
    assert back.role == ("boxer", "boxer", "referee")
    plain = _joints(ring[:12, :3]).to_table()
    assert "role" not in plain.column_names and joints3d_from_table(plain, {}).role is None


def test_metrics_score_each_role_and_count_people_outside_the_ropes(ring):
    roles = np.array(["boxer", "boxer", "referee", "other", "other", "other"], dtype=object)
    truth = GroundTruthJoints(np.arange(len(ring)), np.arange(6), ring, roles)
    noisy = ring + np.random.default_rng(0).normal(0.0, 0.01, ring.shape)
    # the referee and the boxers reconstructed, the boxers' ids in another order
    good, _ = with_roles(_joints(noisy[:, [1, 2, 0]]), 2, 1)
    m = triangulation_metrics(good, truth)
    assert m["extra_persons"] == 1  # the referee, beside the boxers the main figures score
    assert m["id_accuracy"] == 1.0 and m["mpjpe_mm"] < 25.0
    assert m["per_role"]["referee"]["id_accuracy"] == 1.0 and m["per_role"]["referee"]["mpjpe_mm"] < 25.0
    assert m["per_role"]["role_accuracy"] == 1.0 and m["per_role"]["outside_persons"] == 0
    # a person outside the ropes reconstructed in the referee's place
    bad, _ = with_roles(_joints(noisy[:, [0, 1, 4]]), 2, 1)
    m = triangulation_metrics(bad, truth)
    assert m["per_role"]["outside_persons"] == 1 and m["per_role"]["role_accuracy"] == pytest.approx(2 / 3)
    assert m["per_role"]["referee"]["id_accuracy"] == 0.0


def _roles_json(boxer_gap_m: float, referee_gap_m: float) -> dict:
    def other(d: float) -> dict:
        return {"distance_m": d, "facing": 0.0}
    return {"0": {"role": "boxer", "frames": 90, "others": {"1": other(boxer_gap_m), "2": other(referee_gap_m)}},
            "1": {"role": "boxer", "frames": 90, "others": {"0": other(boxer_gap_m), "2": other(2.5)}},
            "2": {"role": "referee", "frames": 90, "others": {"0": other(referee_gap_m), "1": other(2.5)}}}


def test_qa_warns_when_the_roles_are_ambiguous_and_counts_the_referee_as_expected():
    evidence = BoutEvidence(np.arange(10), 30.0, 2, n_referees=1)
    clear = run_checks(evidence, {"triangulate": {"roles": _roles_json(1.1, 2.0)}}, CheckSettings())
    assert not [f for f in clear if f.check == "role_margin_m"]
    close = run_checks(evidence, {"triangulate": {"roles": _roles_json(1.1, 1.2)}}, CheckSettings())
    (finding,) = [f for f in close if f.check == "role_margin_m"]
    assert finding.severity == "warn" and finding.subject == "person #2" and "boxer #0" in finding.message
    assert finding.value == pytest.approx(0.1)
    # three persons for two boxers and a referee is the count expected; without the referee, one too many
    three = {k: PersonSeries() for k in (0, 1, 2)}
    counted = [f.check for f in run_checks(BoutEvidence(np.arange(10), 30.0, 2, persons=three, n_referees=1), {})]
    assert "extra_persons" not in counted and "missing_persons" not in counted
    (extra,) = [f for f in run_checks(BoutEvidence(np.arange(10), 30.0, 2, persons=three), {})
                if f.check == "extra_persons"]
    assert extra.value == 1 and "3 persons triangulated for 2 boxers" in extra.message
    (missing,) = [f for f in run_checks(BoutEvidence(np.arange(10), 30.0, 3, persons=three, n_referees=1), {})
                  if f.check == "missing_persons"]
    assert "only 3 of 3 boxers and 1 referee(s)" in missing.message


@pytest.fixture(scope="module")
def refereed_bout(tmp_path_factory):
    """A rendered 1.5 s bout (seed 3, 4 cameras, 160x120) with a referee and two people outside the ropes."""
    from ringcap.synth.bout import SynthSettings, synthesize_bout

    settings = SynthSettings("refereed", seed=3, seconds=1.5, n_cameras=4, width=160, height=120, referee=True,
                             n_outside=2)
    return synthesize_bout(settings, tmp_path_factory.mktemp("refereed") / "bout").root


def _reconstruct(root, n_in_ring: int, referees: int) -> dict:
    """Ground-truth 2D of everyone in view (as a detector sees them) -> association of ``n_in_ring`` persons ->
    triangulation -> roles -> metrics against the truth of every role."""
    from ringcap.triangulate.metrics import read_ground_truth_joints

    joints, _ = _triangulate_with_roles(root, n_in_ring, referees)
    return triangulation_metrics(joints, read_ground_truth_joints(root / "ground_truth", roles=None))


def _triangulate_with_roles(root, n_persons: int | None, referees: int, ring: bool = False):
    """As :func:`_reconstruct`, to the joints with roles (with ``ring``, the referee chosen among the persons
    inside the ring first, as the workflow does) -> (joints, rig)."""
    from ringcap.triangulate.ring import RoleSettings, outside_ring, ring_centre
    from ringcap.associate.settings import AssociationSettings
    from ringcap.associate.stage import associate
    from ringcap.io.calibration import read_calibration
    from ringcap.io.ground_truth import KIND_KEYPOINTS2D, read_ground_truth
    from ringcap.io.keypoints2d import Keypoints2D
    from ringcap.source2d import noisy_keypoints_from_ground_truth
    from ringcap.triangulate.noise import NoiseSettings
    from ringcap.triangulate.stage import TriangulationSettings, triangulate_bout

    rig = read_calibration(root / "calibration.toml")
    table = read_ground_truth(root / "ground_truth" / "keypoints2d.parquet", KIND_KEYPOINTS2D, roles=None)
    keypoints = Keypoints2D.concat(noisy_keypoints_from_ground_truth(table, c, NoiseSettings(), i)
                                   for i, c in enumerate(rig.names)).sorted()
    association = associate(keypoints, rig, AssociationSettings(n_persons=n_persons))
    joints = triangulate_bout(keypoints, association, rig, TriangulationSettings(), fps_hz=FPS, bout="refereed")
    outside = outside_ring(joints, ring_centre(rig, RoleSettings()), RoleSettings()) if ring else None
    joints, _ = with_roles(joints, 2, referees, outside)
    return joints, rig


def test_a_referee_in_the_sheet_keeps_the_boxers_identities(refereed_bout):
    with_referee = _reconstruct(refereed_bout, 3, 1)
    assert with_referee["persons"] == 3
    assert with_referee["id_accuracy"] >= 0.99 and with_referee["mpjpe_mm"] < 120.0
    roles = with_referee["per_role"]
    assert roles["referee"]["id_accuracy"] >= 0.99 and roles["referee"]["coverage"] >= 0.95
    assert roles["role_accuracy"] == 1.0 and roles["outside_persons"] == 0
    # the control: a sheet that counts the boxers only hands the referee a boxer's identity
    boxers_only = _reconstruct(refereed_bout, 2, 0)
    assert boxers_only["id_accuracy"] <= 0.9 and boxers_only["per_role"]["role_accuracy"] < 1.0


def test_the_referee_between_the_boxers_at_the_break_and_an_id_handed_over_there(ring):
    from ringcap.qa.data import BoutData
    from ringcap.qa.sections import roles_section
    from ringcap.qa.settings import QASettings
    from ringcap.triangulate.roles import between_events

    in_ring = ring[:, :3]
    roles = ("boxer", "boxer", "referee")
    (event,) = between_events(in_ring, roles)
    assert event.person == 2 and event.boxers == (0, 1)
    assert 165 <= event.first <= event.last <= 190  # seed 18's clinch (frames 68-168) breaks at 168-182
    assert not event.swap_likely
    # the boxers' ids exchanged from the middle of the break on: each ends where the other was
    swapped = in_ring.copy()
    middle = (event.first + event.last) // 2
    swapped[middle:, [0, 1]] = swapped[middle:, [1, 0]]
    assert [e.swap_likely for e in between_events(swapped, roles)] == [True]
    # the QA page's Roles section lists the roles and the break
    joints, assignment = with_roles(_joints(in_ring), 2, 1)
    metrics = {"stages": {"triangulate": {"roles": assignment.to_json(joints.person_id)}}}
    section = roles_section(BoutData("b", "all", {"n_boxers": 2, "referees": 1}, joints=joints, metrics=metrics),
                            QASettings())
    assert section is not None and "referee" in section.body_html and "Between the boxers" in section.body_html
    assert ">kept<" in section.body_html
    alone = {"stages": {"triangulate": {"roles": with_roles(_joints(in_ring[:, :2]), 2, 0)[1].to_json(
        np.array([0, 10]))}}}
    assert roles_section(BoutData("b", "all", {"n_boxers": 2}, metrics=alone), QASettings()) is None


def test_track_metrics_score_each_role_and_a_referee_on_a_boxers_id(refereed_bout):
    """Tracks made from the rendered bout's true boxes of one camera: perfect, then with the referee carrying boxer
    0's id while boxer 0 is not detected (frames 10-19): exactly the referee's matched rows there are confused."""
    from ringcap.io.ground_truth import IN_RING, KIND_KEYPOINTS2D, read_ground_truth
    from ringcap.track import gt_boxes, summarize_camera_metrics, track_metrics
    from ringcap.track.table import Tracks

    truth = read_ground_truth(refereed_bout / "ground_truth" / "keypoints2d.parquet", KIND_KEYPOINTS2D,
                              roles=IN_RING)
    assert set(truth.column("person").to_pylist()) == {0, 1, 2}  # the people outside are not the tracker's
    frames, persons, boxes = gt_boxes(truth, "cam01")
    seen = np.isfinite(boxes).all(axis=1)  # boxes of persons large enough in view
    frames, persons, boxes = frames[seen], persons[seen], boxes[seen]
    assert {0, 2} <= set(persons.tolist())

    def tracks(keep: np.ndarray, ids: np.ndarray) -> Tracks:
        return Tracks("cam01", frames[keep], frames[keep], ids[keep], boxes[keep].astype(np.float32),
                      np.ones(int(keep.sum()), np.float32))

    n_frames = int(frames.max()) + 1
    clean = track_metrics(tracks(np.ones(len(frames), bool), persons + 5), truth, FPS, n_frames)
    assert set(clean["per_role"]) == {"boxer", "referee"} and clean["role_confusion_frac"] == 0.0
    assert clean["per_role"]["boxer"]["idf1"] == clean["per_role"]["referee"]["idf1"] == 1.0
    window = (frames >= 10) & (frames < 20)
    ids = np.where(window & (persons == 2), 5, persons + 5)
    keep = ~(window & (persons == 0))
    stolen = track_metrics(tracks(keep, ids), truth, FPS, n_frames)
    n_stolen = int((window & (persons == 2)).sum())
    assert n_stolen > 0
    assert stolen["role_confusion_frac"] == pytest.approx(n_stolen / int(keep.sum()))
    assert stolen["per_role"]["referee"]["idf1"] < 1.0 and stolen["per_role"]["boxer"]["idf1"] < 1.0
    summary = summarize_camera_metrics({"cam01": clean, "cam02": stolen})
    assert summary["role_confusion_frac_worst"] == stolen["role_confusion_frac"]
    assert summary["per_role"]["referee"]["idf1_worst"] == stolen["per_role"]["referee"]["idf1"]


# --- the ring's extent (people outside the ropes are not reconstructed unless asked) --------------------------------
def _moved_rig(rig, turn: np.ndarray, shift: np.ndarray):
    """The same cameras in a world moved by x' = turn x + shift."""
    from ringcap.cameras import Camera, Rig

    return Rig(tuple(Camera(c.name, c.K, c.dist, c.R @ turn.T, c.t - c.R @ turn.T @ shift, c.image_size)
                     for c in rig))


def test_people_outside_the_ring_are_dropped_in_any_world_frame_and_kept_when_asked(ring):
    from ringcap.synth.rig import ring_rig
    from ringcap.triangulate.ring import RoleSettings, axes_meeting_point, drop_outside, outside_ring, ring_centre

    rig = ring_rig(4, 320, 240, seed=3)  # aimed within 0.3 m of the ring's centre
    centre = ring_centre(rig, RoleSettings())
    assert np.linalg.norm(centre[:2]) < 0.3
    joints, _ = with_roles(_joints(ring), 2, 1)  # boxers 0, 10; referee 20; outside 30, 40, 50
    assert joints.role == ("boxer", "boxer", "referee", "other", "other", "other")
    kept, report = drop_outside(joints, centre, RoleSettings())
    assert kept.role == ("boxer", "boxer", "referee") and kept.person_id.tolist() == [0, 10, 20]
    np.testing.assert_array_equal(kept.points, joints.points[:, :3])
    assert set(kept.to_table().column("role").to_pylist()) == {"boxer", "referee"}
    assert [pid for pid, r in report.items() if r["dropped"]] == [30, 40, 50]
    assert all(report[pid]["ring_distance_m"] > 3.5 for pid in (30, 40, 50))
    assert all(report[pid]["ring_distance_m"] < 3.5 for pid in (0, 10, 20))
    assert "outside the ring" in str(report[30]["dropped"])
    # asked to keep them, nobody is dropped; a ring too small for anyone still keeps the boxers and the referee
    assert drop_outside(joints, centre, RoleSettings(keep_outside=True))[0] is joints
    tiny = drop_outside(joints, centre, RoleSettings(ring_half_width_m=0.01, ring_margin_m=0.0))[0]
    assert tiny.role == ("boxer", "boxer", "referee")
    # the calibration world tilted, turned and shifted: the same centre (moved along) and the same people dropped
    turn = Rotation.from_euler("xzx", [10.0, 40.0, 90.0], degrees=True).as_matrix()
    shift = np.array([3.0, -1.3, 7.0])
    moved_centre = axes_meeting_point(_moved_rig(rig, turn, shift))
    np.testing.assert_allclose(moved_centre, turn @ centre + shift, atol=1e-9)
    moved = with_roles(_joints(ring @ turn.T + shift), 2, 1)[0]
    _, moved_report = drop_outside(moved, moved_centre, RoleSettings())
    assert {p: r["dropped"] is not None for p, r in moved_report.items()} == {
        p: r["dropped"] is not None for p, r in report.items()}
    for pid in report:
        assert moved_report[pid]["ring_distance_m"] == pytest.approx(report[pid]["ring_distance_m"], abs=1e-9)
    # a person outside whose hips are never seen is placed by his other joints
    hipless = ring.copy()
    hipless[:, 3, [11, 12]] = np.nan
    _, hipless_report = drop_outside(with_roles(_joints(hipless), 2, 1)[0], centre, RoleSettings())
    assert hipless_report[30]["dropped"] and hipless_report[30]["ring_distance_m"] > 3.5
    # a spectator listed before the referee, both seen throughout: the referee is the one inside the ring
    spectator_first = ring[:, [0, 1, 3, 2]]
    assert assign_roles(spectator_first, 2, 1).roles == ("boxer", "boxer", "referee", "other")  # the tie's order
    flags = outside_ring(_joints(spectator_first), centre, RoleSettings())
    assert flags.tolist() == [False, False, True, False]
    assert assign_roles(spectator_first, 2, 1, flags).roles == ("boxer", "boxer", "other", "referee")
    # a centre from the config wins
    far = RoleSettings(ring_centre_m=(40.0, 0.0, 0.0))
    assert ring_centre(rig, far).tolist() == [40.0, 0.0, 0.0]


def test_ring_settings_match_the_schema_and_reject_bad_values():
    from pathlib import Path

    from ringcap.errors import ConfigError
    from ringcap.io.sheet import load_schema
    from ringcap.settings import parse_settings, settings_defaults
    from ringcap.triangulate.ring import RoleSettings

    schema = load_schema(Path(__file__).resolve().parents[1] / "workflow" / "schemas" / "config.schema.yaml")
    section = schema["properties"]["roles"]["properties"]
    assert {k: v["default"] for k, v in section.items()} == settings_defaults(RoleSettings)
    assert parse_settings(RoleSettings, {"ring_centre_m": [1, 2, 0]}, "roles").ring_centre_m == (1, 2, 0)
    with pytest.raises(ConfigError, match="ring_half_width_m"):
        RoleSettings(ring_half_width_m=0.0)
    with pytest.raises(ConfigError, match="ring_centre_m"):
        RoleSettings(ring_centre_m=(1.0, 2.0))  # type: ignore[arg-type]


@pytest.mark.parametrize("n_persons", [5, None])
def test_everyone_associated_ends_with_nobody_outside_the_ropes_in_the_joints(refereed_bout, n_persons):
    """The rendered bout's 2D of everyone in view, the association asked for more persons than the ring holds (5),
    or for every plausible track (None: config ``association.n_persons: all``): the people outside the ropes it
    keeps are named ``other`` and dropped; with ``keep_outside`` they stay."""
    from ringcap.triangulate.metrics import read_ground_truth_joints
    from ringcap.triangulate.ring import RoleSettings, drop_outside, ring_centre

    joints, rig = _triangulate_with_roles(refereed_bout, n_persons, 1, ring=True)
    truth = read_ground_truth_joints(refereed_bout / "ground_truth", roles=None)
    everyone = triangulation_metrics(joints, truth)
    assert everyone["per_role"]["outside_persons"] >= 1  # the association kept someone from outside
    kept, report = drop_outside(joints, ring_centre(rig, RoleSettings()), RoleSettings())
    m = triangulation_metrics(kept, truth)
    assert m["per_role"]["outside_persons"] == 0 and sorted(kept.role) == ["boxer", "boxer", "referee"]
    assert m["id_accuracy"] >= 0.99 and m["per_role"]["referee"]["id_accuracy"] >= 0.99
    assert sum(r["dropped"] is not None for r in report.values()) == len(joints.person_id) - 3
    assert drop_outside(joints, ring_centre(rig, RoleSettings()), RoleSettings(keep_outside=True))[0] is joints


# --- roles through the fit's and the physics' tables ---------------------------------------------------------------
def _fit(role: tuple[str, ...] | None):
    from ringcap.fit.result import SMPLFit

    t, p = 4, 3
    rng = np.random.default_rng(0)
    transl = rng.normal(size=(t, p, 3))
    transl[0, 2] = np.nan  # the referee enters at frame 1
    return SMPLFit(np.arange(10, 10 + t), np.array([0, 10, 20]), rng.normal(size=(p, 16)),
                   rng.normal(size=(t, p, 3)), rng.normal(size=(t, p, 23, 3)), transl,
                   rng.normal(size=(t, p, 24, 3)), rng.normal(size=(t, p, 17, 3)), role=role)


def test_roles_travel_through_the_fit_and_physics_tables(tmp_path):
    import pyarrow as pa
    import pyarrow.parquet as pq

    from ringcap.errors import StageError
    from ringcap.fit.result import SMPLFit
    from ringcap.io.tables import TABLES, column_problems, with_role_column
    from ringcap.physics.io import read_fit_roles

    roles = ("boxer", "referee", "boxer")
    table = _fit(roles).to_table()
    assert set(zip(table["person_id"].to_pylist(), table["role"].to_pylist())) == {
        (0, "boxer"), (10, "referee"), (20, "boxer")}
    assert SMPLFit.from_table(table).role == roles
    assert not column_problems(table.schema, TABLES["smpl_fit"])
    plain = _fit(None).to_table()
    assert "role" not in plain.column_names and SMPLFit.from_table(plain).role is None
    assert not column_problems(plain.schema, TABLES["smpl_fit"])  # the column is optional
    # the physics adapter: the fit file's roles onto the physics table's persons
    pq.write_table(table, tmp_path / "fit.parquet")
    pq.write_table(plain, tmp_path / "plain.parquet")
    assert read_fit_roles(tmp_path / "fit.parquet") == {0: "boxer", 10: "referee", 20: "boxer"}
    assert read_fit_roles(tmp_path / "plain.parquet") is None
    physics = pa.table({"frame": pa.array([0, 0, 1], pa.int32()), "person_id": pa.array([10, 20, 10], pa.int8())})
    with_roles_table = with_role_column(physics, read_fit_roles(tmp_path / "fit.parquet"))
    assert with_roles_table["role"].to_pylist() == ["referee", "boxer", "referee"]
    assert with_role_column(physics, None) is physics
    with pytest.raises(StageError, match=r"no role for person id\(s\) \[20\]"):
        with_role_column(physics, {10: "referee"})
