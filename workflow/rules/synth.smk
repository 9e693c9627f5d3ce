# The embedded demo: synthetic bouts with ground truth, rendered into ordinary videos.


rule synth:
    output:
        directory("resources/synth/{bout}"),
    params:
        settings=lambda wc: SYNTHETIC[wc.bout],
        code=script_code("../scripts/synth.py"),
    log:
        "logs/synth/{bout}.log",
    benchmark:
        "benchmarks/synth/{bout}.tsv"
    threads: 2
    resources:
        mem_mb=4000,
    conda:
        "../../envs/conda/ringcap.yaml"
    script:
        "../scripts/synth.py"
