# Ingest: probe every video end to end, check it against the sheet and the calibration, write the manifest and
# the calibration in ringcap's own form (metres, validated).


rule ingest:
    input:
        bout_sources,
    output:
        manifest="results/ingest/{bout}/manifest.json",
        calibration="results/ingest/{bout}/calibration.json",
    params:
        bout=lambda wc: BOUTS[wc.bout],
        settings=config["ingest"],
        code=script_code("../scripts/ingest.py"),
    log:
        "logs/ingest/{bout}.log",
    benchmark:
        "benchmarks/ingest/{bout}.tsv"
    resources:
        mem_mb=1000,
    conda:
        "../../envs/conda/ringcap.yaml"
    script:
        "../scripts/ingest.py"
