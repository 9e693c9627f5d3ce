"""Train the demo 2D pose model on synthetic bouts and export it with the ViTPose contract.

``python -m ringcap.training.train_pose --bouts 'DIR/*' --out src/ringcap/models/assets/ringcap_pose.onnx``

Samples: one crop per person and frame of each bout (see :mod:`ringcap.training.data`), augmented by scale, shift,
rotation, horizontal flip (left/right swapped with ``COCO17_FLIP``) and brightness/contrast. Loss: binary cross
entropy against Gaussian heatmaps (sigma 2 px at 64x48), weight 1 for visible joints, 0.5 for joints inside the
image but occluded, 0 outside. AdamW with a one-cycle schedule over ``--steps`` batches (ended early, on the same
schedule, after ``--max-minutes``); CPU, two threads. With ``--eval-bouts`` the exported model is scored through the
stage's own path (:func:`ringcap.pose2d.pose_camera` on the true boxes) and the PCK figures are written to the
``.train.json`` provenance file beside the model.

The shipped model (see ``PROVENANCE.md``) fine-tunes the first one (``--init`` its ``.onnx``: folded weights, frozen
BatchNorms; ``--steps 1500 --batch 16 --lr 1e-3``) on the detector's 60 bouts, whose crops include every rendered
person (the referee and the people outside the ring too). ``--randomise`` adds crops from imperfect boxes (wider
shift and zoom: the detector's boxes on real footage are not the mask boxes), per-crop colour shifts and the camera
effects of :mod:`ringcap.training.randomise` (colour, blur, sensor noise, JPEG); the shipped model does not use it.
"""

from __future__ import annotations

import argparse
import dataclasses
import glob
import json
import logging
import time
from pathlib import Path

import cv2
import numpy as np
import torch
from torch.nn import functional as F

from ringcap.joints import COCO17_FLIP
from ringcap.models import SHIPPED_MODELS
from ringcap.pose2d.crop import normalize_crops
from ringcap.training.data import STORE_PADDING, PoseSamples, pose_samples
from ringcap.training.nets import (STRIDE8_TARGET_SHIFT, PoseContract, TinyPose, export_onnx, freeze_batchnorm,
                                   load_onnx_weights)
from ringcap.training.randomise import RandomiseSettings, camera_effects, jitter_colour

log = logging.getLogger("ringcap.training.train_pose")
INPUT_HW = (256, 192)
MAP_HW = (32, 24)  # TinyPose's own stride-8 maps
SIGMA = 1.0  # at 32x24 (2 px at 64x48, mmpose's default)
PADDING = 1.25


def augment(samples: PoseSamples, idx: np.ndarray, rng: np.random.Generator,
            randomise: RandomiseSettings | None = None) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Random affine re-crops of stored crops -> crops (B, H, W, 3) uint8, xy (B, 17, 2) crop px, weights (B, 17).

    ``randomise``: boxes further off (shift up to 12 % of the crop, zoom 0.7-1.35: a detector's box, not the mask
    box), then colour jitter and the camera effects of :func:`ringcap.training.randomise.camera_effects`."""
    H, W = INPUT_HW
    crops = np.empty((len(idx), H, W, 3), np.uint8)
    xys = np.empty((len(idx), 17, 2), np.float32)
    weights = np.empty((len(idx), 17), np.float32)
    zoom_range, shift_range = ((0.7, 1.35), 0.12) if randomise is not None else ((0.8, 1.25), 0.06)
    for n, i in enumerate(idx):
        zoom = STORE_PADDING / PADDING * rng.uniform(*zoom_range)
        angle = rng.uniform(-25, 25) if rng.random() < 0.6 else 0.0
        shift = rng.uniform(-shift_range, shift_range, 2) * (W, H)
        A = np.asarray(cv2.getRotationMatrix2D((W / 2, H / 2), angle, zoom), np.float64)
        A[:, 2] += shift
        flip = rng.random() < 0.5
        if flip:
            A = np.array([[-1, 0, W - 1], [0, 1, 0]], np.float64) @ np.vstack([A, [0, 0, 1]])
        crop = cv2.warpAffine(samples.crops[i], A, (W, H), flags=cv2.INTER_LINEAR)
        gain, bias = rng.uniform(0.75, 1.25), rng.uniform(-20, 20)
        crop = np.clip(crop.astype(np.float32) * gain + bias, 0, 255).astype(np.uint8)
        if randomise is not None:
            if rng.random() < randomise.person_colour_p:
                crop = jitter_colour(crop, rng)
            crop = camera_effects(crop, rng, randomise)
        crops[n] = crop
        xy = samples.xy[i] @ A[:, :2].T + A[:, 2]
        w = np.where(samples.visible[i], 1.0, np.where(samples.in_image[i], 0.5, 0.0))
        inside = (xy[:, 0] >= 0) & (xy[:, 0] < W) & (xy[:, 1] >= 0) & (xy[:, 1] < H)
        w = w * inside
        if flip:
            xy, w = xy[list(COCO17_FLIP)], w[list(COCO17_FLIP)]
        xys[n], weights[n] = xy, w
    return crops, xys, weights


def gaussian_targets(xy_crop: np.ndarray) -> np.ndarray:
    """(B, 17, 2) crop px -> (B, 17, 32, 24) Gaussian maps at the stride-8 convention of TinyPose."""
    h, w = MAP_HW
    c = xy_crop / 8.0 + STRIDE8_TARGET_SHIFT
    ys, xs = np.arange(h, dtype=np.float32), np.arange(w, dtype=np.float32)
    gx = np.exp(-((xs[None, None] - c[..., 0:1]) ** 2) / (2 * SIGMA ** 2))
    gy = np.exp(-((ys[None, None] - c[..., 1:2]) ** 2) / (2 * SIGMA ** 2))
    return (gy[..., :, None] * gx[..., None, :]).astype(np.float32)


def one_cycle_lr(progress: float, peak: float, warmup: float = 0.15) -> float:
    """Learning rate at ``progress`` in [0, 1]: linear warm-up from peak / 25, then cosine down to peak / 1e4."""
    if progress < warmup:
        return peak * (0.04 + 0.96 * progress / warmup)
    t = (progress - warmup) / (1 - warmup)
    return peak * (1e-4 + (1 - 1e-4) * 0.5 * (1 + np.cos(np.pi * min(t, 1.0))))


def train(samples: PoseSamples, steps: int, batch: int, lr: float, seed: int, init: Path | None = None,
          max_seconds: float | None = None, log_every: int = 50, checkpoint: Path | None = None,
          randomise: RandomiseSettings | None = None) -> tuple[TinyPose, int]:
    """Up to ``steps`` AdamW steps on random batches of augmented crops -> (net in eval mode, steps taken).

    The schedule runs on progress = max(step / steps, elapsed / max_seconds), so a busy machine ends the same
    schedule early instead of overrunning the budget; ``checkpoint`` receives the weights every ``log_every`` steps.
    """
    rng = np.random.default_rng(seed)
    torch.manual_seed(seed)
    net = TinyPose()
    frozen_bn = init is not None and init.suffix == ".onnx"  # folded BatchNorms: keep them as they are
    if init is not None:
        if frozen_bn:
            load_onnx_weights(net, init)
        else:
            net.load_state_dict(torch.load(init, map_location="cpu"))
    opt = torch.optim.AdamW(net.parameters(), lr=lr, weight_decay=1e-4)
    net.train()
    if frozen_bn:
        freeze_batchnorm(net)
    start = time.time()
    order = rng.permutation(len(samples.crops))
    total, at, step = 0.0, 0, 0
    while True:
        progress = step / steps
        if max_seconds:
            progress = max(progress, (time.time() - start) / max_seconds)
        if progress >= 1.0:
            break
        for group in opt.param_groups:
            group["lr"] = one_cycle_lr(progress, lr)
        if at + batch > len(order):
            order, at = rng.permutation(len(samples.crops)), 0
        idx, at = order[at:at + batch], at + batch
        crops, xy, weights = augment(samples, idx, rng, randomise)
        x = torch.from_numpy(normalize_crops(crops))
        target = torch.from_numpy(gaussian_targets(xy))
        wt = torch.from_numpy(weights)[..., None, None]
        loss = (F.binary_cross_entropy_with_logits(net(x), target, reduction="none") * wt).mean()
        opt.zero_grad()
        loss.backward()
        opt.step()
        total += loss.item()
        step += 1
        if step % log_every == 0:
            log.info("step %d (progress %.2f) loss %.5f (%.0f s)", step, progress, total / log_every,
                     time.time() - start)
            total = 0.0
            if checkpoint is not None:
                torch.save(net.state_dict(), checkpoint)
    return net.eval(), step


def evaluate(model: Path, bout_dirs: list[Path]) -> dict[str, float]:
    """PCK of an exported model on synthetic bouts' true boxes, through the stage's door -> pck05, pck10 (means
    over cameras of each bout, then bouts) and the worst camera's."""
    from ringcap.io.ground_truth import KIND_KEYPOINTS2D, read_ground_truth
    from ringcap.pose2d import PoseSettings, pose_camera, pose_metrics
    from ringcap.track import Tracks
    from ringcap.track.stage import gt_boxes

    per_camera = []
    settings = PoseSettings(model=str(model), threads=2)
    for bout in bout_dirs:
        gt = read_ground_truth(bout / "ground_truth" / "keypoints2d.parquet", KIND_KEYPOINTS2D)
        for video in sorted((bout / "videos").glob("*.mp4")):
            f, p, b = gt_boxes(gt, video.stem)
            ok = np.isfinite(b).all(axis=1)
            tracks = Tracks(video.stem, f[ok], f[ok], p[ok], b[ok].astype(np.float32), np.ones(ok.sum(), np.float32))
            per_camera.append(pose_metrics(pose_camera(video, tracks, settings), gt, video.stem))
    return {k: float(np.mean([m[k] for m in per_camera])) for k in ("pck05", "pck10")} | {
        f"{k}_worst_camera": float(np.min([m[k] for m in per_camera])) for k in ("pck05", "pck10")}


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--bouts", required=True, help="glob of synthetic bout directories")
    parser.add_argument("--out", type=Path, default=SHIPPED_MODELS / "ringcap_pose.onnx")
    parser.add_argument("--steps", type=int, default=1200)
    parser.add_argument("--max-minutes", type=float, help="end the schedule early after this much training")
    parser.add_argument("--batch", type=int, default=32)
    parser.add_argument("--lr", type=float, default=4e-3)
    parser.add_argument("--threads", type=int, default=2)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--init", type=Path,
                        help="start from these weights (a .pt state dict a run saved, or an exported .onnx)")
    parser.add_argument("--randomise", action="store_true",
                        help="imperfect boxes and camera effects (ringcap.training.randomise) on every crop")
    parser.add_argument("--recipe", default="", help="free text recorded in the .train.json (how bouts were made)")
    parser.add_argument("--eval-bouts", help="glob of held-out synthetic bouts to score the exported model on")
    args = parser.parse_args(argv)
    logging.basicConfig(level=logging.INFO, format="%(asctime)s %(message)s")
    torch.set_num_threads(args.threads)
    cv2.setNumThreads(1)
    bouts = sorted(Path(p) for p in glob.glob(args.bouts))
    samples = pose_samples(bouts, INPUT_HW)
    log.info("%d crops from %d bouts", len(samples.crops), len(bouts))
    start = time.time()
    weights = args.out.with_suffix(".pt")  # for --init; not shipped
    net, steps = train(samples, args.steps, args.batch, args.lr, args.seed, args.init,
                       args.max_minutes * 60 if args.max_minutes else None, checkpoint=weights,
                       randomise=RandomiseSettings() if args.randomise else None)
    torch.save(net.state_dict(), weights)
    seconds = time.time() - start
    export_onnx(PoseContract(net), torch.zeros(1, 3, *INPUT_HW), args.out, "heatmaps")
    info = {"bouts": [b.name for b in bouts], "crops": len(samples.crops), "steps": steps,
            "batch": args.batch, "lr": args.lr, "seed": args.seed, "init": str(args.init) if args.init else None,
            "train_seconds": round(seconds), "max_minutes": args.max_minutes, "input_hw": list(INPUT_HW),
            "heatmap_hw": [64, 48], "padding": PADDING, "torch": torch.__version__,
            "randomise": dataclasses.asdict(RandomiseSettings()) if args.randomise else None,
            "targets": "every rendered person (boxers, referee, people outside the ring) with >= 150 mask px",
            "recipe": args.recipe or None}
    if args.eval_bouts:
        eval_bouts = sorted(Path(p) for p in glob.glob(args.eval_bouts))
        info["eval"] = {"bouts": [b.name for b in eval_bouts], "boxes": "ground truth",
                        **{k: round(v, 4) for k, v in evaluate(args.out, eval_bouts).items()}}
        log.info("eval %s", info["eval"])
    args.out.with_suffix(".train.json").write_text(json.dumps(info, indent=1))
    log.info("wrote %s (%.0f s training)", args.out, seconds)


if __name__ == "__main__":
    main()
