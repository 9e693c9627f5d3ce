# SMPL kinematic fitting per bout x camera set (the poster's "Kinematics Optimization"): shape, pose and
# translation by staged LBFGS on the triangulated joints and the camera set's 2D keypoints, with GMM and VPoser
# priors. Licensed SMPL / VPoser / GMM files load from the paths in config fit.* (the shipped ones otherwise).


rule fit:
    input:
        unpack(ground_truth_inputs),
        joints3d="results/triangulate/{bout}/{camset}.parquet",
        keypoints=camset_keypoints,
        association="results/associate/{bout}/{camset}.parquet",
        calibration="results/ingest/{bout}/calibration.json",
        manifest="results/ingest/{bout}/manifest.json",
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
    threads: 2
    resources:
        mem_mb=3000,
    conda:
        "../../envs/conda/ringcap.yaml"
    script:
        "../scripts/fit.py"
