"""Build ringcap's SMPL-layout body file from anny (Apache-2.0 code, CC0 MakeHuman assets).

Run in the build-only environment (envs/bodybuild.txt; anny is never a runtime dependency)::

    ANNY_CACHE_DIR=.cache/anny PYTHONPATH=src .venv-bodybuild/bin/python -m ringcap.training.build_from_anny \
        --out src/ringcap/body/assets/ringcap_anny_neutral.npz

Steps: sample adult phenotypes -> anny rest meshes (A-pose, Z up, facing -Y) -> SMPL canonical frame (Y up, facing
+Z) -> merge anny's 104 bones onto SMPL's 24 joints -> re-pose arms to a T-pose by skinning -> pelvis to the origin
-> decimate (fast_simplification, kept vertices are original vertices) -> PCA shape space -> convex joint and COCO17
regressors fitted over the sampled shapes. A JSON report of the fit errors is written beside the output.
"""

from __future__ import annotations

import argparse
import json
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from ringcap.body.data import BodyModelData, save_body_model
from ringcap.body.regressors import fit_convex_regressor
from ringcap.io.atomic import write_text
from ringcap.joints import COCO17, SMPL24, SMPL24_PARENTS

# anny (Z up, facing -Y, left +X) -> SMPL canonical (Y up, facing +Z, left +X): (x, y, z) -> (x, z, -y).
ANNY_TO_SMPL = np.array([[1.0, 0.0, 0.0], [0.0, 0.0, 1.0], [0.0, -1.0, 0.0]])

# Which anny bones each SMPL joint takes over (their skin weights are summed), and the bone heads that place it.
_SIDE_GROUPS = {
    "hip": ["upperleg01", "upperleg02"],
    "knee": ["lowerleg01", "lowerleg02"],
    "ankle": ["foot"],
    "foot": [f"toe{i}-{k}" for i in range(1, 6) for k in range(1, 4) if not (i == 1 and k == 3)],
    "collar": ["clavicle", "shoulder01"],
    "shoulder": ["upperarm01", "upperarm02"],
    "elbow": ["lowerarm01", "lowerarm02"],
    "wrist": ["wrist"] + [f"metacarpal{i}" for i in range(1, 5)] + [f"finger1-{k}" for k in range(1, 4)],
    "hand": [f"finger{i}-{k}" for i in range(2, 6) for k in range(1, 4)],
}
_SIDE_PLACES = {
    "hip": ["upperleg01"], "knee": ["lowerleg01"], "ankle": ["foot"],
    "foot": [f"toe{i}-1" for i in range(1, 6)], "collar": ["clavicle"], "shoulder": ["upperarm01"],
    "elbow": ["lowerarm01"], "wrist": ["wrist"], "hand": [f"finger{i}-1" for i in range(2, 6)],
}
_CENTRE_GROUPS = {
    "pelvis": ["root", "pelvis.L", "pelvis.R", "spine05"], "spine1": ["spine04", "spine03"], "spine2": ["spine02"],
    "spine3": ["spine01"], "neck": ["neck01", "neck02", "neck03"], "head": ["head", "eye.L", "eye.R"],
}
_CENTRE_PLACES = {
    "pelvis": ["root"], "spine1": ["spine04"], "spine2": ["spine02"], "spine3": ["spine01"],
    "neck": ["neck01"], "head": ["head"],
}
# SMPL's zero pose is a T-pose: anny's A-pose arms (about 48 deg down, elbows bent about 40 deg forward) are
# straightened at the elbow and raised at the shoulder to point straight out along +-X.
_ARMS = {"left": +1.0, "right": -1.0}

AnnyModel = Any  # an anny rigged model; anny lives in the build-only venv (envs/bodybuild.txt) and is untyped


def smpl_bone_map(bone_labels: list[str]) -> tuple[list[list[str]], list[list[str]]]:
    """For each SMPL24 joint: the anny bones merged into it, and the bones whose mean head places it."""
    groups: list[list[str]] = []
    places: list[list[str]] = []
    for joint in SMPL24:
        if joint.startswith(("left_", "right_")):
            side, part = joint.split("_", 1)
            suffix = ".L" if side == "left" else ".R"
            groups.append([b + suffix for b in _SIDE_GROUPS[part]])
            places.append([b + suffix for b in _SIDE_PLACES[part]])
        else:
            groups.append(list(_CENTRE_GROUPS[joint]))
            places.append(list(_CENTRE_PLACES[joint]))
    merged = [b for g in groups for b in g]
    missing = sorted(set(bone_labels) - set(merged))
    unknown = sorted(set(merged) - set(bone_labels))
    if missing or unknown or len(merged) != len(set(merged)):
        raise ValueError(f"bone map does not cover anny's rig once: missing {missing}, unknown {unknown}")
    return groups, places


@dataclass(frozen=True)
class AnnyRig:
    """Shape-independent pieces of anny's model, merged to SMPL24."""

    faces: np.ndarray            # (F, 3)
    weights: np.ndarray          # (V, 24)
    place_matrix: np.ndarray     # (24, 104): joint = place_matrix @ bone_heads
    coco_weights: np.ndarray     # (17, V) anny's COCO regressor on its full mesh


def load_anny_rig(model: AnnyModel) -> AnnyRig:
    import torch
    from anny.keypoints import KeypointsRegressor

    labels = list(model.bone_labels)
    groups, places = smpl_bone_map(labels)
    bone_to_joint = np.zeros(len(labels), dtype=np.int64)
    place = np.zeros((len(SMPL24), len(labels)))
    for j, (group, where) in enumerate(zip(groups, places)):
        for b in group:
            bone_to_joint[labels.index(b)] = j
        for b in where:
            place[j, labels.index(b)] = 1.0 / len(where)
    idx = model.vertex_bone_indices.cpu().numpy()
    w = model.vertex_bone_weights.cpu().numpy().astype(np.float64)
    v = idx.shape[0]
    weights = np.zeros((v, len(SMPL24)))
    np.add.at(weights, (np.repeat(np.arange(v), idx.shape[1]), bone_to_joint[idx.reshape(-1)]), w.reshape(-1))
    weights /= weights.sum(axis=1, keepdims=True)
    coco = KeypointsRegressor.coco(model, labels=list(COCO17))
    with torch.no_grad():
        coco_weights = coco.regression_weights.cpu().numpy().astype(np.float64)
    faces = model.get_triangular_faces().cpu().numpy().astype(np.int64)
    return AnnyRig(faces=faces, weights=weights, place_matrix=place, coco_weights=coco_weights)


def sample_phenotypes(n: int, rng: np.random.Generator) -> dict[str, np.ndarray]:
    """Adult phenotypes (anny's [0, 1] controls) of boxers of both sexes and all builds.

    Measured on anny 0.6.2 (other controls at 0.5, age 0.7): height 0 -> 1.29 m, 0.5 -> 1.84 m, 1 -> 2.38 m;
    gender 0 (male) -> 1 (female) takes 0.14 m off; age 2/3 is a young adult (25 y), below about 0.65 a teenager.
    The spreads below give statures of about 1.76 m +- 0.09 m (1 sd).
    """
    def clipped_normal(mean: float, sd: float, lo: float, hi: float) -> np.ndarray:
        return np.clip(rng.normal(mean, sd, n), lo, hi)

    return {
        "gender": rng.uniform(0.0, 1.0, n),
        "age": rng.uniform(0.67, 0.8, n),
        "muscle": rng.uniform(0.3, 1.0, n),
        "weight": clipped_normal(0.5, 0.15, 0.15, 0.85),
        "height": clipped_normal(0.43, 0.075, 0.2, 0.7),
        "proportions": clipped_normal(0.5, 0.15, 0.2, 0.8),
    }


def anny_rest_meshes(model: AnnyModel, phenotypes: dict[str, np.ndarray], batch: int = 50
                     ) -> tuple[np.ndarray, np.ndarray]:
    """Phenotypes (N,) each -> rest vertices (N, V, 3) and bone heads (N, 104, 3), SMPL canonical frame, metres."""
    import torch

    verts, heads = [], []
    n = len(next(iter(phenotypes.values())))
    for start in range(0, n, batch):
        kw = {k: torch.as_tensor(v[start:start + batch], dtype=model.dtype) for k, v in phenotypes.items()}
        with torch.no_grad():
            out = model(phenotype_kwargs=kw)
        verts.append(out["rest_vertices"].cpu().numpy().astype(np.float64) @ ANNY_TO_SMPL.T)
        heads.append(out["rest_bone_heads"].cpu().numpy().astype(np.float64) @ ANNY_TO_SMPL.T)
    return np.concatenate(verts), np.concatenate(heads)


def _rotation_between(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Smallest rotation (3, 3) taking direction a onto direction b."""
    from scipy.spatial.transform import Rotation

    a, b = a / np.linalg.norm(a), b / np.linalg.norm(b)
    axis = np.cross(a, b)
    angle = np.arctan2(np.linalg.norm(axis), a @ b)
    return Rotation.from_rotvec(axis / np.linalg.norm(axis) * angle).as_matrix()


def tpose_rotations(joints: np.ndarray) -> np.ndarray:
    """(24, 3) A-pose joints of the mean shape -> (24, 3, 3) local rotations (rest-frame axes) to the T-pose."""
    rot = np.tile(np.eye(3), (len(SMPL24), 1, 1))
    for side, sign in _ARMS.items():
        shoulder, elbow, wrist = (SMPL24.index(f"{side}_{j}") for j in ("shoulder", "elbow", "wrist"))
        upper = joints[elbow] - joints[shoulder]
        fore = joints[wrist] - joints[elbow]
        # World forearm = R_shoulder R_elbow fore: aligning fore with upper first straightens the arm.
        rot[elbow] = _rotation_between(fore, upper)
        rot[shoulder] = _rotation_between(upper, np.array([sign, 0.0, 0.0]))
    return rot


def skin(vertices: np.ndarray, joints: np.ndarray, weights: np.ndarray, local_rot: np.ndarray
         ) -> tuple[np.ndarray, np.ndarray]:
    """LBS of rest meshes: vertices (N, V, 3), joints (N, 24, 3), weights (V, 24), local_rot (24, 3, 3)
    -> posed vertices (N, V, 3) and joints (N, 24, 3)."""
    world_rot = np.zeros_like(local_rot)
    posed = np.zeros_like(joints)
    for j, parent in enumerate(SMPL24_PARENTS):
        if parent < 0:
            world_rot[j], posed[:, j] = local_rot[j], joints[:, j]
        else:
            world_rot[j] = world_rot[parent] @ local_rot[j]
            posed[:, j] = posed[:, parent] + (joints[:, j] - joints[:, parent]) @ world_rot[parent].T
    trans = posed - np.einsum("jab,njb->nja", world_rot, joints)                     # (N, 24, 3)
    blend_rot = np.einsum("vj,jab->vab", weights, world_rot)                           # (V, 3, 3)
    blend_t = np.einsum("vj,nja->nva", weights, trans)                                 # (N, V, 3)
    return np.einsum("vab,nvb->nva", blend_rot, vertices) + blend_t, posed


def decimate(vertices: np.ndarray, faces: np.ndarray, target_vertices: int) -> tuple[np.ndarray, np.ndarray]:
    """Quadric decimation onto original vertices: (V, 3), (F, 3) -> kept vertex ids (V',) and faces (F', 3).

    Each decimated vertex stands for the cluster of original vertices collapsed into it; it is replaced by the
    cluster member nearest to its optimised position, so the model keeps anny's exact vertices (and their shape
    space) and only the connectivity is simplified.
    """
    import fast_simplification

    reduction = 1.0 - 0.98 * target_vertices / len(vertices)
    tris = np.ascontiguousarray(faces, dtype=np.int32)
    _, _, collapses = fast_simplification.simplify(vertices, tris, target_reduction=reduction, return_collapses=True)
    points, new_faces, cluster_of = fast_simplification.replay_simplification(vertices, tris, collapses)
    dist = np.linalg.norm(vertices - points[cluster_of], axis=1)
    kept = np.full(len(points), -1, dtype=np.int64)
    best = np.full(len(points), np.inf)
    for old in np.argsort(dist):  # nearest member first
        new = cluster_of[old]
        if new >= 0 and dist[old] < best[new]:
            kept[new], best[new] = old, dist[old]
    if np.any(kept < 0):
        raise ValueError("decimation left a vertex without source vertices")
    return kept, np.asarray(new_faces, dtype=np.int32)


def pca_shape_space(vertices: np.ndarray, num_betas: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(N, V, 3) -> mean (V, 3), shapedirs (V, 3, S) scaled so beta ~ N(0, 1) spans the samples, explained (S,)."""
    n, v, _ = vertices.shape
    flat = vertices.reshape(n, -1)
    mean = flat.mean(axis=0)
    _, s, vt = np.linalg.svd(flat - mean, full_matrices=False)
    std = s / np.sqrt(n - 1)
    shapedirs = (vt[:num_betas] * std[:num_betas, None]).T.reshape(v, 3, num_betas)
    explained = np.cumsum(s**2)[:num_betas] / np.sum(s**2)
    return mean.reshape(v, 3), shapedirs, explained


def _nearest(points: np.ndarray, centre: np.ndarray, k: int) -> np.ndarray:
    return np.argsort(np.linalg.norm(points - centre, axis=1))[:k]


def build(num_shapes: int, num_betas: int, target_vertices: int, seed: int) -> tuple[BodyModelData, dict]:
    import anny
    import torch

    torch.set_num_threads(2)
    model = anny.Anny()
    rig = load_anny_rig(model)
    rng = np.random.default_rng(seed)
    phen = sample_phenotypes(num_shapes, rng)
    verts_a, heads = anny_rest_meshes(model, phen)
    joints_a = np.einsum("jb,nbc->njc", rig.place_matrix, heads)
    rot = tpose_rotations(joints_a.mean(axis=0))
    verts_t, joints_t = skin(verts_a, joints_a, rig.weights, rot)
    coco_t = np.einsum("kv,nvc->nkc", rig.coco_weights, verts_t)
    offset = joints_t[:, :1, :]  # pelvis of every shape to the origin
    verts_t, joints_t, coco_t = verts_t - offset, joints_t - offset, coco_t - offset

    kept, faces = decimate(verts_t.mean(axis=0), rig.faces, target_vertices)
    verts = verts_t[:, kept]
    n_train = int(0.8 * num_shapes)
    v_template, shapedirs, explained = pca_shape_space(verts[:n_train], num_betas)
    mean = v_template
    j_cand = [_nearest(mean, joints_t[:n_train, j].mean(0), 1000) for j in range(len(SMPL24))]
    J_regressor = fit_convex_regressor(verts[:n_train], joints_t[:n_train], j_cand)
    k_cand = [_nearest(mean, coco_t[:n_train, k].mean(0), 60 if k < 5 else 400) for k in range(len(COCO17))]
    coco_regressor = fit_convex_regressor(verts[:n_train], coco_t[:n_train], k_cand)
    weights = rig.weights[kept]
    weights /= weights.sum(axis=1, keepdims=True)

    test = slice(n_train, None)
    # Held-out shapes: project onto the shape space, then compare regressed joints with anny's.
    betas = np.einsum("nvc,vcs->ns", verts[test] - mean, shapedirs) @ np.linalg.inv(
        np.einsum("vcs,vct->st", shapedirs, shapedirs))
    recon = mean + np.einsum("vcs,ns->nvc", shapedirs, betas)
    joint_err = np.linalg.norm(np.einsum("jv,nvc->njc", J_regressor, verts[test]) - joints_t[test], axis=-1)
    report = {
        "anny_version": getattr(anny, "__version__", "unknown"),
        "num_shapes": num_shapes, "num_train": n_train, "seed": seed, "num_vertices": int(len(kept)),
        "num_faces": int(len(faces)), "num_betas": num_betas,
        "pca_explained_variance": explained.round(6).tolist(),
        "heldout_vertex_recon_err_mm_max": float(np.linalg.norm(recon - verts[test], axis=-1).max() * 1e3),
        "heldout_joint_err_mm_median": float(np.median(joint_err) * 1e3),
        "heldout_joint_err_mm_max": float(joint_err.max() * 1e3),
        "heldout_joint_err_mm_max_per_joint": dict(zip(SMPL24, (joint_err.max(0) * 1e3).round(2).tolist())),
        "heldout_coco_err_mm_max": float(np.linalg.norm(
            np.einsum("kv,nvc->nkc", coco_regressor, verts[test]) - coco_t[test], axis=-1).max() * 1e3),
        "tpose_rotation_deg": {
            name: float(np.degrees(np.arccos(np.clip((np.trace(rot[SMPL24.index(name)]) - 1) / 2, -1, 1))))
            for name in ("left_shoulder", "right_shoulder", "left_elbow", "right_elbow")},
    }
    data = BodyModelData(
        v_template=v_template, shapedirs=shapedirs, posedirs=np.zeros((len(kept), 3, 207)),
        J_regressor=J_regressor, weights=weights, parents=np.array(SMPL24_PARENTS, dtype=np.int64), faces=faces,
        coco_regressor=coco_regressor, name="ringcap-anny", gender="neutral",
    )
    return data, report


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--out", type=Path, required=True, help="output .npz")
    parser.add_argument("--shapes", type=int, default=400, help="sampled anny phenotypes (80%% fit, 20%% held out)")
    parser.add_argument("--betas", type=int, default=16)
    parser.add_argument("--vertices", type=int, default=7000, help="target vertex count after decimation")
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args(argv)
    data, report = build(args.shapes, args.betas, args.vertices, args.seed)
    save_body_model(data, args.out)
    report["file_bytes"] = args.out.stat().st_size
    write_text(args.out.with_suffix(".build.json"), json.dumps(report, indent=2) + "\n")


if __name__ == "__main__":
    main()
