"""Person detection with ONNX exports of the YOLOX, RTMDet (mmdeploy) and YOLOv8 families, or with MediaPipe
BlazePose's detector through LiteRT (see :mod:`ringcap.detect.detector`, :mod:`ringcap.detect.families`,
:mod:`ringcap.detect.blazepose`)."""

from ringcap.detect.detector import (Detector, DetectorSettings, decode_grid, finish_boxes, letterbox,
                                     make_detector, postprocess)
from ringcap.detect.families import FAMILIES, detect_family
from ringcap.detect.runtime import ModelIO, model_io, open_session, resolve_model_path

__all__ = ["Detector", "DetectorSettings", "FAMILIES", "ModelIO", "decode_grid", "detect_family", "finish_boxes",
           "letterbox", "make_detector", "model_io", "postprocess", "open_session", "resolve_model_path"]
