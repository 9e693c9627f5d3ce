"""ringcap.synth: synthetic bouts whose videos, calibration and ground truth agree with each other."""

from __future__ import annotations

import json

import cv2
import numpy as np
import pyarrow.parquet as pq
import pytest

from ringcap.body import forward_numpy, load_body_model, world_global_orient_matrix
from ringcap.eval.physics import interpenetration_depth_mm
from ringcap.io import ground_truth as gt
from ringcap.io.calibration import read_calibration
from ringcap.physics.humanoid import person_body
from ringcap.synth import kinematics as kin
from ringcap.synth.bodies import make_boxers
from ringcap.synth.bout import SynthSettings, keypoint_visibility, synthesize_bout
from ringcap.synth.motion import generate_motion, penetration_m
from ringcap.synth.render import Views
from ringcap.synth.scene import RING_HALF_M
from ringcap.synth.repertoire import PUNCHES

OFFSETS = (0, 3)


@pytest.fixture(scope="module")
def body():
    return load_body_model()


@pytest.fixture(scope="module")
def bout(tmp_path_factory, body):
    out = tmp_path_factory.mktemp("synth") / "bout_a"
    settings = SynthSettings("bout_a", seed=11, seconds=2.0, n_cameras=2, width=320, height=240,
                             frame_offsets=OFFSETS)
    return synthesize_bout(settings, out, body=body)


def _motion(body, seed: int, seconds: float, fps: float, n_boxers: int = 2):
    shapes, _ = make_boxers(body, n_boxers, np.random.default_rng(seed))
    return generate_motion(shapes, seconds, fps, seed)


def _body_joints(body, boxer) -> np.ndarray:
    """(T, 24, 3) joints from the body model itself (not the synth's own kinematics)."""
    return forward_numpy(body, boxer.shape.betas, boxer.global_orient, boxer.body_pose, boxer.transl)[1]


def test_files_and_manifest(bout):
    for path in (bout.calibration, bout.smpl, bout.joints3d, bout.keypoints2d, bout.manifest, *bout.videos.values()):
        assert path.is_file(), path
    manifest = json.loads(bout.manifest.read_text())
    assert manifest["frames"] == 60 and [c["name"] for c in manifest["cameras"]] == ["cam01", "cam02"]
    assert [c["frame_offset"] for c in manifest["cameras"]] == list(OFFSETS)
    assert not [p for p in bout.root.parent.iterdir() if p.name.startswith(".")]  # no temp dirs left


def test_videos_decode_to_declared_frame_counts(bout):
    manifest = json.loads(bout.manifest.read_text())
    for cam in manifest["cameras"]:
        cap = cv2.VideoCapture(str(bout.root / cam["video"]))
        n = 0
        while True:
            ok, frame = cap.read()
            if not ok:
                break
            assert frame.shape == (240, 320, 3)
            n += 1
        cap.release()
        assert n == cam["frames"] == 60 - cam["frame_offset"]


def test_gt_3d_projects_onto_gt_2d(bout):
    rig = read_calibration(bout.calibration)
    kp = pq.read_table(bout.keypoints2d)
    j3 = gt.read_ground_truth(bout.joints3d, gt.KIND_JOINTS3D)
    coco = gt.fixed_list_to_numpy(j3["coco17_m"], (17, 3))
    index = {(f, p): i for i, (f, p) in enumerate(zip(j3["frame"].to_pylist(), j3["person"].to_pylist()))}
    xy = np.stack([gt.fixed_list_to_numpy(kp["x_px"], (17,)), gt.fixed_list_to_numpy(kp["y_px"], (17,))], axis=-1)
    cams, frames = kp["camera"].to_pylist(), kp["frame"].to_numpy()
    bout_frames, persons = kp["bout_frame"].to_numpy(), kp["person"].to_numpy()
    offsets = dict(zip(rig.names, OFFSETS))
    errors = []
    for r in range(kp.num_rows):
        assert bout_frames[r] == frames[r] + offsets[cams[r]]
        uv = rig[cams[r]].project(coco[index[(bout_frames[r], persons[r])]])
        errors.append(np.abs(uv - xy[r]).max())
    assert max(errors) < 0.5
    assert np.isfinite(xy).all()


def _post_points() -> list[np.ndarray]:
    """Points (N, 3) m outlining each corner post of the ring."""
    r = RING_HALF_M + 0.15
    out = []
    for x, y in ((1, 1), (-1, 1), (-1, -1), (1, -1)):
        ring = np.array([[x * r + dx, y * r + dy, z] for dx in (-0.08, 0.08) for dy in (-0.08, 0.08)
                         for z in (0.0, 1.5)])
        out.append(ring)
    return out


def _glove_points(joints: np.ndarray) -> np.ndarray:
    """(T, 24, 3) joints -> (T, 2 * 26, 3) points on spheres around the glove geoms (centred 3 cm past the hand
    joint, radius 6.5 cm; the renderer's ellipsoids are slightly flatter)."""
    dirs = np.array([[x, y, z] for x in (-1, 0, 1) for y in (-1, 0, 1) for z in (-1, 0, 1) if x or y or z], float)
    dirs /= np.linalg.norm(dirs, axis=1, keepdims=True)
    out = []
    for hand, wrist in ((22, 20), (23, 21)):
        along = joints[:, hand] - joints[:, wrist]
        centre = joints[:, hand] + 0.03 * along / np.linalg.norm(along, axis=-1, keepdims=True)
        out.append(centre[:, None] + 0.065 * dirs[None])
    return np.concatenate(out, axis=1)


def test_gt_boxes_match_rendered_silhouettes(bout, body):
    """Mask boxes from the segmentation render agree with the box of the GT mesh projected through the written
    calibration, wherever the person is not cut by the other boxer or the image border."""
    rig = read_calibration(bout.calibration)
    smpl = gt.read_ground_truth(bout.smpl, gt.KIND_SMPL)
    kp = gt.read_ground_truth(bout.keypoints2d, gt.KIND_KEYPOINTS2D)
    person_col = smpl["person"].to_numpy()
    verts = {}
    for p in (0, 1):
        rows = person_col == p
        go = gt.fixed_list_to_numpy(smpl["global_orient"], (3,))[rows]
        bp = gt.fixed_list_to_numpy(smpl["body_pose"], (23, 3))[rows]
        tr = gt.fixed_list_to_numpy(smpl["transl"], (3,))[rows]
        betas = gt.fixed_list_to_numpy(smpl["betas"], (-1,))[rows][0]
        mesh, joints, _ = forward_numpy(body, betas, go, bp, tr)
        verts[p] = np.concatenate([mesh, _glove_points(joints)], axis=1)
    boxes = np.stack([kp[c].to_numpy() for c in gt.BOX_COLUMNS], axis=1)
    cams, bframes, persons = kp["camera"].to_pylist(), kp["bout_frame"].to_numpy(), kp["person"].to_numpy()
    rles, areas = kp["mask_rle"].to_pylist(), kp["mask_area_px"].to_numpy()
    ious = []
    for r in range(kp.num_rows):
        cam = rig[cams[r]]
        proj = {p: cam.project(verts[p][bframes[r]]) for p in (0, 1)}
        pb = {p: (*np.nanmin(proj[p], 0), *np.nanmax(proj[p], 0)) for p in (0, 1)}
        mine, other = pb[persons[r]], pb[1 - persons[r]]
        overlap = not (mine[2] < other[0] or other[2] < mine[0] or mine[3] < other[1] or other[3] < mine[1])
        inside = mine[0] > 1 and mine[1] > 1 and mine[2] < 318 and mine[3] < 238
        mask = gt.decode_mask(rles[r], 240, 320)
        assert mask.sum() == areas[r]
        assert np.allclose(gt.mask_box(mask), boxes[r], equal_nan=True)
        occ = gt.fixed_list_to_numpy(kp["occluded_by"][r:r + 1], (17,))[0]
        n_parts = cv2.connectedComponents(mask.astype(np.uint8), connectivity=8)[0] - 1
        posts = [cam.project(p) for p in _post_points()]
        behind_post = any(not (mine[2] < q[:, 0].min() or q[:, 0].max() < mine[0] or mine[3] < q[:, 1].min())
                          for q in posts)
        if overlap or not inside or n_parts > 1 or behind_post or not np.isin(occ, (gt.VISIBLE, persons[r])).all():
            continue  # cut by the other boxer, the image border, the ropes or a corner post
        x0, y0, x1, y1 = boxes[r]
        ix = max(0.0, min(x1, mine[2]) - max(x0, mine[0]))
        iy = max(0.0, min(y1, mine[3]) - max(y0, mine[1]))
        inter = ix * iy
        union = (x1 - x0) * (y1 - y0) + (mine[2] - mine[0]) * (mine[3] - mine[1]) - inter
        ious.append(inter / union)
    assert len(ious) >= 20
    assert min(ious) >= 0.9


def test_visibility_from_segmentation():
    person = np.full((10, 10), -1, dtype=np.int8)
    depth = np.full((10, 10), np.inf, dtype=np.float32)
    person[2, 2], depth[2, 2] = 1, 3.0  # the other boxer in front of a keypoint at 4 m
    person[5, 5], depth[5, 5] = 0, 3.95  # own body at the keypoint's depth
    person[7, 7], depth[7, 7] = 0, 3.5  # own arm well in front
    views = Views(np.zeros((10, 10, 3), np.uint8), person, depth)
    uv = np.array([[2.0, 2.0], [5.0, 5.0], [7.0, 7.0], [8.0, 1.0], [20.0, 3.0]])
    visible, occ = keypoint_visibility(uv, np.full(5, 4.0), 0, views)
    assert visible.tolist() == [False, True, False, True, False]
    assert occ.tolist() == [1, gt.VISIBLE, 0, gt.VISIBLE, gt.OCCLUDED_OUTSIDE]


def test_keypoints_behind_the_other_boxer_are_occluded(bout):
    kp = gt.read_ground_truth(bout.keypoints2d, gt.KIND_KEYPOINTS2D)
    vis = gt.fixed_list_to_numpy(kp["visible"], (17,))
    occ = gt.fixed_list_to_numpy(kp["occluded_by"], (17,))
    assert 0.5 < vis.mean() < 1.0
    assert ((occ == gt.VISIBLE) == vis).all()


def test_mask_rle_round_trip():
    rng = np.random.default_rng(0)
    for shape in ((1, 1), (7, 13), (120, 160)):
        mask = rng.uniform(size=shape) < 0.3
        assert (gt.decode_mask(gt.encode_mask(mask), *shape) == mask).all()
    empty = np.zeros((5, 6), bool)
    assert not gt.decode_mask(gt.encode_mask(empty), 5, 6).any()
    assert np.isnan(gt.mask_box(empty)).all()


def test_kinematics_match_the_body_model(body):
    m = _motion(body, 3, 1.0, 30)
    for b in m.boxers:
        assert np.abs(_body_joints(body, b) - b.joints).max() < 1e-6
    yaw = np.linspace(-3, 3, 7)
    assert np.allclose(kin.upright_orient(yaw), world_global_orient_matrix(yaw - np.pi / 2))


def _punch_stats(m, kind: str):
    t = np.arange(m.n_frames) / m.fps
    out = []
    for a in m.actions:
        if a.kind != kind:
            continue
        b = m.boxers[a.person]
        lead = 1 if b.shape.southpaw else 0
        hand = lead if PUNCHES[kind].hand == "lead" else 1 - lead
        fist = b.joints[:, 22 + hand]
        speed = np.linalg.norm(np.gradient(fist, axis=0), axis=-1) * m.fps
        extension = np.linalg.norm(fist - b.joints[:, 16 + hand], axis=-1)
        idx = np.nonzero((t >= a.start_s) & (t <= a.end_s))[0]
        reached = idx[np.argmax(extension[idx] >= extension[idx].max() - 0.005)]
        out.append((speed[idx].max(), t[reached] - a.start_s))
    return out


def test_jab_speed_and_timing(body):
    m = _motion(body, 5, 20.0, 120, n_boxers=1)
    stats = _punch_stats(m, "jab")
    assert len(stats) >= 3
    for peak_speed, time_to_extension in stats:
        assert 6.0 <= peak_speed <= 10.0
        assert 0.2 <= time_to_extension <= 0.3


def test_planted_feet_do_not_skate(body):
    m = _motion(body, 2, 12.0, 30)
    steps = 0
    for b in m.boxers:
        joints = _body_joints(body, b)
        for side, (ankle, foot) in enumerate(((7, 10), (8, 11))):
            planted = b.planted[:, side]
            starts = np.nonzero(planted & ~np.r_[False, planted[:-1]])[0]
            steps += len(starts)
            for s in starts:
                e = s
                while e + 1 < len(planted) and planted[e + 1]:
                    e += 1
                for j in (ankle, foot):
                    drift = np.linalg.norm(joints[s:e + 1, j] - joints[s, j], axis=-1).max()
                    assert drift < 0.01
        assert (~b.planted).any()  # the boxers do step
    assert steps > 8


def test_pelvis_moves_as_feet_can_push_it(body):
    # the pelvis follows the stepping feet smoothly: a median horizontal acceleration near 1 g (the feet's midpoint
    # moves in pulses) would take a root force no pair of feet supplies (the physics stage needed 26 % of body
    # weight of residual to track such a truth)
    m = _motion(body, 1, 8.0, 30)
    for b in m.boxers:
        accel = np.gradient(np.gradient(b.transl, 1 / 30, axis=0), 1 / 30, axis=0)
        assert np.median(np.linalg.norm(accel[:, :2], axis=1)) < 0.4 * 9.81


def test_boxers_do_not_interpenetrate_outside_clinches(body):
    for seed in (0, 4):
        m = _motion(body, seed, 20.0, 30)
        a, b = m.boxers
        pen = penetration_m(a.joints, b.joints).max(axis=(1, 2))
        assert pen[~m.clinch].max() < 0.03
        dist = np.linalg.norm(a.joints[:, 0, :2] - b.joints[:, 0, :2], axis=-1)
        assert dist[~m.clinch].min() > 0.5


def _torso_capsules(body, boxer) -> tuple[np.ndarray, np.ndarray]:
    """(T, 8, 2, 3) m world end points and (8,) m radii of the physics humanoid's capsules (fitted to the shaped
    mesh's vertices, so the chest has its depth) on the pelvis, spine, neck, collars and head."""
    torso = [0, 3, 6, 9, 12, 13, 14, 15]
    ends, radii = person_body(body, boxer.shape.betas).segments()
    local = kin.matrix_from_rotvec(np.concatenate([boxer.global_orient[:, None], boxer.body_pose], axis=1))
    joints, glob = kin.forward_kinematics(boxer.shape.rest_joints, local, boxer.transl)
    return joints[:, torso, None] + np.einsum("tjab,jkb->tjka", glob[:, torso], ends[torso]), radii[torso]


def test_clinched_torsos_touch_without_passing_into_each_other(body):
    # judged with capsules fitted to the mesh, not the joint spheres: at the old clinch distance the spheres barely
    # touched while the true chests passed 7-8 cm into each other (physics cannot reproduce such a truth)
    for seed in (0, 3):
        m = _motion(body, seed, 20.0, 30)
        assert m.clinch.sum() > 30
        (ca, ra), (cb, rb) = (_torso_capsules(body, b) for b in m.boxers)
        depth_mm = interpenetration_depth_mm(ca[m.clinch], ra, cb[m.clinch], rb)
        assert depth_mm.max() < 15.0
        a, b = m.boxers
        pelvis_m = np.linalg.norm(a.joints[m.clinch, 0, :2] - b.joints[m.clinch, 0, :2], axis=-1)
        assert pelvis_m.min() < 0.6  # still a clinch: the torsos touch


def _all_capsules(body, boxer) -> tuple[np.ndarray, np.ndarray]:
    """(T, 24, 2, 3) m world end points and (24,) m radii of all the physics humanoid's capsules (feet as capsules)."""
    ends, radii = person_body(body, boxer.shape.betas).segments()
    local = kin.matrix_from_rotvec(np.concatenate([boxer.global_orient[:, None], boxer.body_pose], axis=1))
    joints, glob = kin.forward_kinematics(boxer.shape.rest_joints, local, boxer.transl)
    return joints[:, :, None] + np.einsum("tjab,jkb->tjka", glob, ends), radii


def test_clinched_limbs_stay_out_of_the_opponent(body):
    # arms, legs and feet too: the old clinch wrapped the forearms through the opponent's flanks and left the
    # fighting stance's lead feet interleaved (104 / 125 mm deepest, 59 / 34 mm median, seeds 0 / 3)
    for seed in (0, 3):
        m = _motion(body, seed, 20.0, 30)
        (ca, ra), (cb, rb) = (_all_capsules(body, b) for b in m.boxers)
        depth_mm = interpenetration_depth_mm(ca[m.clinch], ra, cb[m.clinch], rb)
        assert depth_mm.max() < 45.0
        assert np.median(depth_mm) < 15.0


def test_repertoire_covers_stances_and_clinch(body):
    m = _motion(body, 0, 30.0, 30)
    kinds = {a.kind for a in m.actions}
    assert {"jab", "cross"} <= kinds and kinds & {"lead_hook", "rear_hook"} and kinds & {"slip", "roll", "block"}
    assert m.clinch.any()
    stances = {make_boxers(body, 2, np.random.default_rng(s))[0][1].southpaw for s in range(6)}
    assert stances == {True, False}


def test_same_seed_same_ground_truth(tmp_path, body):
    settings = SynthSettings("tiny", seed=3, seconds=0.5, n_cameras=1, width=64, height=48)
    first = synthesize_bout(settings, tmp_path / "a", body=body)
    second = synthesize_bout(settings, tmp_path / "b", body=body)
    for name in ("smpl", "joints3d", "keypoints2d"):
        assert pq.read_table(getattr(first, name)).equals(pq.read_table(getattr(second, name)))
    other = synthesize_bout(SynthSettings("tiny", seed=4, seconds=0.5, n_cameras=1, width=64, height=48),
                            tmp_path / "c", body=body)
    assert not pq.read_table(other.smpl).equals(pq.read_table(first.smpl))


def test_failed_run_leaves_nothing(tmp_path, body, monkeypatch):
    import ringcap.synth.bout as bout_module

    def broken(*args, **kwargs):
        raise RuntimeError("disk full")

    monkeypatch.setattr(bout_module, "write_calibration", broken)
    with pytest.raises(RuntimeError):
        synthesize_bout(SynthSettings("x", seed=1, seconds=0.3, n_cameras=1, width=64, height=48),
                        tmp_path / "x", body=body)
    assert list(tmp_path.iterdir()) == []
