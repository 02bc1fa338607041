"""The cross-talk separation's share of an amplitude's uncertainty, and a resized line's range."""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest

from polywheel.calibration.model import default_calibration
from polywheel.calibration.reread import reread_finding
from polywheel.detect.findings import OrderFinding
from polywheel.detect.rules import rule
from polywheel.detect.rules.crosstalk import SEPARATION_STATED_DB, separation_db, separation_sd
from polywheel.report.text import uncertainty_text

from .test_rules import CFG, _channel, _crosstalk_calibration, _evidence, _finding

NAMES = ["axlebox_1L", "axlebox_1R", "axlebox_2L", "axlebox_2R"]


def test_separation_sd_is_the_spread_of_sources_unmixed_with_perturbed_ratios():
    # first order in the ratios' error: a Monte Carlo of small complex errors of random phase agrees
    rng = np.random.default_rng(7)
    k = 4
    mat = np.eye(k, dtype=complex) + 0.4 * (rng.uniform(0.2, 1.0, (k, k)) * np.exp(2j * np.pi * rng.uniform(size=(k, k))))
    np.fill_diagonal(mat, 1.0)
    ratio_sd = np.full((k, k), 0.01)
    np.fill_diagonal(ratio_sd, 0.0)
    src = np.array([1.0, 0.6j, 0.0, -0.3])
    y = mat @ src
    draws = []
    for _ in range(4000):
        err = ratio_sd * (rng.normal(size=(k, k)) + 1j * rng.normal(size=(k, k))) / math.sqrt(2.0)
        draws.append(np.linalg.solve(mat + err, y))
    spread = np.sqrt(np.mean(np.abs(np.asarray(draws) - src) ** 2, axis=0))
    np.testing.assert_allclose(separation_sd(np.linalg.inv(mat), ratio_sd, src), spread, rtol=0.08)


def test_separation_db_of_an_own_part():
    assert separation_db(1.0, 0.0) == 0.0
    assert separation_db(1.0, 1.0) == pytest.approx(20 * math.log10(2.0))
    assert separation_db(0.0, 0.1) == math.inf


def _with_uncertainty(o: OrderFinding, u_db: float) -> OrderFinding:
    f = 10 ** (u_db / 20)
    return replace(o, amplitude_uncertainty_db=u_db, amplitude_range_mm=(o.amplitude_mm / f, o.amplitude_mm * f),
                   possible_severities=("medium",))


def test_a_resized_line_has_its_range_about_its_new_amplitude_and_the_separation_in_it():
    # 1L and 1R both carry order 20 (the ratio table says 0.2 on every path): 1R's line holds 1L's copy,
    # so it is resized, and what the ratios' uncertainty leaves of its own part widens its range
    results = [_channel(n, _with_uncertainty(_finding(20, acc=5.0, mm=0.02), 2.0)) for n in NAMES]
    sources = {"axlebox_1L": 1.0, "axlebox_1R": 0.5}
    lines = {n: {20: (sources.get(n, 0.0) + 0.2 * sum(v for m, v in sources.items() if m != n), 1e-3)}
             for n in NAMES}
    out = {c.channel: c for c in rule("crosstalk").apply(results, _evidence(lines, calibration=_crosstalk_calibration()),
                                                         config=CFG)}
    o = out["axlebox_1R"].orders[0]
    assert o.amplitude_mm == pytest.approx(0.02 * 0.5 / 0.7, rel=1e-3)  # its own part of the line
    assert o.separation_uncertainty_db is not None and o.separation_uncertainty_db >= SEPARATION_STATED_DB
    u = math.hypot(2.0, o.separation_uncertainty_db)
    assert o.amplitude_uncertainty_db == pytest.approx(u, abs=0.01)
    lo, hi = o.amplitude_range_mm
    assert lo == pytest.approx(o.amplitude_mm / 10 ** (u / 20), rel=1e-3)
    assert hi == pytest.approx(o.amplitude_mm * 10 ** (u / 20), rel=1e-3)
    assert "from the cross-talk separation" in uncertainty_text(o)


def test_a_lone_source_keeps_the_calibrations_uncertainty():
    # one source and its copies: the ratios' uncertainty barely moves the source (< SEPARATION_STATED_DB)
    results = [_channel(n, _with_uncertainty(_finding(20), 2.0)) for n in NAMES]
    lines = {n: {20: (1.0 if n == "axlebox_1L" else 0.2, 1e-3)} for n in NAMES}
    out = rule("crosstalk").apply(results, _evidence(lines, calibration=_crosstalk_calibration()), config=CFG)
    source = next(c for c in out if c.channel == "axlebox_1L").orders[0]
    assert source.separation_uncertainty_db is None
    assert source.amplitude_uncertainty_db == 2.0
    assert "cross-talk" not in uncertainty_text(source)


def test_a_new_calibration_keeps_the_separations_share():
    cal = default_calibration()
    thresholds = (20.0, 30.0, 40.0)
    plain = reread_finding(2.0, 12, 160.0, 0.46, cal, thresholds)
    separated = reread_finding(2.0, 12, 160.0, 0.46, cal, thresholds, separation_db=3.0)
    assert separated["amplitude_mm"] == plain["amplitude_mm"]
    assert separated["amplitude_uncertainty_db"] == pytest.approx(math.hypot(plain["amplitude_uncertainty_db"], 3.0),
                                                                  abs=0.01)
