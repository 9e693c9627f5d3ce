"""Domain randomisation of training images (detector frames, pose crops): a first step from the synthetic ring
toward real footage, applied at training time to the renders, seeded by the caller's ``numpy`` generator.

* :func:`replace_background` -- everything outside the persons' masks becomes a procedural texture
  (:func:`procedural_texture`: smooth noise, stripes, checkerboards, gradients, blotches), so the detector cannot
  lean on the synthetic ring, floor and walls;
* :func:`shift_person_colours` -- per-person hue / saturation / brightness shifts inside each mask (clothing and
  skin colours the renderer does not make);
* :func:`jitter_colour` -- global brightness, contrast, gamma, hue and saturation;
* :func:`blur` (Gaussian or linear motion blur), :func:`sensor_noise` (Gaussian read noise plus signal-dependent
  shot noise), :func:`jpeg` (re-encoding at a low quality);
* :func:`crop_letterbox` -- a random window of the frame (portrait-shaped on request: real footage is often filmed
  upright) letterboxed to the network input the way the detector stage does, with the boxes carried along.

Images are (H, W, 3) uint8 BGR; masks (H, W) bool; boxes (M, 4) float px (x0, y0, x1, y1, pixel edges).
Nothing here reads files or global state: the same generator state gives the same output.
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

from ringcap.detect.detector import letterbox

TEXTURES = ("noise", "stripes", "checker", "gradient", "blotches")


@dataclass(frozen=True)
class RandomiseSettings:
    """Probability of each transform per image (0 turns it off) and its strength."""

    background_p: float = 0.5  # replace the background (needs masks)
    person_colour_p: float = 0.3  # shift each person's colours (needs masks)
    colour_p: float = 0.8  # global colour jitter
    blur_p: float = 0.25
    noise_p: float = 0.3
    jpeg_p: float = 0.3
    crop_p: float = 0.4  # random window letterboxed to the input (else the whole frame)
    portrait_p: float = 0.3  # of the crops: a portrait-shaped window (9:16)
    min_crop_scale: float = 0.45  # the window's height as a share of the frame's, at least
    jpeg_quality: tuple[int, int] = (15, 60)
    max_blur_px: int = 9  # motion-blur kernel length / Gaussian kernel size at most, px

    def __post_init__(self) -> None:
        for name in ("background_p", "person_colour_p", "colour_p", "blur_p", "noise_p", "jpeg_p", "crop_p",
                     "portrait_p"):
            if not 0.0 <= getattr(self, name) <= 1.0:
                raise ValueError(f"RandomiseSettings.{name} must lie in [0, 1], got {getattr(self, name)}")
        if not 0.1 <= self.min_crop_scale <= 1.0:
            raise ValueError(f"RandomiseSettings.min_crop_scale must lie in [0.1, 1], got {self.min_crop_scale}")


def procedural_texture(hw: tuple[int, int], rng: np.random.Generator, kind: str | None = None) -> np.ndarray:
    """A random (H, W, 3) uint8 texture of ``kind`` (one of ``TEXTURES``; None: drawn at random)."""
    h, w = hw
    kind = kind if kind is not None else TEXTURES[int(rng.integers(len(TEXTURES)))]
    c0, c1 = rng.uniform(0, 255, 3), rng.uniform(0, 255, 3)
    if kind == "noise":  # smooth value noise: a few octaves of upsampled random grids
        t = np.zeros((h, w), np.float32)
        for octave in range(int(rng.integers(1, 4))):
            cells = int(rng.integers(2, 12)) * 2 ** octave
            grid = rng.random((cells, max(2, cells * w // max(h, 1)))).astype(np.float32)
            t += cv2.resize(grid, (w, h), interpolation=cv2.INTER_CUBIC) / 2 ** octave
        t = (t - t.min()) / max(float(np.ptp(t)), 1e-6)
    elif kind == "stripes":
        period = rng.uniform(6, max(8.0, min(h, w) / 3))
        angle = rng.uniform(0, np.pi)
        ys, xs = np.mgrid[0:h, 0:w].astype(np.float32)
        phase = (xs * np.cos(angle) + ys * np.sin(angle)) / period
        t = (np.sin(2 * np.pi * phase) > rng.uniform(-0.5, 0.5)).astype(np.float32)
    elif kind == "checker":
        size = int(rng.integers(6, max(7, min(h, w) // 4)))
        ys, xs = np.mgrid[0:h, 0:w]
        t = (((xs // size) + (ys // size)) % 2).astype(np.float32)
    elif kind == "gradient":
        angle = rng.uniform(0, 2 * np.pi)
        ys, xs = np.mgrid[0:h, 0:w].astype(np.float32)
        t = xs * np.cos(angle) + ys * np.sin(angle)
        t = (t - t.min()) / max(float(np.ptp(t)), 1e-6)
    elif kind == "blotches":  # random filled shapes over a flat colour (furniture, posters, people-sized blobs)
        out = np.empty((h, w, 3), np.uint8)
        out[:] = c0.astype(np.uint8)
        for _ in range(int(rng.integers(3, 15))):
            colour = tuple(float(v) for v in rng.uniform(0, 255, 3))
            x0, y0 = int(rng.integers(0, w)), int(rng.integers(0, h))
            x1, y1 = x0 + int(rng.integers(5, max(6, w // 3))), y0 + int(rng.integers(5, max(6, h // 2)))
            if rng.random() < 0.5:
                cv2.rectangle(out, (x0, y0), (x1, y1), colour, -1)
            else:
                box = (((x0 + x1) / 2, (y0 + y1) / 2), (float(x1 - x0), float(y1 - y0)), float(rng.uniform(0, 180)))
                cv2.ellipse(out, box, colour, -1)
        return out
    else:
        raise ValueError(f"unknown texture kind {kind!r}; known: {', '.join(TEXTURES)}")
    return np.clip(c0 + t[..., None] * (c1 - c0), 0, 255).astype(np.uint8)


def replace_background(image: np.ndarray, person_mask: np.ndarray, texture: np.ndarray) -> np.ndarray:
    """``image`` with every pixel outside ``person_mask`` (H, W) bool taken from ``texture`` (H, W, 3) uint8."""
    if person_mask.shape != image.shape[:2] or texture.shape != image.shape:
        raise ValueError(f"mask {person_mask.shape} and texture {texture.shape} must match image {image.shape}")
    return np.where(person_mask[..., None], image, texture)


def _hsv_shift(image: np.ndarray, hue: float, sat: float, val: float) -> np.ndarray:
    """Hue + ``hue`` (OpenCV units, 0..180), saturation x ``sat``, value x ``val``."""
    hsv = cv2.cvtColor(image, cv2.COLOR_BGR2HSV).astype(np.float32)
    hsv[..., 0] = (hsv[..., 0] + hue) % 180
    hsv[..., 1] = np.clip(hsv[..., 1] * sat, 0, 255)
    hsv[..., 2] = np.clip(hsv[..., 2] * val, 0, 255)
    return cv2.cvtColor(hsv.astype(np.uint8), cv2.COLOR_HSV2BGR)


def shift_person_colours(image: np.ndarray, masks: list[np.ndarray], rng: np.random.Generator) -> np.ndarray:
    """Each person's pixels (``masks``: (H, W) bool each) shifted in hue, saturation and brightness on its own."""
    out = image.copy()
    for mask in masks:
        if not mask.any():
            continue
        shifted = _hsv_shift(image, rng.uniform(0, 180), rng.uniform(0.5, 1.6), rng.uniform(0.6, 1.3))
        out[mask] = shifted[mask]
    return out


def jitter_colour(image: np.ndarray, rng: np.random.Generator) -> np.ndarray:
    """Global brightness, contrast, gamma, hue and saturation jitter."""
    out = _hsv_shift(image, rng.uniform(-12, 12), rng.uniform(0.6, 1.4), 1.0).astype(np.float32) / 255.0
    out = np.clip(out ** rng.uniform(0.7, 1.4), 0, 1)
    mean = out.mean()
    out = (out - mean) * rng.uniform(0.6, 1.4) + mean * rng.uniform(0.6, 1.3) + rng.uniform(-0.08, 0.08)
    out = out * rng.uniform(0.85, 1.15, 3)  # white balance
    return np.clip(out * 255.0, 0, 255).astype(np.uint8)


def blur(image: np.ndarray, rng: np.random.Generator, max_px: int = 9) -> np.ndarray:
    """Gaussian blur or a linear motion blur of random direction, kernel 3..``max_px`` px."""
    k = int(rng.integers(1, max(2, max_px // 2 + 1))) * 2 + 1
    if rng.random() < 0.5:
        return cv2.GaussianBlur(image, (k, k), 0)
    kernel = np.zeros((k, k), np.float32)
    kernel[k // 2] = 1.0
    rot = cv2.getRotationMatrix2D(((k - 1) / 2, (k - 1) / 2), float(rng.uniform(0, 180)), 1.0)
    line = np.asarray(cv2.warpAffine(kernel, rot, (k, k)), np.float32)
    return np.asarray(cv2.filter2D(image, -1, line / max(float(line.sum()), 1e-6)))


def sensor_noise(image: np.ndarray, rng: np.random.Generator) -> np.ndarray:
    """Gaussian read noise (sigma 2-10 of 255) plus shot noise growing with the signal."""
    x = image.astype(np.float32)
    sigma = np.sqrt(rng.uniform(2, 10) ** 2 + x * rng.uniform(0.0, 0.3))
    return np.clip(x + rng.standard_normal(x.shape).astype(np.float32) * sigma, 0, 255).astype(np.uint8)


def jpeg(image: np.ndarray, quality: int) -> np.ndarray:
    """``image`` through JPEG encoding at ``quality`` (1..100) and back."""
    ok, buf = cv2.imencode(".jpg", image, [cv2.IMWRITE_JPEG_QUALITY, int(quality)])
    if not ok:
        raise ValueError("JPEG encoding failed")
    decoded = cv2.imdecode(buf, cv2.IMREAD_COLOR)
    if decoded is None:
        raise ValueError("JPEG decoding failed")
    return np.asarray(decoded)


def crop_letterbox(image: np.ndarray, boxes: np.ndarray, out_hw: tuple[int, int], rng: np.random.Generator,
                   portrait: bool = False, min_scale: float = 0.45, min_visible: float = 0.4
                   ) -> tuple[np.ndarray, np.ndarray]:
    """A random window of ``image`` letterboxed (right/bottom padding, as the detector stage) to ``out_hw``
    -> (image (H, W, 3) uint8, boxes (M', 4) input px). ``portrait``: the window is 9:16 (width:height).

    Boxes are clipped to the window; a box keeping less than ``min_visible`` of its area, or smaller than 4 x 6
    input px, is dropped (a sliver at the edge is no target).
    """
    h, w = image.shape[:2]
    aspect = 9 / 16 if portrait else w / h  # window width / height
    ch = rng.uniform(min_scale, 1.0) * h
    cw = ch * aspect
    if cw > w:
        cw, ch = w, w / aspect
    x0, y0 = rng.uniform(0, w - cw), rng.uniform(0, h - ch)
    xi, yi = int(round(x0)), int(round(y0))
    window = image[yi:yi + max(1, int(round(ch))), xi:xi + max(1, int(round(cw)))]
    boxed, r, _ = letterbox(window, out_hw)
    out_boxes = np.zeros((0, 4), np.float32)
    if len(boxes):
        b = boxes.astype(np.float64) - [xi, yi, xi, yi]
        area = (b[:, 2] - b[:, 0]) * (b[:, 3] - b[:, 1])
        c = b.copy()
        c[:, [0, 2]] = c[:, [0, 2]].clip(0, window.shape[1])
        c[:, [1, 3]] = c[:, [1, 3]].clip(0, window.shape[0])
        kept = (c[:, 2] - c[:, 0]) * (c[:, 3] - c[:, 1])
        c *= r
        ok = (kept >= min_visible * np.maximum(area, 1e-9)) & ((c[:, 2] - c[:, 0]) > 4) & ((c[:, 3] - c[:, 1]) > 6)
        out_boxes = c[ok].astype(np.float32)
    return boxed, out_boxes


def randomise_frame(image: np.ndarray, masks: list[np.ndarray], boxes: np.ndarray, out_hw: tuple[int, int],
                    rng: np.random.Generator, settings: RandomiseSettings = RandomiseSettings()
                    ) -> tuple[np.ndarray, np.ndarray]:
    """One detector training frame through the randomisation -> (image ``out_hw`` uint8, boxes input px).

    ``masks``: every rendered person's (H, W) bool mask (the people outside the ring too: they stay people);
    ``boxes``: the target boxes, frame px. Order: background and person colours (in frame pixels, where the
    masks are exact), window and letterbox, then the camera effects (colour, blur, noise, JPEG) over the whole
    input, padding included, as a real camera and codec would not spare it.
    """
    out = image
    if masks and rng.random() < settings.background_p:
        union = np.logical_or.reduce(masks)
        out = replace_background(out, union, procedural_texture(image.shape[:2], rng))
    if masks and rng.random() < settings.person_colour_p:
        out = shift_person_colours(out, masks, rng)
    if rng.random() < settings.crop_p:
        portrait = bool(rng.random() < settings.portrait_p)
        out, boxes = crop_letterbox(out, boxes, out_hw, rng, portrait, settings.min_crop_scale)
    else:
        out, r, _ = letterbox(out, out_hw)
        boxes = (np.asarray(boxes, np.float64) * r).astype(np.float32).reshape(-1, 4)
    out = camera_effects(out, rng, settings)
    return out, boxes


def camera_effects(image: np.ndarray, rng: np.random.Generator, settings: RandomiseSettings = RandomiseSettings()
                   ) -> np.ndarray:
    """Colour jitter, blur, sensor noise and JPEG re-encoding, each with its probability (shape kept)."""
    out = image
    if rng.random() < settings.colour_p:
        out = jitter_colour(out, rng)
    if rng.random() < settings.blur_p:
        out = blur(out, rng, settings.max_blur_px)
    if rng.random() < settings.noise_p:
        out = sensor_noise(out, rng)
    if rng.random() < settings.jpeg_p:
        out = jpeg(out, int(rng.integers(settings.jpeg_quality[0], settings.jpeg_quality[1] + 1)))
    return out

