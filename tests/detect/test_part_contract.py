"""One contract for every registered part (as scikit-learn's ``parametrize_with_checks``).

Each exclusion rule and line extractor is checked for what its declaration promises:
settings declared once with a default that passes its own check, a bad value refused
with a message naming the flat key, every setting reachable under its flat name and its
nested table, record rules saying what they lack with a structured reason, and the docs
table written from the registry. The settings' canonical JSON (the fleet's settings hash)
is compared with the value the code gave before the settings moved into the parts.
"""

from __future__ import annotations

import dataclasses
import hashlib
import importlib
import json
from pathlib import Path

import pytest

from polywheel._settings import Unmet, settings_fields
from polywheel.detect import AnalysisConfig
from polywheel.detect.config import OPTIONAL_FLAT_SETTINGS, SECTIONS
from polywheel.detect.extractors import EXTRACTORS, extract_lines
from polywheel.detect.rules import RULES, rule_settings_types, rule_table, unmet_requirements
from polywheel.io.recording import WheelPosition

DOCS = Path(__file__).resolve().parents[2] / "docs" / "architecture.md"
CAR = [f"{a}{s}" for a in (1, 2, 3, 4) for s in "LR"]


def _canonical(cfg: AnalysisConfig) -> str:
    return json.dumps(cfg.to_flat_dict(), sort_keys=True, separators=(",", ":"))


def _positions(names: list[str]) -> dict[str, WheelPosition]:
    return {n: WheelPosition(int(n[0]), n[1]) for n in names}


@pytest.mark.parametrize("r", RULES, ids=[r.code for r in RULES])
class TestRuleContract:
    def test_declared_in_its_own_module(self, r):
        module = importlib.import_module(f"polywheel.detect.rules.{r.code}")
        assert module.RULE is r and module.CODE == r.code
        doc = module.__doc__ or ""
        assert doc.startswith(f"``{r.code}``") and "Triggers" in doc and "Does not" in doc, r.code

    def test_settings_defaults_pass_their_checks(self, r):
        if r.settings is None:
            assert r.section is None and r.arguments(AnalysisConfig())[0] == ()
            return
        defaults = r.settings()
        cfg = AnalysisConfig()
        assert cfg.section_config(r.section) == defaults
        for leaf, (_f, spec) in settings_fields(r.settings).items():
            assert getattr(cfg, spec.flat) == getattr(defaults, leaf)
            assert SECTIONS[r.section][leaf] == spec.flat
            assert spec.doc, f"{spec.flat} has no doc"

    def test_a_bad_value_is_refused_naming_the_flat_key(self, r):
        if r.settings is None:
            assert r.section is None and r.arguments(AnalysisConfig())[0] == ()
            return
        for _leaf, (_f, spec) in settings_fields(r.settings).items():
            if spec.check is None:
                continue
            with pytest.raises(ValueError, match=spec.flat):
                AnalysisConfig.from_dict({spec.flat: "not a value"})

    def test_nested_and_flat_keys_reach_the_same_setting(self, r):
        if r.settings is None:
            assert r.section is None and r.arguments(AnalysisConfig())[0] == ()
            return
        *parents, table = r.section.split(".")
        for leaf, (f, spec) in settings_fields(r.settings).items():
            value = f.default
            if isinstance(value, bool):
                changed = not value
            elif isinstance(value, int):
                changed = value + 1
            elif isinstance(value, float):
                changed = value * 0.75 if value != 1.0 else 1.25
            else:
                continue
            nested = AnalysisConfig.from_dict({parents[0]: {table: {leaf: changed}}})
            flat = AnalysisConfig.from_dict({spec.flat: changed})
            assert nested == flat
            assert getattr(nested.section_config(r.section), leaf) == changed
            assert flat.replace(**{spec.flat: value}) == AnalysisConfig()

    def test_requirements_are_structured(self, r):
        full = r.requires(CAR, _positions(CAR))
        assert full == [], f"{r.code} lacks something on a whole car: {full}"
        for names in (["1L"], ["1L", "1R"], ["1L", "2L", "3L"]):
            for unmet in r.requires(names, _positions(names)):
                assert isinstance(unmet, Unmet) and unmet.part == r.code
                assert unmet.reason and "\n" not in unmet.reason
                assert set(unmet.wheels) <= {f"{a}{s}" for a in range(1, 9) for s in "LR"}


def test_record_rules_say_what_one_axle_box_lacks():
    # one axle box: every neighbour-comparing rule names what it lacks, for that wheel
    record_rules = [r for r in RULES if r.scope == "record"]
    unmet = {u.part: u for u in unmet_requirements(record_rules, ["2L"], _positions(["2L"]))}
    assert set(unmet) == {"track_fixed", "common_mode", "crosstalk", "crosstalk_residue"}
    assert all(u.concerns("2L") for u in unmet.values())
    # the bogie rules concern the wheels of the incomplete bogie only
    assert not unmet["crosstalk"].concerns("3L")
    # a channel without a position concerns every wheel
    unplaced = unmet_requirements(record_rules, ["2L", "x"], {"2L": WheelPosition(2, "L"), "x": None})
    assert all(u.concerns("4R") for u in unplaced if u.part in ("track_fixed", "crosstalk"))


def test_every_flat_setting_is_declared_once():
    flat = [spec.flat for t in rule_settings_types().values() for _f, spec in settings_fields(t).values()]
    assert len(flat) == len(set(flat))
    fields = {f.name for f in dataclasses.fields(AnalysisConfig)}
    assert set(flat) <= fields
    # an optional setting added later (OPTIONAL_FLAT_SETTINGS) is written only when set: the hash stays
    assert fields == set(AnalysisConfig().to_flat_dict()) | set(OPTIONAL_FLAT_SETTINGS)
    assert fields == set(AnalysisConfig(limit_curve="iso3095").to_flat_dict())


def test_docs_rule_table_is_the_registrys():
    text = DOCS.read_text(encoding="utf-8")
    begin, end = "<!-- rule-table:begin -->\n", "\n<!-- rule-table:end -->"
    assert text[text.index(begin) + len(begin) : text.index(end)] == rule_table()


def test_the_settings_hash_did_not_move():
    # independent reference: sha256 of the canonical JSON that polywheel 763a729 (flat fields
    # hand-kept in config.py) wrote for the defaults, and for a config with integers given for
    # floats (an int must stay an int: "5" and "5.0" hash apart). Its default radius_uncertainty was
    # 0.0; the default since (0.006) is a new setting of the analysis and hashes apart
    default = "79db0a0edd4fe76d5ecb7a683a9ca15f8599ebabb2211f87a6163430670ac8c2"
    as_then = AnalysisConfig(radius_uncertainty=0.0)
    assert hashlib.sha256(_canonical(as_then).encode()).hexdigest() == default
    assert hashlib.sha256(_canonical(AnalysisConfig()).encode()).hexdigest() != default
    custom = AnalysisConfig.from_dict(
        {"detection_snr": 5, "crosstalk_margin": 1, "rules": {"fastener": {"harmonics": 3}}, "lines": {"max_order": 30},
         "speed": {"radius_uncertainty": 0.0}}
    )
    assert hashlib.sha256(_canonical(custom).encode()).hexdigest() == "b4a69eca61b16972581980c4f043dd546c0966ba12bb7cdcc78154f59e788cab"


@pytest.mark.parametrize("name", sorted(EXTRACTORS))
def test_extractor_contract(name):
    chosen = EXTRACTORS[name]
    assert chosen.name == name and chosen.summary
    assert chosen.capabilities <= {"lazy_samples"}


def test_a_sample_builder_is_called_for_an_extractor_without_lazy_samples(monkeypatch):
    seen = []

    def fake(x, fs, speed_mps, radius_m, config, *, track=None, angle=None):
        seen.append(x)
        return "table"

    monkeypatch.setitem(EXTRACTORS, "fake", dataclasses.replace(EXTRACTORS["eemd-wvd"], name="fake", run=fake))
    assert extract_lines("fake", lambda: "built", 1.0, None, 0.46, AnalysisConfig()) == "table"
    assert seen == ["built"]
    lazy = dataclasses.replace(EXTRACTORS["eemd-wvd"], name="lazy", run=fake, capabilities=frozenset({"lazy_samples"}))
    monkeypatch.setitem(EXTRACTORS, "lazy", lazy)
    builder = lambda: "built"  # noqa: E731
    extract_lines("lazy", builder, 1.0, None, 0.46, AnalysisConfig())
    assert seen[-1] is builder
