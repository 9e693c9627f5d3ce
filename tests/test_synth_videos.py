"""Blank-video synthetic bouts (``SynthSettings.videos = "blank"``): the same ground truth as a rendered bout,
grey videos of the same size and length, and a refusal where the video 2D source would read them."""

from __future__ import annotations

import json

import cv2
import numpy as np
import pyarrow.parquet as pq
import pytest

from ringcap.body import load_body_model
from ringcap.errors import ConfigError
from ringcap.io.sheet import Bout, check_synthetic_sources
from ringcap.synth.bout import BLANK_GREY, SynthSettings, synthesize_bout


def _settings(videos: str) -> SynthSettings:
    return SynthSettings("tiny", seed=4, seconds=0.5, n_cameras=2, width=96, height=72, videos=videos)


@pytest.fixture(scope="module")
def bouts(tmp_path_factory):
    root, body = tmp_path_factory.mktemp("synth_videos"), load_body_model()
    return (synthesize_bout(_settings("rendered"), root / "rendered", body=body),
            synthesize_bout(_settings("blank"), root / "blank", body=body))


def _frames(path) -> list[np.ndarray]:
    cap, frames = cv2.VideoCapture(str(path)), []
    ok, frame = cap.read()
    while ok:
        frames.append(frame)
        ok, frame = cap.read()
    cap.release()
    return frames


def test_blank_bout_has_the_rendered_bouts_ground_truth(bouts):
    rendered, blank = bouts
    for name in ("smpl", "joints3d", "keypoints2d"):
        a, b = pq.read_table(getattr(rendered, name)), pq.read_table(getattr(blank, name))
        assert a.equals(b), f"{name} differs between the rendered and the blank bout"
    kp = pq.read_table(blank.keypoints2d).to_pydict()
    assert any(any(v) for v in kp["visible"]), "nobody visible: the id and depth renders did not run"
    assert max(kp["mask_area_px"]) > 0


def test_blank_videos_are_grey_frames_of_the_cameras_size_and_count(bouts):
    rendered, blank = bouts
    for cam in rendered.videos:
        colour, grey = _frames(rendered.videos[cam]), _frames(blank.videos[cam])
        assert len(grey) == len(colour) == 15
        assert grey[0].shape == colour[0].shape == (72, 96, 3)
        # flat, near the grey written (mp4v's YUV 4:2:0 round trip moves a flat grey by a few levels)
        assert grey[3].reshape(-1, 3).std(axis=0).max() < 1.0 and np.abs(grey[3].astype(int) - BLANK_GREY).max() <= 8
        assert colour[3].std() > 5.0  # the rendered one has a picture
    manifest = json.loads(blank.manifest.read_text(encoding="utf-8"))
    assert manifest["settings"]["videos"] == "blank"
    assert "videos" not in json.loads(rendered.manifest.read_text(encoding="utf-8"))["settings"]


def _bout(source2d: str) -> Bout:
    return Bout("b1", source2d, ("c1", "c2"), {}, {}, "openpose", "cal.toml", "toml", 30.0, {"c1": 0, "c2": 0}, 2,
                None, ("all",), 1)


def test_blank_videos_are_refused_by_the_video_source_and_by_validation():
    with pytest.raises(ConfigError, match="bout 'b1'.*videos is 'blank'.*source2d is 'video'"):
        check_synthetic_sources({"b1": {"videos": "blank"}}, {"b1": _bout("video")})
    check_synthetic_sources({"b1": {"videos": "blank"}}, {"b1": _bout("ground_truth")})
    check_synthetic_sources({"b1": {"videos": "rendered"}}, {"b1": _bout("video")})
    with pytest.raises(ConfigError, match="videos must be one of"):
        _settings("none").validate()
