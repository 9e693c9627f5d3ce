"""The bout sheet and config: validation errors name the sheet, row, bout and column."""

from pathlib import Path

import pytest

from ringcap.errors import ConfigError
from ringcap.io.sheet import load_bouts, load_schema, validate_config
from support import write_sheet

SCHEMAS = Path(__file__).resolve().parents[1] / "workflow" / "schemas"
SHEET_SCHEMA = load_schema(SCHEMAS / "bouts.schema.yaml")
CONFIG_SCHEMA = load_schema(SCHEMAS / "config.schema.yaml")
CAMSETS = {"all": [], "pair": ["cam01", "cam02"]}


def row(**over):
    base = {"bout_id": "b1", "source2d": "video", "cameras": "cam01,cam02,cam03", "videos": "v/{camera}.mp4",
            "calibration": "c.toml", "fps": "30", "n_boxers": "2"}
    base.update(over)
    return base


def load(tmp_path, rows, camsets=CAMSETS):
    sheet = tmp_path / "bouts.tsv"
    write_sheet(sheet, rows)
    return load_bouts(sheet, SHEET_SCHEMA, camsets)


def test_valid_sheet_parses_with_defaults(tmp_path):
    bouts = load(tmp_path, [row(frame_offsets="cam02=3"), row(bout_id="b2", videos="cam01=a.mp4;cam02=b.mp4;cam03=c.mp4")])
    b1, b2 = bouts["b1"], bouts["b2"]
    assert b1.cameras == ("cam01", "cam02", "cam03")
    assert b1.videos["cam02"] == "v/cam02.mp4"
    assert b1.frame_offsets == {"cam01": 0, "cam02": 3, "cam03": 0}
    assert b1.calibration_format == "auto" and b1.camera_sets == ("all", "pair")
    assert b2.videos == {"cam01": "a.mp4", "cam02": "b.mp4", "cam03": "c.mp4"}
    assert b1.camset_cameras("all", CAMSETS) == b1.cameras
    assert b1.camset_cameras("pair", CAMSETS) == ("cam01", "cam02")
    assert b1.referees == 0 and b1.n_in_ring == 2  # no referee unless the sheet says so


def test_referees_column_adds_persons_in_the_ring(tmp_path):
    bout = load(tmp_path, [row(referees="1")])["b1"]
    assert (bout.n_boxers, bout.referees, bout.n_in_ring) == (2, 1, 3)


def test_ring_centre_column_is_a_point_in_metres(tmp_path):
    bouts = load(tmp_path, [row(ring_centre="1.5,-2,0.13"), row(bout_id="b2")])
    assert bouts["b1"].ring_centre_m == (1.5, -2.0, 0.13) and bouts["b2"].ring_centre_m is None


@pytest.mark.parametrize("over, needle", [
    ({"fps": "fast"}, "row 1 (bout 'b1'), column 'fps'"),
    ({"fps": "-5"}, "column 'fps'"),
    ({"n_boxers": "0"}, "column 'n_boxers'"),
    ({"referees": "3"}, "column 'referees'"),
    ({"referees": "one"}, "column 'referees'"),
    ({"ring_centre": "1,2"}, "column 'ring_centre'"),
    ({"ring_centre": "a,b,c"}, "column 'ring_centre'"),
    ({"ring_centre": "1.2.3,0,0"}, "column 'ring_centre': expected three finite numbers"),
    ({"source2d": "magic"}, "column 'source2d'"),
    ({"bout_id": "bad id!"}, "column 'bout_id'"),
    ({"cameras": "cam01"}, "column 'cameras': need at least two"),
    ({"videos": "cam01=a.mp4"}, "column 'videos': no entry for camera(s) cam02, cam03"),
    ({"videos": "cam09=a.mp4"}, "camera 'cam09' is not in the row's cameras"),
    ({"frame_offsets": "cam02=x"}, "column 'frame_offsets'"),
    ({"camera_sets": "nope"}, "column 'camera_sets': unknown camera set 'nope'"),
    ({"calibration": ""}, "'calibration' is a required property"),
])
def test_bad_cells_name_row_and_column(tmp_path, over, needle):
    with pytest.raises(ConfigError) as err:
        load(tmp_path, [row(**over)])
    assert needle in str(err.value)
    assert "bouts.tsv" in str(err.value)


def test_duplicated_bout_id_names_both_rows(tmp_path):
    with pytest.raises(ConfigError, match=r"row 2 \(bout 'b1'\), column 'bout_id': duplicated bout id 'b1' "
                                          r"\(first in row 1\)"):
        load(tmp_path, [row(), row()])


def test_camera_set_naming_unknown_camera(tmp_path):
    with pytest.raises(ConfigError, match="camera set 'pair' names camera\\(s\\) cam07"):
        load(tmp_path, [row()], {"all": [], "pair": ["cam01", "cam07"]})


def test_malformed_tsv_unknown_column_and_stray_tab(tmp_path):
    sheet = tmp_path / "bouts.tsv"
    sheet.write_text("bout_id\tcameras\tcolour\nb1\tcam01,cam02\tred\n")
    with pytest.raises(ConfigError, match="unknown column\\(s\\) 'colour'"):
        load_bouts(sheet, SHEET_SCHEMA, CAMSETS)
    sheet.write_text("bout_id\tcameras\nb1\tcam01,cam02\textra\n")
    with pytest.raises(ConfigError, match="row 1: 3 cells but 2 columns"):
        load_bouts(sheet, SHEET_SCHEMA, CAMSETS)


def test_config_defaults_and_errors():
    config = {"bouts": "x.tsv", "camera_sets": {"all": []}, "synthetic": {"d1": {"seed": 3}}}
    validate_config(config, CONFIG_SCHEMA)
    assert config["ingest"] == {"fps_tolerance": 0.01, "max_frame_mismatch": 0}
    assert config["synthetic"]["d1"] == {"seed": 3, "seconds": 8.0, "fps": 30, "n_cameras": 4, "width": 640,
                                         "height": 480, "referee": False, "n_outside": 0,
                                         "repertoire": "boxing", "videos": "rendered"}
    with pytest.raises(ConfigError, match="config key 'ingest.max_frame_mismatch'"):
        validate_config({"bouts": "x", "camera_sets": {}, "ingest": {"max_frame_mismatch": -1}}, CONFIG_SCHEMA)
    with pytest.raises(ConfigError, match="Additional properties"):
        validate_config({"bouts": "x", "camera_sets": {}, "typo": 1}, CONFIG_SCHEMA)


def test_every_schema_key_has_description_and_default_or_is_required():
    def walk(schema, where):
        for key, prop in schema.get("properties", {}).items():
            assert "description" in prop, f"{where}.{key} lacks a description"
            assert "default" in prop or key in schema.get("required", []), f"{where}.{key} lacks a default"
            walk(prop, f"{where}.{key}")
        extra = schema.get("additionalProperties")
        if isinstance(extra, dict):
            walk(extra, f"{where}.*")
    walk(CONFIG_SCHEMA, "config")
    walk(SHEET_SCHEMA, "sheet")


def test_command_line_config_strings_are_coerced_by_the_schema():
    """Snakemake's --config parses nested values with YAML's BaseLoader: every scalar arrives as a string."""
    import yaml
    from snakemake.cli import parse_config
    from snakemake.utils import update_config

    config = yaml.safe_load((SCHEMAS.parents[1] / "config" / "config.yaml").read_text(encoding="utf-8"))
    given = parse_config(["physics={floor_z_m: -0.13}", "association={n_persons: 3, max_floor_clearance_m: null}",
                          "triangulation={use_ekf: false, trajectory: {smoothing_cutoff_hz: 6}}",
                          "pose2d={input_hw: [128, 96]}"])
    assert given["physics"] == {"floor_z_m": "-0.13"}  # what the Snakefile receives
    update_config(config, given)
    validate_config(config, CONFIG_SCHEMA)
    assert config["physics"]["floor_z_m"] == -0.13
    assert config["physics"]["humanoid"] is not None  # the rest of the section is kept (and defaults filled)
    assert config["association"]["n_persons"] == 3 and config["association"]["max_floor_clearance_m"] is None
    for value, expected in (("all", "all"), ("null", None)):  # every plausible track; the sheet's count
        update_config(config, parse_config([f"association={{n_persons: {value}}}"]))
        assert validate_config(config, CONFIG_SCHEMA)["association"]["n_persons"] == expected
    for wrong in ("everyone", "0"):
        update_config(config, parse_config([f"association={{n_persons: {wrong}}}"]))
        with pytest.raises(ConfigError, match="config key 'association.n_persons'"):
            validate_config(config, CONFIG_SCHEMA)
    update_config(config, parse_config(["association={n_persons: 3}"]))
    assert config["triangulation"]["use_ekf"] is False
    assert config["triangulation"]["trajectory"]["smoothing_cutoff_hz"] == 6.0
    assert config["pose2d"]["input_hw"] == [128, 96]
    # a string that spells no declared type still fails, naming the key
    update_config(config, parse_config(["physics={floor_z_m: low}"]))
    with pytest.raises(ConfigError, match=r"config key 'physics.floor_z_m': 'low' is not of type 'number'"):
        validate_config(config, CONFIG_SCHEMA)
    with pytest.raises(ValueError, match="valid identifier"):  # Snakemake refuses dotted keys before ringcap
        parse_config(["physics.floor_z_m=-0.13"])
