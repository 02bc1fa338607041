"""The given speed cross-checked against the record's fastener line; the radius check.

A speed typed in the wrong unit scales the spatial period of the fastener
line by the slip's exact factor (3.6 for m/s typed as km/h, 1.609344 for
mph): the record is analysed at the corrected speed and says so. A right
speed raises nothing (analytic cars, the simulator's normal runs, the demo's
recording).
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from typer.testing import CliRunner

from polywheel.cli import app
from polywheel.detect import AnalysisConfig, analyze
from polywheel.detect.geometry import TrackLine
from polywheel.detect.speed_check import check_speed
from polywheel.io import Recording

from ._synth import flat_calibration
from .test_geometry import FS, R, car_recording

CFG = AnalysisConfig(tf_picture=False)


def _line(spacing_m: float, v_kmh: float, snr: float = 100.0) -> TrackLine:
    return TrackLine(spacing_m, v_kmh / 3.6 / spacing_m, snr, 20.0, 1e-3)


@pytest.mark.parametrize(
    ("true_kmh", "given_kmh", "factor"),
    [(300.0, 300.0 / 3.6, 3.6), (80.0, 80.0 * 3.6, 1 / 3.6), (300.0, 300.0 / 1.609344, 1.609344),
     (100.0, 100.0 * 1.609344, 1 / 1.609344)],
    ids=["m/s as km/h", "km/h as m/s", "mph as km/h", "km/h as mph"],
)
def test_unit_slip_is_named_and_corrected(true_kmh, given_kmh, factor):
    # the line read at the given speed: spacing 0.65 m x given / true
    check = check_speed([_line(0.65 * given_kmh / true_kmh, given_kmh)], given_kmh)
    assert check.factor == pytest.approx(factor)
    assert check.fastener is not None and check.fastener.spacing_m == pytest.approx(0.65)
    assert check.warning is not None and f"x{factor:.4g}" in check.warning


@pytest.mark.parametrize("spacing", [0.5, 0.55, 0.65, 0.8])
def test_a_plausible_spacing_at_the_given_speed_raises_nothing(spacing):
    check = check_speed([_line(spacing, 300.0), _line(0.2, 300.0, snr=500.0)], 300.0)
    assert check.factor == 1.0 and check.warning is None and check.fastener is not None


def test_mains_hum_is_not_taken_for_a_slipped_fastener_line():
    # 50 Hz at 30 km/h reads as a 0.167 m spacing, x3.6 = 0.6 m: hum, not a unit slip
    hum = TrackLine(30 / 3.6 / 50.0, 50.0, 200.0, 50.0, 1e-3)
    check = check_speed([hum], 30.0)
    assert check.factor == 1.0


def test_hum_smeared_by_the_speed_change_is_not_taken_for_a_slipped_fastener_line():
    # under an 11 % ramp a 50 Hz tone's family reads 49.66 Hz (its peak on the distance axis times the
    # mean speed): 0.7 % off, outside the mains tolerance of a steady speed, inside half the ramp
    smeared = TrackLine(30 / 3.6 / 49.66, 49.66, 200.0, 50.0, 1e-3)
    assert check_speed([smeared], 30.0).factor == pytest.approx(3.6)  # as a steady record reads it
    check = check_speed([smeared], 30.0, speed_spread=0.055)
    assert check.factor == 1.0 and check.slip is None


@pytest.mark.parametrize(("n", "radius", "given", "kept"), [
    (3, 0.432, 294.0, True),  # 0.905 m at the given speed; x0.6214 (km/h typed as mph) 0.562 m
    (7, 0.46, 200.0, True),  # 0.413 m; x1.609 (mph typed as km/h) 0.665 m
    (16, 0.46, 300.0 / 3.6, False),  # 0.181 m; x3.6 (m/s typed as km/h) 0.650 m: the default vehicle's slip
])
def test_a_family_on_a_low_whole_order_of_the_wheel_is_no_slip(n, radius, given, kept):
    # a polygon of order n with its harmonics: spacing 2 pi R / n at the given speed. A slipped support line
    # lands within n x 0.7 % (radius uncertainty 0.006, the spectrum's resolution 0.001) of a whole order
    # by chance 2 n x 0.007 of the time: 4.2 % at order 3 and 9.8 % at 7 (read as the polygon, the speed
    # kept), 22 % at 16 (the slip stands)
    line = _line(2 * math.pi * radius / n, given)
    check = check_speed([line], given, radii_m=(radius,), radius_uncertainty=0.006)
    assert (check.factor == 1.0) is kept
    if kept:
        assert check.warning is not None and f"a polygon of order {n} with its harmonics" in check.warning
    assert check_speed([line], given).factor != 1.0  # without the radii: the slip as before


@pytest.mark.parametrize(("slipped_spacing", "kept"), [(0.716, True), (0.65, False), (0.67, False)])
def test_a_family_on_any_whole_order_is_no_slip_off_the_spacing_in_force(slipped_spacing, kept):
    # order 13 of a 0.409 m wheel at 64.75 km/h (sim pair record 2004: a polygon with its 2nd harmonic) reads
    # 0.198 m, x3.6 0.711 m: plausible, but 9 % off the 0.65 m in force, where a unit slip on that track
    # would put it (within 5 %); on order 13 a slipped line lands by chance 2 x 13 x 0.007 = 18 % of the
    # time, too often for the low-order test alone
    radius = slipped_spacing / 3.6 * 13 / (2 * math.pi)
    line = _line(2 * math.pi * radius / 13, 64.75)
    check = check_speed([line], 64.75, radii_m=(radius,), radius_uncertainty=0.006, spacing_m=0.65)
    assert (check.factor == 1.0) is kept
    assert check_speed([line], 64.75, radii_m=(radius,), radius_uncertainty=0.006).factor == pytest.approx(3.6)
    if kept:
        assert "a polygon of order 13 with its harmonics" in check.warning and "233.1 km/h" in check.warning


@pytest.mark.parametrize("slipped_spacing", [0.632, 0.67])
def test_a_family_on_a_whole_order_is_no_slip_when_the_support_line_stands_at_the_given_speed(slipped_spacing):
    # sim pair records 2005 and 2038: order 16 / 14 with its harmonic, x3.6 within 5 % of 0.65 m; the
    # one box also shows a line at 0.65 m at the given speed, where the support line of the given speed is
    radius = slipped_spacing / 3.6 * 14 / (2 * math.pi)
    line = _line(2 * math.pi * radius / 14, 82.0)
    args = ([line], 82.0, 0.0, (radius,), 0.006, 0.65)
    assert check_speed(*args).factor == pytest.approx(3.6)  # no line at the spacing in force: a slip
    check = check_speed(*args, support_seen=True)
    assert check.factor == 1.0
    assert "a polygon of order 14 with its harmonics" in check.warning


def test_lines_that_fit_no_speed_are_warned_and_the_speed_kept():
    check = check_speed([_line(1.5, 200.0)], 200.0)  # 1.5 m: x3.6, /3.6, x1.609, /1.609 all outside 0.5-0.8
    assert check.factor == 1.0 and check.warning is not None and "check the speed" in check.warning


def test_a_family_whose_double_is_a_plausible_spacing_is_no_mph_slip():
    # 0.325 m at 44 km/h: x1.609 is 0.523 m (mph typed as km/h) and x2 is 0.65 m (the support line's second
    # harmonic, its fundamental under the floor): both plausible, so the speed stands and both are said
    check = check_speed([_line(0.325, 44.0)], 44.0)
    assert check.factor == 1.0 and check.fastener is None
    assert check.warning is not None and "second harmonic of a support line at 0.650 m" in check.warning
    assert "70.8 km/h" in check.warning  # 44 x 1.609344
    # a true mph slip on 0.65 m: 0.404 m at the given speed, doubled 0.808 m (not plausible): corrected
    assert check_speed([_line(0.65 / 1.609344, 44.0)], 44.0).factor == pytest.approx(1.609344)


def test_a_car_whose_support_line_shows_only_its_harmonic_keeps_its_speed_and_polygon():
    # the independent generator's high-speed car on 0.65 m sleepers at 43.9 km/h (attribution_families
    # independent car 7): the line family at 0.325 m was once read as an mph slip (x1.609), every order moved
    from tests.validation.independent_car import HIGH_SPEED
    from tests.validation.independent_car import car_recording as independent_car

    rec, _ = independent_car(HIGH_SPEED, speed_kmh=43.9, duration_s=2.0, polygons={"1L": {6: 0.0409}}, corrugation=None,
                             hum=False, seed=809140806, radii=None)
    f = analyze(rec, config=AnalysisConfig(tf_picture=False))
    # the harmonics off the 0.325 m family's comb (at 3 and 5 x 1/0.65 m) tell the 0.65 m sleepers
    assert f.geometry.get("speed_check", {"factor": 1.0})["factor"] == 1.0
    assert f.geometry["fastener_spacing_m"]["measured"] == pytest.approx(0.65, rel=0.003)
    assert all(c.speed_kmh == pytest.approx(43.9) for c in f.channels)
    assert [o.order for o in f.channel("axlebox_1L").orders] == [6]


def test_analyze_at_a_slipped_speed_finds_the_polygon():
    rec = car_recording(wheelbase=2.5, bogies=17.5, spacing=0.60, polygons={"2R": (18, 1.0)}, seed=21, duration=2.0)
    slipped = Recording(channels=rec.channels, fs=FS, speed=rec.speed / 3.6, wheel_radius=R, positions=rec.positions)
    f = analyze(slipped, config=CFG, calibration=flat_calibration(10.0))
    assert f.geometry["speed_check"]["factor"] == pytest.approx(3.6)
    assert f.geometry["fastener_spacing_m"]["value"] == pytest.approx(0.60, rel=0.003)
    assert all(c.speed_kmh == pytest.approx(300.0, rel=1e-6) for c in f.channels)
    assert [o.order for o in f.channel("axlebox_2R").orders] == [18]
    assert all(any(w.startswith("speed: the given 83.3 km/h") for w in c.warnings) for c in f.channels)
    # switching the fastener speed check off keeps the given (wrong) speed
    kept = analyze(slipped, config=CFG.replace(speed_from_fastener=False), calibration=flat_calibration(10.0))
    assert "speed_check" not in kept.geometry and kept.channels[0].speed_kmh == pytest.approx(300 / 3.6, abs=1e-3)


def test_cli_says_so_on_the_terminal(tmp_path):
    from polywheel.detect import default_calibration

    line = 0.03 * default_calibration().sensitivity_at(20, 300.0)  # m/s² of a 0.03 mm polygon
    rec = car_recording(spacing=0.65, polygons={"1L": (20, line)}, wheels=("1L",), seed=22, duration=2.0)
    x = rec.channels["axlebox_1L"]
    path = tmp_path / "rec.csv"
    np.savetxt(path, np.column_stack([np.arange(x.size) / FS, x]), delimiter=",",
               header="time_s,axlebox_1L", comments="", fmt="%.9g")
    res = CliRunner().invoke(app, ["analyze", str(path), "--speed-kmh", "83.33"])
    assert res.exit_code == 0, res.output
    assert "m/s given as km/h" in res.stderr
    assert "no polygon" not in res.stdout and "order 20, 0.030 mm" in res.stdout
    assert "fasteners 0.65 m" in res.stdout


def test_right_speed_no_alarm_on_analytic_cars():
    for spacing, kmh, seed in ((0.55, 80.0, 31), (0.65, 200.0, 32), (0.70, 350.0, 33)):
        rec = car_recording(spacing=spacing, speed_kmh=kmh, seed=seed, duration=2.5)
        f = analyze(rec, config=CFG, calibration=flat_calibration(10.0))
        assert "speed_check" not in f.geometry
        assert not any(w.startswith("speed:") for c in f.channels for w in c.warnings)


def test_right_speed_no_alarm_on_the_simulator():
    from polywheel.dynamics import Scenario, simulate
    from polywheel.params import Harmonic

    # the demo's recording (full car, 24th order, 300 km/h, Chinese irregularity), 1 s of it
    demo = simulate(Scenario(speed_kmh=300.0, duration=1.0, polygons={"1L": (Harmonic(24, 0.02e-3),)},
                             track_irregularity="chinese", seed=0))
    ramp = simulate(Scenario(speed_profile_kmh=((0.0, 120.0), (1.5, 150.0)), duration=1.5, model="wheelset",
                             polygons={"1L": (Harmonic(12, 0.03e-3),)}, track_irregularity="chinese", seed=3))
    for rec in (demo, ramp):
        f = analyze(rec, config=CFG)
        assert "speed_check" not in f.geometry
        assert not any(w.startswith(("speed:", "geometry:")) for w in f.warnings)
    assert [o.order for o in analyze(demo, config=CFG).channel("axlebox_1L").orders] == [24]


def test_radius_that_makes_every_strong_line_integer_is_suggested():
    # a worn wheel (R = 0.44 m) read with the nominal 0.46 m: its orders 9 and 14 read 9.41, 14.64
    true_r = 0.44
    n = int(2.5 * FS)
    s = 300 / 3.6 * np.arange(n) / FS
    rng = np.random.default_rng(5)
    x = 2.0 * np.sin(9 * s / true_r) + 1.5 * np.sin(14 * s / true_r + 1.0) + 0.3 * rng.standard_normal(n)
    x += 1.5 * np.cos(2 * math.pi * s / 0.65)
    rec = Recording(channels={"axlebox_1L": x}, fs=FS, speed=300 / 3.6, wheel_radius=R)
    f = analyze(rec, config=CFG, calibration=flat_calibration(10.0))
    hints = [w for w in f.channels[0].warnings if w.startswith("radius: every strong line")]
    assert hints and "at R = 0.440 m they are orders 9, 14" in hints[0]


@pytest.mark.parametrize("speed_kmh", [40.0, 68.0, 90.0, 160.0, 300.0])
@pytest.mark.parametrize("duration", [1.5, 4.0])
def test_right_speed_no_alarm_when_the_support_line_harmonic_outgrows_its_fundamental(speed_kmh, duration):
    # the independent generator's support line is weaker at its fundamental than at its second
    # harmonic at metro speeds (the fundamental sits under the P2 resonance): the harmonic's
    # family (spacing 0.325 m at the given speed) once read as an mph slip (x1.609 -> 0.523 m)
    from tests.validation import independent as ind

    sig = ind.generate(speed_kmh=speed_kmh, duration=duration, fs=5000.0, polygon_mm={3: 0.05}, seed=1)
    f = analyze(ind.recording(sig), config=AnalysisConfig(tf_picture=False))
    assert "speed_check" not in f.geometry, f.warnings
    assert f.channels[0].speed_kmh == pytest.approx(speed_kmh)


def test_smear_band_is_the_run_of_bins_in_the_band():
    """The smear check's band in an ``n``-point spectrum: the first and last bin whose frequency lies between
    its lower edge and the observable limit (the bins rfftfreq puts there), none when the band is empty."""
    from polywheel.detect.speed import _SMEAR_F_LO, OBSERVABLE_FRACTION_OF_FS, _smear_band

    for n, fs in ((65536, 20_000.0), (4096, 25_600.0), (1000, 999.0)):
        f = np.fft.rfftfreq(n, 1.0 / fs)
        inside = np.flatnonzero((f >= _SMEAR_F_LO) & (f <= OBSERVABLE_FRACTION_OF_FS * fs))
        first, last = _smear_band(n, fs)
        assert (first, last) == (inside[0], inside[-1]) and last - first + 1 == inside.size
        assert f[first - 1] < _SMEAR_F_LO <= f[first]
    assert _smear_band(64, 40.0) is None  # the observable limit lies below the band's lower edge


def test_smear_check_reads_the_segments_only_while_the_whole_record_does_not_settle_it():
    """A line at one frequency keeps its amplitude over the whole record: the check says nothing, and no
    segment's peak can exceed the sum of its windowed samples' magnitudes, so the whole record's spectrum
    settles it without the segment spectra. Under noise as strong as the line each bound is loose, but once
    four segments are read their clear peaks fix the median whatever the last two hold. A line sweeping
    400 -> 1000 Hz in 3 s is smeared over the whole record (each sixth sweeps 100 Hz): every segment is
    read, and the loss is the one their own ``band_peak`` gives (over 50 %: the check's threshold)."""
    from polywheel.detect.speed import band_peak, smeared_lines

    fs, n = 20_000.0, 60_000
    t = np.arange(n) / fs
    rng = np.random.default_rng(4)
    steady = np.sin(2 * np.pi * 480.0 * t) + 0.01 * rng.standard_normal(n)
    noisy = 0.3 * np.sin(2 * np.pi * 480.0 * t) + rng.standard_normal(n)
    swept = np.sin(2 * np.pi * (400.0 * t + 100.0 * t * t)) + 0.01 * rng.standard_normal(n)
    read: list[int] = []

    def peaks_of(x):
        def peak(i):
            read.append(i)
            seg = n // 6
            return band_peak(x[i * seg : (i + 1) * seg], fs, 20.0, 0.4 * fs)
        return peak

    assert smeared_lines(steady, fs, segment_peaks=peaks_of(steady)) is None and not read
    assert smeared_lines(noisy, fs, segment_peaks=peaks_of(noisy)) is None and read == [0, 1, 2, 3]
    assert smeared_lines(noisy, fs) is None
    read.clear()
    loss = smeared_lines(swept, fs, segment_peaks=peaks_of(swept))
    assert read == list(range(6)) and loss is not None and loss > 50.0
    assert loss == smeared_lines(swept, fs)


def test_smear_lower_bound_is_at_most_the_whole_records_peak():
    """Every fourth or eighth bin of the padded spectrum (the folded record's DFT) is one of its bins: their
    largest never exceeds ``band_peak``'s peak, and a line between two of them is read less than 2.5 dB low
    (the eighth bins lie at most 1.2 record bins apart: a Hann window loses 2.1 dB at 0.6 bin)."""
    from polywheel.detect.speed import _band_peak_lower_bound, band_peak

    fs = 20_000.0
    rng = np.random.default_rng(8)
    for _ in range(60):
        n = int(rng.integers(2_000, 90_000))
        f = rng.uniform(40.0, 0.38 * fs)
        x = np.sin(2 * np.pi * f * np.arange(n) / fs + rng.uniform(0, 2 * np.pi)) + 0.1 * rng.standard_normal(n)
        low = _band_peak_lower_bound(x, fs, 20.0, 0.4 * fs)
        peak, _ = band_peak(x, fs, 20.0, 0.4 * fs, median=False)
        assert low is not None and 10 ** (-2.5 / 20) * peak <= low <= peak * (1 + 1e-12)


@pytest.mark.filterwarnings("ignore:invalid value encountered")
def test_spread_of_a_constant_view_is_numpys():
    """Whether the speed's spread is zero, for a view of one number without scanning it: ``np.ptp``'s answer
    (zero for a finite number, NaN -- not zero -- for an infinity or NaN), and the scan for a real array."""
    from polywheel.detect.speed import _spread_is_zero

    for value in (69.4, 0.0, -0.0, np.inf, -np.inf, np.nan, 5e-324):
        for n in (1, 3, 1000):
            for v in (np.broadcast_to(np.float64(value), (n,)), np.full(n, value)):
                assert _spread_is_zero(v) == (float(np.ptp(v)) == 0.0)
    assert not _spread_is_zero(np.array([1.0, 1.0, 1.0 + 1e-15]))


def test_extremes_of_a_constant_view_are_numpys():
    """The largest and smallest speed, a view of one number read once: what ``max`` and ``min`` give."""
    from polywheel.detect.speed import _extremes

    for value in (69.4, -0.0, np.inf, np.nan):
        v = np.broadcast_to(np.float64(value), (500,))
        got, want = _extremes(v), (float(v.max()), float(v.min()))
        assert np.array_equal(got, want, equal_nan=True)
    v = np.linspace(50.0, 60.0, 11)
    assert _extremes(v) == (60.0, 50.0)
