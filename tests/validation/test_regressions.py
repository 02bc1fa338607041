"""Regressions for the defects found by the validation on unseen conditions.

Each case is the validation engineer's reproducer; the truth is the polygon put
in (independent generator or our simulator with settings the detector was not
tuned on).
"""

from __future__ import annotations

import functools

import numpy as np
import pytest

from polywheel.detect import AnalysisConfig, analyze
from polywheel.dynamics import Scenario, simulate
from polywheel.io import Recording
from polywheel.params import Harmonic, ParameterSet, TrackParams, VehicleParams

from .independent import generate, recording

CFG = AnalysisConfig(tf_picture=False)
WHEELS = ("1L", "1R", "2L", "2R", "3L", "3R", "4L", "4R")


def _orders(sig, *, radius=0.46, speed_channel=True):
    f = analyze(recording(sig, radius=radius, speed_channel=speed_channel), config=CFG).channels[0]
    return f, sorted(o.order for o in f.orders)


@functools.lru_cache(maxsize=16)
def _sim(polys: tuple, *, speed: float = 300.0, duration: float = 2.0, seed: int = 1, **kw):
    polygons = {w: tuple(Harmonic(n, a * 1e-3, phase=0.3 * n + 0.1 * i) for i, (n, a) in enumerate(hs))
                for w, hs in polys}
    kw = dict(kw)
    kw.setdefault("track_irregularity", "chinese")
    if "wheel_radii" in kw:
        kw["wheel_radii"] = dict(kw["wheel_radii"])
    sc = Scenario(speed_kmh=speed, duration=duration, polygons=polygons, noise_rms=0.5, seed=seed, **kw)
    return simulate(sc)


def _got(f):
    return {c.channel.removeprefix("axlebox_"): sorted(o.order for o in c.orders) for c in f.channels if c.orders}


# -- 1. worn wheels: polygon x fastener sidebands ------------------------------------------
def test_worn_wheel_sidebands_are_not_orders_independent():
    sig = generate(polygon_mm={19: 0.03}, radius=0.42, support_modulation=0.2, seed=4)
    _, got = _orders(sig, radius=0.42)
    assert got == [19]


def test_worn_wheel_order_19_at_350_kmh_simulator():
    rec = _sim((("3R", ((19, 0.03),)),), speed=350.0, seed=4, wheel_radii=tuple((w, 0.42) for w in WHEELS))
    assert _got(analyze(rec, config=CFG)) == {"3R": [19]}


# -- 2. cross-talk with different radii within a bogie --------------------------------------
def test_crosstalk_removed_when_axles_of_a_bogie_have_different_radii():
    radii = {"1L": 0.43, "1R": 0.43, "2L": 0.43, "2R": 0.43, "3L": 0.42, "3R": 0.42, "4L": 0.44, "4R": 0.44}
    polys = (("3R", ((9, 0.05),)), ("4L", ((14, 0.03),)))
    f = analyze(_sim(polys, seed=15, wheel_radii=tuple(radii.items())), config=CFG)
    assert _got(f) == {"3R": [9], "4L": [14]}
    assert f.channel("axlebox_3R").orders[0].amplitude_mm == pytest.approx(0.05, rel=0.15)
    assert f.channel("axlebox_4L").orders[0].amplitude_mm == pytest.approx(0.03, rel=0.15)


# -- 3. cross-talk residue on another vehicle / track ---------------------------------------
@pytest.mark.parametrize(("polys", "kw"), [
    ((("3R", ((7, 0.05),)),),
     {"params": ParameterSet(vehicle=VehicleParams(wheelset_mass=2000.0, axlebox_mass=80.0,
                                                   primary_stiffness=1.5e6))}),
    ((("1L", ((8, 0.05),)),), {"params": ParameterSet(track=TrackParams(mortar_stiffness=1.5e9))}),
], ids=["heavy vehicle", "stiff mortar"])
def test_crosstalk_residue_on_another_vehicle_or_track(polys, kw):
    f = analyze(_sim(polys, **kw), config=CFG)
    assert _got(f) == {w: [n for n, _ in hs] for w, hs in polys}


@pytest.mark.parametrize(("speed", "a", "b", "seed"), [(160.0, 5, 19, 102), (350.0, 24, 9, 109)])
def test_crosstalk_residue_on_a_stiff_mortar_track_grid_case(speed, a, b, seed):
    # the validation report's grid cases: 3R's line left on 4R (same rail) at 15 % of 3R's
    polygons = {"1L": (Harmonic(a, 0.03e-3, phase=0.7 * a),), "3R": (Harmonic(b, 0.03e-3, phase=0.7 * b),)}
    rec = simulate(Scenario(speed_kmh=speed, duration=2.0, polygons=polygons, noise_rms=0.5, seed=seed,
                            track_irregularity="chinese", params=ParameterSet(track=TrackParams(mortar_stiffness=1.5e9))))
    f = analyze(rec, config=CFG)
    assert _got(f) == {"1L": [a], "3R": [b]}


# -- 4. fastener speed correction must not lock onto a sideband -----------------------------
def test_speed_correction_ignores_a_polygon_sideband():
    f, got = _orders(generate(polygon_mm={9: 0.05}, support_modulation=0.25, seed=9))
    assert got == [9]
    assert not any(w.startswith("speed corrected") for w in f.warnings)


def test_speed_correction_still_corrects_a_wrong_speed():
    # the generator's fastener spacing (0.65 m) given: the line is then a measure of the speed
    sig = generate(polygon_mm={14: 0.03}, speed_kmh=300.0, seed=3)
    rec = Recording(channels={"axlebox_1L": sig.acc}, fs=sig.fs, speed=300 / 3.6 * 1.025, wheel_radius=0.46)
    f = analyze(rec, config=CFG.replace(fastener_spacing_m=0.65)).channels[0]
    assert [o.order for o in f.orders] == [14]
    assert any(w.startswith("speed corrected by -2.4") for w in f.warnings)


def test_speed_against_the_default_spacing_is_corrected_when_the_wheel_lines_say_so():
    # the same record with the spacing not given: v = f l_s alone cannot tell a 2.5 % speed error from a
    # track whose spacing is 0.65 x 1.025 = 0.666 m; the wheel's own line can: order 14 of the true
    # distance run reads 14 x 1.025 = 14.35 at the given speed, an integer only at the corrected one
    sig = generate(polygon_mm={14: 0.03}, speed_kmh=300.0, seed=3)
    rec = Recording(channels={"axlebox_1L": sig.acc}, fs=sig.fs, speed=300 / 3.6 * 1.025, wheel_radius=0.46)
    f = analyze(rec, config=CFG).channels[0]
    assert f.speed_kmh == pytest.approx(300.0, rel=0.002)
    assert [o.order for o in f.orders] == [14]
    said = [w for w in f.warnings if w.startswith("speed corrected by -2.4")]
    assert len(said) == 1 and "a spacing not given" in said[0], f.warnings


def test_speed_against_the_default_spacing_without_a_wheel_line_is_warned_not_corrected():
    # a round wheel: no line of its own decides between the two readings, so the given speed stands
    # and the warning names both (a speed 2.5 % off, or a spacing of 0.666 m)
    sig = generate(polygon_mm={}, speed_kmh=300.0, seed=3)
    rec = Recording(channels={"axlebox_1L": sig.acc}, fs=sig.fs, speed=300 / 3.6 * 1.025, wheel_radius=0.46)
    f = analyze(rec, config=CFG).channels[0]
    assert f.speed_kmh == pytest.approx(300 * 1.025)
    assert not any(w.startswith("speed corrected") for w in f.warnings)
    said = [w for w in f.warnings if w.startswith("speed not corrected")]
    assert len(said) == 1 and "-2.4" in said[0] and "0.666 m" in said[0]


# -- 6. orders above ~0.4 fs are not judged -------------------------------------------------
def test_orders_above_the_observable_band_are_not_reported():
    # fs 1600 Hz at 300 km/h: 0.4 fs = 640 Hz is order 22.2; order 24 (692 Hz) is not judged
    sig = generate(polygon_mm={10: 0.03, 24: 0.03}, speed_kmh=300.0, fs=1600.0, seed=3)
    f, got = _orders(sig)
    assert got == [10]
    assert f.orders[0].amplitude_mm == pytest.approx(0.03, rel=0.15)
    assert any("not observable" in w and "orders above 22" in w for w in f.warnings)


# -- 8. amplitude under a speed ramp with cross-talk correction -----------------------------
def test_amplitude_under_a_speed_ramp_full_car():
    rec = _sim((("1L", ((19, 0.03),)),), speed_profile_kmh=((0.0, 255.0), (2.0, 345.0)), seed=11)
    f = analyze(rec, config=CFG)
    assert _got(f) == {"1L": [19]}
    assert f.channel("axlebox_1L").orders[0].amplitude_mm == pytest.approx(0.03, rel=0.05)


def test_amplitude_under_a_ramp_same_with_and_without_crosstalk_correction():
    rec = _sim((("1L", ((19, 0.03),)),), speed_profile_kmh=((0.0, 255.0), (2.0, 345.0)), seed=11)
    a = analyze(rec, config=CFG).channel("axlebox_1L").orders[0].amplitude_mm
    b = analyze(rec, config=CFG.replace(crosstalk_correction=False)).channel("axlebox_1L").orders[0].amplitude_mm
    assert a == pytest.approx(b, rel=0.03)
    assert np.isfinite(a)


# -- 9. implausible speed -------------------------------------------------------------------
def _analyze_csv(path, sig, speed_header: str, json_out: str):
    """Write ``sig`` as a CSV (time, speed in km/h under ``speed_header``, axlebox_1L) and run analyze on it."""
    from typer.testing import CliRunner

    from polywheel.cli import app

    t = np.arange(sig.acc.size) / sig.fs
    np.savetxt(path, np.column_stack([t, sig.speed_mps * 3.6, sig.acc]), delimiter=",",
               header=f"time_s,{speed_header},axlebox_1L", comments="", fmt="%.9g")
    return CliRunner().invoke(app, ["analyze", str(path), "--json", json_out])


def test_speed_ms_column_holding_kmh_exits_2(tmp_path):
    sig = generate(polygon_mm={20: 0.03}, speed_kmh=300.0, duration=2.0, seed=1)
    out = tmp_path / "f.json"
    res = _analyze_csv(tmp_path / "kmh_in_ms.csv", sig, "speed_ms", str(out))
    assert res.exit_code == 2, res.output
    assert "implausible speed 1080 km/h" in res.output
    assert not out.exists()


def test_implausible_speed_warns_in_analyze():
    sig = generate(polygon_mm={20: 0.03}, speed_kmh=300.0, seed=1)
    rec = Recording(channels={"axlebox_1L": sig.acc}, fs=sig.fs, speed=sig.speed_mps * 3.6, wheel_radius=0.46)
    f = analyze(rec, config=CFG).channels[0]
    assert any(w.startswith("implausible speed 1080 km/h") for w in f.warnings)


# -- 10. dead sensor --------------------------------------------------------------------------
@pytest.mark.parametrize("dead", [0.0, 0.3], ids=["zeros", "constant offset"])
def test_dead_channel_is_not_silently_round(dead):
    sig = generate(polygon_mm={14: 0.03}, speed_kmh=300.0, seed=3)
    rec = Recording(channels={"axlebox_1L": sig.acc, "axlebox_1R": np.full(sig.acc.size, dead)},
                    fs=sig.fs, speed=sig.speed_mps, wheel_radius=0.46)
    f = analyze(rec, config=CFG)
    live, gone = f.channel("axlebox_1L"), f.channel("axlebox_1R")
    assert [o.order for o in live.orders] == [14]
    assert not any("dead" in w for w in live.warnings)
    assert gone.orders == ()
    assert any("dead or constant sensor" in w and "could not be judged" in w for w in gone.warnings)


# -- 11. fixed tone on a known resonance at constant speed --------------------------------------
def test_tone_on_the_p2_resonance_is_flagged_by_default():
    # 5 m/s^2 at 58 Hz is order 2.01 at 300 km/h: constant speed cannot tell it from a polygon
    f, got = _orders(generate(polygon_mm={}, tones={58.0: 5.0}, speed_kmh=300.0, seed=3))
    assert got in ([], [2])
    if got:
        assert any("known resonance 58 Hz" in w for w in f.warnings)
    # a polygon away from the default resonances gets no such warning
    f, got = _orders(generate(polygon_mm={9: 0.03}, speed_kmh=300.0, seed=3))
    assert got == [9]
    assert not any("known resonance" in w for w in f.warnings)


# -- 12. radius hint lists the plausible (order, radius) pairs ---------------------------------
def test_radius_hint_names_the_true_radius_among_the_pairs():
    f, got = _orders(generate(polygon_mm={19: 0.03}, radius=0.43, seed=5), radius=0.46)
    hints = [w for w in f.warnings if w.startswith("strong line at order 20.3")]
    assert hints, f.warnings
    assert "order 19 at R = 0.430 m" in hints[0]
    assert "order 20 at R = 0.453 m" in hints[0]


# -- 5. speed varying but only a mean speed given ---------------------------------------------
PROFILES = [((0.0, 255.0), (3.0, 345.0)), ((0.0, 340.0), (3.0, 270.0))]


@pytest.mark.parametrize("profile", PROFILES, ids=["ramp up", "ramp down"])
def test_moving_fastener_line_warns_when_only_a_mean_speed_is_given(profile):
    sig = generate(polygon_mm={18: 0.03}, speed_kmh=profile, seed=9)
    f, _ = _orders(sig, speed_channel=False)
    assert any(w.startswith("speed not constant: the fastener passing line moves") for w in f.warnings)


@pytest.mark.parametrize("profile", PROFILES, ids=["ramp up", "ramp down"])
def test_speed_profile_from_the_fastener_line_finds_the_polygon(profile):
    sig = generate(polygon_mm={18: 0.03}, speed_kmh=profile, seed=9)
    cfg = CFG.replace(speed_profile_from_fastener=True)
    f = analyze(recording(sig, speed_channel=False), config=cfg).channels[0]
    assert [o.order for o in f.orders] == [18]
    assert any("used the speed profile estimated from that line" in w for w in f.warnings)
    # the same amplitude as with the true speed channel
    ref = analyze(recording(sig), config=CFG).channels[0].orders[0].amplitude_mm
    assert f.orders[0].amplitude_mm == pytest.approx(ref, rel=0.05)


def test_strong_moving_polygon_line_warns_when_the_fastener_line_is_hidden():
    # a dip 300-250-300 km/h with a 0.05 mm order 5 (stronger than the fastener line, next to it)
    sig = generate(polygon_mm={5: 0.05, 16: 0.03}, speed_kmh=((0.0, 300.0), (1.5, 250.0), (3.0, 300.0)), seed=10)
    f, _ = _orders(sig, speed_channel=False)
    assert any(w.startswith("speed ") and "not constant" in w for w in f.warnings)


@pytest.mark.parametrize("poly", [{18: 0.03}, {5: 0.05, 16: 0.03}, {}])
def test_constant_speed_gets_no_speed_warning(poly):
    f, got = _orders(generate(polygon_mm=poly, speed_kmh=300.0, seed=9), speed_channel=False)
    assert got == sorted(poly)
    assert not any("not constant" in w for w in f.warnings)


# -- 7. amplitude on a worn wheel (calibration physics) --------------------------------------
def test_worn_wheel_amplitude_simulator():
    rec = _sim((("3R", ((19, 0.03),)),), speed=350.0, seed=4, wheel_radii=tuple((w, 0.42) for w in WHEELS))
    (o,) = analyze(rec, config=CFG).channel("axlebox_3R").orders
    assert o.amplitude_mm == pytest.approx(0.03, rel=0.10)


# -- 6. the CLI checks the input and carries the check's warnings -------------------------------
def test_cli_carries_the_input_check_warnings(tmp_path):
    import json

    sig = generate(polygon_mm={12: 0.03}, speed_kmh=((0.0, 270.0), (2.0, 320.0)), duration=2.0, seed=2)
    res = _analyze_csv(tmp_path / "ramp.csv", sig, "speed_kmh", "-")
    assert res.exit_code == 0, res.output
    doc = json.loads(res.stdout)
    assert [o["order"] for o in doc["channels"][0]["orders"]] == [12]
    assert any("speed varies by" in w for w in doc["warnings"])


def test_cli_refuses_a_rate_too_low_for_the_order_band(tmp_path):
    sig = generate(polygon_mm={10: 0.03}, speed_kmh=300.0, duration=2.0, fs=1200.0, seed=2)
    out = tmp_path / "f.json"
    res = _analyze_csv(tmp_path / "low.csv", sig, "speed_kmh", str(out))
    assert res.exit_code == 2, res.output
    assert "Nyquist limit is 600 Hz" in res.output
    assert not out.exists()
