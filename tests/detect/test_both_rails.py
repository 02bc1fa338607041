"""A line alike on every axle box of both rails is stated ``unresolved`` (issue 22).

Corrugation of both rails, or the fastener passing line on an integer order, reaches every wheel of
the car with nearly one size; where the axle positions are not known (a vehicle whose wheelbase and
bogie centres the file does not give, a short record at low speed) ``track_fixed`` cannot exclude it
by its phases, and no box can say whose polygon it would be.
"""

from __future__ import annotations

import functools
import math

import numpy as np
import pytest

from polywheel.detect import AnalysisConfig, analyze
from polywheel.detect.attribution import on_both_rails
from polywheel.detect.findings import OrderFinding

CFG = AnalysisConfig(tf_picture=False)
WHEELS = [f"{a}{s}" for a in (1, 2, 3, 4) for s in "LR"]


def _evidence(amps: dict[str, float], n: int = 19, rates: dict[str, float] | None = None):
    """Axle boxes ``amps`` (wheel: |line| m/s^2, floor 0.01) of one wheel size holding order ``n``."""
    from polywheel.calibration.model import default_calibration
    from polywheel.detect.evidence import ChannelEvidence, RecordEvidence
    from polywheel.io.recording import WheelPosition

    rates = rates or dict.fromkeys(amps, 10.0)
    chans = {f"axlebox_{w}": ChannelEvidence(
        lines={n: (complex(a), 0.01)}, mean_speed_kmh=3.6 * rates[w] * 2 * math.pi * 0.46, signal=lambda: None,
        samples=np.zeros(8), n_samples=20000, fs=1e4, rev_rate_hz=rates[w], refined_orders={n: float(n)}, cancelled_max_order=0,
        distance_scale=None) for w, a in amps.items()}
    return RecordEvidence(channels=chans, positions={f"axlebox_{w}": WheelPosition(int(w[0]), w[1]) for w in amps},
                          radii=dict.fromkeys(chans, 0.46), axle_positions={}, calibration=default_calibration(),
                          wheelbase_m=2.5)


def _line(n: int = 19) -> OrderFinding:
    return OrderFinding(order=n, frequency_hz=190.0, amplitude_mm=0.008, roughness_db=0.0, acceleration_ms2=1.0,
                        severity="low")


def test_the_pattern_needs_every_box_of_both_rails_alike():
    alike = dict(zip(WHEELS, (1.0, 0.8, 1.3, 0.9, 0.7, 1.1, 1.6, 0.6), strict=True))
    named = on_both_rails(_line(), "axlebox_1L", _evidence(alike), CFG)
    assert named[0] == "1L" and sorted(named) == sorted(WHEELS)  # this wheel first, then strongest first
    assert named[1:3] == ["4L", "2L"]
    # one box at 2.5x: a polygon there (with copies elsewhere), not one line over the car
    assert on_both_rails(_line(), "axlebox_1L", _evidence({**alike, "3R": 2.5}), CFG) == []
    # one box without the line above detection
    assert on_both_rails(_line(), "axlebox_1L", _evidence({**alike, "4R": 0.02}), CFG) == []
    # one rail only (the rail's own rule, on_its_rail, judges that)
    assert on_both_rails(_line(), "axlebox_1L", _evidence({w: a for w, a in alike.items() if w[1] == "L"}), CFG) == []
    # two boxes on the other rail: not enough of it to say it is alike
    two_r = {w: a for w, a in alike.items() if w[1] == "L" or w in ("1R", "2R")}
    assert on_both_rails(_line(), "axlebox_1L", _evidence(two_r), CFG) == []
    # a box analysed 3 % slower looked at another frequency: no witness, so the R rail has three
    rates = {**dict.fromkeys(alike, 10.0), "4R": 9.7}
    named = on_both_rails(_line(), "axlebox_1L", _evidence({**alike, "4R": 0.0}, rates=rates), CFG)
    assert sorted(named) == sorted(w for w in WHEELS if w != "4R")


@functools.lru_cache(maxsize=1)
def _car_with_both_rails_corrugated():
    """The simulator at 60 km/h for 2 s on a car whose 2.1 m wheelbase and 11 m bogie centres the file
    does not give (defaults 2.5 m, 17.5 m), corrugation of both rails at order 19 of its 0.43 m wheels,
    and a 0.05 mm order-7 polygon on 3L."""
    import dataclasses

    from polywheel.dynamics import Scenario, simulate
    from polywheel.excitation.track import Corrugation
    from polywheel.params import Harmonic, ParameterSet, VehicleParams

    radius = 0.43
    v0 = VehicleParams()
    params = ParameterSet(vehicle=dataclasses.replace(v0, wheel_radius=radius, half_wheelbase=1.05,
                                                      half_bogie_distance=5.5))
    corr = Corrugation(wavelength=2 * math.pi * radius / 19, amplitude=0.01e-3, start=-100.0, length=1e4)
    sc = Scenario(speed_kmh=60.0, duration=2.0, track_irregularity="chinese", noise_rms=0.5, seed=8, params=params,
                  polygons={"3L": (Harmonic(7, 0.05e-3, phase=1.0),)}, corrugation=corr)
    return simulate(sc)


@pytest.mark.parametrize("rail_rule", ["on", "off"])
def test_both_rails_corrugation_on_an_unknown_vehicle_is_no_wheels_polygon(rail_rule, monkeypatch):
    import polywheel.detect.analysis as analysis
    from polywheel.detect.attribution import AttributionModel, attribute

    if rail_rule == "off":  # as the cross-family fit chooses it: the one-rail pattern rule switched off
        model = AttributionModel(rail_alike_at=1.5)
        monkeypatch.setattr(analysis, "attribute", lambda r, e, c: attribute(r, e, c, model))
    f = analyze(_car_with_both_rails_corrugated(), config=CFG)
    on_19 = [(c.channel, o) for c in f.channels for o in c.orders if o.order == 19]
    assert on_19, "the corrugation line is expected among the stated orders (the test would then prove nothing)"
    for channel, o in on_19:
        assert o.attribution == "unresolved", (channel, o)
        assert len(o.possible_wheels) == 8 and o.possible_wheels[0] == channel.removeprefix("axlebox_")
        assert o.confidence <= 1 / 8 + 1e-9
        assert o.unresolved_because[0] == "both_rails"  # the track, told to the user before any wheel's copy
    (seven,) = [o for o in f.channel("axlebox_3L").orders if o.order == 7]
    assert seven.attribution == "wheel" and seven.amplitude_mm == pytest.approx(0.05, rel=0.35)
