"""Train the demo person detector on synthetic bouts and export it with the YOLOX ONNX contract.

``python -m ringcap.training.train_detector --bouts 'DIR/*' --out src/ringcap/models/assets/ringcap_detector.onnx``

The first model: 24 bouts made by ``ringcap synth --out DIR/sN --bout-id sN --seed N --seconds 4 --fps 10
--cameras 4`` for N = 3000..3023 (none of them a demo bout), then
``--every 1 --epochs 8 --input-hw 480 640 --overlap-weight 3`` (frames where one boxer is partly hidden behind the
other drawn 3x as often).

The shipped model (see ``PROVENANCE.md``) is a fine-tune of that one: ``--init`` its ``.onnx`` (the folded weights
load into :class:`TinyDetector`) ``--freeze-bn --lr 1e-3 --epochs 3 --every 1 --overlap-weight 3 --input-hw 480 640``
on those 24 bouts and 36 with a referee and people outside the ring (``--referee --n-outside 3 --seconds 4 --fps
10`` for seeds 5000-5015, ``--referee --n-outside K --seconds 8 --fps 5`` with K = 2 + seed mod 4 for seeds
5016-5035). ``--randomise`` (:mod:`ringcap.training.randomise`: background replacement outside the person masks,
person colours, colour jitter, blur, sensor noise, JPEG, portrait and landscape windows) and ``--max-minutes`` (the
one-cycle schedule runs on the elapsed share of the budget when that is larger) are there for real footage; the
shipped model uses neither. Its ``.train.json`` records the bouts' settings, the data and the training.

CenterNet-style targets at stride 8: a Gaussian objectness peak at each box centre (focal loss), and in the 3x3
cells around it the YOLOX regression (centre offset from the cell in cells, log width and height in cells, L1).
Augmentation: horizontal flip, scale 0.75-1.3 with shift (pad 114), brightness/contrast. The export wraps the net
in :class:`ringcap.training.nets.YoloxContract`: output (1, N, 6), raw YOLOX layout, ``strides = [8]``.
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

from ringcap.detect.detector import PAD_VALUE
from ringcap.eval.tracking import box_iou
from ringcap.models import SHIPPED_MODELS
from ringcap.training.data import DetectorSamples, detector_samples
from ringcap.training.nets import TinyDetector, YoloxContract, export_onnx, freeze_batchnorm, load_onnx_weights
from ringcap.training.randomise import RandomiseSettings, randomise_frame
from ringcap.training.train_pose import one_cycle_lr

log = logging.getLogger("ringcap.training.train_detector")
INPUT_HW = (256, 320)  # default network input (h, w) px; --input-hw overrides
STRIDE = 8
OVERLAP_IOU = 0.3  # boxes overlapping this much: one boxer partly hidden behind the other


def augment(samples: DetectorSamples, idx: np.ndarray, rng: np.random.Generator,
            randomise: RandomiseSettings | None = None) -> tuple[np.ndarray, list[np.ndarray]]:
    """Images ``idx`` -> (B, H, W, 3) uint8 and their boxes, through ``randomise`` (domain randomisation, see
    :func:`ringcap.training.randomise.randomise_frame`) when given, then flip, scale, shift, brightness."""
    H, W = samples.images.shape[1:3]
    images = np.empty((len(idx), H, W, 3), np.uint8)
    boxes = []
    for n, i in enumerate(idx):
        source, b = samples.images[i], samples.boxes[i].astype(np.float64)
        if randomise is not None:
            source, rb = randomise_frame(source, samples.person_masks(i), b, (H, W), rng, randomise)
            b = rb.astype(np.float64)
        s = rng.uniform(0.75, 1.3)
        A = np.array([[s, 0, rng.uniform(-0.2, 0.2) * W + (1 - s) * W / 2],
                      [0, s, rng.uniform(-0.15, 0.15) * H + (1 - s) * H / 2]])
        if rng.random() < 0.5:
            A = np.array([[-1, 0, W], [0, 1, 0]], np.float64) @ np.vstack([A, [0, 0, 1]])
        img = cv2.warpAffine(source, A, (W, H), borderValue=(PAD_VALUE,) * 3)
        images[n] = np.clip(img.astype(np.float32) * rng.uniform(0.75, 1.25) + rng.uniform(-20, 20), 0, 255)
        corners = np.stack([b[:, [0, 1]], b[:, [2, 3]]], axis=1) @ A[:, :2].T + A[:, 2]
        bb = np.concatenate([corners.min(axis=1), corners.max(axis=1)], axis=1)
        bb[:, [0, 2]] = bb[:, [0, 2]].clip(0, W)
        bb[:, [1, 3]] = bb[:, [1, 3]].clip(0, H)
        big = ((bb[:, 2] - bb[:, 0]) > 4) & ((bb[:, 3] - bb[:, 1]) > 6)
        boxes.append(bb[big])
    return images, boxes


def targets(boxes: list[np.ndarray], input_hw: tuple[int, int]) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Boxes per image -> heat (B, 1, h, w), regression (B, 4, h, w), regression weight (B, 1, h, w)."""
    h, w = input_hw[0] // STRIDE, input_hw[1] // STRIDE
    B = len(boxes)
    heat = np.zeros((B, 1, h, w), np.float32)
    reg = np.zeros((B, 4, h, w), np.float32)
    wt = np.zeros((B, 1, h, w), np.float32)
    ys, xs = np.mgrid[0:h, 0:w].astype(np.float32)
    for n, bb in enumerate(boxes):
        # Larger boxes first so a smaller (nearer the camera, less visible) person's cells win where they meet.
        for x0, y0, x1, y1 in sorted(bb, key=lambda b: -(b[2] - b[0]) * (b[3] - b[1])):
            cx, cy = (x0 + x1) / 2 / STRIDE, (y0 + y1) / 2 / STRIDE
            bw, bh = (x1 - x0) / STRIDE, (y1 - y0) / STRIDE
            sigma = max(0.6, 0.15 * min(bw, bh))
            ix, iy = int(cx), int(cy)
            heat[n, 0] = np.maximum(heat[n, 0], np.exp(-((xs - (ix + 0.5)) ** 2 + (ys - (iy + 0.5)) ** 2)
                                                       / (2 * sigma ** 2)))
            heat[n, 0, min(iy, h - 1), min(ix, w - 1)] = 1.0
            for gy in range(max(iy - 1, 0), min(iy + 2, h)):
                for gx in range(max(ix - 1, 0), min(ix + 2, w)):
                    reg[n, :, gy, gx] = (cx - gx, cy - gy, np.log(bw), np.log(bh))
                    wt[n, 0, gy, gx] = 1.0 if (gx, gy) == (ix, iy) else 0.5
    return heat, reg, wt


def focal_loss(logits: torch.Tensor, heat: torch.Tensor) -> torch.Tensor:
    """CenterNet's penalty-reduced focal loss, normalised by the number of peaks."""
    p = torch.sigmoid(logits).clamp(1e-4, 1 - 1e-4)
    pos = (heat >= 1.0).float()
    pos_loss = -torch.log(p) * (1 - p) ** 2 * pos
    neg_loss = -torch.log(1 - p) * p ** 2 * (1 - heat) ** 4 * (1 - pos)
    return (pos_loss.sum() + neg_loss.sum()) / pos.sum().clamp(min=1.0)


def overlap_weights(boxes: list[np.ndarray], weight: float, min_iou: float = OVERLAP_IOU) -> np.ndarray:
    """(S,) sampling probabilities: images where two persons' boxes overlap by more than ``min_iou`` (one boxer
    partly hidden behind the other, the detector's hardest case) are drawn ``weight`` times as often."""
    w = np.ones(len(boxes))
    for i, b in enumerate(boxes):
        if len(b) > 1:
            iou = box_iou(b.astype(np.float64), b.astype(np.float64)) - np.eye(len(b))
            if iou.max() > min_iou:
                w[i] = weight
    return w / w.sum()


def load_init(init: Path, freeze_bn: bool = False) -> tuple[TinyDetector, bool]:
    """Starting weights -> (net, BatchNorms frozen): a ``.pt`` state dict a run saved (``freeze_bn``: one saved by
    a fine-tune of an ``.onnx``, whose BatchNorms are folded), or an exported ``.onnx`` (folded BatchNorms, see
    :func:`ringcap.training.nets.load_onnx_weights`)."""
    net = TinyDetector()
    if init.suffix == ".onnx":
        load_onnx_weights(net, init)
        return net, True
    net.load_state_dict(torch.load(init, map_location="cpu"))
    return net, freeze_bn


def train(samples: DetectorSamples, epochs: int, batch: int, lr: float, seed: int,
          init: Path | None = None, overlap_weight: float = 1.0, randomise: RandomiseSettings | None = None,
          max_seconds: float | None = None, freeze_bn: bool = False) -> tuple[TinyDetector, int]:
    """-> (net in eval mode, steps taken). ``max_seconds``: the one-cycle schedule runs on
    max(step share, time share) and ends when either is spent."""
    rng = np.random.default_rng(seed)
    draw = overlap_weights(samples.boxes, overlap_weight)
    torch.manual_seed(seed)
    net, frozen_bn = load_init(init, freeze_bn) if init is not None else (TinyDetector(), False)
    opt = torch.optim.AdamW(net.parameters(), lr=lr, weight_decay=1e-4)
    steps_per_epoch = len(samples.images) // batch
    total_steps = epochs * steps_per_epoch
    sched = torch.optim.lr_scheduler.OneCycleLR(opt, lr, total_steps=total_steps, pct_start=0.15) \
        if max_seconds is None else None
    net.train()
    if frozen_bn:
        freeze_batchnorm(net)
    start = time.time()
    taken = 0
    for epoch in range(epochs):
        order = rng.choice(len(samples.images), len(samples.images), p=draw) if overlap_weight != 1.0 \
            else rng.permutation(len(samples.images))
        total = 0.0
        for step in range(steps_per_epoch):
            if sched is None:
                progress = max(taken / total_steps, (time.time() - start) / max_seconds)  # type: ignore[operator]
                if progress >= 1.0:
                    break
                for group in opt.param_groups:
                    group["lr"] = one_cycle_lr(progress, lr)
            images, boxes = augment(samples, order[step * batch:(step + 1) * batch], rng, randomise)
            heat, reg, wt = (torch.from_numpy(a) for a in targets(boxes, samples.images.shape[1:3]))
            out = net(torch.from_numpy(images).permute(0, 3, 1, 2).float())
            l_reg = (F.l1_loss(out[:, :4], reg, reduction="none") * wt).sum() / wt.sum().clamp(min=1.0)
            loss = focal_loss(out[:, 4:5], heat) + l_reg
            opt.zero_grad()
            loss.backward()
            opt.step()
            if sched is not None:
                sched.step()
            total += loss.item()
            taken += 1
            if taken % 50 == 0:
                log.info("step %d loss %.4f (%.0f s)", taken, loss.item(), time.time() - start)
        log.info("epoch %d/%d loss %.4f (%.0f s)", epoch + 1, epochs, total / max(steps_per_epoch, 1),
                 time.time() - start)
        if max_seconds is not None and time.time() - start >= max_seconds:
            break
    return net.eval(), taken


def bout_settings(bouts: list[Path]) -> dict[str, dict]:
    """What each synthetic training bout was made with (its ``bout.json``: seed, fps, frames, cameras)."""
    out = {}
    for bout in bouts:
        meta = json.loads((bout / "bout.json").read_text(encoding="utf-8"))
        out[bout.name] = {"seed": meta.get("seed"), "fps": meta.get("fps"), "frames": meta.get("frames"),
                          "cameras": len(meta.get("cameras", []))}
    return out


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--bouts", required=True, help="glob of synthetic bout directories")
    parser.add_argument("--out", type=Path, default=SHIPPED_MODELS / "ringcap_detector.onnx")
    parser.add_argument("--epochs", type=int, default=6)
    parser.add_argument("--batch", type=int, default=16)
    parser.add_argument("--every", type=int, default=2, help="use every n-th frame of each video")
    parser.add_argument("--lr", type=float, default=4e-3)
    parser.add_argument("--threads", type=int, default=2)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--overlap-weight", type=float, default=1.0,
                        help="draw images where two persons overlap (IoU > 0.3) this many times as often")
    parser.add_argument("--init", type=Path,
                        help="start from these weights (a .pt state dict a run saved, or an exported .onnx)")
    parser.add_argument("--randomise", action="store_true",
                        help="domain randomisation (ringcap.training.randomise) on every drawn image")
    parser.add_argument("--max-minutes", type=float, help="end the schedule early after this much training")
    parser.add_argument("--freeze-bn", action="store_true",
                        help="keep BatchNorms frozen (an --init .pt from a fine-tune of an .onnx: folded BatchNorms)")
    parser.add_argument("--recipe", default="", help="free text recorded in the .train.json (how bouts were made)")
    parser.add_argument("--input-hw", type=int, nargs=2, default=INPUT_HW, metavar=("H", "W"),
                        help="network input, px (multiples of 32)")
    args = parser.parse_args(argv)
    logging.basicConfig(level=logging.INFO, format="%(asctime)s %(message)s")
    torch.set_num_threads(args.threads)
    cv2.setNumThreads(1)
    bouts = sorted(Path(p) for p in glob.glob(args.bouts))
    input_hw = tuple(args.input_hw)
    if input_hw[0] % 32 or input_hw[1] % 32:
        parser.error(f"--input-hw must be multiples of 32, got {input_hw}")
    samples = detector_samples(bouts, input_hw, args.every, with_masks=args.randomise)
    log.info("%d images from %d bouts", len(samples.images), len(bouts))
    start = time.time()
    randomise = RandomiseSettings() if args.randomise else None
    net, steps = train(samples, args.epochs, args.batch, args.lr, args.seed, args.init, args.overlap_weight,
                       randomise, args.max_minutes * 60 if args.max_minutes else None, args.freeze_bn)
    torch.save(net.state_dict(), args.out.with_suffix(".pt"))
    seconds = time.time() - start
    export_onnx(YoloxContract(net), torch.zeros(1, 3, *input_hw), args.out, "output", dynamic_batch=False)
    info = {"bouts": [b.name for b in bouts], "bout_settings": bout_settings(bouts), "images": len(samples.images),
            "epochs": args.epochs,
            "batch": args.batch, "lr": args.lr, "seed": args.seed, "init": str(args.init) if args.init else None,
            "overlap_weight": args.overlap_weight,
            "freeze_bn": args.freeze_bn or bool(args.init and args.init.suffix == ".onnx"), "steps": steps,
            "max_minutes": args.max_minutes,
            "randomise": dataclasses.asdict(randomise) if randomise else None,
            "targets": "every rendered person (boxers, referee, people outside the ring) with >= 150 mask px",
            "recipe": args.recipe or None,
            "train_seconds": round(seconds),
            "input_hw": list(input_hw), "strides": [STRIDE], "torch": torch.__version__}
    args.out.with_suffix(".train.json").write_text(json.dumps(info, indent=1))
    log.info("wrote %s (%.0f s training)", args.out, seconds)


if __name__ == "__main__":
    main()
