"""Person detection with ONNX exports of the YOLOX, RTMDet (mmdeploy) and YOLOv8 families, or with MediaPipe
BlazePose's detector through LiteRT (see :mod:`ringcap.detect.detector`, :mod:`ringcap.detect.families`,
:mod:`ringcap.detect.blazepose`)."""

from ringcap.detect.blazepose import BlazePoseBoxes
from ringcap.detect.detector import (Detector, DetectorSettings, decode_grid, finish_boxes, letterbox,
                                     postprocess)
from ringcap.detect.families import FAMILIES, detect_family
from ringcap.detect.runtime import ModelIO, model_io, open_session, resolve_model_path

__all__ = ["BlazePoseBoxes", "Detector", "DetectorSettings", "FAMILIES", "ModelIO", "decode_grid", "detect_family",
           "finish_boxes", "letterbox", "make_detector", "model_io", "postprocess", "open_session",
           "resolve_model_path"]


def make_detector(settings: DetectorSettings) -> Detector | BlazePoseBoxes:
    """The detector ``settings`` name: BlazePose's (LiteRT) for ``blazepose``, else an ONNX export's."""
    return BlazePoseBoxes(settings) if settings.is_blazepose else Detector(settings)
