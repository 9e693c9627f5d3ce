# QA: metrics.json and index.html per bout x camera set; the dataset index over all of them.


rule qa:
    input:
        unpack(stage_metric_inputs),
        manifest="results/ingest/{bout}/manifest.json",
        calibration="results/ingest/{bout}/calibration.json",
        # The stage tables the page draws from; empty for bouts whose 3D stages do not run.
        keypoints=lambda wc: camset_keypoints(wc) if reconstructed(wc.bout) else [],
        # The 2D checks (rule checks_2d), here to be in the DAG: they run, and log why, also when association fails.
        checks_2d=lambda wc: f"results/qa/{wc.bout}/{wc.camset}/checks2d.json" if reconstructed(wc.bout) else [],
        association=lambda wc: f"results/associate/{wc.bout}/{wc.camset}.parquet" if reconstructed(wc.bout) else [],
        joints3d=lambda wc: f"results/triangulate/{wc.bout}/{wc.camset}.parquet" if reconstructed(wc.bout) else [],
        # (Named *_table: the stage names themselves are the stages' metrics inputs.)
        ground_truth_files=lambda wc: ground_truth_inputs(wc).get("ground_truth_files", []),
        fit_table=lambda wc: f"results/fit/{wc.bout}/{wc.camset}.parquet" if "fit" in stage_metric_inputs(wc) else [],
        physics_table=lambda wc: (f"results/physics/{wc.bout}/{wc.camset}.parquet"
                                  if "physics" in stage_metric_inputs(wc) else []),
        # The floor the feet checks measure from: the ground stage's, where physics needed it (else qa.floor_z_m).
        ground=lambda wc: (f"results/ground/{wc.bout}/{wc.camset}.json"
                           if "physics" in stage_metric_inputs(wc) else []),
        benchmarks=lambda wc: [f for fs in stage_benchmarks(wc).values() for f in fs],
    output:
        metrics=report("results/qa/{bout}/{camset}/metrics.json", caption="../../reports/qa_metrics.rst",
                       category="{bout}", subcategory="{camset}",
                       labels={"bout": "{bout}", "camera set": "{camset}", "file": "metrics.json"}),
        page=report("results/qa/{bout}/{camset}/index.html", caption="../../reports/qa_page.rst",
                    category="{bout}", subcategory="{camset}",
                    labels={"bout": "{bout}", "camera set": "{camset}", "file": "QA page"}),
    params:
        stages=lambda wc: list(stage_metric_inputs(wc)),
        benchmarks=stage_benchmarks,
        cameras=camset_cameras,
        body_model=config.get("fit", {}).get("body_model_path"),
        ground_truth=lambda wc: BOUTS[wc.bout].ground_truth,
        settings=config.get("qa", {}),
        code=script_code("../scripts/qa.py"),
    log:
        "logs/qa/{bout}/{camset}.log",
    benchmark:
        "benchmarks/qa/{bout}/{camset}.tsv"
    conda:
        "../../envs/conda/ringcap.yaml"
    script:
        "../scripts/qa.py"


# The dataset index (results/dataset/index.html, manifest.json, README.md) is a view of what every bout x camera set
# under results/ produced (whichever sheet listed it) or why it failed. It is rebuilt at the end of every run,
# successful or not, rather than by a rule: with --keep-going a rule could not run once one bout failed, and a file
# written outside a rule would look up to date to the next run.
onsuccess:
    from ringcap.qa.dataset import write_dataset_index

    write_dataset_index(bout_camsets(), Path("results"), Path("logs"), sheet=str(config["bouts"]))


onerror:
    from ringcap.qa.dataset import write_dataset_index

    write_dataset_index(bout_camsets(), Path("results"), Path("logs"), sheet=str(config["bouts"]))
