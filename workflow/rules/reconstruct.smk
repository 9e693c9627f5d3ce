# The 3D core per bout x camera set: cross-view identity association, then confidence-weighted triangulation with
# outlier handling, cubic-spline gap filling and the EKF fallback.


rule associate:
    input:
        keypoints=camset_keypoints,
        calibration="results/ingest/{bout}/calibration.json",
        manifest="results/ingest/{bout}/manifest.json",
    output:
        "results/associate/{bout}/{camset}.parquet",
    params:
        cameras=camset_cameras,
        settings=lambda wc: association_settings(wc.bout),
        code=script_code("../scripts/associate.py"),
    log:
        "logs/associate/{bout}/{camset}.log",
    benchmark:
        "benchmarks/associate/{bout}/{camset}.tsv"
    resources:
        mem_mb=2000,
    conda:
        "../../envs/conda/ringcap.yaml"
    script:
        "../scripts/associate.py"


rule triangulate:
    input:
        unpack(ground_truth_inputs),
        keypoints=camset_keypoints,
        association="results/associate/{bout}/{camset}.parquet",
        calibration="results/ingest/{bout}/calibration.json",
        manifest="results/ingest/{bout}/manifest.json",
    output:
        joints="results/triangulate/{bout}/{camset}.parquet",
        metrics="results/triangulate/{bout}/{camset}.metrics.json",
    params:
        cameras=camset_cameras,
        settings=config["triangulation"],
        code=script_code("../scripts/triangulate.py"),
        ground_truth=lambda wc: BOUTS[wc.bout].ground_truth,
        n_boxers=lambda wc: BOUTS[wc.bout].n_boxers,  # the roles: which persons are boxers, which referees
        referees=lambda wc: BOUTS[wc.bout].referees,
        roles=lambda wc: role_settings(wc.bout),  # the ring's extent: people outside it dropped
    log:
        "logs/triangulate/{bout}/{camset}.log",
    benchmark:
        "benchmarks/triangulate/{bout}/{camset}.tsv"
    threads: 2
    resources:
        mem_mb=2000,
    conda:
        "../../envs/conda/ringcap.yaml"
    script:
        "../scripts/triangulate.py"
