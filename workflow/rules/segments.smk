# Long bouts in time segments (config `segments`, ringcap.segments): a checkpoint plans each bout x camera set's
# segments from its triangulated frames; the fit's shape pass runs once per bout x camera set, its pose pass and
# the physics tracking once per segment; rules fit and physics (fit.smk, physics.smk) join the segments into the
# bout's tables at the paths every later stage reads. Input functions: common.smk (segment_files).

wildcard_constraints:
    segment=r"\d+",


localrules:
    segment_plan,


checkpoint segment_plan:
    input:
        joints3d="results/triangulate/{bout}/{camset}.parquet",
        manifest="results/ingest/{bout}/manifest.json",
    output:
        plan=f"{SEGMENT_DIR}/plan.json",
    params:
        settings=config["segments"],
        code=script_code("../scripts/segment_plan.py"),
    log:
        "logs/segment_plan/{bout}/{camset}.log",
    benchmark:
        "benchmarks/segment_plan/{bout}/{camset}.tsv"
    resources:
        mem_mb=500,
    conda:
        "../../envs/conda/ringcap.yaml"
    script:
        "../scripts/segment_plan.py"


FIT_INPUTS = dict(
    joints3d="results/triangulate/{bout}/{camset}.parquet",
    keypoints=camset_keypoints,
    association="results/associate/{bout}/{camset}.parquet",
    calibration="results/ingest/{bout}/calibration.json",
    manifest="results/ingest/{bout}/manifest.json",
)


rule fit_shape:
    input:
        **FIT_INPUTS,
    output:
        shape=f"{SEGMENT_DIR}/shape.json",
    params:
        cameras=camset_cameras,
        settings=config.get("fit", {}),
        code=script_code("../scripts/fit_shape.py"),
    log:
        "logs/fit_shape/{bout}/{camset}.log",
    benchmark:
        "benchmarks/fit_shape/{bout}/{camset}.tsv"
    threads: 2
    resources:
        mem_mb=3000,
    conda:
        "../../envs/conda/ringcap.yaml"
    script:
        "../scripts/fit_shape.py"


rule fit_segment:
    input:
        **FIT_INPUTS,
        plan=f"{SEGMENT_DIR}/plan.json",
        shape=f"{SEGMENT_DIR}/shape.json",
    output:
        fit=f"{SEGMENT_DIR}/fit/{{segment}}.parquet",
    params:
        cameras=camset_cameras,
        settings=config.get("fit", {}),
        code=script_code("../scripts/fit_segment.py"),
    log:
        "logs/fit_segment/{bout}/{camset}/{segment}.log",
    benchmark:
        "benchmarks/fit_segment/{bout}/{camset}/{segment}.tsv"
    threads: 2
    resources:
        mem_mb=3000,
    conda:
        "../../envs/conda/ringcap.yaml"
    script:
        "../scripts/fit_segment.py"


rule physics_segment:
    input:
        fit="results/fit/{bout}/{camset}.parquet",  # the joined fit: every segment starts from it
        ground="results/ground/{bout}/{camset}.json",
        manifest="results/ingest/{bout}/manifest.json",
        plan=f"{SEGMENT_DIR}/plan.json",
    output:
        result=f"{SEGMENT_DIR}/physics/{{segment}}.npz",
    params:
        settings=config.get("physics", {}),
        body_model=config.get("fit", {}).get("body_model_path"),  # the body model the fit used (None: shipped)
        keypoint_regressor=config.get("fit", {}).get("keypoint_regressor_path"),  # None: the model's own
        code=script_code("../scripts/physics_segment.py"),
    log:
        "logs/physics_segment/{bout}/{camset}/{segment}.log",
    benchmark:
        "benchmarks/physics_segment/{bout}/{camset}/{segment}.tsv"
    threads: 2
    resources:
        mem_mb=3000,
    conda:
        "../../envs/conda/ringcap.yaml"
    script:
        "../scripts/physics_segment.py"
