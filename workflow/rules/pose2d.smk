# The video 2D source, per camera (independent of the camera set): person detection + tracking, then top-down 2D
# pose on the tracked boxes, for bouts with source2d == "video". Per-camera metrics are summarised per camera set
# for QA. On a GPU cluster give pose2d (and track) a GPU in the profile, e.g. `set-resources: {pose2d: {gpu: 1}}`
# (slurm plugin: `gres: "gpu:1"`); onnxruntime takes CUDA first when present (settings `providers`).

from ringcap.detect import DetectorSettings
from ringcap.pose2d import PoseSettings
from ringcap.provenance import model_hash

VIDEO_BOUTS = _alternatives(bouts_with_source("video"))
# Content hashes of the configured model files (a param): replacing a model file re-runs what it made. BlazePose
# (.tflite, LiteRT) reads two files in each rule: the detector's landmark model, the pose model's region detector.
_DETECTOR = config.get("tracking", {}).get("detector", {})
_POSE = config.get("pose2d", {})
DETECTOR_MODELS = [_DETECTOR.get("model", DetectorSettings.model)]
if DetectorSettings(model=DETECTOR_MODELS[0], family=_DETECTOR.get("family", "auto")).is_blazepose:
    DETECTOR_MODELS.append(_DETECTOR.get("landmark_model", DetectorSettings.landmark_model))
POSE_MODELS = [_POSE.get("model", PoseSettings.model)]
if PoseSettings(model=POSE_MODELS[0], family=_POSE.get("family", "auto")).is_blazepose:
    POSE_MODELS.append(_POSE.get("region_model", PoseSettings.region_model))


rule track:
    input:
        sources=bout_sources,
        manifest="results/ingest/{bout}/manifest.json",
        calibration="results/ingest/{bout}/calibration.json",  # the ring gate: where each box's person stands
    output:
        tracks="results/track/{bout}/{camera}.parquet",
        metrics="results/track/{bout}/cameras/{camera}.metrics.json",
    wildcard_constraints:
        bout=VIDEO_BOUTS,
    params:
        settings=config.get("tracking", {}),
        roles=config.get("roles", {}),
        n_in_ring=lambda wc: BOUTS[wc.bout].n_in_ring,  # ids the tracker may give: boxers and referees
        ground_truth=lambda wc: BOUTS[wc.bout].ground_truth,
        code=script_code("../scripts/track.py"),
        model=lambda wc: [model_hash(m) for m in DETECTOR_MODELS],
    log:
        "logs/track/{bout}/{camera}.log",
    benchmark:
        "benchmarks/track/{bout}/{camera}.tsv"
    threads: 2
    resources:
        mem_mb=2000,
    conda:
        "../../envs/conda/ringcap.yaml"
    script:
        "../scripts/track.py"


rule pose2d:
    input:
        sources=bout_sources,
        manifest="results/ingest/{bout}/manifest.json",
        tracks="results/track/{bout}/{camera}.parquet",
    output:
        keypoints="results/keypoints2d/{bout}/{camera}.parquet",
        metrics="results/pose2d/{bout}/cameras/{camera}.metrics.json",
    wildcard_constraints:
        bout=VIDEO_BOUTS,
    params:
        settings=config.get("pose2d", {}),
        ground_truth=lambda wc: BOUTS[wc.bout].ground_truth,
        # A bout with both videos and imported keypoints: the keypoints are the QA's reference (recall, PCK).
        reference=lambda wc: [BOUTS[wc.bout].keypoints.get(wc.camera, ""), BOUTS[wc.bout].keypoints_format],
        code=script_code("../scripts/pose2d.py"),
        model=lambda wc: [model_hash(m) for m in POSE_MODELS],
    log:
        "logs/pose2d/{bout}/{camera}.log",
    benchmark:
        "benchmarks/pose2d/{bout}/{camera}.tsv"
    threads: 2
    resources:
        mem_mb=3000,
        gpu=0,
    conda:
        "../../envs/conda/ringcap.yaml"
    script:
        "../scripts/pose2d.py"


rule video_stage_metrics:
    # One camera set's summary of the per-camera track / pose2d metrics (mean and worst camera), for QA.
    input:
        lambda wc: [f"results/{wc.stage}/{wc.bout}/cameras/{c}.metrics.json" for c in camset_cameras(wc)],
    output:
        "results/{stage}/{bout}/{camset}.metrics.json",
    wildcard_constraints:
        bout=VIDEO_BOUTS,
        stage="track|pose2d",
    params:
        cameras=camset_cameras,
        code=script_code("../scripts/video_stage_metrics.py"),
    log:
        "logs/{stage}_metrics/{bout}/{camset}.log",
    conda:
        "../../envs/conda/ringcap.yaml"
    script:
        "../scripts/video_stage_metrics.py"
