$schema: "https://json-schema.org/draft/2020-12/schema"
description: >
  One row per bout of config/bouts.tsv (tab-separated). Lists inside a cell are comma-separated; per-camera maps
  are `camera=value` pairs separated by semicolons. Paths are relative to the working directory.
type: object
properties:
  bout_id:
    type: string
    pattern: "^[A-Za-z0-9][A-Za-z0-9_.-]*$"
    description: Unique bout identifier; becomes the {bout} wildcard and the `bout` column of every table.
  source2d:
    type: string
    enum: [video, keypoints, ground_truth, none]
    default: video
    description: >
      Where the 2D keypoints come from. `video`: detection, tracking and 2D pose on the videos. `keypoints`:
      imported per-camera JSON (column `keypoints`). `ground_truth`: the synthetic ground truth through the
      documented noise model (config `noise2d`), to measure the 3D stages apart from the 2D models. `none`: no
      2D source; the videos are only ingested (probed, checked against the calibration) and get a QA page.
  cameras:
    type: string
    description: Comma-separated camera names, as named in the calibration file (for example `cam01,cam02`).
  videos:
    type: string
    default: ""
    description: >
      One video per camera: a template with `{camera}` (`videos/{camera}.mp4`) or `cam01=path;cam02=path`.
      May be empty when source2d is `keypoints`.
  keypoints:
    type: string
    default: ""
    description: Per-camera 2D keypoints (template with `{camera}` or `cam=path;...`); a directory of OpenPose JSON per camera, or a COCO-17 JSON file.
  keypoints_format:
    type: string
    enum: [openpose, coco17, ""]
    default: ""
    description: Format of `keypoints` (OpenPose BODY_25 / COCO-18 JSON directories, or COCO-17 keypoint JSON).
  calibration:
    type: string
    description: Calibration file of the bout's cameras.
  calibration_format:
    type: string
    enum: [toml, opencv_yaml, opencv_json, qca, shelf_json, auto]
    default: auto
    description: Calibration format; `auto` detects it from the file.
  fps:
    type: number
    exclusiveMinimum: 0
    description: Frame rate of the videos and keypoints, frames per second (Hz).
  frame_offsets:
    type: string
    default: ""
    description: >
      Synchronisation, `cam=offset;...` in frames: video frame i of that camera shows bout frame i + offset.
      Cameras not named have offset 0.
  n_boxers:
    type: integer
    minimum: 1
    maximum: 8
    default: 2
    description: Number of boxers in the bout.
  referees:
    type: integer
    minimum: 0
    maximum: 2
    default: 0
    description: >
      Referees in the ring. Tracking and association keep n_boxers + referees persons in the ring (the referee gets
      his own identity instead of a boxer's), and the triangulation tells the roles apart (ringcap.triangulate.roles).
  ground_truth:
    type: string
    default: ""
    description: Optional ground-truth directory (the synthetic generator's `ground_truth/`), for metrics.
  camera_sets:
    type: string
    default: ""
    description: Comma-separated names of camera sets (config `camera_sets`) to reconstruct; empty means every set.
  floor:
    type: string
    default: ""
    pattern: "^(|[zZ]=[-+]?[0-9.]+([eE][-+]?[0-9]+)?|([-+]?[0-9.]+([eE][-+]?[0-9]+)?,){3}[-+]?[0-9.]+([eE][-+]?[0-9]+)?)$"
    description: >
      Optional floor of the bout in the calibration's world, m: `z=<m>` (a horizontal floor at that height) or a
      plane `nx,ny,nz,d` (n . x + d = 0). Empty: the ground stage estimates it from the standing feet.
  ring_centre:
    type: string
    default: ""
    pattern: "^(|([-+]?[0-9.]+([eE][-+]?[0-9]+)?,){2}[-+]?[0-9.]+([eE][-+]?[0-9]+)?)$"
    description: >
      Optional centre of the ring in the calibration's world, m: `x,y,z` (a point on the canvas under the ring's
      middle, or any point on the vertical through it). Empty: config `roles.ring_centre_m`, else the point nearest
      all the bout's cameras' optical axes. People of role `other` beyond the ring's extent from it are dropped.
required: [bout_id, cameras, calibration, fps]
additionalProperties: false
