# Config and sheet validation, camera sets, wildcard constraints and the path helpers every rule uses.

import json
import re
from pathlib import Path

from ringcap.io.sheet import check_synthetic_sources, load_bouts, load_schema, validate_config
from ringcap.provenance import code_hash_of_script
from stages import SOURCE_RULES, STAGE_BY_NAME, STAGES  # workflow/rules/stages.py: the stages, declared once

SCHEMAS = Path(workflow.current_basedir).parent / "schemas"
validate_config(config, load_schema(SCHEMAS / "config.schema.yaml"))
CAMERA_SETS = config["camera_sets"]
BOUTS = load_bouts(config["bouts"], load_schema(SCHEMAS / "bouts.schema.yaml"), CAMERA_SETS)
SYNTHETIC = {b: s for b, s in config["synthetic"].items() if b in BOUTS}
check_synthetic_sources(SYNTHETIC, BOUTS)


def _alternatives(names):
    """A wildcard regex matching exactly these names (or nothing when there are none)."""
    names = sorted(set(names))
    return "|".join(re.escape(n) for n in names) if names else "(?!x)x"


def bouts_with_source(source):
    return [b for b, bout in BOUTS.items() if bout.source2d == source]


wildcard_constraints:
    bout=_alternatives(BOUTS),
    camset=_alternatives(CAMERA_SETS),
    camera=_alternatives(c for bout in BOUTS.values() for c in bout.cameras),


def bout_camsets():
    """(bout, camset) pairs the DAG fans out over."""
    return [(b, s) for b, bout in BOUTS.items() for s in bout.camera_sets]


def camset_cameras(wildcards):
    return BOUTS[wildcards.bout].camset_cameras(wildcards.camset, CAMERA_SETS)


def existing(paths):
    """Declare only files that exist: a missing one then fails its bout's job with a clear message (raised by the
    stage) instead of failing the whole DAG at build time with a MissingInputException."""
    return [p for p in paths if Path(p).exists()]


def bout_sources(wildcards):
    """Input files of a bout: the synth rule's directory for synthetic bouts, else its videos and calibration."""
    bout = BOUTS[wildcards.bout]
    if bout.bout_id in SYNTHETIC:
        return [f"resources/synth/{bout.bout_id}"]
    return existing([bout.calibration, *bout.videos.values(), *bout.keypoints.values()])


def script_code(script):
    """The code version of a script, given as in a script directive (relative to the calling rule file). It hashes
    the script and the ringcap modules it imports, transitively (ringcap.provenance.code_hash_of_script)."""
    return code_hash_of_script(Path(workflow.current_basedir) / script)


def reconstructed(bout):
    """Whether the 3D stages run for this bout: its 2D source has a rule (stages.SOURCE_RULES) and the Snakefile
    defines that rule."""
    source_rule = SOURCE_RULES.get(BOUTS[bout].source2d)
    return source_rule is not None and workflow.is_rule(source_rule)


def _stage_defined(stage, bout):
    """Whether the Snakefile defines the stage's rule for this bout and, for a 3D stage, the bout is reconstructed."""
    stage_rule = stage.rule_for(BOUTS[bout].source2d)
    return (stage_rule is not None and workflow.is_rule(stage_rule)
            and (not stage.reconstructed_only or reconstructed(bout)))


def stage_metric_inputs(wildcards):
    """Each stage's own metrics file for this bout x camera set, by stage name (stages.STAGES)."""
    bout, camset = wildcards.bout, wildcards.camset
    source2d = BOUTS[bout].source2d
    paths = {stage.name: stage.metrics_path(bout, camset, source2d, config)
             for stage in STAGES if _stage_defined(stage, bout)}
    return {name: path for name, path in paths.items() if path}


def runs_on_camset(stage, camset):
    """Whether stage ``stage`` (a name in stages.STAGES) runs on camera set ``camset`` (physics: config
    physics_camsets)."""
    camsets = STAGE_BY_NAME[stage].camsets(config)
    return camsets is None or camset in camsets


def stage_benchmarks(wildcards):
    """Benchmark files of every job this bout x camera set depends on, by QA stage name (stages.STAGES)."""
    bout, camset = wildcards.bout, wildcards.camset
    cameras = camset_cameras(wildcards)
    files = {stage.name: stage.benchmark_paths(bout, camset, cameras, BOUTS[bout].source2d, config)
             for stage in STAGES if _stage_defined(stage, bout)}
    for name in ("fit", "physics"):  # stages joined from segments (segments.smk): their segment jobs count too
        if files.get(name):
            files[name] = files[name] + segment_benchmarks(name, wildcards)
    return {name: paths for name, paths in files.items() if paths}


def camset_keypoints(wildcards):
    return [f"results/keypoints2d/{wildcards.bout}/{c}.parquet" for c in camset_cameras(wildcards)]


def association_settings(bout):
    """The config's association section, with the sheet's persons in the ring where the config leaves it open
    (``n_persons: all`` keeps every plausible track: the library's None)."""
    settings = dict(config["association"])
    if settings.get("n_persons") is None:
        settings["n_persons"] = BOUTS[bout].n_in_ring  # boxers and referees
    elif settings["n_persons"] == "all":
        settings["n_persons"] = None
    return settings


def role_settings(bout):
    """The config's roles section, with the sheet's ring centre where the bout's row gives one."""
    settings = dict(config["roles"])
    if BOUTS[bout].ring_centre_m is not None:
        settings["ring_centre_m"] = list(BOUTS[bout].ring_centre_m)
    return settings


def ground_truth_inputs(wildcards):
    """The bout's ground truth (the synth directory for synthetic bouts), when it has one."""
    bout = BOUTS[wildcards.bout]
    if not bout.ground_truth:
        return {}
    return {"ground_truth_files": bout_sources(wildcards) if bout.bout_id in SYNTHETIC else existing([bout.ground_truth])}


def ground_foot_inputs(wildcards):
    """For bouts with imported keypoints (the only 2D source that may carry foot keypoints): the camera set's foot
    keypoint files, the association indexing their rows and the calibration, to triangulate the soles of the feet."""
    if BOUTS[wildcards.bout].source2d != "keypoints":
        return {}
    return {"feet": [f"results/feet2d/{wildcards.bout}/{c}.parquet" for c in camset_cameras(wildcards)],
            "association": f"results/associate/{wildcards.bout}/{wildcards.camset}.parquet",
            "calibration": f"results/ingest/{wildcards.bout}/calibration.json"}


SEGMENT_DIR = "results/segments/{bout}/{camset}"  # segments.smk: plan, shape and per-segment fits and physics


def segment_indices(wildcards):
    """The segment numbers of this bout x camera set (its plan, the checkpoint's output)."""
    plan = checkpoints.segment_plan.get(bout=wildcards.bout, camset=wildcards.camset).output.plan
    with open(plan, encoding="utf-8") as fh:
        return list(range(len(json.load(fh)["segments"])))


def segment_files(pattern):
    """An input function: ``pattern`` (with {bout}, {camset}, {segment}) for every segment of the plan."""
    return lambda wc: [pattern.format(bout=wc.bout, camset=wc.camset, segment=i) for i in segment_indices(wc)]


def segment_benchmarks(stage, wildcards):
    """The benchmark files of a stage's segment jobs (QA's seconds of stages fit and physics include them)."""
    per_segment = {"fit": ["benchmarks/fit_segment/{bout}/{camset}/{segment}.tsv"],
                   "physics": ["benchmarks/physics_segment/{bout}/{camset}/{segment}.tsv"]}[stage]
    once = {"fit": ["benchmarks/segment_plan/{bout}/{camset}.tsv", "benchmarks/fit_shape/{bout}/{camset}.tsv"],
            "physics": []}[stage]
    files = [p.format(bout=wildcards.bout, camset=wildcards.camset) for p in once]
    return files + [f for p in per_segment for f in segment_files(p)(wildcards)]
