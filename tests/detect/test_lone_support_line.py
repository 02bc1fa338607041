"""The support line without its second harmonic (issue 22): measured from the two rails, or said to be unmeasured.

Over a rigid slab with rail roughness the simulator's fastener passing line stands alone: its second
harmonic is below the roughness floor, so no line family is found and the default 0.65 m stood. The
sleepers (paired fasteners) carry both rails, so the two boxes of every axle see the line in phase and
alike; a polygon of the same order on every wheel has each wheel's own phase, and hum reaches every box
at once. The expected spacings are the ones the track was built with, the expected orders ``2 pi R / L``.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from polywheel.detect import AnalysisConfig, analyze
from polywheel.detect.geometry.common_lines import lone_support_line, spatial_spectra
from polywheel.dynamics import Scenario, simulate
from polywheel.params import ParameterSet, TrackParams, VehicleParams

FS = 5000.0
SPEED = 20.0  # m/s
PAIRS = [(0, 1), (2, 3), (4, 5), (6, 7)]  # (L, R) of axles 1-4
AXLE_X = (0.0, -2.5, -17.5, -20.0)  # m along the track


def _boxes(k0: float, phases: list[float], speed: float = SPEED, tone_hz: float | None = None) -> list[np.ndarray]:
    """Eight boxes (1L, 1R, 2L, ...) with noise and a line at ``k0`` cycles/m of the given phases (or a tone)."""
    rng = np.random.default_rng(5)
    t = np.arange(int(2.0 * FS)) / FS
    out = []
    for i, ph in enumerate(phases):
        x = rng.normal(0.0, 1.0, t.size)
        x += np.sin(2 * math.pi * tone_hz * t + 0.3) if tone_hz else np.sin(2 * math.pi * k0 * (speed * t + AXLE_X[i // 2]) + ph)
        out.append(x)
    return out


def _line(records: list[np.ndarray], speed: float = SPEED):
    v = np.full(records[0].size, speed)
    spectra = spatial_spectra(records, FS, v)
    assert spectra is not None
    return lone_support_line(records, PAIRS, FS, v, spectra)


def test_a_line_alike_on_both_rails_of_every_axle_is_the_support_line():
    line = _line(_boxes(1.0 / 0.6, [0.0] * 8))
    assert line is not None
    assert line.spacing_m == pytest.approx(0.6, rel=line.resolution + 1e-3)


def test_one_order_on_every_wheel_at_its_own_phase_is_no_support_line():
    phases = list(np.random.default_rng(3).uniform(0.0, 2 * math.pi, 8))
    assert _line(_boxes(1.0 / 0.6, phases)) is None


def test_mains_hum_at_a_plausible_spacing_is_no_support_line():
    # 50 Hz at 30 m/s: 0.6 m, in phase on every box; a line in phase on every box off the mains frequencies is
    # taken (a car whose axle spacings are whole numbers of bays sees its support line so)
    assert _line(_boxes(0.0, [0.0] * 8, speed=30.0, tone_hz=50.0), speed=30.0) is None
    assert _line(_boxes(0.0, [0.0] * 8, speed=30.0, tone_hz=47.0), speed=30.0) is not None


def _slab_car(spacing: float, speed_kmh: float, seed: int):
    return simulate(Scenario(
        speed_kmh=speed_kmh, duration=2.0, track_base="rigid-slab", track_irregularity="german-low",
        rail_roughness=True, noise_rms=0.8, seed=seed, params=ParameterSet(track=TrackParams(fastener_spacing=spacing)),
    ))


@pytest.mark.parametrize(("spacing", "speed_kmh", "seed"), [(0.575, 69.0, 1), (0.69, 65.0, 1)])
def test_the_slab_tracks_spacing_is_measured_without_its_harmonic(spacing, speed_kmh, seed):
    rec = _slab_car(spacing, speed_kmh, seed)
    f = analyze(rec, config=AnalysisConfig(tf_picture=False))
    entry = f.geometry["fastener_spacing_m"]
    assert entry["source"] == "measured" and entry["harmonic"] is False, entry
    assert entry["value"] == pytest.approx(spacing, rel=0.005)
    order = 2 * math.pi * 0.46 / spacing  # 5.03 and 4.19
    for c in f.channels:
        assert not c.orders, (c.channel, c.orders)  # a round car
        fastener = [e for e in c.excluded if e.rule == "fastener" and abs((e.order_estimate or 0) - order) < 0.05]
        assert fastener, (c.channel, [(e.rule, e.order_estimate) for e in c.excluded if (e.order_estimate or 0) < 6])


def test_one_wheelset_says_its_order_may_be_the_fastener_line():
    # two boxes of one axle cannot tell the lone support line (order 5.03) from a polygon of order 5 (2 pi R / 5 = 0.578 m)
    rec = _slab_car(0.575, 69.0, 1).select(["axlebox_2L", "axlebox_2R"])
    f = analyze(rec, config=AnalysisConfig(tf_picture=False))
    assert f.geometry["fastener_spacing_m"] == {"value": 0.65, "source": "default", "measured": None}
    said = [w for w in f.warnings if w.startswith("geometry: the fastener spacing was not given")]
    assert len(said) == 1 and "order 5 on axlebox_2L (0.578 m)" in said[0], f.warnings


def test_a_support_line_inside_the_defaults_window_is_named_where_it_lies():
    # 0.637 m on 0.41 m wheels: order 2 pi R / L = 4.04, where the default 0.65 m puts it at 3.96. The default
    # stands (within 5 % a spacing and a speed error look alike) but the fastener rule reads the line at 4.04:
    # fastener passing, not an order-4 line of the track or a wheel
    radius, spacing = 0.41, 0.637
    rec = simulate(Scenario(
        speed_kmh=65.0, duration=2.0, noise_rms=0.5, seed=2, track_irregularity="chinese",
        params=ParameterSet(vehicle=VehicleParams(wheel_radius=radius), track=TrackParams(fastener_spacing=spacing)),
    ))
    f = analyze(rec, config=AnalysisConfig(tf_picture=False))
    entry = f.geometry["fastener_spacing_m"]
    assert entry["source"] == "default" and entry["measured"] == pytest.approx(spacing, rel=0.005), entry
    order = 2 * math.pi * radius / spacing
    for c in f.channels:
        assert not c.orders, (c.channel, c.orders)
        near = [e for e in c.excluded if abs((e.order_estimate or 0) - order) < 0.03]
        assert near and near[0].rule == "fastener", (c.channel, [(e.rule, e.order_estimate) for e in near])
