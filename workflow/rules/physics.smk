# Physics per bout x camera set: generate the MuJoCo humanoids from the fit's shapes (MJCF written beside the
# result), track the SMPL fit with the multi-person iLQR controller, report plausibility metrics into QA.
# The tracking runs per segment (physics_segment, segments.smk); this rule joins the segments and measures them.


rule physics:
    input:
        unpack(ground_truth_inputs),
        fit="results/fit/{bout}/{camset}.parquet",
        ground="results/ground/{bout}/{camset}.json",  # the floor frame the simulation runs in
        manifest="results/ingest/{bout}/manifest.json",
        plan=f"{SEGMENT_DIR}/plan.json",
        segments=segment_files(f"{SEGMENT_DIR}/physics/{{segment}}.npz"),
    output:
        motion="results/physics/{bout}/{camset}.parquet",
        mjcf="results/physics/{bout}/{camset}.xml",
        metrics="results/physics/{bout}/{camset}.metrics.json",
    params:
        settings=config.get("physics", {}),
        body_model=config.get("fit", {}).get("body_model_path"),  # the body model the fit used (None: shipped)
        keypoint_regressor=config.get("fit", {}).get("keypoint_regressor_path"),  # None: the model's own
        code=script_code("../scripts/physics.py"),
        ground_truth=lambda wc: BOUTS[wc.bout].ground_truth,
    log:
        "logs/physics/{bout}/{camset}.log",
    benchmark:
        "benchmarks/physics/{bout}/{camset}.tsv"
    threads: 1  # a join: the segments' jobs do the work
    resources:
        mem_mb=3000,
    conda:
        "../../envs/conda/ringcap.yaml"
    script:
        "../scripts/physics.py"
