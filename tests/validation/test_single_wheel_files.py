"""One-channel files of one wheel from generators outside ``polywheel.dynamics`` (issue 22, single channel).

The cases are records of ``benchmarks/single_channel_families.py`` (the seeded draw named in each
test) that the detector got wrong before: the parameters are written out here so that the test
does not depend on the benchmark.
"""

from __future__ import annotations

import importlib
import math
import sys
from pathlib import Path

import numpy as np
import pytest
from tests.validation import independent as ind

from polywheel.detect import AnalysisConfig, analyze
from polywheel.io import Recording

# imported by its file's name, as the benchmarks do: numba's cache of its integrator holds the
# module's name, and one name for all keeps the cache loadable whichever test compiles it first
sys.path.insert(0, str(Path(__file__).resolve().parent))
chain4 = importlib.import_module("chain4")

CFG = AnalysisConfig(tf_picture=False)


def _with_hum(acc: np.ndarray, fs: float, tones: list[tuple[float, float, float]]) -> np.ndarray:
    t = np.arange(acc.size) / fs
    return acc + sum(a * np.sin(2 * math.pi * f0 * t + phi) for f0, a, phi in tones)


def test_a_fastener_harmonic_under_hum_is_not_read_as_a_speed_slip():
    # indep record 68: 48 km/h on 0.65 m fasteners with 16.7 Hz hum. The fastener family's fundamental
    # (20.6 Hz) stays under the floor; its third harmonic (61.9 Hz, with its own second) was read as the
    # support line of a speed in m/s typed as km/h, and the record analysed at 173.7 km/h: orders 1, 2,
    # 3 and 8 were stated instead of the wheel's 5 and 29.
    sig = ind.generate(speed_kmh=48.249, duration=3.46, fs=10_000.0, radius=0.46166, polygon_mm={29: 0.0827, 5: 0.091},
                       noise_rms=0.39, seed=821936705)
    acc = _with_hum(sig.acc, sig.fs, [(50 / 3, 2.94, 2.1337), (100 / 3, 1.4, 5.8421), (50.0, 1.11, 3.8669)])
    f = analyze(Recording(channels={"axlebox_1L": acc}, fs=sig.fs, speed=sig.speed_mps, wheel_radius=0.45918),
                config=CFG)
    (c,) = f.channels
    assert "speed_check" not in f.geometry and c.speed_kmh == pytest.approx(48.249, rel=1e-3)
    assert f.geometry["fastener_spacing_m"]["measured"] == pytest.approx(0.65, rel=0.005)
    assert [o.order for o in c.orders] == [5, 29]


def _chain4(speed_kmh: float, fs: float, radius: float, given: float, polygon_mm: dict[int, float], noise: float,
            duration: float, seed: int, hum: list[tuple[float, float, float]] = ()) -> Recording:
    sig = chain4.generate(speed_kmh=speed_kmh, duration=duration, fs=fs, radius=radius, polygon_mm=polygon_mm,
                          noise_rms=noise, seed=seed)
    return Recording(channels={"axlebox_1L": _with_hum(sig.acc, fs, list(hum))}, fs=fs, speed=sig.speed_mps,
                     wheel_radius=given)


def test_a_round_wheel_alone_in_its_file_states_no_order():
    # chain4 record 103 (nonlinear contact, sleeper-modulated rail, integrated in time): a round wheel
    # at 41 km/h with 50 Hz hum. Order 35 at 0.005 mm was stated (unresolved, tentative). With no other
    # axle box to compare, a line that its size and its margin over the noise make improbable as a
    # polygon (p = 0.13 as this wheel's) is noise or a hump (the attribution's drop). It is the hum's
    # 150 Hz (order 35.28): with 50 Hz on order 11.76 in the record, `mains_hum` now tells it first.
    rec = _chain4(41.288, 12_800.0, 0.43142, 0.42922, {}, 1.94, 3.78, 370760807,
                  hum=[(50.0, 2.51, 4.8221), (100.0, 1.06, 1.8224), (150.0, 1.6, 0.9907)])
    (c,) = analyze(rec, config=CFG).channels
    assert c.orders == ()
    assert [x.rule for x in c.excluded if round(x.order_estimate) == 35] == ["mains_hum"]


@pytest.mark.parametrize(("order", "mm", "speed_kmh", "fs", "radius", "given", "noise", "seed"), [
    (31, 0.0204, 292.878, 10_000.0, 0.46333, 0.46092, 0.62, 963678885),  # chain4 record 113, p = 0.64
    (2, 0.0325, 191.679, 20_000.0, 0.40504, 0.40288, 1.02, 1965728754),  # chain4 record 125, p = 0.62
    (25, 0.0236, 364.338, 10_000.0, 0.40371, 0.40562, 1.59, 1990634956),  # chain4 record 37, p = 0.47
])
def test_a_weak_polygon_alone_in_its_file_is_still_stated(order, mm, speed_kmh, fs, radius, given, noise, seed):
    # among the least probable true lines of the chain4 set: polygons of 0.02-0.03 mm stay stated,
    # unresolved (the neighbours that could have put the line there were not recorded)
    (c,) = analyze(_chain4(speed_kmh, fs, radius, given, {order: mm}, noise, 2.0, seed), config=CFG).channels
    assert [o.order for o in c.orders] == [order]
    assert c.orders[0].attribution == "unresolved" and "unrecorded_wheel" in c.orders[0].unresolved_because


def test_hum_smeared_by_a_speed_ramp_is_not_read_as_a_speed_slip():
    # sim record 12: 156 -> 139 km/h with 50 Hz hum and two harmonics. On the distance axis the
    # fixed tones are smeared by the 11 % ramp, and their family's frequency (peak times mean speed)
    # read 49.7 Hz, outside the 0.3 % of a mains frequency: it was taken for the support line of a
    # speed in km/h typed as mph, the record analysed at 91 km/h and the order-7 polygon lost.
    from polywheel.dynamics import Scenario, simulate
    from polywheel.params import Harmonic

    v, fs = 155.843, 20_000.0
    sc = Scenario(speed_kmh=v, duration=2.0, fs=fs, model="wheelset", wheels=("1L",), wheel_radii={"1L": 0.45960},
                  polygons={"1L": (Harmonic(order=7, amplitude=0.0563e-3),)}, rail_roughness=True, noise_rms=1.69,
                  speed_profile_kmh=((0.0, v), (2.0, v * (1 - 0.11059))), seed=922162717)
    rec = simulate(sc).select(["axlebox_1L"])
    acc = _with_hum(np.asarray(rec.channels["axlebox_1L"]), fs, [(50.0, 1.07, 1.5472), (100.0, 2.99, 3.0152),
                                                                 (150.0, 1.75, 1.5822)])
    f = analyze(Recording(channels={"axlebox_1L": acc}, fs=fs, speed=rec.speed, wheel_radius=0.46108), config=CFG)
    assert "speed_check" not in f.geometry
    assert [o.order for o in f.channels[0].orders] == [7]


def test_a_low_order_polygon_with_its_harmonics_is_not_read_as_a_speed_slip():
    # chain4 record 134: orders 3 (0.092 mm) and 9 at 294 km/h, whole-record corrugation of order 21.5.
    # The polygon's family (90.2 Hz and its harmonics) read at the given speed as a support line 0.906 m
    # apart, and at x0.6214 (km/h typed as mph) as 0.563 m: the record was analysed at 182.7 km/h and
    # both polygons lost. The family sits on order 3 of the wheel, where a slipped support line lands
    # by chance about 1 time in 15: the speed is kept and both readings are warned.
    r = 0.43239
    sig = chain4.generate(speed_kmh=294.041, duration=2.0, fs=20_000.0, radius=r, polygon_mm={9: 0.0549, 3: 0.0915},
                          noise_rms=1.32, seed=262954978, corrugation=(2 * math.pi * r / 21.5487, 0.0065))
    f = analyze(Recording(channels={"axlebox_1L": sig.acc}, fs=sig.fs, speed=sig.speed_mps, wheel_radius=0.43119),
                config=CFG)
    (c,) = f.channels
    assert c.speed_kmh == pytest.approx(294.041, rel=1e-3)
    assert [o.order for o in c.orders] == [3, 9]
    assert any("a polygon of order 3 with its harmonics" in w and "the given speed is used" in w for w in f.warnings)


@pytest.mark.parametrize(("speed_kmh", "radius", "given", "polygon_mm", "noise", "duration", "seed", "hum", "hum_order"), [
    # indep record 57: 50 Hz hum, its 100 Hz on order 15.06 (50 and 150 Hz on orders 7.5 and 22.6)
    (61.56076, 0.40905, 0.40975, {7: 0.0215}, 0.74, 2.4, 638277600,
     [(50.0, 2.06, 2.7643), (100.0, 1.28, 5.5986), (150.0, 2.51, 3.8617)], 15),
    # indep record 26: 16.7 Hz railway hum, its 33.3 Hz on order 3 (16.7 Hz on order 1.5)
    (106.19137, 0.42957, 0.42806, {4: 0.0655}, 1.61, 2.0, 833470943,
     [(50 / 3, 2.77, 3.6132), (100 / 3, 2.0, 1.7988), (50.0, 2.86, 1.1196)], 3),
])
def test_hum_on_an_order_is_told_by_its_family(speed_kmh, radius, given, polygon_mm, noise, duration, seed, hum,
                                               hum_order):
    # at a constant speed one harmonic of the hum sat on an integer order and was stated beside the
    # wheel's polygon; the rest of its family, off the wheel's orders, tells it for the supply's
    sig = ind.generate(speed_kmh=speed_kmh, duration=duration, fs=20_000.0, radius=radius, polygon_mm=polygon_mm,
                       noise_rms=noise, seed=seed)
    acc = _with_hum(sig.acc, sig.fs, hum)
    (c,) = analyze(Recording(channels={"axlebox_1L": acc}, fs=sig.fs, speed=sig.speed_mps, wheel_radius=given),
                   config=CFG).channels
    assert [o.order for o in c.orders] == list(polygon_mm)
    assert [x.rule for x in c.excluded if round(x.order_estimate) == hum_order] == ["mains_hum"]


def test_a_polygon_on_a_fastener_harmonic_of_a_track_that_shows_none():
    # chain4 record 60: order 12 (0.024 mm) at 61 -> 58 km/h on a worn wheel (0.41518 m, given 0.41664).
    # Its track shows no fastener line; the default 0.65 m spacing's third harmonic lies at order 12.04,
    # where the polygon reads, and the fastener rule took it. It stands 20.6 dB over that comb's
    # harmonics 2 and 4, which the fastener's own harmonics never did (at most 9 dB on the one-wheel files)
    v = 61.0722
    sig = chain4.generate(speed_kmh=(v, v * (1 - 0.05124)), duration=2.46, fs=20_000.0, radius=0.41518,
                          polygon_mm={12: 0.0238}, noise_rms=0.3, seed=2087882734)
    (c,) = analyze(Recording(channels={"axlebox_1L": sig.acc}, fs=sig.fs, speed=sig.speed_mps, wheel_radius=0.41664),
                   config=CFG).channels
    assert [o.order for o in c.orders] == [12]


def test_a_polygon_with_its_second_harmonic_is_not_read_as_a_speed_slip():
    # sim pair record 2004: order 13 (0.097 mm) with its 2nd harmonic (0.033 mm) at 67 -> 62 km/h. The
    # family (91 Hz and 182 Hz) read at the given speed as a 0.198 m support line, x3.6 (m/s typed as
    # km/h) 0.711 m: plausible, and the record was analysed at 233 km/h, both polygons lost. Order 13 is
    # too high for the low-order test (a slipped line lands there by chance 18 % of the time), but the
    # slipped spacing is 9 % off the 0.65 m in force, where a unit slip on that track would put it
    from polywheel.dynamics import Scenario, simulate
    from polywheel.params import Harmonic

    v, fs = 67.01874, 2000.0
    sc = Scenario(speed_kmh=v, duration=2.21, fs=fs, model="wheelset", wheels=("1L",), wheel_radii={"1L": 0.40886},
                  polygons={"1L": (Harmonic(order=13, amplitude=0.0968e-3), Harmonic(order=26, amplitude=0.0325e-3))},
                  rail_roughness=True, noise_rms=1.46, speed_profile_kmh=((0.0, v), (2.21, v * (1 - 0.06771))),
                  seed=120669623)
    rec = simulate(sc).select(["axlebox_1L"])
    f = analyze(Recording(channels={"axlebox_1L": np.asarray(rec.channels["axlebox_1L"])}, fs=fs, speed=rec.speed,
                          wheel_radius=0.40644), config=CFG)
    assert f.geometry["speed_check"]["factor"] == 1.0
    assert any("a polygon of order 13 with its harmonics" in w for w in f.warnings)
    assert [o.order for o in f.channels[0].orders] == [13, 26]


def test_a_polygon_with_its_harmonic_beside_the_support_line_is_no_speed_slip():
    # sim pair record 2005: order 16 (0.052 mm) with its 2nd harmonic at 65.6 km/h. The family (104 Hz,
    # 208 Hz) read x3.6 is a 0.632 m support line, within 5 % of the 0.65 m in force, and the record was
    # analysed at 236 km/h; but the box also shows the support line at 0.65 m at the given speed (28 Hz)
    from polywheel.dynamics import Scenario, simulate
    from polywheel.params import Harmonic

    v, fs = 65.62232, 5000.0
    sc = Scenario(speed_kmh=v, duration=2.47, fs=fs, model="wheelset", wheels=("1L",), wheel_radii={"1L": 0.44699},
                  polygons={"1L": (Harmonic(order=16, amplitude=0.0521e-3), Harmonic(order=32, amplitude=0.0074e-3))},
                  rail_roughness=True, noise_rms=0.74, seed=2042245729)
    rec = simulate(sc).select(["axlebox_1L"])
    f = analyze(Recording(channels={"axlebox_1L": np.asarray(rec.channels["axlebox_1L"])}, fs=fs, speed=rec.speed,
                          wheel_radius=0.44802), config=CFG)
    assert f.geometry["speed_check"]["factor"] == 1.0
    assert any("a polygon of order 16 with its harmonics" in w for w in f.warnings)
    assert 16 in [o.order for o in f.channels[0].orders]


def test_hum_with_a_polygons_line_is_no_support_family():
    # sim record 43: order 9 (0.021 mm) at 105 km/h under 16.7 Hz railway hum (16.7, 33.3, 50 Hz). The
    # 50 Hz line with the polygon's line at 100.4 Hz made a line family every 0.583 m, taken for the
    # fastener spacing: order 9 was then its "harmonic 2" and the fastener line on order 4.02 was stated.
    # The base's other harmonics in the record (16.7, 33.3 Hz, off the family's comb) say it is hum.
    from polywheel.dynamics import Scenario, simulate
    from polywheel.params import Harmonic

    v, fs = 104.78698, 12800.0
    sc = Scenario(speed_kmh=v, duration=2.0, fs=fs, model="wheelset", wheels=("1L",), wheel_radii={"1L": 0.41593},
                  polygons={"1L": (Harmonic(order=9, amplitude=0.0208e-3),)}, rail_roughness=True, noise_rms=0.37,
                  seed=298335698)
    acc = np.asarray(simulate(sc).select(["axlebox_1L"]).channels["axlebox_1L"])
    acc = _with_hum(acc, fs, [(50 / 3, 2.71, 1.8535), (100 / 3, 1.48, 1.9184), (50.0, 2.5, 4.8397)])
    f = analyze(Recording(channels={"axlebox_1L": acc}, fs=fs, speed=v / 3.6, wheel_radius=0.41363), config=CFG)
    assert f.geometry["fastener_spacing_m"]["source"] == "default"
    assert [o.order for o in f.channels[0].orders] == [9]
