"""Build one bout x camera set's QA: the metrics document and its HTML page."""

from __future__ import annotations

import json
import os
from typing import Any, Mapping, Sequence

from ringcap.qa.checks import run_checks, verdict
from ringcap.qa.data import QAInputs, load_bout_data
from ringcap.qa.evidence import FloorPlane, floor_plane_at, gather_evidence
from ringcap.qa.metrics import assemble_metrics, benchmark_seconds
from ringcap.qa.pages import Section, render_bout_page
from ringcap.qa.scrubber import SCRUBBER_JS, scrubber_section
from ringcap.qa.sections import SECTION_BUILDERS, SectionBuilder, build_sections
from ringcap.qa.settings import QASettings
from ringcap.qa.timeline import camera_section, timeline_section
from ringcap.qa.viewer import viewer_script

PathLike = str | os.PathLike[str]


def _read_json(path: PathLike) -> dict[str, Any]:
    with open(path, encoding="utf-8") as fh:
        return json.load(fh)


def ingest_metrics(manifest: Mapping[str, Any]) -> dict[str, Any]:
    return {"n_frames": manifest.get("n_frames"), "fps": manifest.get("fps"),
            "n_cameras": len(manifest.get("cameras", {})), "n_boxers": manifest.get("n_boxers")}


def read_truth_joints(directory: PathLike | None):
    """(frames, person ids, (F, G, 17, 3) m) of a synthetic bout's true joints, or None without them."""
    if not directory or not os.path.isfile(os.path.join(directory, "joints3d.parquet")):
        return None
    from ringcap.triangulate.metrics import read_ground_truth_joints

    gt = read_ground_truth_joints(directory)
    return gt.frame, gt.person_id, gt.points


def build_bout_qa(bout: str, camset: str, manifest_path: PathLike, stage_metric_paths: Mapping[str, PathLike],
                  stage_benchmarks: Mapping[str, Sequence[PathLike]],
                  extra_sections: Sequence[Section] = (), inputs: QAInputs | None = None,
                  settings: QASettings = QASettings(),
                  builders: Sequence[SectionBuilder] = SECTION_BUILDERS,
                  ground_truth_dir: PathLike | None = None,
                  floor: FloorPlane | None = None) -> tuple[dict[str, Any], str]:
    """Return ``(metrics, page_html)`` for one bout x camera set.

    ``inputs`` names the stage tables the page draws from (overlays, heatmaps, flagged frames, the 3D view); with
    only the manifest, the page shows the metrics and run times. The metrics carry the checks' ``verdict``
    (``{"status": "ok" | "warn" | "fail", "reasons": [...]}``) and every ``checks`` finding;
    ``ground_truth_dir`` (a synthetic bout's) adds the 3D error against the truth over time; ``floor`` is the plane
    the feet checks measure from (the ground stage's; default: z = ``settings.floor_z_m``).
    """
    manifest = _read_json(manifest_path)
    stage_metrics: dict[str, dict[str, Any]] = {"ingest": ingest_metrics(manifest)}
    for stage, path in stage_metric_paths.items():
        stage_metrics.setdefault(stage, {}).update(_read_json(path))
    seconds = {stage: benchmark_seconds(paths) for stage, paths in stage_benchmarks.items() if paths}
    metrics = assemble_metrics(bout, camset, stage_metrics, seconds)
    data = load_bout_data(bout, camset, inputs or QAInputs(manifest_path), metrics)
    evidence = gather_evidence(data, floor or floor_plane_at(settings.floor_z_m), read_truth_joints(ground_truth_dir))
    findings = run_checks(evidence, metrics["stages"], settings.checks)
    metrics["verdict"] = verdict(findings)
    metrics["checks"] = [f.as_json() for f in findings]
    sections = [*build_sections(data, settings, builders), *extra_sections]
    own = [s for s in (camera_section(evidence), scrubber_section(data, settings),
                       timeline_section(evidence, settings.checks)) if s is not None]
    sections = sections[:2] + own + sections[2:]  # after the manifest and the stage metrics
    scripts = [viewer_script()] if any("ringcap-viewer" in s.body_html for s in sections) else []
    if any(s.title == "Frame scrubber" for s in sections):
        scripts.append(SCRUBBER_JS)
    return metrics, render_bout_page(metrics, sections, scripts)
