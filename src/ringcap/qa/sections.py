"""The bout page's sections, one small function per stage. Each takes the bout's tables and the settings and
returns a :class:`Section`, or None when its input is absent (the stage did not run for this bout).

A later stage adds its function to :data:`SECTION_BUILDERS` (fit: SMPL joints in the 3D view and its 2D
reprojection; physics: :func:`physics_section` reads its before/after metrics already).
"""

from __future__ import annotations

from typing import Any, Callable, Mapping, Sequence

import numpy as np

from ringcap.io.ground_truth import fixed_list_to_numpy
from ringcap.joints import COCO17
from ringcap.qa.data import BoutData, person_confidence
from ringcap.qa.flags import flag_frames
from ringcap.qa.overlays import (Skeleton2D, camera_strips, choose_frames, draw_overlay, draw_tracked, jpeg_data_uri,
                                  read_camera_frames, reproject)
from ringcap.qa.mesh_overlay import fit_mesh_section
from ringcap.qa.pages import Section, _esc, data_table, manifest_section, metrics_sections
from ringcap.qa.palette import REPROJECTED_HEX, UNASSIGNED_HEX, person_hex
from ringcap.qa.plots import Category, heatmap_svg, timeseries_svg
from ringcap.qa.settings import QASettings
from ringcap.triangulate.roles import between_events
from ringcap.qa.viewer import viewer_html
from ringcap.triangulate.stage import Source

SectionBuilder = Callable[[BoutData, QASettings], "Section | list[Section] | None"]

# Source codes re-ranked by severity so pooling a long bout into heatmap columns keeps the worst one.
SOURCE_SEVERITY = {int(Source.TRIANGULATED): 0, int(Source.SPLINE): 1, int(Source.EKF): 2, int(Source.MISSING): 3}
SOURCE_CATEGORIES = {0: Category("triangulated", "#4c9a5f"), 1: Category("spline-filled", "#e8c547"),
                     2: Category("EKF-filled", "#e07b39"), 3: Category("missing", "#5a5a5a")}


def ingest_section(data: BoutData, settings: QASettings) -> Section:
    return manifest_section(data.manifest)


def stage_metrics_section(data: BoutData, settings: QASettings) -> list[Section]:
    return metrics_sections(data.metrics)


def _overlay_frames(data: BoutData, settings: QASettings) -> np.ndarray:
    if data.joints is not None and len(data.joints.frame):
        present = (data.joints.source != Source.MISSING).any(axis=(1, 2))
        return choose_frames(data.joints.frame[present], settings.overlay_frames)
    if data.keypoints is not None and len(data.keypoints):
        return choose_frames(data.keypoints.frame, settings.overlay_frames)
    first, n = data.manifest.get("first_frame") or 0, data.manifest.get("n_frames") or 0
    return choose_frames(np.arange(first, first + n), settings.overlay_frames)


FrameDrawer = Callable[[Any, int, np.ndarray, int], np.ndarray]


def detections_and_reprojections(data: BoutData) -> FrameDrawer:
    """``draw(camera, frame, image, width_px)``: the image scaled to ``width_px`` with that camera's 2D detections
    in their person's colour (grey: not associated) and the triangulated joints reprojected; the one drawing of the
    overlay strips and the frame scrubber."""
    person_of_row: dict[int, int] = {}
    if data.association is not None:
        person_of_row = dict(zip(data.association.row.tolist(), data.association.person_id.tolist()))
    joints = data.joints
    joint_index = {int(f): i for i, f in enumerate(joints.frame)} if joints is not None else {}
    kp = data.keypoints
    predicted = kp.predicted_xy if kp is not None else None  # (N, 17, 2), once: per row it cost O(N) each time
    rows_of: dict[tuple[str, int], list[int]] = {}  # (camera, frame) -> keypoint rows, grouped once
    if kp is not None:
        for r, (c, f) in enumerate(zip(kp.camera.tolist(), kp.frame.tolist())):
            rows_of.setdefault((c, int(f)), []).append(r)

    def draw(cam: Any, f: int, image: np.ndarray, width_px: int) -> np.ndarray:
        detections = ([Skeleton2D(person_of_row.get(r, -1), predicted[r]) for r in rows_of.get((cam.name, f), ())]
                      if predicted is not None else [])
        reprojections = (reproject(cam, joints.person_id, joints.points[joint_index[f]])
                         if joints is not None and f in joint_index else [])
        return draw_overlay(image, detections, reprojections, width_px)

    return draw


def overlay_section(data: BoutData, settings: QASettings) -> Section | None:
    """A strip of frames per camera: the video frame (blank without video), the 2D detections in their person's
    colour (grey: rejected by the association) and the triangulated joints reprojected (white-rimmed rings)."""
    if data.rig is None or settings.overlay_frames == 0:
        return None
    frames = _overlay_frames(data, settings)
    if frames.size == 0:
        return None
    drawer = detections_and_reprojections(data)
    strips = camera_strips(data.rig, data.video, frames, lambda cam, f, image: drawer(
        cam, f, image, settings.overlay_width_px), settings.jpeg_quality)
    persons = (data.joints.person_id.tolist() if data.joints is not None
               else sorted(set(data.association.person_id.tolist())) if data.association is not None else [])
    legend = "".join(f"<span><i class='swatch' style='background:{person_hex(p)}'></i>{person_label(data, p)}</span>"
                     for p in persons)
    legend += (f"<span><i class='swatch' style='background:{UNASSIGNED_HEX}'></i>not associated (?)</span>"
               f"<span><i class='swatch' style='border:2px solid {REPROJECTED_HEX};background:#888'></i>"
               f"reprojected 3D joints (dashed bones)</span>")
    return Section("Frames with reprojected skeletons",
                   f"<p class='legend'>Filled dots and solid bones: 2D detections. {legend}</p>{strips}")


def tracking_section(data: BoutData, settings: QASettings) -> Section | None:
    """Bouts whose 2D comes from the videos (a ``track`` stage in the metrics): per camera, a strip of frames with
    the tracked boxes, their per-view track ids and the 2D keypoints, one colour per track id."""
    if data.keypoints is None or "track" not in data.metrics.get("stages", {}) or settings.overlay_frames == 0:
        return None
    kp = data.keypoints
    xy = kp.predicted_xy
    frames = choose_frames(kp.frame, settings.overlay_frames)
    cameras = data.rig.names if data.rig is not None else tuple(kp.cameras)
    strips = []
    for cam in cameras:
        video, offset = data.video(cam)
        size = data.rig[cam].image_size if data.rig is not None else (640, 480)
        images = read_camera_frames(video, offset, frames.tolist(), size, cam)
        figures = []
        for f in frames.tolist():
            rows = np.flatnonzero((kp.camera == cam) & (kp.frame == f))
            # A hidden boxer's keypoints (confidence 0) are the front boxer's: his box and id are drawn, no skeleton.
            image = draw_tracked(images[f], kp.box[rows], kp.track_id[rows], xy[rows], settings.overlay_width_px)
            ids = ", ".join(str(t) for t in sorted(set(kp.track_id[rows].tolist()))) or "none"
            figures.append(f"<figure><img alt='{_esc(cam)} frame {f} tracks' src='"
                           f"{jpeg_data_uri(image, settings.jpeg_quality)}'><figcaption>{_esc(cam)}, frame {f}: "
                           f"track ids {_esc(ids)}</figcaption></figure>")
        strips.append(f"<h3>{_esc(cam)}</h3><div class='strip'>{''.join(figures)}</div>")
    return Section("Tracks and 2D keypoints per camera",
                   "<p class='legend'>Boxes, per-view track ids and keypoints as the track and pose2d stages "
                   "produced them (colour: the camera's track id, not the global person).</p>" + "".join(strips))


def association_section(data: BoutData, settings: QASettings) -> Section | None:
    """Detections per camera, how many the association kept, and the views per person."""
    if data.association is None or data.keypoints is None:
        return None
    assoc, kp = data.association, data.keypoints
    cameras = data.rig.names if data.rig is not None else kp.cameras
    persons = np.unique(assoc.person_id).tolist()
    rows = []
    for cam in cameras:
        mine = assoc.camera == cam
        rows.append([cam, int((kp.camera == cam).sum()), int(mine.sum()),
                     *[int((mine & (assoc.person_id == p)).sum()) for p in persons]])
    return Section("Association", data_table(["camera", "detections", "associated",
                                              *[f"person #{p} detections" for p in persons]], rows))


def triangulation_section(data: BoutData, settings: QASettings) -> Section | None:
    """Per person: joints x frames heatmaps of reprojection error, source, views and 2D confidence; and the
    per-frame median reprojection error of every person."""
    joints = data.joints
    if joints is None or len(joints.frame) == 0:
        return None
    conf = person_confidence(data)
    n_cams = max(len(joints.cameras), 1)
    vmax_px = 2 * settings.flag_reproj_error_px
    blocks = []
    for p, pid in enumerate(joints.person_id.tolist()):
        src = np.vectorize(SOURCE_SEVERITY.get, otypes=[float])(joints.source[:, p].T)
        views = np.where(joints.source[:, p] == Source.MISSING, np.nan, joints.n_views[:, p]).T
        plots = [
            heatmap_svg(joints.reproj_error_px[:, p].T, COCO17, joints.frame,
                        f"person #{pid}: reprojection error", unit="px", vmin=0.0, vmax=vmax_px,
                        max_columns=settings.heatmap_max_columns),
            heatmap_svg(src, COCO17, joints.frame, f"person #{pid}: source of each joint",
                        categories=SOURCE_CATEGORIES, max_columns=settings.heatmap_max_columns),
            heatmap_svg(views, COCO17, joints.frame, f"person #{pid}: views used", unit="views", vmin=0.0,
                        vmax=float(n_cams), max_columns=settings.heatmap_max_columns),
        ]
        if conf is not None:
            plots.append(heatmap_svg(conf[:, p].T, COCO17, joints.frame, f"person #{pid}: mean 2D confidence",
                                     unit="conf.", vmin=0.0, vmax=1.0, max_columns=settings.heatmap_max_columns))
        blocks.append(f"<details open><summary>{_esc(person_label(data, pid))}</summary>{''.join(plots)}</details>")
    with np.errstate(all="ignore"):
        tri = joints.source == Source.TRIANGULATED
        err = np.where(tri, joints.reproj_error_px, np.nan)
        median = np.full(err.shape[:2], np.nan)
        has = np.isfinite(err).any(axis=-1)
        median[has] = np.nanmedian(err[has], axis=-1)
    series = [(f"#{pid}", median[:, p], person_hex(pid)) for p, pid in enumerate(joints.person_id.tolist())]
    counts = [(f"#{pid}", tri[:, p].sum(axis=-1).astype(float), person_hex(pid))
              for p, pid in enumerate(joints.person_id.tolist())]
    note = ("<p class='muted'>Long bouts are pooled into columns keeping the worst value (highest error, "
            "most severe source). Grey: no value.</p>")
    return Section("Triangulation", note + timeseries_svg(joints.frame, series, "median reprojection error "
                                                          "(triangulated joints)", unit="px")
                   + timeseries_svg(joints.frame, counts, "joints triangulated (of 17)", unit="joints")
                   + "".join(blocks))


def person_label(data: BoutData, person_id: int) -> str:
    """``person #k``, with its role (``person #k, referee``) where the triangulation told more roles than boxers."""
    joints = data.joints
    if joints is None or joints.role is None or set(joints.role) <= {"boxer"}:
        return f"person #{person_id}"
    where = np.flatnonzero(joints.person_id == person_id)
    return f"person #{person_id}, {joints.role[int(where[0])]}" if len(where) else f"person #{person_id}"


def roles_section(data: BoutData, settings: QASettings) -> Section | None:
    """Who is who: each person's role and how far (median pelvis distance, m) and how squarely (mutual facing,
    -1..1) he stays from each other person; the boxers are the pair that stays closest, facing each other."""
    roles = data.metrics.get("stages", {}).get("triangulate", {}).get("roles") or {}
    if len(roles) <= int(data.manifest.get("n_boxers") or 0) and all(r["role"] == "boxer" for r in roles.values()):
        return None
    ids = sorted(roles, key=int)
    header = ["person", "role", "frames", *[f"#{q}: distance m / facing" for q in ids]]

    def pair(p: str, q: str) -> str:
        other = roles[p]["others"].get(q)
        if not other or other.get("distance_m") is None:
            return "" if p == q else "apart"
        return f"{other['distance_m']:.2f} / {other['facing']:+.2f}"

    rows = [[f"#{p}", roles[p]["role"], roles[p]["frames"], *[pair(p, q) for q in ids]] for p in ids]
    note = ("<p class='muted'>Roles from how the persons move: the boxers are the pair that stays closest and faces "
            "each other; the referee the next person in the ring. Check <code>role_margin_m</code> warns where "
            "another person stays nearly as close to a boxer.</p>")
    return Section("Roles", note + data_table(header, rows, sortable=False) + _between_html(data))


def _between_html(data: BoutData) -> str:
    """The stretches where a non-boxer stands between the boxers (a clinch break), with the ids on either side
    before and after and how far each boxer moved across it: an id handed over in the break shows as a jump."""
    joints = data.joints
    if joints is None or joints.role is None:
        return ""
    events = between_events(joints.points, joints.role)
    if not events:
        return "<p>No one stood between the boxers.</p>"
    ids = joints.person_id.tolist()
    rows = [[f"#{ids[e.person]} ({joints.role[e.person]})", int(joints.frame[e.first]), int(joints.frame[e.last]),
             f"#{ids[e.boxers[0]]} / #{ids[e.boxers[1]]}", f"{e.moved_m[0]:.2f} / {e.moved_m[1]:.2f}",
             f"{e.crossed_m[0]:.2f} / {e.crossed_m[1]:.2f}",
             "swapped?" if e.swap_likely else "kept"] for e in events]
    return ("<h3>Between the boxers</h3><p class='muted'>Each boxer from 5 frames before to 5 after: how far he "
            "moved, and how far he ends from where the other boxer was. An id handed over in the break puts each "
            "where the other was.</p>" + data_table(
                ["person", "first frame", "last frame", "boxers", "moved, m", "from the other's place, m", "ids"],
                rows, sortable=False))


def flags_section(data: BoutData, settings: QASettings) -> Section | None:
    """Frame ranges to review, with their reasons; a click on a row shows its first frame in the 3D view."""
    if data.joints is None or len(data.joints.frame) == 0:
        return None
    boxers = data.manifest.get("n_boxers") or data.metrics.get("stages", {}).get("ingest", {}).get("n_boxers")
    expected = int(boxers) + int(data.manifest.get("referees") or 0) if boxers else None
    flagged = flag_frames(data.joints, settings, expected)
    if not flagged:
        return Section("Flagged frames", "<p class='ok'>Nothing flagged.</p>")
    rows = [["all" if r.person_id is None else f"#{r.person_id}", r.first, r.last, r.n_frames, r.reason]
            for r in flagged]
    table = data_table(["person", "first", "last", "frames", "reason"], rows,
                       row_attrs=[{"frame": r.first} for r in flagged], table_id="flags")
    return Section("Flagged frames", f"<p class='muted'>{len(flagged)} range(s), bout frames [first, last]. "
                                     f"Click a row to show it in the 3D view.</p>{table}")


def viewer_section(data: BoutData, settings: QASettings) -> Section | None:
    """The triangulated motion in 3D: orbit, play/pause, frame slider, one colour per person."""
    if data.joints is None or len(data.joints.frame) == 0:
        return None
    centres = np.array([c.center for c in data.rig]) if data.rig is not None else None
    names = data.rig.names if data.rig is not None else ()
    return Section("3D view (triangulated joints)", viewer_html(
        data.joints.frame, data.joints.person_id.tolist(), data.joints.points, fps=data.fps,
        max_frames=settings.viewer_max_frames, cameras_m=centres, camera_names=names))


def physics_before_after(physics: Mapping[str, Any]) -> list[tuple[str, Any, Any]]:
    """Pairs ``{name}_before`` / ``{name}_after`` of the physics metrics, and the physics stage's own
    ``kinematic_{name}`` (the fit, before) / ``{name}`` (after) -> [(name, before, after)]."""
    names = sorted({k[: -len("_before")] for k in physics if k.endswith("_before")}
                   | {k[: -len("_after")] for k in physics if k.endswith("_after")})
    pairs = [(n, physics.get(f"{n}_before"), physics.get(f"{n}_after")) for n in names]
    prefix = "kinematic_"
    kin = sorted(k[len(prefix):] for k in physics if k.startswith(prefix) and k[len(prefix):] in physics)
    return pairs + [(n, physics[prefix + n], physics[n]) for n in kin]


def physics_section(data: BoutData, settings: QASettings) -> Section | None:
    """Physics before/after: penetration and foot skating of the kinematic fit (before) and the physics-corrected
    motion (after). Reads ``stages.physics`` keys ``{metric}_before`` / ``{metric}_after`` (e.g.
    ``penetration_max_mm_before``); absent until the physics stage reports them."""
    physics = data.metrics.get("stages", {}).get("physics", {})
    pairs = physics_before_after(physics)
    if not pairs:
        return None
    rows = []
    for name, before, after in pairs:
        change = after - before if isinstance(before, (int, float)) and isinstance(after, (int, float)) else None
        rows.append([name, before, after, change])
    return Section("Physics: before and after", data_table(["metric", "before (kinematic fit)", "after (physics)",
                                                            "change"], rows, sortable=False))


PHYSICS_SERIES = (("penetration_mm", "overlap with the other boxer", "mm"),
                  ("floor_penetration_mm", "depth below the floor", "mm"),
                  ("feet_in_contact", "foot joints in contact with the floor", "joints"))


def physics_timeseries_section(data: BoutData, settings: QASettings) -> Section | None:
    """Per person, over the bout: penetration of the other boxer, of the floor, and feet in contact, before (the
    kinematic fit, grey) and after (the physics, the person's colour); from the physics table's ``kinematic_*``
    columns. Absent without the physics table."""
    table = data.physics
    if table is None or table.num_rows == 0 or "kinematic_penetration_mm" not in table.column_names:
        return None
    frame, person = table["frame"].to_numpy(), table["person_id"].to_numpy()
    column = lambda name: np.asarray(table[name].to_numpy(zero_copy_only=False), dtype=np.float64)  # noqa: E731
    plots = []
    for pid in np.unique(person).tolist():
        rows = np.flatnonzero(person == pid)
        rows = rows[np.argsort(frame[rows])]
        for name, what, unit in PHYSICS_SERIES:
            series = [("before (fit)", column(f"kinematic_{name}")[rows], "#999999"),
                      ("after (physics)", column(name)[rows], person_hex(int(pid)))]
            plots.append(timeseries_svg(frame[rows], series, f"person {pid}: {what}", unit=unit))
    return Section("Physics over time: before and after", "".join(plots))


def fit_section(data: BoutData, settings: QASettings) -> Section | None:
    """The fitted SMPL meshes drawn onto frames of every camera of the set."""
    if data.fit is None or data.body is None or data.rig is None:
        return None
    videos = {cam.name: data.video(cam.name) for cam in data.rig}
    return fit_mesh_section(data.fit, data.body, data.rig, videos, settings.overlay_frames, settings.overlay_width_px,
                            settings.jpeg_quality)


def ground_truth_section(data: BoutData, settings: QASettings) -> Section | None:
    """A synthetic bout's contact sheet: the true 2D skeletons drawn over frames of each camera, so that a reader
    can see each skeleton sit on its boxer (a check of the renderer, the calibration and the truth together)."""
    if data.ground_truth_2d is None or data.rig is None or settings.overlay_frames == 0:
        return None
    table = data.ground_truth_2d
    frame = table["bout_frame"].to_numpy()
    camera = np.asarray(table["camera"].to_pylist())
    person = table["person"].to_numpy()
    xy = np.stack([fixed_list_to_numpy(table["x_px"], (17,)), fixed_list_to_numpy(table["y_px"], (17,))], axis=-1)

    def draw(cam, f, image):
        rows = np.flatnonzero((camera == cam.name) & (frame == f))
        return draw_overlay(image, [Skeleton2D(int(person[r]), xy[r]) for r in rows], [], settings.overlay_width_px)

    strips = camera_strips(data.rig, data.video, choose_frames(frame, settings.overlay_frames), draw,
                           settings.jpeg_quality, alt="ground truth ")
    return Section("Ground truth contact sheet",
                   "<p class='legend'>The synthetic bout's true 2D skeletons (all joints, hidden ones included) in "
                   "their boxer's colour.</p>" + strips)


SECTION_BUILDERS: tuple[SectionBuilder, ...] = (
    ingest_section, stage_metrics_section, roles_section, flags_section, overlay_section, tracking_section,
    viewer_section, triangulation_section, association_section, fit_section, ground_truth_section, physics_section,
    physics_timeseries_section,
)


def build_sections(data: BoutData, settings: QASettings,
                   builders: Sequence[SectionBuilder] = SECTION_BUILDERS) -> list[Section]:
    """Every builder's section(s), in order, skipping those whose input is absent."""
    out: list[Section] = []
    for build in builders:
        result = build(data, settings)
        if result is None:
            continue
        out.extend(result if isinstance(result, list) else [result])
    return out
