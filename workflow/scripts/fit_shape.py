"""Adapter: the fit's shape pass over one camera set's whole bout -> each person's betas, shared by its segments."""

import json

from ringcap.associate import read_association
from ringcap.body import load_body_model
from ringcap.fit import FitSettings, load_priors
from ringcap.fit.inputs import read_joints3d
from ringcap.fit.join import shape_to_json
from ringcap.fit.stage import fit_shape
from ringcap.io.atomic import write_text
from ringcap.io.calibration import read_calibration
from ringcap.io.keypoints2d import read_camera_set
from ringcap.logs import job_logging
from ringcap.settings import parse_settings

wc = snakemake.wildcards
with job_logging(snakemake.log[0], where=f"bout {wc.bout!r}, camera set {wc.camset!r}"):
    settings = parse_settings(FitSettings, snakemake.params.settings, "fit")
    manifest = json.loads(open(snakemake.input.manifest, encoding="utf-8").read())
    rig = read_calibration(snakemake.input.calibration, "opencv_json").subset(snakemake.params.cameras)
    shape = fit_shape(read_joints3d(snakemake.input.joints3d), read_camera_set(snakemake.input.keypoints),
                      read_association(snakemake.input.association), rig,
                      load_body_model(settings.body_model_path, settings.gender,
                                      settings.keypoint_regressor_path),
                      load_priors(settings.gmm_path, settings.vposer_path), settings, manifest["fps"], bout=wc.bout)
    write_text(snakemake.output.shape, json.dumps(shape_to_json(shape)))
