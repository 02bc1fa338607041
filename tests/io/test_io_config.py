"""polywheel.config: defaults < file < environment < flags, with sources recorded."""

from __future__ import annotations

import tomllib

import pytest

from polywheel.config import ConfigError, load_config

DEFAULTS = {
    "analysis": {
        "max_order": 25,
        "snr": 4.0,
        "mode": "none",
        "use": True,
        "freqs": [1.0],
        "ref": None,
    },
    "io": {"units": None},
}


def test_precedence_and_sources(tmp_path):
    cfg_file = tmp_path / "run.toml"
    cfg_file.write_text('[analysis]\nmax_order = 20\nsnr = 3\nmode = "file"\n[io]\nunits = "g"\n')
    env = {"POLYWHEEL_ANALYSIS__MAX_ORDER": "22", "POLYWHEEL_ANALYSIS__MODE": "env", "OTHER": "x"}
    cfg = load_config(
        cfg_file, env=env, flags={"analysis.mode": "flag", "analysis.use": None}, defaults=DEFAULTS
    )
    assert cfg.section("analysis") == {
        "max_order": 22,
        "snr": 3.0,
        "mode": "flag",
        "use": True,
        "freqs": [1.0],
        "ref": None,
    }
    assert cfg.sources["analysis.max_order"] == "env:POLYWHEEL_ANALYSIS__MAX_ORDER"
    assert cfg.sources["analysis.snr"] == f"file:{cfg_file}"
    assert cfg.sources["analysis.mode"] == "flag" and cfg.sources["analysis.use"] == "default"
    assert isinstance(cfg.get("analysis.snr"), float)
    record = cfg.to_dict()
    assert record["config_file"] == str(cfg_file) and record["polywheel_version"]
    assert record["values"]["io"]["units"] == "g"


def test_config_env_names_the_file(tmp_path):
    f = tmp_path / "c.toml"
    f.write_text("[analysis]\nmax_order = 7\n")
    assert (
        load_config(env={"POLYWHEEL_CONFIG": str(f)}, defaults=DEFAULTS).get("analysis.max_order")
        == 7
    )


@pytest.mark.parametrize(
    ("text", "fragment"),
    [
        ("[analysis]\nmax_order = 2.5\n", "analysis.max_order must be an integer, was 2.5"),
        ("[analysis]\nbogus = 1\n", "unknown setting analysis.bogus"),
        ("[nope]\n", "unknown section [nope]"),
        # a setting of a section written at the top level was called an "unknown section"
        ("max_order = 7\n", "setting max_order outside a section: put it under [analysis]"),
        ("nope = 7\n", "setting nope outside a section (sections: "),
        ("[analysis\n", "not valid TOML"),
        ("[analysis]\nuse = 1\n", "analysis.use must be true or false"),
        ("[analysis]\nfreqs = 3\n", "analysis.freqs must be a list"),
    ],
)
def test_bad_files_name_file_and_key(tmp_path, text, fragment):
    f = tmp_path / "bad.toml"
    f.write_text(text)
    with pytest.raises(ConfigError) as info:
        load_config(f, env={}, defaults=DEFAULTS)
    assert fragment in str(info.value) and str(f) in str(info.value)


def test_bad_env_and_flags_and_missing_file(tmp_path):
    with pytest.raises(
        ConfigError, match="environment variable POLYWHEEL_ANALYSIS__MAX_ORDER: .* integer"
    ):
        load_config(env={"POLYWHEEL_ANALYSIS__MAX_ORDER": "lots"}, defaults=DEFAULTS)
    with pytest.raises(ConfigError, match="flag 'max_order': expected 'section.key'"):
        load_config(env={}, flags={"max_order": 3}, defaults=DEFAULTS)
    with pytest.raises(ConfigError, match="not found"):
        load_config(tmp_path / "none.toml", env={}, defaults=DEFAULTS)


def test_toml_round_trip_with_real_defaults():
    from polywheel.detect import AnalysisConfig

    sections = {"analysis": AnalysisConfig()}
    cfg = load_config(env={}, sections=sections, flags={"analysis.max_order": 30, "io.units": 'g "quoted"'})
    data = tomllib.loads(cfg.to_toml())
    assert data["analysis"]["max_order"] == 30 and data["io"]["units"] == 'g "quoted"'
    again = load_config(env={}, sections=sections, flags=data)
    assert again.values == cfg.values


def test_stage_section_at_the_top_level_says_where_it_belongs(tmp_path):
    """``[geometry]`` (a stage of ``[analysis]``) at the top level names its home, ``[analysis.geometry]``."""
    from polywheel.cli._analyze import load_analysis_config

    f = tmp_path / "run.toml"
    f.write_text("[geometry]\ntrack_period_m = 6.45\n")
    with pytest.raises(ConfigError, match=r"unknown section \[geometry\]: put it under \[analysis\.geometry\]"):
        load_analysis_config(f)
    f.write_text("[analysis.geometry]\ntrack_period_m = 6.45\n")
    cfg, _ = load_analysis_config(f)
    assert cfg.geometry.track_period_m == 6.45
