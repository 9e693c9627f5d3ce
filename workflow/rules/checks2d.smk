# The 2D checks per bout x camera set from the keypoint tables alone (ringcap.qa.gate), beside association: a camera
# set whose detections do not look like people gets its verdict and a logged reason naming the cameras even when the
# association then finds nobody (the dataset index reads the logs of failed bouts).


rule checks_2d:
    input:
        keypoints=camset_keypoints,
        manifest="results/ingest/{bout}/manifest.json",
    output:
        "results/qa/{bout}/{camset}/checks2d.json",
    params:
        cameras=camset_cameras,
        settings=config.get("qa", {}),
        code=script_code("../scripts/checks_2d.py"),
    log:
        "logs/checks_2d/{bout}/{camset}.log",
    benchmark:
        "benchmarks/checks_2d/{bout}/{camset}.tsv"
    conda:
        "../../envs/conda/ringcap.yaml"
    script:
        "../scripts/checks_2d.py"
