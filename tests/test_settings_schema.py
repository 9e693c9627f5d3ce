"""The config schema and the settings dataclasses agree: same keys, same defaults; parsing names bad keys."""

from pathlib import Path

import pytest

from ringcap.associate import AssociationSettings
from ringcap.errors import ConfigError
from ringcap.ingest import IngestSettings
from ringcap.io.sheet import load_schema
from ringcap.physics import PhysicsSettings
from ringcap.export import ExportSettings
from ringcap.fit import FitSettings
from ringcap.ground import GroundSettings
from ringcap.pose2d import PoseSettings
from ringcap.qa.settings import QASettings
from ringcap.segments import SegmentSettings
from ringcap.settings import parse_settings, settings_defaults
from ringcap.track import TrackStageSettings
from ringcap.triangulate.noise import NoiseSettings
from ringcap.triangulate.stage import TriangulationSettings

SCHEMA = load_schema(Path(__file__).resolve().parents[1] / "workflow" / "schemas" / "config.schema.yaml")
SECTIONS = {"ingest": IngestSettings, "noise2d": NoiseSettings, "association": AssociationSettings,
            "triangulation": TriangulationSettings, "qa": QASettings, "export": ExportSettings,
            "fit": FitSettings, "tracking": TrackStageSettings, "pose2d": PoseSettings, "physics": PhysicsSettings,
            "ground": GroundSettings, "segments": SegmentSettings}


def schema_defaults(section):
    out = {}
    for key, prop in section["properties"].items():
        out[key] = schema_defaults(prop) if "properties" in prop else prop["default"]
    return out


@pytest.mark.parametrize("name", SECTIONS)
def test_schema_defaults_equal_dataclass_defaults(name):
    assert schema_defaults(SCHEMA["properties"][name]) == settings_defaults(SECTIONS[name])


def test_parse_settings_nested_and_unknown_keys():
    s = parse_settings(TriangulationSettings, {"reject_threshold_px": 9.0, "trajectory": {"max_gap_frames": 4}},
                       "triangulation")
    assert s.reject_threshold_px == 9.0 and s.trajectory.max_gap_frames == 4
    assert s.ekf == TriangulationSettings().ekf
    n = parse_settings(NoiseSettings, {"occluded_confidence": [0.1, 0.2]}, "noise2d")
    assert n.occluded_confidence == (0.1, 0.2)
    with pytest.raises(ConfigError, match=r"config section 'triangulation.trajectory': unknown key\(s\) max_gap"):
        parse_settings(TriangulationSettings, {"trajectory": {"max_gap": 4}}, "triangulation")
    with pytest.raises(ConfigError, match="association setting max_step_m must be > 0"):
        parse_settings(AssociationSettings, {"max_step_m": -1.0}, "association")
