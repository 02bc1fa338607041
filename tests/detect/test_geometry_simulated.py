"""Issue 13's geometry checks on the simulator: other cars and tracks, axle 4 leading.

The ``wheelset`` model (each wheel on its own rail, the track irregularity and
corrugation reaching every axle at its along-track position from
``half_bogie_distance`` / ``half_wheelbase``), 8 wheels, 2 s. Corrugation at
order 8 along the whole record on both rails (a track line every wheel sees)
and one polygon. Axle 4 leading is the car running the other way round: the
simulator's car is symmetric, so relabelling its axles 1<->4, 2<->3 is that
car seen from the other end (no simulator change needed).
"""

from __future__ import annotations

import math

import pytest

from polywheel.detect import AnalysisConfig, analyze
from polywheel.dynamics import Scenario, simulate
from polywheel.excitation.track import Corrugation
from polywheel.io import Recording
from polywheel.params import Harmonic, ParameterSet, TrackParams, VehicleParams

WHEELS = tuple(f"{a}{s}" for a in "1234" for s in "LR")
_MIRROR = {"1": "4", "2": "3", "3": "2", "4": "1"}


def _car(bogies: float, wheelbase: float, spacing: float, polygon: str, seed: int, leading: int) -> Recording:
    params = ParameterSet(
        vehicle=VehicleParams(half_wheelbase=wheelbase / 2, half_bogie_distance=bogies / 2),
        track=TrackParams(fastener_spacing=spacing),
    )
    corr = Corrugation(wavelength=2 * math.pi * 0.46 / 8.0, amplitude=0.01e-3, start=-60.0, length=600.0)
    rec = simulate(Scenario(
        speed_kmh=300.0, duration=2.0, polygons={polygon: (Harmonic(20, 0.03e-3, phase=1.0),)}, wheels=WHEELS,
        model="wheelset", track_irregularity="chinese", corrugation=corr, noise_rms=0.5, seed=seed, params=params,
    ))
    if leading == 1:
        return rec
    mirrored = {f"axlebox_{_MIRROR[n[8]]}{n[9]}": x for n, x in rec.channels.items()}
    return Recording(channels=mirrored, fs=rec.fs, speed=rec.speed, wheel_radius=0.46, metadata=rec.metadata)


@pytest.mark.parametrize(
    ("bogies", "wheelbase", "spacing", "leading"),
    [(9.0, 2.0, 0.55, 1), (12.0, 2.8, 0.60, 4), (19.0, 2.0, 0.70, 4)],
)
def test_other_cars_and_tracks(bogies, wheelbase, spacing, leading):
    polygon = "2L"
    rec = _car(bogies, wheelbase, spacing, polygon, seed=int(bogies), leading=leading)
    wheel = f"{_MIRROR[polygon[0]]}{polygon[1]}" if leading == 4 else polygon
    f = analyze(rec, config=AnalysisConfig(tf_picture=False))
    # the polygon found on its wheel, nothing else anywhere (the order-8 corrugation is the track's)
    for c in f.channels:
        expected = [20] if c.channel == f"axlebox_{wheel}" else []
        assert [o.order for o in c.orders] == expected, (c.channel, c.orders)
        assert not any("wheel-radius" in w or "worn wheel" in w for w in c.warnings), c.warnings
        at_8 = [e.rule for e in c.excluded if abs((e.order_estimate or 0) - 8) < 0.2]
        assert at_8 and at_8[0] == "track_fixed", (c.channel, at_8)
    g = f.geometry
    # stated tolerances: wheelbase 3 cm, bogie centres 5 cm, fastener spacing 0.5 %
    assert g["wheelbase_m"]["value"] == pytest.approx(wheelbase, abs=0.03)
    assert g["bogie_distance_m"]["value"] == pytest.approx(bogies, abs=0.05)
    assert g["leading_axle"]["value"] == leading
    assert g["fastener_spacing_m"]["value"] == pytest.approx(spacing, rel=0.005)
    assert g["fastener_spacing_m"]["source"] == "measured"
