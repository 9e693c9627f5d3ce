# The floor per bout x camera set: the sheet's `floor` when given, else a robust plane through the standing feet of
# the triangulation; its floor frame (z up, floor at z = 0) is where the physics stage simulates.


rule ground:
    input:
        unpack(ground_foot_inputs),
        joints3d="results/triangulate/{bout}/{camset}.parquet",
        manifest="results/ingest/{bout}/manifest.json",
    output:
        ground="results/ground/{bout}/{camset}.json",
    params:
        settings=config.get("ground", {}),
        floor=lambda wc: BOUTS[wc.bout].floor or "",
        body_model=config.get("fit", {}).get("body_model_path"),  # ankle height of the fit's body model
        keypoint_regressor=config.get("fit", {}).get("keypoint_regressor_path"),  # None: the model's own
        cameras=camset_cameras,
        triangulation=config["triangulation"],  # the foot keypoints are triangulated as the joints are
        code=script_code("../scripts/ground.py"),
    log:
        "logs/ground/{bout}/{camset}.log",
    benchmark:
        "benchmarks/ground/{bout}/{camset}.tsv"
    resources:
        mem_mb=1500,
    conda:
        "../../envs/conda/ringcap.yaml"
    script:
        "../scripts/ground.py"
