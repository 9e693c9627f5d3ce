"""The frame scrubber: the bout played back per camera with the 2D detections (filled, person colour) and the
triangulated joints reprojected (white-rimmed rings), as small pre-rendered JPEG frames inlined in the page.

Frames are subsampled to ``qa.scrubber_fps`` of bout time (and at most ``qa.scrubber_max_frames``), their longer side
``qa.scrubber_size_px``, so a page grows with the bout's length at a bounded rate: 4 cameras at 240 px, JPEG quality
60 and 5 frames/s are about 10 MB per bout-minute (measured on the Pose2Sim bout's portrait 1080x1920 frames).
"""

from __future__ import annotations

import math

import numpy as np

from ringcap.qa.data import BoutData
from ringcap.qa.overlays import iter_camera_frames, jpeg_data_uri
from ringcap.qa.pages import Section, _esc, json_for_script
from ringcap.qa.sections import detections_and_reprojections
from ringcap.qa.settings import QASettings

SCRUBBER_JS = """
(function(){
  var root = document.getElementById('scrubber'); if (!root) return;
  var data = JSON.parse(root.querySelector('script[type="application/json"]').textContent);
  var imgs = root.querySelectorAll('img[data-camera]'), slider = root.querySelector('input[type=range]');
  var label = root.querySelector('.scrub-label'), button = root.querySelector('button.play'), timer = null;
  function show(i){
    i = Math.max(0, Math.min(data.frames.length - 1, i)); slider.value = i;
    imgs.forEach(function(img){ img.src = data.images[img.dataset.camera][i]; });
    label.textContent = 'frame ' + data.frames[i] + ' (' + (i + 1) + '/' + data.frames.length + ')';
  }
  slider.addEventListener('input', function(){ show(+slider.value); });
  button.addEventListener('click', function(){
    if (timer) { clearInterval(timer); timer = null; button.textContent = 'play'; return; }
    button.textContent = 'pause';
    timer = setInterval(function(){ show((+slider.value + 1) % data.frames.length); }, 1000 / data.fps);
  });
  window.ringcapScrub = function(frame){
    var best = 0;
    data.frames.forEach(function(f, i){ if (Math.abs(f - frame) < Math.abs(data.frames[best] - frame)) best = i; });
    show(best);
  };
  show(0);
})();
"""


def scrubber_frames(first: int, n_frames: int, fps: float, settings: QASettings) -> np.ndarray:
    """The bout frames the scrubber keeps: every k-th so that about ``scrubber_fps`` remain per bout-second and
    at most ``scrubber_max_frames`` in all."""
    if n_frames <= 0 or settings.scrubber_max_frames == 0:
        return np.zeros(0, np.int64)
    per_second = fps / settings.scrubber_fps if fps > 0 else 1.0
    stride = max(1, int(round(per_second)), math.ceil(n_frames / settings.scrubber_max_frames))
    return np.arange(first, first + n_frames, stride, dtype=np.int64)


def scrubber_section(data: BoutData, settings: QASettings) -> Section | None:
    """Per camera, the kept frames with the detections and the reprojected joints drawn; a slider, play/pause and
    ``window.ringcapScrub(frame)`` for links from the verdict and the flagged frames. None without a rig."""
    if data.rig is None:
        return None
    if data.joints is not None and len(data.joints.frame):
        first, n = int(data.joints.frame[0]), len(data.joints.frame)
    else:
        first, n = int(data.manifest.get("first_frame") or 0), int(data.manifest.get("n_frames") or 0)
    frames = scrubber_frames(first, n, data.fps, settings)
    if frames.size == 0:
        return None
    draw = detections_and_reprojections(data)
    images: dict[str, list[str]] = {}
    figures = []
    for cam in data.rig:
        video, offset = data.video(cam.name)
        w, h = cam.image_size
        width_px = max(16, int(round(settings.scrubber_size_px * w / max(w, h))))  # the longer side capped
        uris = [jpeg_data_uri(draw(cam, f, image, width_px), settings.scrubber_jpeg_quality)  # one frame at a time
                for f, image in iter_camera_frames(video, offset, frames.tolist(), cam.image_size, cam.name)]
        images[cam.name] = uris
        name = _esc(cam.name)
        figures.append(f"<figure><img data-camera='{name}' alt='{name} scrubber frame'>"  # src set by the script
                       f"<figcaption>{name}{'' if video else ' (no video: blank frames)'}</figcaption></figure>")
    payload = {"frames": frames.tolist(), "fps": float(settings.scrubber_fps), "images": images}
    stride = int(frames[1] - frames[0]) if frames.size > 1 else 1
    kept = "Every frame" if stride == 1 else f"Every {stride}th frame"
    body = (f"<div id='scrubber' class='scrubber'><p class='muted'>{kept}, played at "
            f"{settings.scrubber_fps:g} frames/s. Filled dots: 2D detections in their person's colour (grey: not "
            f"associated); white-rimmed rings: triangulated joints reprojected. Click a verdict reason's frames or a "
            f"flagged row to jump here.</p>"
            f"<div class='controls'><button class='play' type='button'>play</button>"
            f"<input type='range' min='0' max='{frames.size - 1}' value='0' aria-label='frame'>"
            f"<span class='scrub-label'></span></div><div class='views'>{''.join(figures)}</div>"
            f"<script type='application/json'>{json_for_script(payload)}</script></div>")
    return Section("Frame scrubber", body)
