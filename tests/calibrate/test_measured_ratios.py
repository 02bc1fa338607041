"""Cross-talk ratios measured on the calibration runs (:mod:`polywheel.calibration.measured_ratios`)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from polywheel.calibration.measured_ratios import (
    BRACKET_OCTAVES,
    MIN_RATIO_UNCERTAINTY,
    RatioSample,
    _model_ratio,
    measure_ratio_samples,
    ratio_at,
    with_measured_ratios,
)
from polywheel.calibration.measurements import read_measurements
from polywheel.calibration.model import default_calibration
from polywheel.detect.rules.crosstalk import RATIO_UNCERTAINTY, crosstalk_table, ratio_uncertainty
from polywheel.io import Recording
from polywheel.io.formats import write_recording

WHEELS = ("1L", "1R", "2L", "2R", "3L", "3R", "4L", "4R")
RADIUS = 0.46
SPEED = 150 / 3.6
#: The ratios the synthetic bogie puts on the other boxes of a source on 1L.
RATIOS = {"1R": 0.3 * np.exp(0.7j), "2L": 0.12 * np.exp(-2.0j), "2R": 0.05 * np.exp(2.5j)}


def _run(path, sources, seed=0):
    """A car run at constant speed: each (wheel, order) of ``sources`` a sine in the wheel's angle on its
    own box and RATIOS times it on the others of its bogie, in white noise."""
    fs, duration = 5000.0, 2.0
    t = np.arange(int(fs * duration)) / fs
    rng = np.random.default_rng(seed)
    phase = SPEED * t / RADIUS
    channels = {f"axlebox_{w}": rng.normal(0, 0.01, t.size) for w in WHEELS}
    for (wheel, order), amplitude in sources.items():
        line = amplitude * np.exp(1j * (order * phase + 0.4))
        channels[f"axlebox_{wheel}"] += line.real
        if wheel == "1L":
            for box, r in RATIOS.items():
                channels[f"axlebox_{box}"] += (r * line).real
    write_recording(Recording(channels=channels, fs=fs, speed=SPEED, wheel_radius=RADIUS), path)


def _rows(folder, lines):
    (folder / "measured.csv").write_text("recording,wheel,order,amplitude_mm\n" + "\n".join(lines) + "\n")
    return read_measurements(folder / "measured.csv")[0]


def test_a_lone_source_gives_its_bogies_ratios_and_a_shared_order_none(tmp_path):
    _run(tmp_path / "a.csv", {("1L", 9): 2.0, ("1L", 14): 2.0, ("1R", 14): 1.0})
    samples = measure_ratio_samples(_rows(tmp_path, ["a.csv,1L,9,0.03", "a.csv,1L,14,0.03", "a.csv,1R,14,0.02"]))
    # order 14 is on 1L and 1R: neither is a lone source; order 9 is, on all three relations
    assert {(s.wheel, s.order) for s in samples} == {("1L", 9)}
    got = {s.relation: s.ratio for s in samples}
    for rel, box in (("side", "1R"), ("axle", "2L"), ("diagonal", "2R")):
        assert abs(got[rel] - RATIOS[box]) < 0.01
    (s,) = [x for x in samples if x.relation == "side"]
    assert s.frequency_hz == pytest.approx(9 * SPEED / (2 * math.pi * RADIUS), rel=1e-9)


def test_a_bogie_on_which_the_analysis_states_the_order_on_another_wheel_gives_no_sample(tmp_path):
    # 2R has no row of order 9, but the analysis of the run states order 9 as 2R's polygon: 1L's
    # order 9 is then no lone source (2R's line may be its own), while 1L's order 14 still is
    _run(tmp_path / "a.csv", {("1L", 9): 2.0, ("1L", 14): 2.0})
    rows = _rows(tmp_path, ["a.csv,1L,9,0.03", "a.csv,1L,14,0.03"])
    samples = measure_ratio_samples(rows, stated={(rows[0].recording, "axlebox_2R"): {9}})
    assert {s.order for s in samples} == {14}


def test_a_line_too_weak_over_the_noise_gives_no_sample(tmp_path):
    _run(tmp_path / "a.csv", {("1L", 9): 0.0008})  # 3-4 times the noise line (0.00025)
    assert measure_ratio_samples(_rows(tmp_path, ["a.csv,1L,9,0.001"])) == []


def test_ratio_at_interpolates_between_close_samples_only():
    freqs = np.array([100.0, 105.0, 400.0])
    ratios = np.array([0.1 + 0j, 0.3j, -0.2 + 0j])
    value, width = ratio_at(freqs, ratios, 102.5)
    assert value == pytest.approx(0.05 + 0.15j) and width == pytest.approx(math.log2(1.05))
    assert ratio_at(freqs, ratios, 400.0 * 2 ** (BRACKET_OCTAVES / 4)) == (-0.2, 0.0)  # the nearest, close enough
    assert ratio_at(freqs, ratios, 200.0) is None  # 105 and 400 Hz are two octaves apart
    t = (200.0 - 105.0) / (400.0 - 105.0)  # linear in frequency between the two samples around it
    assert ratio_at(freqs, ratios, 200.0, max_octaves=2.0)[0] == pytest.approx(0.3j * (1 - t) - 0.2 * t)
    assert ratio_at(np.array([]), np.array([], dtype=complex), 100.0) is None


def _smooth_ratio(f):
    """A ratio that turns with the frequency as a rail's wave between the axles does."""
    return 0.25 * np.exp(-1j * f / 60.0)


def _samples(ratio_of, freqs, relation="axle"):
    return [RatioSample(float(f), relation, complex(ratio_of(f)), "a.csv", "1L", 10, 200.0, k % 2)
            for k, f in enumerate(freqs)]


def test_the_measured_ratios_replace_the_models_where_they_read_better():
    cal = default_calibration()
    freqs = np.geomspace(60.0, 600.0, 45)  # 0.075 octave apart
    out = with_measured_ratios(cal, _samples(_smooth_ratio, freqs))
    before, after = crosstalk_table(cal), crosstalk_table(out)
    f_cells = cal.orders[:, None] * cal.speeds_kmh[None, :] / 3.6 / (2 * math.pi * cal.wheel_radius_m)
    inside = (f_cells > 70.0) & (f_cells < 500.0)
    outside = (f_cells < 50.0) | (f_cells > 700.0)
    for place in (0, 1):
        np.testing.assert_allclose(after[(place, "axle")][inside], _smooth_ratio(f_cells[inside]), atol=0.01)
        assert np.array_equal(after[(place, "axle")][outside], before[(place, "axle")][outside])
        assert np.array_equal(after[(place, "side")], before[(place, "side")])  # no side samples
    m = out.metadata["crosstalk_measured"]
    assert m["samples"] == {"side": 0, "axle": 45, "diagonal": 0}
    assert m["reach"]["axle"]["max_octaves"] > 0 and m["reach"]["side"]["max_octaves"] == 0
    assert cal.metadata["crosstalk"] is not out.metadata["crosstalk"]  # the input is not changed
    # the rule's ratio uncertainty: the samples' own error (here the floor) where measured, the model's elsewhere
    n_cal = 10.0 * (150 / 200)  # a cell inside, at 200 km/h: ~ 86 Hz
    assert ratio_uncertainty(out, "axle", n_cal * 200 / 150, 150.0) == pytest.approx(MIN_RATIO_UNCERTAINTY, abs=1e-3)
    assert ratio_uncertainty(out, "axle", 40.0, 400.0) == RATIO_UNCERTAINTY["axle"]
    assert ratio_uncertainty(out, "side", 10.0, 200.0) == RATIO_UNCERTAINTY["side"]
    assert ratio_uncertainty(cal, "axle", 10.0, 200.0) == RATIO_UNCERTAINTY["axle"]


def test_samples_the_model_already_predicts_leave_it_alone():
    # a vehicle the fit's model describes: the model is right at every sample, so no gap is read across
    cal = default_calibration()
    freqs = np.geomspace(60.0, 600.0, 45)
    table = crosstalk_table(cal)
    model = {(round(s.frequency_hz, 6)): _model_ratio(cal, table, s) for s in _samples(_smooth_ratio, freqs)}
    out = with_measured_ratios(cal, _samples(lambda f: model[round(float(f), 6)], freqs))
    assert out.metadata["crosstalk_measured"]["reach"]["axle"]["max_octaves"] == 0
    assert np.array_equal(crosstalk_table(out)[(0, "axle")], crosstalk_table(cal)[(0, "axle")])


def test_samples_at_one_frequency_are_taken_as_they_come():
    # two runs can put lines at the same frequency; sorting must not compare their ratios
    cal = default_calibration()
    samples = _samples(lambda f: 0.1 + 0.1j, [200.0, 200.0], "side")
    out = with_measured_ratios(cal, samples)
    assert out.metadata["crosstalk_measured"]["samples"]["side"] == 2
