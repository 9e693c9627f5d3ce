"""The page's plots over time, per-camera table and frame scrubber, from crafted evidence."""

from __future__ import annotations

import numpy as np

from ringcap.qa.check_settings import CheckSettings
from ringcap.qa.pages import key_value_table
from ringcap.qa.scrubber import scrubber_frames
from ringcap.qa.settings import QASettings
from ringcap.qa.timeline import camera_table, timeline_section
from test_qa_checks import T, demo_evidence, demo_person


def test_scrubber_keeps_its_rate_and_its_cap() -> None:
    settings = QASettings(scrubber_fps=5.0, scrubber_max_frames=600)
    assert scrubber_frames(10, 300, 30.0, settings).tolist() == list(range(10, 310, 6))  # 10 s at 30 fps: 50 kept
    long = scrubber_frames(0, 30 * 3600, 30.0, settings)  # an hour: capped
    assert len(long) <= 600 and long[0] == 0 and np.all(np.diff(long) == np.diff(long)[0])
    assert scrubber_frames(0, 0, 30.0, settings).size == 0
    assert scrubber_frames(0, 100, 30.0, QASettings(scrubber_max_frames=0)).size == 0


def test_timeline_plots_each_measured_quantity_and_lists_the_flat_ones() -> None:
    evidence = demo_evidence(persons={0: demo_person(fit_feet_height_m=np.full(T, -0.2)), 1: demo_person()})
    section = timeline_section(evidence, CheckSettings())
    assert section is not None and section.title == "Over time"
    body = section.body_html
    # confidence + 9 person quantities: no truth here, and penetration, floor depth and lost are zero throughout
    assert body.count("class='timeseries'") == 10
    for title in ("mean keypoint confidence", "median reprojection error", "lower foot above the floor: SMPL fit",
                  "physics motion vs the SMPL fit", "root residual force"):
        assert title in body, title
    assert "Zero in every frame for every person: physics: overlap" in body and "lost tracking" in body
    assert ">-20</text>" in body  # the feet 20 cm below the floor stay in view (the axis goes below 0)
    assert "warn 0.4" in body and "warn 10" in body  # check levels drawn


def test_per_camera_figures_are_tables() -> None:
    html = key_value_table({"idf1": 0.9, "per_camera": {"cam01": {"idf1": 0.95, "n": 3}, "cam02": {"idf1": 0.8}}})
    assert "{" not in html and "<h4>per_camera</h4>" in html
    assert html.count("<tr>") == 1 + 1 + 2  # idf1 row, header, two cameras
    table = camera_table(demo_evidence())
    assert table.count("<tr") == 1 + 4 and "0.78" in table
