"""Adapter: one table of one bout x camera set in the dataset (results/dataset/{table}/bout=/camset=/part-0)."""

import json
from pathlib import Path

from ringcap.export import partition_table, write_partition_table
from ringcap.io.calibration import read_calibration
from ringcap.logs import job_logging

wc, inp, params = snakemake.wildcards, snakemake.input, snakemake.params
with job_logging(snakemake.log[0], where=f"bout {wc.bout!r}, camera set {wc.camset!r}, table {wc.table!r}"):
    fps = json.loads(Path(inp.manifest).read_text(encoding="utf-8"))["fps"]
    rig = read_calibration(inp.calibration, "opencv_json").subset(params.cameras)
    fill = {"bout": wc.bout, "camset": wc.camset, "cameras": list(rig.names), "fps": fps}
    table, metadata = partition_table(wc.table, list(params.sources), fill)
    write_partition_table(snakemake.output[0], wc.table, table, metadata)
