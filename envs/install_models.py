"""Setup step: install the third-party models ringcap ships for real footage, MediaPipe BlazePose's person detector
and full-body landmark model (Apache-2.0, Google), from the mediapipe wheel on PyPI into this environment's
``share/ringcap/models/mediapipe/`` (where ``ringcap.models.resolve_model_path`` finds them by name).

    .venv/bin/python envs/install_models.py

Idempotent: files already there with the recorded SHA-256 are kept and nothing is downloaded. Otherwise it runs
``pip download --no-deps mediapipe==0.10.14`` (the last wheel that bundles the pose models) into a temporary
directory, takes the two ``.tflite`` files and the licence out of it, checks their hashes and moves them into place.
"""

from __future__ import annotations

import hashlib
import os
import subprocess
import sys
import tempfile
import zipfile
from pathlib import Path

WHEEL = "mediapipe==0.10.14"
TARGET = Path(sys.prefix) / "share" / "ringcap" / "models" / "mediapipe"
# installed name -> (member of the wheel, SHA-256 or None for the licence text)
FILES = {
    "pose_detection.tflite": ("mediapipe/modules/pose_detection/pose_detection.tflite",
                              "9ba9dd3d42efaaba86b4ff0122b06f29c4122e756b329d89dca1e297fd8f866c"),
    "pose_landmark_full.tflite": ("mediapipe/modules/pose_landmark/pose_landmark_full.tflite",
                                  "e9a5c5cb17f736fafd4c2ec1da3b3d331d6edbe8a0d32395855aeb2cdfd64b9f"),
    "LICENSE": ("mediapipe-0.10.14.dist-info/LICENSE", None),
}


def _sha256(data: bytes) -> str:
    return hashlib.sha256(data).hexdigest()


def _installed() -> bool:
    for name, (_, digest) in FILES.items():
        path = TARGET / name
        if not path.is_file() or (digest and _sha256(path.read_bytes()) != digest):
            return False
    return True


def main() -> int:
    if _installed():
        return 0
    print(f"setup: installing the BlazePose models from PyPI's {WHEEL} into {TARGET}", flush=True)
    TARGET.mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryDirectory() as tmp:
        subprocess.run([sys.executable, "-m", "pip", "download", "-q", "--no-deps", WHEEL, "-d", tmp], check=True)
        wheels = sorted(Path(tmp).glob("mediapipe-*.whl"))
        if not wheels:
            sys.exit(f"setup: pip download {WHEEL} gave no wheel for this platform")
        with zipfile.ZipFile(wheels[0]) as wheel:
            for name, (member, digest) in FILES.items():
                data = wheel.read(member)
                if digest and _sha256(data) != digest:
                    sys.exit(f"setup: {member} in {wheels[0].name} has SHA-256 {_sha256(data)}, expected {digest}")
                part = TARGET / f".{name}.part"
                part.write_bytes(data)
                os.replace(part, TARGET / name)
    return 0


if __name__ == "__main__":
    sys.exit(main())
