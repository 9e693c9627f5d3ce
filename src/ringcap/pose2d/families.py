"""The top-down pose export families ringcap reads, told apart by their ONNX outputs.

* ``heatmap`` (ViTPose, HRNet, SimpleBaseline; the shipped demo model): one output ``(B, K, h, w)`` heatmaps,
  usually at 1/4 of the input (64 x 48 for a 256 x 192 input); decoded with DARK.
* ``simcc`` (RTMPose as mmdeploy / rtmlib export it): ``simcc_x`` ``(B, K, W * r)`` and ``simcc_y``
  ``(B, K, H * r)``, r the split ratio (2.0); named so, or the first two outputs in that order.

K is 17 (COCO), or 26 (Halpe) / 133 (COCO-WholeBody), whose first 17 keypoints are COCO's and are the ones read.
"""

from __future__ import annotations

from ringcap.detect.runtime import Dim, ModelIO, choose_family

POSE_FAMILIES = ("heatmap", "simcc")
KEYPOINT_COUNTS = (17, 26, 133)  # the first 17 of each are COCO-17

LAYOUTS_READ = ("heatmap: one output (B, K, h, w) (ViTPose / HRNet heatmaps); simcc: 'simcc_x' (B, K, Wx) and "
                "'simcc_y' (B, K, Hy) (RTMPose); K = 17 (COCO), 26 (Halpe) or 133 (COCO-WholeBody), input "
                "(B, 3, H, W) or (B, H, W, 3)")


def _keypoints_ok(d: Dim) -> bool:
    return not isinstance(d, int) or d in KEYPOINT_COUNTS


def simcc_outputs(io: ModelIO) -> tuple[int, int] | None:
    """Indices of the (B, K, Wx) and (B, K, Hy) outputs: by name ``simcc_x``/``simcc_y``, else the first two."""
    names = [name for name, _ in io.outputs]
    if "simcc_x" in names and "simcc_y" in names:
        ix, iy = names.index("simcc_x"), names.index("simcc_y")
    elif len(io.outputs) >= 2:
        ix, iy = 0, 1
    else:
        return None
    sx, sy = io.outputs[ix][1], io.outputs[iy][1]
    if len(sx) == 3 and len(sy) == 3 and _keypoints_ok(sx[1]) and _keypoints_ok(sy[1]):
        return ix, iy
    return None


def fits(io: ModelIO, family: str) -> bool:
    """Whether the outputs of ``io`` have the signature of ``family``."""
    if family == "simcc":
        return simcc_outputs(io) is not None
    shape = io.outputs[0][1] if io.outputs else ()
    return family == "heatmap" and len(io.outputs) == 1 and len(shape) == 4 and _keypoints_ok(shape[1])


def pose_family(io: ModelIO, family: str) -> str:
    """The family of a pose model's graph: ``family`` checked against its outputs, or found from them (``auto``).

    An unknown signature raises :class:`StageError` naming the file, its outputs and the layouts ringcap reads."""
    return choose_family(io, family, POSE_FAMILIES, fits, "pose model", "pose", "pose2d.family", LAYOUTS_READ)
