"""The whole-car generator against physics worked out here, not read from the generator.

If these fail, the whole-car validation cases built on it mean nothing.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from . import independent
from .independent_car import (
    HIDDEN,
    INTERCITY,
    METRO,
    POLYWHEEL_DEFAULT,
    PRESETS,
    WHEELS,
    CarVehicle,
    car_recording,
    car_transfer,
    rail_receptance,
)

FS = 10_000.0


def _quiet(vehicle: CarVehicle, **changes) -> CarVehicle:
    """The vehicle with no noise, no fastener line and no rail roughness unless given."""
    return vehicle.replace(**{"noise_rms": 0.0, "fastener_mm": 0.0, "roughness_rms_mm": 0.0, **changes})


def _line(x: np.ndarray, f: float, fs: float = FS) -> complex:
    """Complex amplitude of the line at ``f`` Hz (Hann-windowed lock-in)."""
    w = np.hanning(x.size)
    t = np.arange(x.size) / fs
    return complex(2.0 * np.sum(x * w * np.exp(-2j * math.pi * f * t)) / np.sum(w))


def _lag_s(a: np.ndarray, b: np.ndarray, fs: float = FS) -> float:
    """Lag (s) by which ``b`` follows ``a``, from the peak of the cross-correlation (FFT, zero-padded)."""
    n = a.size
    xc = np.fft.irfft(np.conj(np.fft.rfft(a - a.mean(), 2 * n)) * np.fft.rfft(b - b.mean(), 2 * n), 2 * n)
    lags = np.concatenate((np.arange(n), np.arange(-n, 0)))
    k = int(np.argmax(xc))
    # parabolic refinement of the peak
    y0, y1, y2 = xc[k - 1], xc[k], xc[(k + 1) % (2 * n)]
    return float(lags[k] + 0.5 * (y0 - y2) / (y0 - 2 * y1 + y2)) / fs


def test_reduces_to_the_one_wheel_model_without_coupling():
    # one free unsprung mass on its own rail: exactly the one-wheel generator's transfer
    tv = independent.TrackVehicle()
    v = CarVehicle()  # same mass, contact, rail and pads as TrackVehicle()
    f = np.linspace(5.0, 3000.0, 200)
    h = car_transfer(f, v, rail_coupling=False, suspension=False)
    assert np.allclose(h[:, 3, 3], independent.transfer(f, tv), rtol=1e-9)
    assert np.allclose(h - h[:, :1, :1] * np.eye(8), 0.0, atol=1e-12)  # no wheel talks to another


def test_rail_receptance_is_the_beam_greens_function():
    # static limit of an infinite beam on a Winkler foundation: 1 / (8 EI beta^3), beta^4 = k / 4 EI
    v = CarVehicle()
    k = v.pad_stiffness / v.fastener_spacing
    beta = (k / (4 * v.rail_ei)) ** 0.25
    assert abs(rail_receptance(0.01, v)[0]) == pytest.approx(1 / (8 * v.rail_ei * beta**3), rel=1e-3)
    # static deflection at x: exp(-beta x) (cos + sin)(beta x) of the peak
    for x in (0.5, 1.5, 2.5):
        want = math.exp(-beta * x) * (math.cos(beta * x) + math.sin(beta * x))
        assert rail_receptance(0.01, v, x)[0].real / rail_receptance(0.01, v)[0].real == pytest.approx(want, abs=2e-3)
    # every preset's track is dissipative: the point receptance has a negative imaginary part
    f = np.linspace(1, 3000, 300)
    for veh in PRESETS.values():
        assert np.all(rail_receptance(f, veh).imag < 0), veh.name


@pytest.mark.parametrize("vehicle", [HIDDEN, INTERCITY], ids=lambda v: v.name)
@pytest.mark.parametrize("order", [3, 18, 33])
def test_polygon_line_amplitude_is_the_transfer_times_the_polygon(vehicle, order):
    speed = 120.0
    # without the couplings: the one-wheel model's |H| (the slab set to a rigid base for the comparison)
    veh = _quiet(vehicle, slab_mass=0.0)
    rec, truth = car_recording(veh, speed_kmh=speed, duration_s=2.0, polygons={"2R": {order: 0.04}},
                               rail_coupling=False, suspension=False, seed=order)
    f = order * speed / 3.6 / (2 * math.pi * veh.wheel_radius)
    tv = independent.TrackVehicle(unsprung_mass=veh.unsprung_mass, hertz_stiffness=veh.hertz_stiffness,
                                  rail_ei=veh.rail_ei, rail_mass=veh.rail_mass, pad_stiffness=veh.pad_stiffness,
                                  pad_damping=veh.pad_damping, fastener_spacing=veh.fastener_spacing)
    want = abs(independent.transfer(f, tv)[0]) * 0.04e-3
    assert abs(_line(rec.channels["axlebox_2R"], f)) == pytest.approx(want, rel=0.01)
    assert truth.wheels["2R"][order].acc_ms2 == pytest.approx(want, rel=1e-6)
    # with the couplings on, the truth still states the line the record carries
    rec, truth = car_recording(_quiet(vehicle), speed_kmh=speed, duration_s=2.0, polygons={"2R": {order: 0.04}},
                               seed=order)
    assert abs(_line(rec.channels["axlebox_2R"], f)) == pytest.approx(truth.wheels["2R"][order].acc_ms2, rel=0.01)


@pytest.mark.parametrize("leading", [1, 4])
def test_axle_delays_are_the_axle_spacing_over_the_speed(leading):
    veh = _quiet(METRO, roughness_rms_mm=0.003, leading_axle=leading)
    speed = 72.0  # 20 m/s
    rec, truth = car_recording(veh, speed_kmh=speed, duration_s=3.0, seed=3)
    b, lc = veh.wheelbase, veh.bogie_distance
    # distance behind axle 1 in the running direction (axle 4 leading: the order reverses)
    behind = {1: 0.0, 2: b, 3: lc, 4: lc + b} if leading == 1 else {1: 0.0, 2: -b, 3: -lc, 4: -lc - b}
    for side in ("L", "R"):
        ref = rec.channels[f"axlebox_1{side}"]
        for axle in (2, 3, 4):
            lag = _lag_s(ref, rec.channels[f"axlebox_{axle}{side}"])
            assert lag == pytest.approx(behind[axle] / (speed / 3.6), abs=1.5 / FS), (side, axle)
            assert truth.delay_s(axle, 1) == pytest.approx(behind[axle] / (speed / 3.6), rel=1e-9)


def test_left_and_right_rails_are_uncorrelated():
    veh = _quiet(HIDDEN, roughness_rms_mm=0.003)
    speed = 90.0
    rec, _ = car_recording(veh, speed_kmh=speed, duration_s=3.0, seed=5)
    ch = rec.channels
    lag = round(veh.wheelbase / (speed / 3.6) * FS)

    def corr(a, b, shift=0):
        a, b = (a[:-shift], b[shift:]) if shift else (a, b)
        return float(np.corrcoef(a, b)[0, 1])

    # same rail, aligned by the wheelbase delay: strongly correlated (same profile, same transfer)
    assert corr(ch["axlebox_1L"], ch["axlebox_2L"], lag) > 0.8
    # across the rails: the profiles are independent; only the bogie frame couples the wheels (< 1 %)
    for shift in (0, lag):
        assert abs(corr(ch["axlebox_1L"], ch["axlebox_1R"], shift)) < 0.05
        assert abs(corr(ch["axlebox_1L"], ch["axlebox_2R"], shift)) < 0.05


@pytest.mark.parametrize(("vehicle", "speed", "order"), [(HIDDEN, 60.0, 6), (METRO, 50.0, 4), (HIDDEN, 120.0, 5)])
def test_bogie_crosstalk_is_the_primary_suspension_transmissibility(vehicle, speed, order):
    # wheel 1 moves z1; its axle box pushes the frame with K* z1 (the frame barely moves); the frame's
    # bounce and pitch put z_f2 at the other corner, which pushes wheel 2 on its own track stiffness
    veh = _quiet(vehicle, slab_mass=0.0)
    rec, _ = car_recording(veh, speed_kmh=speed, duration_s=3.0, polygons={"1L": {order: 0.1}},
                           rail_coupling=False, seed=7)
    f = order * speed / 3.6 / (2 * math.pi * veh.wheel_radius)
    w = 2 * math.pi * f
    ks = veh.primary_stiffness + 1j * w * veh.primary_damping
    half_b = veh.wheelbase / 2
    frame = 1 / (4 * ks - w**2 * veh.bogie_mass) - half_b**2 / (4 * ks * half_b**2 - w**2 * veh.bogie_pitch_inertia)
    tv = independent.TrackVehicle(hertz_stiffness=veh.hertz_stiffness, rail_ei=veh.rail_ei, rail_mass=veh.rail_mass,
                                  pad_stiffness=veh.pad_stiffness, pad_damping=veh.pad_damping,
                                  fastener_spacing=veh.fastener_spacing)
    track = 1 / (1 / veh.hertz_stiffness + independent.rail_receptance(f, tv)[0])
    want = abs(ks**2 * frame / (ks + track - veh.unsprung_mass * w**2))
    got = abs(_line(rec.channels["axlebox_2L"], f) / _line(rec.channels["axlebox_1L"], f))
    assert got == pytest.approx(want, rel=0.1)
    assert got < 0.05  # a little of it, not a second polygon
    # the other bogie is not reached through the frames (the car body is not modelled)
    assert abs(_line(rec.channels["axlebox_3L"], f)) < 1e-6 * abs(_line(rec.channels["axlebox_1L"], f))


def test_frame_crosstalk_falls_with_frequency_and_the_rail_carries_the_high_orders():
    f = np.array([20.0, 100.0, 500.0])
    h = car_transfer(f, POLYWHEEL_DEFAULT, rail_coupling=False)
    ratio = np.abs(h[:, 2, 0] / h[:, 0, 0])
    assert ratio[0] > ratio[1] > ratio[2] and ratio[2] < 1e-3
    hr = car_transfer(f, POLYWHEEL_DEFAULT)
    assert abs(hr[2, 2, 0] / hr[2, 0, 0]) > 0.05  # along the rail, 2.5 m: a few tens of % at 500 Hz


def test_corrugation_stretch_reaches_each_axle_in_turn_on_its_rail_only():
    veh = _quiet(INTERCITY)
    speed = 108.0  # 30 m/s
    lam = 0.05  # 600 Hz
    rec, truth = car_recording(veh, speed_kmh=speed, duration_s=3.0, corrugation={"R": (lam, 0.02, 40.0, 55.0)},
                               seed=9)
    f = speed / 3.6 / lam
    t = np.arange(rec.n_samples) / FS
    for axle in (1, 2, 3, 4):
        x = rec.channels[f"axlebox_{axle}R"]
        env = np.abs(np.convolve(x * np.exp(-2j * math.pi * f * t), np.ones(200) / 200, mode="same"))
        on = t[env > 0.5 * env.max()]
        centre = 0.5 * (on[0] + on[-1])
        # the stretch's centre (47.5 m) reaches axle a when s(t) + p_a = 47.5
        assert centre == pytest.approx((47.5 - truth.offsets_m[axle]) / (speed / 3.6), abs=0.02), axle
        assert np.max(np.abs(rec.channels[f"axlebox_{axle}L"])) < 0.1 * env.max()


def test_hum_is_in_phase_on_every_channel_and_the_gain_scales():
    veh = _quiet(METRO)
    rec, _ = car_recording(veh, speed_kmh=60.0, duration_s=1.0, hum=True, gains={"3R": 1.25}, seed=2)
    for f0, amp in veh.hum:
        lines = {w: _line(rec.channels[f"axlebox_{w}"], f0) for w in WHEELS}
        for w, y in lines.items():
            assert abs(y) == pytest.approx(amp * (1.25 if w == "3R" else 1.0), rel=0.01)
            assert abs(np.angle(y / lines["1L"])) < 1e-6


def test_varying_speed_keeps_the_polygon_at_its_order():
    veh = _quiet(HIDDEN)
    rec, truth = car_recording(veh, speed_kmh=lambda t: 100.0 + 10.0 * t, duration_s=3.0,
                               polygons={"4L": {12: 0.05}}, radii={"4L": 0.42}, seed=4)
    v = np.asarray(rec.speed)
    assert v[0] * 3.6 == pytest.approx(100.0) and v[-1] * 3.6 == pytest.approx(130.0, abs=0.01)
    theta = np.concatenate(([0.0], np.cumsum(0.5 * (v[1:] + v[:-1]) / FS))) / 0.42
    revs = theta / (2 * math.pi)
    grid = np.arange(0, math.floor(revs[-1]), 1 / 128)
    y = np.interp(grid, revs, rec.channels["axlebox_4L"])
    spec = np.abs(np.fft.rfft(y * np.hanning(y.size)))
    orders = np.fft.rfftfreq(y.size, 1 / 128)
    assert orders[np.argmax(spec)] == pytest.approx(12, abs=0.05)
    assert truth.radii["4L"] == 0.42 and rec.wheel_radius["axlebox_4L"] == 0.42


def test_seeded_and_checked():
    a, _ = car_recording(METRO, speed_kmh=60.0, duration_s=0.5, polygons={"1L": {5: 0.02}}, seed=3)
    b, _ = car_recording(METRO, speed_kmh=60.0, duration_s=0.5, polygons={"1L": {5: 0.02}}, seed=3)
    c, _ = car_recording(METRO, speed_kmh=60.0, duration_s=0.5, polygons={"1L": {5: 0.02}}, seed=4)
    assert a.equals(b) and not a.equals(c)
    with pytest.raises(ValueError, match="order on 1L must be an integer 1-40"):
        car_recording(METRO, polygons={"1L": {41: 0.02}})
    with pytest.raises(ValueError, match="'5L' is not one of"):
        car_recording(METRO, polygons={"5L": {4: 0.02}})
    with pytest.raises(ValueError, match="leading_axle must be 1 or 4"):
        METRO.replace(leading_axle=2)
    with pytest.raises(ValueError, match="pad_stiffness"):
        METRO.replace(pad_stiffness=-1.0)


def test_presets_cover_the_geometry_range_and_hidden_is_not_polywheels_vehicle():
    from polywheel.params import default_parameters

    presets = [p for p in PRESETS.values() if p is not POLYWHEEL_DEFAULT]
    assert min(p.bogie_distance for p in presets) <= 9.0 and max(p.bogie_distance for p in presets) >= 19.0
    assert min(p.wheelbase for p in presets) <= 2.0 and max(p.wheelbase for p in presets) >= 2.8
    assert min(p.fastener_spacing for p in presets) <= 0.55 and max(p.fastener_spacing for p in presets) >= 0.70
    assert min(p.wheel_radius for p in presets) <= 0.40 and max(p.wheel_radius for p in presets) >= 0.46
    d = default_parameters()
    assert POLYWHEEL_DEFAULT.unsprung_mass == d.vehicle.wheelset_mass / 2 + d.vehicle.axlebox_mass
    assert POLYWHEEL_DEFAULT.pad_stiffness == d.track.fastener_stiffness
    assert POLYWHEEL_DEFAULT.wheelbase == 2 * d.vehicle.half_wheelbase
    assert POLYWHEEL_DEFAULT.bogie_distance == 2 * d.vehicle.half_bogie_distance
    assert HIDDEN.unsprung_mass != POLYWHEEL_DEFAULT.unsprung_mass
    assert HIDDEN.hertz_stiffness != POLYWHEEL_DEFAULT.hertz_stiffness
    assert HIDDEN.pad_stiffness != d.track.fastener_stiffness
