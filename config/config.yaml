# ringcap configuration. Schema with every key, its unit and default: workflow/schemas/config.schema.yaml.

bouts: config/bouts.tsv            # the bout sheet

# Named camera subsets; an empty list means all of a bout's cameras. The DAG fans out over bout x camera set.
camera_sets:
  all: []
  pair_front: [cam01, cam02]

# Camera sets the physics stage (MuJoCo humanoids + iLQR tracking, ~10 s CPU per bout-second) runs on.
physics_camsets: [all]

# Long bouts run as time segments (one fit and one physics job each), joined over the overlap.
segments: {length_s: 20.0, overlap_s: 2.0}

# Synthetic bouts generated into resources/synth/{bout}/ (the embedded demo); the sheet lists them like real ones.
synthetic:
  demo01: {seed: 1, seconds: 8.0, fps: 30, n_cameras: 4, width: 640, height: 480}
  demo02: {seed: 2, seconds: 10.0, fps: 30, n_cameras: 4, width: 640, height: 480}
  # a referee (who steps between the boxers at the clinch's break) and three people outside the ropes
  demo03: {seed: 18, seconds: 8.0, fps: 30, n_cameras: 4, width: 640, height: 480, referee: true, n_outside: 3}

# The ring's extent: after the roles are named, people of role 'other' standing farther than half width + margin
# from the ring's centre (null: where the cameras' optical axes meet) are dropped from the 3D tables.
roles: {ring_half_width_m: 3.0, ring_margin_m: 0.5, ring_centre_m: null, keep_outside: false}

ingest:
  fps_tolerance: 0.01              # relative (1 %)
  max_frame_mismatch: 0            # frames, after the declared offsets

# QA pages and verdicts (results/qa/{bout}/{camset}/): each check has a warn and a fail level (null = never); the
# worst level crossed is the bout x camera set's verdict, with one reason per crossing (schema: qa.checks).
qa:
  checks:
    keypoint_confidence_warn: 0.4      # per camera, mean keypoint confidence of its detections, 0..1 (lower is bad)
    keypoint_confidence_fail: 0.25
    associated_share_warn: 0.5         # per camera, share of detections associated across views (lower is bad)
    associated_share_fail: 0.2
    reprojection_error_px_warn: 10.0   # per person, median reprojection error of triangulated joints, px
    reprojection_error_px_fail: 25.0
    views_per_joint_warn: 3.0          # per person, median views of a triangulated joint (two cameras: weak)
    feet_height_m_warn: 0.10           # per person, lower foot's distance from the floor at the median frame, m
    feet_height_m_fail: 0.30
