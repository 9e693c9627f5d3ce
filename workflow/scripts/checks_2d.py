"""Adapter: the camera set's 2D checks (ringcap.qa.gate), beside association: the verdict is written either way;
a failed check is logged as an error naming the cameras, so that a bout whose association then fails says why."""

import json

from ringcap.io.atomic import write_text
from ringcap.io.keypoints2d import read_camera_set
from ringcap.logs import job_logging
from ringcap.qa.gate import check_2d, failure_message
from ringcap.qa.settings import QASettings
from ringcap.settings import parse_settings

wc = snakemake.wildcards
with job_logging(snakemake.log[0], where=f"bout {wc.bout!r}, camera set {wc.camset!r}") as log:
    settings = parse_settings(QASettings, snakemake.params.settings, "qa")
    paths = snakemake.input.keypoints
    keypoints = read_camera_set([paths] if isinstance(paths, str) else list(paths))
    manifest = json.loads(open(snakemake.input.manifest, encoding="utf-8").read())
    result = check_2d(wc.bout, wc.camset, manifest, keypoints, list(snakemake.params.cameras), settings.checks)
    for reason in result["verdict"]["reasons"]:
        log.warning("2D check: %s", reason)
    if (message := failure_message(result)) is not None:
        log.error("QAFail: %s", message)
    write_text(snakemake.output[0], json.dumps(result, indent=1))
