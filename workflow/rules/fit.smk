# SMPL kinematic fitting per bout x camera set (the poster's "Kinematics Optimization"): shape, pose and
# translation by staged LBFGS on the triangulated joints and the camera set's 2D keypoints, with GMM and VPoser
# priors. Licensed SMPL / VPoser / GMM files load from the paths in config fit.* (the shipped ones otherwise).
# Shape pass and per-segment pose passes: segments.smk; this rule joins the segments and measures the joined fit.


rule fit:
    input:
        unpack(ground_truth_inputs),
        **FIT_INPUTS,
        plan=f"{SEGMENT_DIR}/plan.json",
        shape=f"{SEGMENT_DIR}/shape.json",
        segments=segment_files(f"{SEGMENT_DIR}/fit/{{segment}}.parquet"),
    output:
        fit="results/fit/{bout}/{camset}.parquet",
        metrics="results/fit/{bout}/{camset}.metrics.json",
    params:
        cameras=camset_cameras,
        settings=config.get("fit", {}),
        code=script_code("../scripts/fit.py"),
        ground_truth=lambda wc: BOUTS[wc.bout].ground_truth,
    log:
        "logs/fit/{bout}/{camset}.log",
    benchmark:
        "benchmarks/fit/{bout}/{camset}.tsv"
    threads: 1  # a join: the segments' jobs do the work
    resources:
        mem_mb=3000,
    conda:
        "../../envs/conda/ringcap.yaml"
    script:
        "../scripts/fit.py"
