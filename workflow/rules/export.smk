# Per bout x camera set: the interop exports (USD, AMASS .npz, TRC) and the bout's partition of the hive-partitioned
# dataset (the dataset card, index and manifest are written with the index at the end of the run, qa.smk). SMPL motion comes from the fit rule when one is defined before
# this file is included (include it after the fit and physics rules), else from a synthetic bout's ground truth
# (config export.smpl_source).

from ringcap.export.stage import choose_smpl_source

EXPORT_PAIRS = [(b, s) for b, s in bout_camsets() if reconstructed(b)]
EXPORT_SMPL = {
    (b, s): choose_smpl_source(config.get("export", {}).get("smpl_source", "auto"), workflow.is_rule("fit"),
                               BOUTS[b].ground_truth, b, s)
    for b, s in EXPORT_PAIRS
}


rule export:
    input:
        unpack(ground_truth_inputs),
        keypoints=camset_keypoints,
        association="results/associate/{bout}/{camset}.parquet",
        joints3d="results/triangulate/{bout}/{camset}.parquet",
        calibration="results/ingest/{bout}/calibration.json",
        manifest="results/ingest/{bout}/manifest.json",
        smpl=lambda wc: EXPORT_SMPL[(wc.bout, wc.camset)].fit_inputs,
        physics=lambda wc: ([f"results/physics/{wc.bout}/{wc.camset}.parquet"]
                            if workflow.is_rule("physics") and runs_on_camset("physics", wc.camset) else []),
    output:
        export=directory("results/export/{bout}/{camset}"),
        partition=directory("results/dataset/bout={bout}/camset={camset}"),
    params:
        settings=config.get("export", {}),
        cameras=camset_cameras,
        smpl=lambda wc: EXPORT_SMPL[(wc.bout, wc.camset)],
        ground_truth=lambda wc: BOUTS[wc.bout].ground_truth,
        body_model=config.get("fit", {}).get("body_model_path"),  # the body model the fit used (None: shipped)
        code=code_hash("export", "body", "io", "physics.humanoid", "physics.reference"),
    log:
        "logs/export/{bout}/{camset}.log",
    benchmark:
        "benchmarks/export/{bout}/{camset}.tsv"
    resources:
        mem_mb=2000,
    conda:
        "../../envs/conda/ringcap.yaml"
    script:
        "../scripts/export.py"
