"""The workflow's stages, declared once: the rule that makes each 2D source, and for every stage that reports into
QA its rule, where it writes its metrics and benchmarks, and which bouts and camera sets it runs for.

common.smk (``stage_metric_inputs``, ``stage_benchmarks``, ``runs_on_camset``, ``reconstructed``) and qa.smk read
this table; rule files register nothing. Plain Python (imported by common.smk: Snakemake puts an included file's
directory on ``sys.path``), so tests read it too. Stages are listed in data-flow order, the order of their sections
in ``qa/metrics.json``.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from types import MappingProxyType

# 2D source (bout sheet column ``source2d``) -> the rule writing its results/keypoints2d/{bout}/{camera}.parquet.
# A bout whose source has no rule here (``none``) is only ingested; the 3D stages run for the others.
SOURCE_RULES: Mapping[str, str] = MappingProxyType({
    "keypoints": "import_keypoints",
    "ground_truth": "keypoints_from_ground_truth",
    "video": "pose2d",
})
SOURCE_RULE = "{source_rule}"  # a Stage.rule standing for the rule of the bout's 2D source


@dataclass(frozen=True)
class Stage:
    """One stage as QA sees it.

    ``rule``: the rule whose jobs the stage is (``SOURCE_RULE``: that of the bout's 2D source); the stage is left out
    where the Snakefile does not define it. ``metrics``: its metrics file per bout x camera set (``{bout}``,
    ``{camset}``), None when it reports none. ``benchmark``: its benchmark files (``{rule}``, ``{bout}``, ``{camset}``,
    ``{camera}``: one file per camera of the camera set where the pattern names the camera). ``sources``: the 2D
    sources whose bouts it runs for (None: every reconstructed bout); ``metrics_sources``: those whose bouts have its
    metrics (None: the same as ``sources``). ``camsets_config``: the config key listing the camera sets it runs on
    (default ``camsets_default``), None when it runs on all. ``reconstructed_only``: whether it runs only for bouts
    whose 2D source has a rule (the ingest runs for every bout).
    """

    name: str
    rule: str
    metrics: str | None
    benchmark: str
    sources: tuple[str, ...] | None = None
    metrics_sources: tuple[str, ...] | None = None
    camsets_config: str | None = None
    camsets_default: tuple[str, ...] = ()
    reconstructed_only: bool = True

    def rule_for(self, source2d: str) -> str | None:
        """The rule of this stage's jobs for a bout with this 2D source (None: its source has no rule)."""
        return SOURCE_RULES.get(source2d) if self.rule == SOURCE_RULE else self.rule

    def camsets(self, config: Mapping) -> tuple[str, ...] | None:
        """The camera sets the stage runs on under this config (None: all)."""
        if self.camsets_config is None:
            return None
        return tuple(config.get(self.camsets_config, self.camsets_default))

    def runs_for(self, source2d: str, camset: str, config: Mapping) -> bool:
        """Whether the stage runs for a bout with this 2D source, on this camera set."""
        camsets = self.camsets(config)
        return ((not self.reconstructed_only or source2d in SOURCE_RULES)
                and (self.sources is None or source2d in self.sources)
                and (camsets is None or camset in camsets))

    def metrics_path(self, bout: str, camset: str, source2d: str, config: Mapping) -> str | None:
        """This bout x camera set's metrics file of the stage, None where it writes none."""
        sources = self.metrics_sources if self.metrics_sources is not None else self.sources
        if self.metrics is None or not self.runs_for(source2d, camset, config) or (
                sources is not None and source2d not in sources):
            return None
        return self.metrics.format(bout=bout, camset=camset)

    def benchmark_paths(self, bout: str, camset: str, cameras: Sequence[str], source2d: str,
                        config: Mapping) -> list[str]:
        """The benchmark files of the stage's jobs this bout x camera set depends on (sorted; none where it does
        not run)."""
        if not self.runs_for(source2d, camset, config):
            return []
        rule = self.rule_for(source2d)
        return sorted({self.benchmark.format(rule=rule, bout=bout, camset=camset, camera=c) for c in cameras})


STAGES: tuple[Stage, ...] = (
    Stage("ingest", "ingest", None, "benchmarks/{rule}/{bout}.tsv", reconstructed_only=False),
    Stage("track", "track", "results/track/{bout}/{camset}.metrics.json", "benchmarks/{rule}/{bout}/{camera}.tsv",
          sources=("video",)),
    # The 2D source's benchmarks for every bout (import, noise model or pose2d); metrics for video bouts only.
    Stage("pose2d", SOURCE_RULE, "results/pose2d/{bout}/{camset}.metrics.json", "benchmarks/{rule}/{bout}/{camera}.tsv",
          metrics_sources=("video",)),
    Stage("triangulate", "triangulate", "results/triangulate/{bout}/{camset}.metrics.json",
          "benchmarks/{rule}/{bout}/{camset}.tsv"),
    Stage("fit", "fit", "results/fit/{bout}/{camset}.metrics.json", "benchmarks/{rule}/{bout}/{camset}.tsv"),
    # The costliest stage runs on the camera sets in config physics_camsets only.
    Stage("physics", "physics", "results/physics/{bout}/{camset}.metrics.json", "benchmarks/{rule}/{bout}/{camset}.tsv",
          camsets_config="physics_camsets", camsets_default=("all",)),
)
STAGE_BY_NAME: Mapping[str, Stage] = MappingProxyType({s.name: s for s in STAGES})
