# ringcap: multi-view video of boxing bouts -> multi-person 3D motion dataset.
# This file is the table of contents; rules live in workflow/rules/, adapters in workflow/scripts/,
# the library in src/ringcap/. Data flow and file layout: README.md.

from snakemake.utils import min_version

min_version("9.0")


configfile: "config/config.yaml"


report: "reports/workflow.rst"


include: "workflow/rules/common.smk"
include: "workflow/rules/synth.smk"
include: "workflow/rules/ingest.smk"
include: "workflow/rules/keypoints2d.smk"
include: "workflow/rules/pose2d.smk"
include: "workflow/rules/checks2d.smk"  # the 2D checks, beside association
include: "workflow/rules/reconstruct.smk"
include: "workflow/rules/segments.smk"  # long bouts as time segments (fit, physics)
include: "workflow/rules/fit.smk"
include: "workflow/rules/ground.smk"
include: "workflow/rules/physics.smk"
include: "workflow/rules/qa.smk"
include: "workflow/rules/export.smk"  # after the stages whose tables it exports


rule all:
    input:
        expand("results/qa/{pair[0]}/{pair[1]}/index.html", pair=bout_camsets()),
        expand("results/export/{pair[0]}/{pair[1]}", pair=EXPORT_PAIRS),
        DATASET_FILES,  # exactly the tables each pair has (export.smk DATASET_TABLES)
    default_target: True
