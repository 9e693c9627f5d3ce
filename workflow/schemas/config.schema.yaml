$schema: https://json-schema.org/draft/2020-12/schema
description: ringcap workflow configuration (config/config.yaml). Units are given per key.
type: object
properties:
  bouts:
    type: string
    default: config/bouts.tsv
    description: Path of the bout sheet (tab-separated; schema workflow/schemas/bouts.schema.yaml).
  camera_sets:
    type: object
    description: 'Named camera subsets. Each value is a list of camera names; an empty list means all of a bout''s
      cameras. The workflow fans out over bout x camera set.

      '
    additionalProperties:
      type: array
      items:
        type: string
    default:
      all: []
  physics_camsets:
    type: array
    items:
      type: string
    description: Camera sets on which the physics stage runs (it is the costliest stage, about 10 s of CPU per
      bout-second for two boxers); an empty list runs it nowhere. Names not in camera_sets are ignored.
    default:
    - all
  segments:
    type: object
    additionalProperties: false
    description: Long bouts are cut into time segments that the fit and the physics run as one job each, then
      joined (ringcap.segments). A remainder shorter than half a segment (or than two overlaps) is merged into the
      last segment, so a bout shorter than 1.5 segments is one segment.
    default: {}
    properties:
      length_s:
        type: number
        exclusiveMinimum: 0
        default: 20.0
        description: Length of a segment (the frames it owns), s.
      overlap_s:
        type: number
        minimum: 0
        default: 2.0
        description: Context each segment adds on either side of a seam, cross-faded with its neighbour's, s
          (less than half of length_s).
  synthetic:
    type: object
    description: Bouts the `synth` rule generates into resources/synth/{bout}/ (the embedded demo), keyed by bout
      id.
    default: {}
    additionalProperties:
      type: object
      additionalProperties: false
      properties:
        seed:
          type: integer
          default: 0
          description: Random seed of motion and look.
        seconds:
          type: number
          exclusiveMinimum: 0
          default: 8.0
          description: Bout length, s.
        fps:
          type: number
          exclusiveMinimum: 0
          default: 30
          description: Frame rate, Hz.
        n_cameras:
          type: integer
          minimum: 2
          maximum: 8
          default: 4
          description: Cameras around the ring.
        width:
          type: integer
          minimum: 64
          default: 640
          description: Image width, px.
        height:
          type: integer
          minimum: 48
          default: 480
          description: Image height, px.
        referee:
          type: boolean
          default: false
          description: A referee in the ring (white shirt, dark trousers) who circles the boxers 1.6-2.4 m from
            their midpoint and steps between them to break each clinch; person id after the boxers', ground truth
            with role 'referee'. Opt-in (the tracker and association know no roles yet).
        n_outside:
          type: integer
          minimum: 0
          maximum: 8
          default: 0
          description: People standing or slowly walking on the hall floor 0.85-1.4 m outside the ropes (ground
            truth role 'other'), count.
        repertoire:
          type: string
          enum: [boxing, general]
          default: boxing
          description: The two people's motion. boxing (the default) = the boxing generator; general = standing,
            walking, turning, bending, reaching, squatting, arms overhead, sitting-like poses and idling
            (ringcap.synth.general) where the boxers would stand, 1.6x further apart, feet on the floor. Opt-in;
            for judging the fit and its pose priors outside the boxing repertoire.
        videos:
          type: string
          enum: [rendered, blank]
          default: rendered
          description: rendered (the default) = the cameras' colour images; blank = flat grey frames of the same
            size and count, for a bout read through the ground_truth 2D source alone (its visibility, boxes and
            masks still come from the person-id and depth renders; about 3x less synthesis; the cost sheet's long
            bouts). The video 2D source refuses such a bout.
  ingest:
    type: object
    default: {}
    description: Checks of each bout's videos against the sheet and the calibration.
    additionalProperties: false
    properties:
      fps_tolerance:
        type: number
        minimum: 0
        default: 0.01
        description: Allowed relative difference between a video's fps and the sheet's fps (0.01 = 1 %).
      max_frame_mismatch:
        type: integer
        minimum: 0
        default: 0
        description: Frames by which the cameras' synchronised ends may differ after the declared offsets, frames.
  noise2d:
    type: object
    default: {}
    description: Noise model turning ground-truth 2D keypoints into detections (bouts with source2d = ground_truth);
      ringcap.triangulate.noise.
    properties:
      jitter_px:
        description: Gaussian jitter per axis on every keypoint, px.
        type: number
        default: 2.0
      swap_prob:
        description: Probability per person, camera and frame of a left/right swap.
        type: number
        default: 0.01
      outlier_prob:
        description: Probability per keypoint of an outlier.
        type: number
        default: 0.01
      outlier_px:
        description: Displacement of an outlier, px.
        type: number
        default: 60.0
      occluded_drop_prob:
        description: Probability that an occluded keypoint is dropped (else kept with low confidence).
        type: number
        default: 0.6
      occluded_confidence:
        description: Range [lo, hi] of the confidence of a kept occluded keypoint.
        type: array
        items:
          type: number
        default:
        - 0.05
        - 0.3
      visible_confidence:
        description: Peak confidence of a visible keypoint (lowered by its error).
        type: number
        default: 0.95
      confidence_scale_px:
        description: Error at which a visible keypoint's confidence falls to exp(-1/2) of its peak, px.
        type: number
        default: 10.0
    additionalProperties: false
  association:
    type: object
    default: {}
    description: Cross-view identity matching by epipolar constraints and temporal linking; ringcap.associate.
    properties:
      max_epipolar_px:
        description: Gate on a detection pair's cost (confidence-weighted mean symmetric epipolar distance over
          shared joints, blended with the box-centroid term), px.
        type: number
        default: 25.0
      centroid_weight:
        description: Weight in [0, 1] of the box-centroid epipolar distance in the pair cost (the poster's centroid
          constraint).
        type: number
        default: 0.2
      min_joint_confidence:
        description: Joints below this detector confidence (0..1) are ignored.
        type: number
        default: 0.2
      min_keypoints:
        description: A detection with fewer confident joints is ignored, joints.
        type: integer
        default: 5
      min_common_joints:
        description: A camera pair needs this many joints confident in both views to get a cost, joints.
        type: integer
        default: 3
      min_views:
        description: Views a group needs to be triangulated; fewer -> 2D-only evidence, views.
        type: integer
        default: 2
      max_reprojection_px:
        description: A group whose mean reprojection error exceeds this loses its worst view, px.
        type: number
        default: 20.0
      max_step_m:
        description: Gate on the torso centroid's ground-plane move from its predicted position between consecutive
          frames, m.
        type: number
        default: 0.5
      reid_max_gap_frames:
        description: A track unseen for up to this many frames may be re-linked, frames.
        type: integer
        default: 30
      reid_max_distance_m:
        description: Gate for re-linking after a gap, m.
        type: number
        default: 1.0
      vote_bonus_m:
        description: Cost reduction for a candidate whose per-view track ids are linked to a track, m (a linked
          candidate may also be matched up to reid_max_distance_m after one frame).
        type: number
        default: 0.5
      id_memory_frames:
        description: Memory of the link from a per-view track id to a person; its tally fades by 1 - 1/this per
          row, so geometry must contradict a link for about this long to turn it, frames.
        type: number
        default: 20.0
      max_single_view_px:
        description: Gate for attaching a 1-view detection to a track by reprojection, px.
        type: number
        default: 80.0
      n_persons:
        description: Persons kept, count; null (the default) = the sheet's n_boxers + referees; all = every plausible
          track (the people outside the ropes too, for the ring's extent to drop, roles.ring_half_width_m), when the
          crowd's size is not known.
        type: [integer, 'null', string]
        minimum: 1
        pattern: '^all$'
        default: null
      min_track_frames:
        description: Tracks triangulated in fewer frames are dropped, frames.
        type: integer
        default: 3
      floor_z_m:
        description: "null (default) estimates the people's ankle level from the tracks (the support-weighted
          median along their mean spine direction; the world may put the floor anywhere, z need not be up); a
          number fixes it to the plane z = floor_z_m of the world, m."
        type:
        - number
        - 'null'
        default: null
      max_floor_clearance_m:
        description: A candidate whose lowest ankle is higher above the people's ankle level than this is
          implausible, m; null disables.
        type:
        - number
        - 'null'
        default: 0.5
      max_limb_m:
        description: Any limb longer than this marks a candidate implausible, m.
        type: number
        default: 1.0
      min_plausible_fraction:
        description: A track must be plausible in this fraction (0..1) of the frames where it is judged.
        type: number
        default: 0.5
    additionalProperties: false
  triangulation:
    type: object
    default: {}
    description: Confidence-weighted triangulation (the poster's Eq. 1), trajectory clean-up and the EKF fallback;
      ringcap.triangulate.
    properties:
      weighting:
        description: '`person_mean` (Eq. 1: mu_j = mean confidence of the person''s keypoints in camera j) or `joint`
          (each keypoint''s own confidence).'
        type: string
        default: person_mean
      min_confidence:
        description: Keypoints below this confidence are not used.
        type: number
        default: 0.1
      reject_threshold_px:
        description: A view whose reprojection error exceeds this is dropped while >= 2 remain, px.
        type: number
        default: 15.0
      use_ekf:
        description: Fill stretches the splines leave missing with the EKF and RTS smoother.
        type: boolean
        default: true
      ekf_context_frames:
        description: Frames of context either side of a missing stretch given to the EKF, frames.
        type: integer
        default: 30
      trajectory:
        type: object
        additionalProperties: false
        default: {}
        description: Outlier flags, spline gap filling and smoothing of joint trajectories.
        properties:
          max_reproj_error_px:
            description: A triangulated joint with a larger reprojection error is an outlier, px.
            type: number
            default: 20.0
          max_bone_deviation:
            description: Relative deviation of a bone from the person's median length that flags an outlier.
            type: number
            default: 0.3
          min_bone_deviation_m:
            description: A bone must also deviate from its median length by more than this to flag an outlier, m
              (keeps triangulation noise on short face bones from flagging).
            type: number
            default: 0.1
          max_speed_m_s:
            description: Speed limit of a joint, m/s (fists peak near 10 m/s).
            type: number
            default: 15.0
          max_gap_frames:
            description: Longest gap filled by cubic splines, frames (longer ones go to the EKF, which also uses
              single views).
            type: integer
            default: 3
          smoothing_cutoff_hz:
            description: Cut-off of the zero-phase Butterworth low-pass, Hz; null disables smoothing.
            type:
            - number
            - 'null'
            default: 8.0
          filter_order:
            description: Order of the Butterworth low-pass.
            type: integer
            default: 4
      ekf:
        type: object
        additionalProperties: false
        default: {}
        description: Extended Kalman filter (constant acceleration per joint) where triangulation fails.
        properties:
          jerk_std_m_s3:
            description: 'Process noise: standard deviation of the jerk, m/s^3.'
            type: number
            default: 200.0
          pixel_std_px:
            description: Measurement noise of a 2D observation, px.
            type: number
            default: 4.0
          point_std_m:
            description: Measurement noise of a triangulated 3D point, m.
            type: number
            default: 0.02
          initial_speed_std_m_s:
            description: Initial speed uncertainty, m/s.
            type: number
            default: 2.0
          initial_accel_std_m_s2:
            description: Initial acceleration uncertainty, m/s^2.
            type: number
            default: 20.0
          max_speed_m_s:
            description: Speed limit of a joint, m/s (fists peak near 10 m/s).
            type: number
            default: 15.0
          max_accel_m_s2:
            description: Acceleration limit, m/s^2.
            type: number
            default: 200.0
          gate_chi2:
            description: 'Chi-square gate on a 2D innovation (13.8: 99.9 % for 2 dof).'
            type: number
            default: 13.8
          min_confidence:
            description: Keypoints below this confidence are not used.
            type: number
            default: 0.05
          max_position_std_m:
            description: Frames less certain than this are reported missing, m.
            type: number
            default: 0.3
          smooth:
            description: Run the RTS smoother backward after the forward filter.
            type: boolean
            default: true
    additionalProperties: false
  roles:
    type: object
    default: {}
    description: The ring's extent after the roles are named (ringcap.triangulate.ring). Persons of role 'other' whose
      median pelvis lies farther from the ring's centre (horizontally, across the people's up) than ring_half_width_m
      + ring_margin_m are dropped from the 3D tables and reported in stages.triangulate.roles; boxers and referees
      are never dropped. The ring is the disc of that radius (a calibration does not say how the ring's square is
      turned). Outside people reach the triangulation only where the association keeps them (association.n_persons
      above the sheet's n_boxers + referees, or all).
    properties:
      ring_half_width_m:
        description: Half the ring's width inside the ropes, m.
        type: number
        exclusiveMinimum: 0
        default: 3.0
      ring_margin_m:
        description: How far beyond ring_half_width_m a person still counts as in the ring, m.
        type: number
        minimum: 0
        default: 0.5
      ring_centre_m:
        description: The ring's centre (x, y, z) in the calibration's world, m; null takes the point nearest all the
          bout's cameras' optical axes (least squares).
        type:
        - array
        - 'null'
        items:
          type: number
        minItems: 3
        maxItems: 3
        default: null
      keep_outside:
        description: Keep the people outside the ring in the 3D tables (and the fit and physics after them).
        type: boolean
        default: false
    additionalProperties: false
  tracking:
    type: object
    default: {}
    additionalProperties: false
    description: Person detection and per-view tracking of bouts with source2d = video (rule track); ringcap.track,
      ringcap.detect.
    properties:
      detector:
        type: object
        default: {}
        additionalProperties: false
        description: The person detector, an ONNX export of the YOLOX, RTMDet (mmdeploy) or YOLOv8 family, its
          input size and layout (NCHW or NHWC) read from the graph; examples in config/models/;
          ringcap.detect.DetectorSettings.
        properties:
          model:
            description: Path of the ONNX detector, or the name of a shipped asset (the demo's detector trained on
              synthetic renders).
            type: string
            default: ringcap_detector.onnx
          family:
            description: 'Output layout: `yolox` (one output (1, N, 5 + C): cx, cy, w, h, objectness, class scores),
              `rtmdet` (mmdeploy `dets` (1, N, 5) x0, y0, x1, y1, score and `labels` (1, N)), `yolov8` (one output
              (1, 4 + C, N): cx, cy, w, h, class scores), `blazepose` (MediaPipe BlazePose''s detector, a .tflite
              file run with LiteRT; config/models/blazepose.yaml), or `auto` (from the graph''s outputs; a .tflite
              file is blazepose); it sets the defaults of channel_order, mean, std and letterbox_center.'
            type: string
            enum:
            - auto
            - yolox
            - rtmdet
            - yolov8
            - blazepose
            default: auto
          landmark_model:
            description: blazepose family only - BlazePose's full-body landmark model (.tflite, LiteRT), whose 33
              landmarks' extent is each detected person's box; a path or the name setup installed it under.
            type: string
            default: mediapipe/pose_landmark_full.tflite
          input_hw:
            description: Input height and width used when the model's input shape is dynamic, px.
            type: array
            items:
              type: integer
            default:
            - 256
            - 320
          channel_order:
            description: Channel order the model expects, `bgr` or `rgb`; `auto` = the family's (yolox, rtmdet
              `bgr`; yolov8 `rgb`).
            type: string
            enum:
            - auto
            - bgr
            - rgb
            default: auto
          mean:
            description: Per-channel mean subtracted from the input, 0..255 scale, in channel_order; empty = the
              family's (yolox none; rtmdet 103.53, 116.28, 123.675; yolov8 0, 0, 0). [0, 0, 0] with std [1, 1, 1]
              is no normalisation.
            type: array
            items:
              type: number
            default: []
          std:
            description: Per-channel standard deviation dividing the input, 0..255 scale, in channel_order; empty
              = the family's (yolox none; rtmdet 57.375, 57.12, 58.395; yolov8 255, 255, 255).
            type: array
            items:
              type: number
            default: []
          letterbox_center:
            description: Centre the letterboxed frame (true) or pad right and bottom only (false); null = the
              family's (yolox, rtmdet false; yolov8 true).
            type:
            - boolean
            - 'null'
            default: null
          decoded:
            description: yolox family only - model outputs are already boxes in input px (YOLOX
              decode_in_inference), else grid offsets and log sizes.
            type: boolean
            default: false
          strides:
            description: yolox family, raw outputs - grid strides of the output pyramid levels, px per cell
              (official YOLOX [8, 16, 32]; a static anchor count that does not match fails when the model loads).
            type: array
            items:
              type: integer
            default:
            - 8
          person_class:
            description: Index of the person class among the model's class scores (yolox, yolov8) or labels
              (rtmdet); 0 in COCO.
            type: integer
            default: 0
          score_threshold:
            description: Minimum score (objectness x class score) of a kept box, 0..1.
            type: number
            default: 0.3
          nms_iou:
            description: IoU above which non-maximum suppression drops the lower-scored box, 0..1.
            type: number
            default: 0.65
          min_box_px:
            description: Boxes with a side shorter than this are dropped, px (frame).
            type: number
            default: 8.0
          providers:
            description: onnxruntime execution providers in order of preference (CPU is always appended).
            type: array
            items:
              type: string
            default:
            - CUDAExecutionProvider
            - CPUExecutionProvider
          threads:
            description: onnxruntime intra-op threads, threads (0 = all cores).
            type: integer
            default: 0
      tracker:
        type: object
        default: {}
        additionalProperties: false
        description: The tracker (Kalman motion + colour appearance memory, Hungarian assignment);
          ringcap.track.TrackerSettings. Frames are the camera's video frames.
        properties:
          max_tracks:
            description: Track ids that may exist, ids (null = the bout's persons in the ring, n_boxers + referees; 0 = unlimited).
            type:
            - integer
            - 'null'
            default: null
          iou_weight:
            description: Weight of 1 - IoU with the predicted box in the assignment cost.
            type: number
            default: 1.0
          appearance_weight:
            description: Weight of the appearance distance (Bhattacharyya, 0..1) in the assignment cost.
            type: number
            default: 2.0
          min_iou:
            description: Motion gate, the minimum IoU of a detection with a track's predicted box, 0..1 (a track
              that loses its person takes him back by appearance, ringcap.track.tracker).
            type: number
            default: 0.2
          max_appearance_distance:
            description: Appearance gate, the largest appearance distance of a match, 0..1.
            type: number
            default: 0.6
          reid_distance:
            description: A lost track is revived by appearance alone below this distance, 0..1.
            type: number
            default: 0.45
          min_hits:
            description: Consecutive detections before a new track is reported, frames.
            type: integer
            default: 3
          max_lost_frames:
            description: A lost track is forgotten after this many frames, frames.
            type: integer
            default: 300
          min_score:
            description: Detections below this score never start or revive a track, 0..1.
            type: number
            default: 0.3
          memory_rate:
            description: Weight of a new clean view in a track's long-term appearance memory, (0, 1].
            type: number
            default: 0.1
          clean_iou:
            description: A detection overlapping another by more than this IoU is not clean (no memory update).
            type: number
            default: 0.05
          max_coast_frames:
            description: A confirmed track whose predicted box is hidden inside another person's detection is
              carried on its prediction (rows with score 0) for at most this long, frames.
            type: integer
            minimum: 0
            default: 30
          hidden_ioa:
            description: Fraction of a track's predicted box that must lie inside another detection for it to count
              as hidden, (0, 1].
            type: number
            default: 0.5
          coast_velocity_decay:
            description: Factor applied to a carried track's Kalman velocity per frame, [0, 1].
            type: number
            default: 0.85
      max_bad_frames:
        description: Undecodable frames tolerated per video (skipped, no detections) before the camera fails,
          frames.
        type: integer
        minimum: 0
        default: 10
      max_empty_s:
        description: Fail the camera when no person is detected for longer than this, s (null = only log it).
        type:
        - number
        - 'null'
        default: null
      max_gap_frames:
        description: Offline, a hidden boxer's box is interpolated between his detections around a gap up to this
          long, where it lies inside a detected box (0 = off), frames.
        type: integer
        minimum: 0
        default: 60
      ring_gate:
        description: Only people standing in the ring take the tracker's ids (ringcap.track.ring_gate). Each box's
          person is placed by his box (the rays through its top and bottom, a standing person of person_height_m
          between them) and judged by his horizontal distance from the roles' ring centre; a track whose recent
          detections read beyond the roles' ring radius + margin_m, or whose feet read below_canvas_m under the
          canvas, is never given an id, so people outside the ropes cannot take a boxer's or the referee's. To
          track everyone, set enabled false and tracker.max_tracks 0.
        type: object
        default: {}
        additionalProperties: false
        properties:
          enabled:
            description: Judge boxes by where their person stands (needs upright cameras).
            type: boolean
            default: true
          person_height_m:
            description: The height assumed of everyone in view, m.
            type: number
            exclusiveMinimum: 0
            default: 1.7
          margin_m:
            description: How far beyond roles.ring_half_width_m + roles.ring_margin_m a box's person may read and
              still count as in the ring, m (the height assumption errs by ~10 % of the distance to the camera).
            type: number
            minimum: 0
            default: 0.5
          window:
            description: A track is judged by the median of its last this many detections, frames.
            type: integer
            minimum: 1
            default: 15
          below_canvas_m:
            description: A box whose feet read this far below the canvas stands off the ring's platform (a
              spectator whose box the detector drew down over the platform), m; the canvas's height is learnt per
              camera from the boxes reading inside the ring. null turns the test off.
            type: [number, "null"]
            exclusiveMinimum: 0
            default: 0.5
          canvas_samples:
            description: Boxes read inside the ring before the canvas's height is trusted.
            type: integer
            minimum: 1
            default: 30
      identity:
        description: Offline identity smoothing of each camera's tracks (Viterbi over id permutations with the
          whole video in view; ringcap.track.identity).
        type: object
        default: {}
        additionalProperties: false
        properties:
          enabled:
            description: Relabel the online tracks (false keeps the online tracker's ids).
            type: boolean
            default: true
          switch_cost:
            description: Cost of a change of the id permutation, appearance-distance units.
            type: number
            minimum: 0
            default: 0.5
          motion_weight:
            description: Cost per box height that an identity's box centre moves between frames.
            type: number
            minimum: 0
            default: 10.0
          rounds:
            description: Viterbi and appearance-memory re-estimation rounds, count.
            type: integer
            minimum: 1
            default: 3
          seed_frames:
            description: Each id's first appearance memory comes from its first rows within this many frames,
              frames.
            type: integer
            minimum: 1
            default: 30
  pose2d:
    type: object
    default: {}
    additionalProperties: false
    description: Top-down 2D pose on the tracked boxes (rule pose2d), an ONNX heatmap (ViTPose, HRNet) or
      SimCC (RTMPose) model, its input size and layout (NCHW or NHWC) read from the graph (mmpose's affine crop,
      ImageNet normalisation, 17 COCO keypoints); examples in config/models/; ringcap.pose2d.PoseSettings.
    properties:
      model:
        description: Path of the ONNX pose model (official ViTPose, HRNet and RTMPose exports load as they are), or
          the name of a shipped asset (the demo's model trained on synthetic renders).
        type: string
        default: ringcap_pose.onnx
      family:
        description: 'Output layout: `heatmap` (one output (B, K, h, w)), `simcc` (`simcc_x` (B, K, Wx) and
          `simcc_y` (B, K, Hy), RTMPose; K = 17 (COCO), 26 (Halpe) or 133 (COCO-WholeBody): the first 17
          keypoints are read), `blazepose` (MediaPipe BlazePose''s full-body
          landmark model, a .tflite file run with LiteRT, 33 landmarks regressed in crop px; it needs input_hw
          [256, 256], mean [0, 0, 0], std [255, 255, 255]: config/models/blazepose.yaml), or `auto` (from the
          graph''s outputs; a .tflite file is blazepose).'
        type: string
        enum:
        - auto
        - heatmap
        - simcc
        - blazepose
        default: auto
      region_model:
        description: blazepose family only - BlazePose's person detector (.tflite, LiteRT), run on each tracked
          box's neighbourhood to turn the person upright for the landmark model; a path or the name setup
          installed it under.
        type: string
        default: mediapipe/pose_detection.tflite
      landmark_passes:
        description: "blazepose family only - landmark passes per box. Pass 1 crops the detector's region; each
          further pass crops the region of the previous landmarks' alignment points (MediaPipe's video mode crops
          each frame from the last frame's landmarks)."
        type: integer
        minimum: 1
        maximum: 4
        default: 3
      input_hw:
        description: Input height and width used when the model's input shape is dynamic, px.
        type: array
        items:
          type: integer
        default:
        - 256
        - 192
      padding:
        description: Box enlargement before the crop, factor (mmpose's and RTMPose's 1.25).
        type: number
        default: 1.25
      channel_order:
        description: Channel order the model reads, `rgb` (mmpose's ViTPose, HRNet and RTMPose) or `bgr`.
        type: string
        enum:
        - rgb
        - bgr
        default: rgb
      mean:
        description: Per-channel mean subtracted from the crop, 0..255 scale, in channel_order (ImageNet).
        type: array
        items:
          type: number
        default:
        - 123.675
        - 116.28
        - 103.53
      std:
        description: Per-channel standard deviation dividing the crop, 0..255 scale, in channel_order (ImageNet).
        type: array
        items:
          type: number
        default:
        - 58.395
        - 57.12
        - 57.375
      decode:
        description: Sub-pixel heatmap decoding (`dark`, `quarter` shift, or `argmax`); heatmap family.
        type: string
        enum:
        - dark
        - quarter
        - argmax
        default: dark
      blur_kernel:
        description: Size of DARK's Gaussian blur, heatmap px (odd).
        type: integer
        default: 11
      simcc_split_ratio:
        description: simcc family - SimCC bins per input px (RTMPose 2.0; checked against the graph's output
          lengths when they are static), bins/px.
        type: number
        default: 2.0
      simcc_score:
        description: simcc family - keypoint score from the maxima of its x and y vectors, `min` (mmpose,
          rtmlib) or `mean`; clipped to 0..1.
        type: string
        enum:
        - min
        - mean
        default: min
      flip_test:
        description: Average with the outputs (heatmaps or SimCC vectors) of the horizontally flipped crop (twice
          the cost).
        type: boolean
        default: false
      flip_shift:
        description: Shift the flipped heatmaps by 1 px (non-UDP models such as ViTPose's classic head); heatmap
          family (SimCC vectors are flipped without a shift).
        type: boolean
        default: true
      batch_size:
        description: Crops per InferenceSession.run (across persons and frames), crops.
        type: integer
        minimum: 1
        default: 32
      providers:
        description: onnxruntime execution providers in order of preference (CPU is always appended; CUDA first
          when present).
        type: array
        items:
          type: string
        default:
        - CUDAExecutionProvider
        - CPUExecutionProvider
      threads:
        description: onnxruntime intra-op threads, threads (0 = all cores).
        type: integer
        default: 0
      hidden_confidence:
        description: Scale of the keypoint confidences of a hidden boxer's box (a tracks row with score 0, carried
          or interpolated), whose crop shows mostly the boxer in front (0 = triangulation ignores them), fraction.
        type: number
        minimum: 0
        maximum: 1
        default: 0.0
  qa:
    type: object
    default: {}
    additionalProperties: false
    description: The QA page of each bout x camera set (results/qa/{bout}/{camset}/index.html); ringcap.qa.
    properties:
      overlay_frames:
        description: Frames per camera in the strip of frames with reprojected skeletons, frames (0 = no strip).
        type: integer
        default: 4
      overlay_width_px:
        description: Width each overlay frame is scaled to, px.
        type: integer
        default: 320
      jpeg_quality:
        description: JPEG quality of the overlay frames, 1..100.
        type: integer
        default: 80
      heatmap_max_columns:
        description: Longer bouts are max-pooled over frames into at most this many heatmap columns, columns.
        type: integer
        default: 600
      flag_reproj_error_px:
        description: A person-frame whose median joint reprojection error exceeds this is flagged for review, px.
        type: number
        default: 10.0
      flag_min_views:
        description: A person-frame whose median joint is seen by fewer views than this is flagged, views.
        type: integer
        default: 2
      flag_merge_gap_frames:
        description: Flagged runs of one person and reason at most this many frames apart are merged, frames.
        type: integer
        default: 2
      viewer_max_frames:
        description: The 3D view keeps every k-th frame so that at most this many remain, frames.
        type: integer
        default: 3000
      scrubber_fps:
        description: Frames per bout-second the frame scrubber keeps and plays at, frames/s.
        type: number
        default: 5.0
      scrubber_max_frames:
        description: At most this many frames per camera in the frame scrubber, frames (0 = no scrubber).
        type: integer
        default: 600
      scrubber_size_px:
        description: Longer side of each frame scrubber image, px.
        type: integer
        default: 240
      scrubber_jpeg_quality:
        description: JPEG quality of the frame scrubber images, 1..100 (with 240 px and 5 frames/s, 4 cameras take
          about 10 MB per bout-minute).
        type: integer
        default: 60
      floor_z_m:
        description: Height of the floor the feet check measures from (world frame, Z up), m; as physics.floor_z_m.
        type: number
        default: 0.0
      checks:
        type: object
        default: {}
        additionalProperties: false
        description: Levels of the checks behind each bout x camera set's verdict (metrics.json `verdict`, top of
          the QA page; ringcap.qa.checks). Each check has a `warn` and a `fail` level in its unit (null = never);
          crossing one adds that severity and a reason. Checks need no ground truth.
        properties:
          keypoint_confidence_warn:
            description: 'Per camera: mean keypoint confidence of its detections (rows with any confident keypoint),
              0..1; lower is bad (the 2D model does not see people). Level at which it warns (null = never).'
            type: [number, 'null']
            default: 0.4
          keypoint_confidence_fail:
            description: 'Per camera: mean keypoint confidence of its detections (rows with any confident keypoint),
              0..1; lower is bad (the 2D model does not see people). Level at which it fails (null = never).'
            type: [number, 'null']
            default: 0.25
          associated_share_warn:
            description: 'Per camera: share of its detections the association matched with another view, 0..1; lower
              is bad (detections that are not people, or a wrong calibration). Level at which it warns (null = never).'
            type: [number, 'null']
            default: 0.5
          associated_share_fail:
            description: 'Per camera: share of its detections the association matched with another view, 0..1; lower
              is bad (detections that are not people, or a wrong calibration). Level at which it fails (null = never).'
            type: [number, 'null']
            default: 0.2
          reference_recall_warn:
            description: 'Per camera of a video bout that also brings imported keypoints: share of their persons (4
              or more keypoints of confidence > 0.3) a tracked box meets at IoU >= 0.5, 0..1; lower is bad (the
              detector misses people). Level at which it warns (null = never).'
            type: [number, 'null']
            default: 0.5
          reference_recall_fail:
            description: 'Per camera of a video bout that also brings imported keypoints: share of their persons (4
              or more keypoints of confidence > 0.3) a tracked box meets at IoU >= 0.5, 0..1; lower is bad (the
              detector misses people). Level at which it fails (null = never).'
            type: [number, 'null']
            default: 0.2
          track_segment_s_warn:
            description: 'Per camera (video 2D source): median length of its per-view track segments, s; lower is bad
              (fragmented tracks). Level at which it warns (null = never).'
            type: [number, 'null']
            default: 1.0
          track_segment_s_fail:
            description: 'Per camera (video 2D source): median length of its per-view track segments, s; lower is bad
              (fragmented tracks). Level at which it fails (null = never).'
            type: [number, 'null']
            default: null
          extra_persons_warn:
            description: 'Persons triangulated beyond the sheet''s n_boxers + referees, persons; higher is bad. Level
              at which it warns (null = never).'
            type: [number, 'null']
            default: 0
          extra_persons_fail:
            description: 'Persons triangulated beyond the sheet''s n_boxers + referees, persons; higher is bad. Level
              at which it fails (null = never).'
            type: [number, 'null']
            default: null
          missing_persons_warn:
            description: 'Boxers and referees of the sheet never triangulated, persons; higher is bad. Level at which
              it warns (null = never).'
            type: [number, 'null']
            default: 0
          missing_persons_fail:
            description: 'Boxers and referees of the sheet never triangulated, persons; higher is bad. Level at which
              it fails (null = never).'
            type: [number, 'null']
            default: null
          role_margin_m_warn:
            description: 'Where more persons than boxers are triangulated: how much farther (median pelvis distance)
              the nearest other person stays from a boxer than the boxers from each other, m; lower is bad (the
              roles, told apart by that distance, are ambiguous). Level at which it warns (null = never).'
            type: [number, 'null']
            default: 0.3
          role_margin_m_fail:
            description: 'As role_margin_m_warn, m; lower is bad. Level at which it fails (null = never).'
            type: [number, 'null']
            default: null
          reprojection_error_px_warn:
            description: 'Per person: median reprojection error of the triangulated joints, px; higher is bad. Level
              at which it warns (null = never).'
            type: [number, 'null']
            default: 10.0
          reprojection_error_px_fail:
            description: 'Per person: median reprojection error of the triangulated joints, px; higher is bad. Level
              at which it fails (null = never).'
            type: [number, 'null']
            default: 25.0
          views_per_joint_warn:
            description: 'Per person: median number of views of a triangulated joint, views; lower is bad (a boxer
              seen by two cameras only is weak evidence). Level at which it warns (null = never).'
            type: [number, 'null']
            default: 3.0
          views_per_joint_fail:
            description: 'Per person: median number of views of a triangulated joint, views; lower is bad (a boxer
              seen by two cameras only is weak evidence). Level at which it fails (null = never).'
            type: [number, 'null']
            default: null
          filled_share_warn:
            description: 'Per person: share of present joints filled by spline or EKF instead of triangulated, 0..1;
              higher is bad. Level at which it warns (null = never).'
            type: [number, 'null']
            default: 0.3
          filled_share_fail:
            description: 'Per person: share of present joints filled by spline or EKF instead of triangulated, 0..1;
              higher is bad. Level at which it fails (null = never).'
            type: [number, 'null']
            default: 0.7
          bone_length_cv_warn:
            description: 'Per person: median over limbs of the limb length''s coefficient of variation (std / mean)
              over the bout, 0..1; higher is bad. Level at which it warns (null = never).'
            type: [number, 'null']
            default: 0.15
          bone_length_cv_fail:
            description: 'Per person: median over limbs of the limb length''s coefficient of variation (std / mean)
              over the bout, 0..1; higher is bad. Level at which it fails (null = never).'
            type: [number, 'null']
            default: 0.35
          fit_residual_mm_warn:
            description: 'Per person: median over frames of the mean distance between fitted and triangulated COCO17
              joints, mm; higher is bad. Level at which it warns (null = never).'
            type: [number, 'null']
            default: 50.0
          fit_residual_mm_fail:
            description: 'Per person: median over frames of the mean distance between fitted and triangulated COCO17
              joints, mm; higher is bad. Level at which it fails (null = never).'
            type: [number, 'null']
            default: 120.0
          fit_residual_over_noise_warn:
            description: 'Per person: the fit''s mean distance to its triangulated joints over the random error
              their varying bone lengths imply (stages.fit.per_person.residual_over_noise), ratio; higher is bad.
              Level at which it warns (null = never).'
            type: [number, 'null']
            default: 1.5
          fit_residual_over_noise_fail:
            description: 'Per person: the fit''s mean distance to its triangulated joints over the random error
              their varying bone lengths imply (stages.fit.per_person.residual_over_noise), ratio; higher is bad.
              Level at which it fails (null = never).'
            type: [number, 'null']
            default: 3.0
          fit_reprojection_px_warn:
            description: 'Per person: median distance between the fitted joints projected into each camera and its 2D
              detections, px; higher is bad. Level at which it warns (null = never).'
            type: [number, 'null']
            default: 15.0
          fit_reprojection_px_fail:
            description: 'Per person: median distance between the fitted joints projected into each camera and its 2D
              detections, px; higher is bad. Level at which it fails (null = never).'
            type: [number, 'null']
            default: 40.0
          reference_correction_mm_warn:
            description: 'Physics: mean distance the floor-consistent reference moved the fit''s joints
              (stages.physics.reference_correction_mm), mm; higher is bad. Level at which it warns (null = never).'
            type: [number, 'null']
            default: 30.0
          reference_correction_mm_fail:
            description: 'Physics: mean distance the floor-consistent reference moved the fit''s joints
              (stages.physics.reference_correction_mm), mm; higher is bad. Level at which it fails (null = never).'
            type: [number, 'null']
            default: 80.0
          physics_departure_mm_warn:
            description: 'Per person: mean distance of the simulated joints from the floor-consistent reference the
              tracker followed, mm; higher is bad (the physics motion is not the fit''s). Level at which it warns
              (null = never).'
            type: [number, 'null']
            default: 50.0
          physics_departure_mm_fail:
            description: 'Per person: mean distance of the simulated joints from the floor-consistent reference the
              tracker followed, mm; higher is bad (the physics motion is not the fit''s). Level at which it fails
              (null = never).'
            type: [number, 'null']
            default: 150.0
          lost_share_warn:
            description: 'Per person: share of frames where the physics lost tracking, 0..1; higher is bad. Level at
              which it warns (null = never).'
            type: [number, 'null']
            default: 0.05
          lost_share_fail:
            description: 'Per person: share of frames where the physics lost tracking, 0..1; higher is bad. Level at
              which it fails (null = never).'
            type: [number, 'null']
            default: 0.25
          falls_warn:
            description: 'Per person: physics lost-tracking events (falls), count; higher is bad. Level at which it
              warns (null = never).'
            type: [number, 'null']
            default: 0
          falls_fail:
            description: 'Per person: physics lost-tracking events (falls), count; higher is bad. Level at which it
              fails (null = never).'
            type: [number, 'null']
            default: null
          residual_force_pct_warn:
            description: 'Physics: median root residual force (stages.physics.residual_force_pct_median), % of body
              weight; higher is bad. Level at which it warns (null = never).'
            type: [number, 'null']
            default: 25.0
          residual_force_pct_fail:
            description: 'Physics: median root residual force (stages.physics.residual_force_pct_median), % of body
              weight; higher is bad. Level at which it fails (null = never).'
            type: [number, 'null']
            default: 60.0
          feet_height_m_warn:
            description: 'Per person: distance of the lower foot (SMPL ankles and feet) from the floor (qa.floor_z_m)
              at the median frame, physics motion where it ran else the fit, above or below, m; higher is bad. Level
              at which it warns (null = never).'
            type: [number, 'null']
            default: 0.1
          feet_height_m_fail:
            description: 'Per person: distance of the lower foot (SMPL ankles and feet) from the floor (qa.floor_z_m)
              at the median frame, physics motion where it ran else the fit, above or below, m; higher is bad. Level
              at which it fails (null = never).'
            type: [number, 'null']
            default: 0.3
  fit:
    type: object
    default: {}
    description: SMPL kinematic fitting by staged LBFGS (the poster's kinematic optimisation); ringcap.fit.
    properties:
      body_model_path:
        description: Body model file or directory; null takes the shipped ringcap (anny-built, SMPL-layout) model.
          Official SMPL files (`SMPL_NEUTRAL.pkl`, `.npz`, or a directory holding them) load by this path.
        type:
        - string
        - 'null'
        default: null
      keypoint_regressor_path:
        description: Table of the 2D detector's keypoints as body-mesh vertex combinations, replacing the body
          model's own COCO17 regressor in the fit, its shape pass, ground, physics and export; null keeps the
          model's. A `.npy` array, or a `.npz` holding it under `regressor` (or as its only array) or written by
          scipy.sparse.save_npz; shape (17, V) in COCO17 order or (25, V) in OpenPose BODY_25 order (e.g.
          EasyMocap's `J_regressor_body25.npy` for SMPL), V the body model's vertices, each row's weights summing
          to 1.
        type:
        - string
        - 'null'
        default: null
      gender:
        description: '`neutral`, `male` or `female`; picks the file in a directory of official SMPL models.'
        type: string
        enum:
        - neutral
        - male
        - female
        default: neutral
      gmm_path:
        description: Pose GMM prior; null takes the shipped mixture trained on the synthetic repertoire, else
          SMPLify's official `gmm_08.pkl`.
        type:
        - string
        - 'null'
        default: null
      vposer_path:
        description: VPoser v2 checkpoint (official V02_05 `.ckpt`, or a state-dict `.pt`); null takes the shipped
          small VPoser trained on the synthetic repertoire.
        type:
        - string
        - 'null'
        default: null
      num_betas:
        description: Shape coefficients fitted (the first of the model's), count.
        type: integer
        minimum: 0
        default: 10
      weights:
        description: The poster's w1..w6 (w3 split into pose and shape).
        type: object
        default: {}
        properties:
          data_2d:
            description: w1 on the Geman-McClure-robustified reprojection error, per px^2.
            type: number
            default: 0.05
          data_3d:
            description: w2 on the confidence-weighted squared 3D joint distance, per m^2.
            type: number
            default: 1000.0
          reg_pose:
            description: w3 on the squared body pose, per rad^2.
            type: number
            default: 0.001
          reg_shape:
            description: w3 on the squared shape coefficients (unit-variance units).
            type: number
            default: 0.01
          smooth:
            description: w4 on frame-to-frame pose (rad^2) and vertex (m^2) differences, at smooth_reference_fps.
            type: number
            default: 1.0
          accel:
            description: On the vertices' squared second differences over time (m^2, summed over the mesh; zero at
              constant velocity), at smooth_reference_fps (scaled by (fps / it)^4 otherwise) and by each stage's
              smooth_scale; 0 = off.
            type: number
            minimum: 0
            default: 0.0
          gmm:
            description: w5 on the GMM negative log-likelihood of the body pose, per nat.
            type: number
            default: 0.005
          vposer:
            description: w6 on the squared norm of the VPoser latent.
            type: number
            default: 0.005
        additionalProperties: false
      stages:
        description: The LBFGS schedule, run in order. Each stage frees some of `global` (orientation and
          translation), `body_pose`, `betas` for `iterations` LBFGS iterations, scaling the prior, smoothness and
          2D weights by prior_scale, smooth_scale, data_2d_scale.
        type: array
        items:
          type: object
          required:
          - name
          - free
          - iterations
          properties:
            name:
              type: string
              description: Stage name (logs).
            free:
              type: array
              items:
                type: string
                enum:
                - global
                - body_pose
                - betas
              description: Parameter groups optimised in this stage.
            iterations:
              type: integer
              minimum: 1
              description: LBFGS iterations (max_iter), count.
            prior_scale:
              type: number
              description: Multiplies reg_pose, reg_shape, gmm and vposer.
            smooth_scale:
              type: number
              description: Multiplies smooth.
            data_2d_scale:
              type: number
              description: Multiplies data_2d.
          additionalProperties: false
        default:
        - name: orient_transl
          free:
          - global
          iterations: 10
          prior_scale: 1.0
          smooth_scale: 1.0
          data_2d_scale: 0.0
        - name: body_pose
          free:
          - global
          - body_pose
          iterations: 25
          prior_scale: 4.0
          smooth_scale: 1.0
          data_2d_scale: 1.0
        - name: all
          free:
          - global
          - body_pose
          - betas
          iterations: 25
          prior_scale: 1.0
          smooth_scale: 1.0
          data_2d_scale: 1.0
      gm_sigma_px:
        description: Geman-McClure scale of the 2D term, px (reference px, see reference_px_per_m).
        type: number
        default: 20.0
      gmm_saturation_nats:
        description: null (the default) = the GMM prior as the poster has it; c = each frame's GMM negative
          log-likelihood above the mixture's floor passes through c x / (c + x), so that the prior shapes the poses
          it knows and stops pulling a pose far outside them (the evidence then decides), nats. The demo's fitted
          poses sit at a median 107 nats, the Pose2Sim bystander's at 3900 (boxing prior).
        type: [number, 'null']
        exclusiveMinimum: 0
        default: null
      vposer_saturation:
        description: As gmm_saturation_nats, for each frame's VPoser ||z||^2 (demo median 20, Pose2Sim bystander
          1200); null = off.
        type: [number, 'null']
        exclusiveMinimum: 0
        default: null
      min_confidence_2d:
        description: 2D keypoints below this confidence are ignored.
        type: number
        default: 0.2
      confidence_triangulated:
        description: Confidence c_i of a triangulated 3D joint in L3D.
        type: number
        default: 1.0
      confidence_spline:
        description: Confidence c_i of a spline-filled 3D joint in L3D.
        type: number
        default: 0.5
      confidence_ekf:
        description: Confidence c_i of an EKF-filled 3D joint in L3D.
        type: number
        default: 0.3
      chunk_frames:
        description: Long bouts are fitted in windows of this many frames (bounds memory), frames.
        type: integer
        default: 300
      overlap_frames:
        description: Consecutive windows share (and cross-fade over) this many frames, frames.
        type: integer
        default: 30
      shape_frames:
        description: Frames spread over the bout on which the shared shape is fitted first, frames.
        type: integer
        default: 48
      smooth_vertices:
        description: Evenly spaced mesh vertices whose displacement enters L_smooth (0 = all), count.
        type: integer
        default: 128
      smooth_reference_fps:
        description: Frame rate at which weights.smooth applies as given (scaled by (fps / this)^2 otherwise), Hz.
        type: number
        default: 30.0
      lbfgs_history:
        description: LBFGS history size, count.
        type: integer
        default: 20
      reference_px_per_m:
        description: The 2D term's weight and gm_sigma_px are per px of a view that images 1 m at the person as this many px (about the synthetic 640x480 ring rig's scale); each view's residuals are rescaled by this / (f / depth), so that the 2D-3D balance does not depend on image resolution or distance; null = raw px. px/m.
        type:
        - number
        - "null"
        default: 85.0
      views_full_confidence:
        description: A joint triangulated from n views gets confidence_triangulated * min(1, (n - 1) / (views_full_confidence - 1)); two-view points have no redundancy and a weak depth, so their 2D evidence decides more; 1 or 2 = all views alike. Views.
        type: integer
        default: 1
      precondition:
        description: Optimise each parameter in units that move the keypoints about equally (a diagonal preconditioner from the body's lever arms, ringcap.fit.model.parameter_scales); LBFGS converges in far fewer iterations.
        type: boolean
        default: true
      double_precision:
        description: Optimise in float64 (else float32).
        type: boolean
        default: false
    additionalProperties: false
  export:
    type: object
    default: {}
    description: Per-bout interop exports (USD, AMASS .npz, TRC) and the dataset partitions; ringcap.export.
    properties:
      trc_units:
        description: Length unit of the TRC marker files, declared in their header (`mm` or `m`).
        type: string
        enum:
        - mm
        - m
        default: mm
      trc_up_axis:
        description: Up axis of the TRC files; `Y` (OpenSim's convention, world Z written as Y by a rotation) or
          `Z` (ringcap's world frame as is).
        type: string
        enum:
        - Y
        - Z
        default: Y
      usd_format:
        description: USD file encoding; `usd` (binary crate) or `usda` (text, about 4x larger).
        type: string
        enum:
        - usd
        - usda
        default: usd
      smpl_source:
        description: SMPL motion exported to USD, AMASS and the SMPL24 TRC; `auto` (the fit stage's when the workflow
          has a fit rule, else a synthetic bout's ground truth, else none), `fit`, `ground_truth` or `none`.
        type: string
        enum:
        - auto
        - fit
        - ground_truth
        - none
        default: auto
      amass_gender:
        description: Gender written to the AMASS files (`neutral`, `male`, `female`); null takes the body model's.
        type:
        - string
        - 'null'
        default: null
    additionalProperties: false
  physics:
    type: object
    default: {}
    description: MuJoCo humanoids generated from each person's shape and the multi-person iLQR tracker that
      makes the kinematic fit physically plausible; ringcap.physics.
    properties:
      humanoid:
        type: object
        additionalProperties: false
        default: {}
        description: How each person's MuJoCo humanoid is generated (geoms, masses, servos, contacts).
        properties:
          density_kg_m3:
            description: Body density giving each geom's mass from its volume, kg/m^3.
            type: number
            default: 1000.0
          radius_percentile:
            description: "Capsule radius: this percentile of the distances of a segment's skin vertices from its axis, %."
            type: number
            default: 80.0
          armature_kg_m2:
            description: Armature (reflected rotor inertia) of every hinge; steadies light segments, kg m^2.
            type: number
            default: 0.02
          joint_damping_nm_s:
            description: Passive viscous damping of every hinge, N m s/rad.
            type: number
            default: 2.0
          kp_legs_nm_rad:
            description: Position-servo stiffness of hips and knees, N m/rad.
            type: number
            default: 1500.0
          kp_spine_nm_rad:
            description: Position-servo stiffness of the three spine joints, N m/rad.
            type: number
            default: 1500.0
          kp_neck_nm_rad:
            description: Position-servo stiffness of neck and head, N m/rad.
            type: number
            default: 150.0
          kp_arms_nm_rad:
            description: Position-servo stiffness of collars, shoulders and elbows, N m/rad.
            type: number
            default: 250.0
          kp_ankles_nm_rad:
            description: Position-servo stiffness of the ankles, N m/rad.
            type: number
            default: 600.0
          kp_wrists_nm_rad:
            description: Position-servo stiffness of wrists and toes (light segments), N m/rad.
            type: number
            default: 40.0
          damping_ratio:
            description: Servo damping as a ratio of critical damping (MuJoCo `dampratio`), dimensionless.
            type: number
            default: 1.0
          friction:
            description: Sliding friction coefficient of floor and body contacts, dimensionless.
            type: number
            default: 1.0
          residual_force_max_frac:
            description: Bound of each component of the weak root residual force (world frame), as a fraction of body weight.
            type: number
            default: 0.3
          residual_torque_max_nm:
            description: Bound of each component of the root residual torque, N m.
            type: number
            default: 250.0
          timestep_s:
            description: Simulation step (rounded so that a whole number of steps makes one mocap frame), s.
            type: number
            default: 0.0033333333333333335
          contact_timeconst_s:
            description: Contact stiffness as MuJoCo's solref time constant (>= 2 steps), s.
            type: number
            default: 0.006666666666666667
          contact_dmax:
            description: Contact impedance reached at depth (MuJoCo solimp[1], in (0, 1)); closer to 1 is harder, dimensionless.
            type: number
            default: 0.99
      tracking:
        type: object
        additionalProperties: false
        default: {}
        description: The receding-horizon iLQR tracker (cost weights, horizon, derivatives, iterations).
        properties:
          flat_toes:
            description: Set the reference's toe hinges to zero (COCO-17 keypoints do not observe the toes).
            type: boolean
            default: true
          level_feet:
            description: Turn the reference's soles level where a foot is near the floor (the fit does not observe foot pitch).
            type: boolean
            default: true
          bend_legs:
            description: Raise a reference foot that is below the floor by bending its leg (hip fixed, foot orientation kept); the whole body is lifted only by the depth both feet share. False lifts the whole body for the deeper foot.
            type: boolean
            default: true
          reference_smoothing_frames:
            description: Gaussian sigma of the low-pass over time on the fit's root position, root orientation and joint angles before it becomes the reference (its frame-to-frame jitter makes the controls chatter); 0 turns it off, frames.
            type: number
            minimum: 0
            default: 1.0
          horizon_s:
            description: iLQR planning horizon, s.
            type: number
            default: 0.2
          derivative_skip:
            description: Transition derivatives (mjd_transitionFD) every this many knots (simulation steps), interpolated between; 10 puts them on the mocap frames at 30 fps and 300 Hz, so that every window starts on one the last plan took, knots.
            type: integer
            default: 10
          derivative_reuse:
            description: Take the transition derivatives on the simulation steps that are multiples of derivative_skip and reuse them in later iterations and re-plans while the state there moved at most derivative_reuse_tolerance and the same contacts are active (false, the tracker before; every window then takes its own, every derivative_skip knots from its start).
            type: boolean
            default: true
          derivative_reuse_tolerance:
            description: Largest change of any position coordinate at a knot (m for the root translation, rad for the rest) for which its earlier transition derivatives are reused, m or rad.
            type: number
            minimum: 0
            default: 0.05
          derivative_window_ends:
            description: With derivative_reuse, also take transition derivatives at each window's first and last knot (off the derivative_skip grid, so never reused); false holds the nearest grid knot's derivatives there, boolean.
            type: boolean
            default: false
          analytic_control_jacobian:
            description: Take the control Jacobian B of each transition derivative in closed form (the constraint solver's Hessian and the implicitfast step; it matches the finite difference to about 1e-6) and only A by finite differences, about a third of each derivative's cost saved; false, or a model with parts it does not cover, takes both by finite differences, boolean.
            type: boolean
            default: true
          backward_float32:
            description: Run the iLQR backward pass (Riccati recursion) in single precision, about 1.8x its double-precision rate; the gains are handed back in double precision, boolean.
            type: boolean
            default: false
          iterations:
            description: iLQR iterations per mocap frame (warm-started from the previous frame's plan).
            type: integer
            default: 1
          first_iterations:
            description: iLQR iterations at the first frame (cold start).
            type: integer
            default: 3
          replan_every:
            description: iLQR iterations every this many mocap frames; between them the shifted plan, rolled out with its feedback gains, is applied, frames.
            type: integer
            default: 2
          threads:
            description: Persons optimised in parallel (block updates against the others' last plans), at most this many at once.
            type: integer
            minimum: 1
            default: 2
          parallel:
            description: How the persons run in parallel; processes (forked workers that each own their persons, free of Python's interpreter lock; the same motion as threads, measured 1.3x less CPU) or threads (one Python thread per person; taken where fork is unavailable).
            type: string
            enum: [processes, threads]
            default: processes
          w_position:
            description: Weight of the joint positions relative to the root joint (L_p), per m^2.
            type: number
            default: 100.0
          world_offsets:
            description: Measure those relative positions in world axes (a trunk leaning or turned away from the reference costs at every joint) instead of in the root frame.
            type: boolean
            default: true
          w_root_position:
            description: Weight of the root position in the world (part of L_p), per m^2.
            type: number
            default: 2000.0
          w_root_orientation:
            description: Weight of the root orientation in the world (part of L_p), per rad^2.
            type: number
            default: 30.0
          w_velocity:
            description: Weight of the joint velocities (L_v), per (rad/s)^2 or (m/s)^2.
            type: number
            default: 0.01
          w_control:
            description: Weight of L_reg = ||u - u_ref||^2 with u_ref = q_ref + (kv + damping) / kp * qdot_ref (servo targets that make each servo a PD tracker of the reference), per rad^2.
            type: number
            default: 4.0
          w_residual:
            description: Weight of the root residual, per (fraction of its bound)^2.
            type: number
            default: 0.5
          w_collision:
            description: Weight of max(0, eps - dist)^2 between geoms of different persons (L_collision), per m^2.
            type: number
            default: 30000.0
          collision_margin_m:
            description: "eps of the collision term: geoms of different persons closer than this are penalised, m."
            type: number
            default: 0.01
          w_floor:
            description: Weight of max(0, -dist)^2 of the person's geoms penetrating the floor, per m^2.
            type: number
            default: 30000.0
          control_deviation_max_rad:
            description: Servo targets stay within this of the reference angles, rad.
            type: number
            default: 0.5
          regularization:
            description: Initial Levenberg-Marquardt term added to Quu, dimensionless.
            type: number
            default: 0.0001
          lost_position_error_m:
            description: Mean joint error to the reference beyond which tracking is lost (person reset), m.
            type: number
            default: 0.35
          fall_height_frac:
            description: Root below this fraction of its reference height counts as a fall (tracking lost).
            type: number
            default: 0.6
      floor_z_m:
        description: Optional override of the floor, m; null (default) takes the ground stage's plane
          (results/ground). Set, the physics floor is the horizontal plane z = floor_z_m of the calibration's world;
          the simulation, its floor contact and its floor, skate and contact metrics all use that plane.
        type: [number, "null"]
        default: null
    additionalProperties: false
  ground:
    type: object
    default: {}
    additionalProperties: false
    description: The floor plane of each bout x camera set from the triangulated standing feet (when the sheet gives
      no `floor`), and the floor frame the physics runs in; ringcap.ground.
    properties:
      ankle_height_m:
        description: Height of the COCO ankle keypoint above the sole of a flat foot for a person of the body model's
          mean leg length (scaled by each person's leg length), m; null measures it on the fit's body model.
        type: [number, "null"]
        default: null
      still_speed_m_s:
        description: A foot slower than this (over still_window_s) is standing, m/s.
        type: number
        default: 0.3
      still_window_s:
        description: The foot's speed is its displacement over this centred window (averaging out the
          triangulation's frame-to-frame noise), s.
        type: number
        default: 0.2
      max_jump_m:
        description: A foot moving more than this between two frames is a jump (not standing), m.
        type: number
        default: 0.15
      min_still_feet:
        description: Fewest standing-foot samples (person-frames) a floor is fitted to; fewer is an error.
        type: integer
        default: 20
      min_extent_m:
        description: Spread (standard deviation along the plane) the standing feet need for the floor's tilt to be
          fitted; below, the tilt the feet cannot show is the calibration's z axis (or the people's up), m.
        type: number
        default: 0.3
      ransac_threshold_m:
        description: Inlier distance of the RANSAC plane, m.
        type: number
        default: 0.03
      ransac_iterations:
        description: RANSAC plane hypotheses, count.
        type: integer
        default: 400
      max_up_angle_deg:
        description: Largest angle between the floor's normal and the people's mean spine direction (pelvis to neck);
          beyond, the floor is refused as incoherent, degrees.
        type: number
        default: 40.0
      inconsistent_foot_m:
        description: A person whose median foot height over the floor is beyond this is named inconsistent, m.
        type: number
        default: 0.1
      sheet_disagreement_m:
        description: A sheet `floor` farther than this from the feet's floor (at the people's mean position) is
          warned about in the ground json, m.
        type: number
        default: 0.2
      preferred_views:
        description: The plane is fitted to feet triangulated from at least this many cameras when there are
          min_still_feet of them, else to all, count.
        type: integer
        default: 3
      seed:
        description: RANSAC random seed.
        type: integer
        default: 0
      foot_keypoints:
        description: Take each sole from the foot's lowest triangulated foot keypoint (heel, big or small toe) where
          the 2D source carries them (imported OpenPose BODY_25 / BODY_25B), else, and without them, from the ankle
          less the body model's ankle height; the ground json's sole_source says which. Off by default, as on the
          Pose2Sim bout OpenPose's triangulated toe points sit 3-8 cm over the sole (floor 77 mm high, the ankles'
          61 mm).
        type: boolean
        default: false
      foot_keypoint_height_m:
        description: Height over the floor of a standing foot's lowest foot keypoint (toe tip or heel, annotated on
          the foot's outline), m; 0 takes it as touching the floor.
        type: number
        default: 0.0
      max_foot_from_ankle_m:
        description: A foot keypoint farther than this from its ankle is not taken as that foot's sole (a
          mistriangulation or the other foot's), m.
        type: number
        default: 0.3
required:
- bouts
- camera_sets
additionalProperties: false
