# Per bout x camera set: the interop exports (USD, AMASS .npz, TRC), and one job per table of the table-first dataset
# (results/dataset/{table}/bout={bout}/camset={camset}/part-0.parquet; the dataset card, index and manifest are
# written beside the table directories with the index at the end of the run, qa.smk). SMPL motion comes from the fit
# rule when one is defined before this file is included (include it after the fit and physics rules), else from a
# synthetic bout's ground truth (config export.smpl_source).

from ringcap.export.dataset import dataset_kinds, partition_path, partition_pattern, stage_sources
from ringcap.export.stage import choose_smpl_source
from ringcap.io.tables import DATASET_KINDS

EXPORT_PAIRS = [(b, s) for b, s in bout_camsets() if reconstructed(b)]
EXPORT_SMPL = {
    (b, s): choose_smpl_source(config.get("export", {}).get("smpl_source", "auto"), workflow.is_rule("fit"),
                               BOUTS[b].ground_truth, b, s)
    for b, s in EXPORT_PAIRS
}
PHYSICS_CAMSETS = {s for _, s in EXPORT_PAIRS if workflow.is_rule("physics") and runs_on_camset("physics", s)}
# The table kinds each pair has (physics only where it runs, ground truth only where it exists); rule all asks for
# exactly these files.
DATASET_TABLES = {
    (b, s): dataset_kinds(fit=workflow.is_rule("fit"), physics=s in PHYSICS_CAMSETS,
                          ground_truth=bool(BOUTS[b].ground_truth))
    for b, s in EXPORT_PAIRS
}
DATASET_FILES = [str(partition_path("results/dataset", k, b, s)) for (b, s), ks in DATASET_TABLES.items() for k in ks]


rule export:
    input:
        unpack(ground_truth_inputs),
        joints3d="results/triangulate/{bout}/{camset}.parquet",
        calibration="results/ingest/{bout}/calibration.json",
        manifest="results/ingest/{bout}/manifest.json",
        smpl=lambda wc: EXPORT_SMPL[(wc.bout, wc.camset)].fit_inputs,
        physics=lambda wc: [f"results/physics/{wc.bout}/{wc.camset}.parquet"] if wc.camset in PHYSICS_CAMSETS else [],
    output:
        export=directory("results/export/{bout}/{camset}"),
    params:
        settings=config.get("export", {}),
        cameras=camset_cameras,
        smpl=lambda wc: EXPORT_SMPL[(wc.bout, wc.camset)],
        body_model=config.get("fit", {}).get("body_model_path"),  # the body model the fit used (None: shipped)
        keypoint_regressor=config.get("fit", {}).get("keypoint_regressor_path"),  # None: the model's own
        code=script_code("../scripts/export.py"),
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


rule dataset_table:
    input:
        # A ground-truth table's files lie in the synth rule's directory output: that directory (ground_truth_inputs)
        # is its input, the files its sources (params).
        ground_truth=lambda wc: (ground_truth_inputs(wc).get("ground_truth_files", []) if wc.table.startswith("gt_")
                                 else []),
        stage_files=lambda wc: ([] if wc.table.startswith("gt_") else
                                stage_sources(wc.table, wc.bout, wc.camset, camset_cameras(wc), None)),
        calibration="results/ingest/{bout}/calibration.json",
        manifest="results/ingest/{bout}/manifest.json",
    output:
        partition_pattern("results/dataset"),
    wildcard_constraints:
        table="|".join(DATASET_KINDS),
    params:
        sources=lambda wc: stage_sources(wc.table, wc.bout, wc.camset, camset_cameras(wc),
                                         BOUTS[wc.bout].ground_truth),
        cameras=camset_cameras,
        code=script_code("../scripts/dataset_table.py"),
    log:
        "logs/dataset/{bout}/{camset}/{table}.log",
    benchmark:
        "benchmarks/dataset/{bout}/{camset}/{table}.tsv"
    conda:
        "../../envs/conda/ringcap.yaml"
    script:
        "../scripts/dataset_table.py"
