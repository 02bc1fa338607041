"""Corrugation of one rail on a car whose axle delays are not measured, and polygons on both rails.

Whole cars from the independent generator (``independent_car``), speeds,
orders and seeds outside ``car_grid``'s. Truth is what the generator put in:
a round car on a corrugated rail must show no order (``rail_common`` takes
the line when ``track_fixed`` has no measured positions to judge by, or when
their phases do not place it on the track), and one
polygon order on all eight wheels (independent phases) must be found on
every wheel.
"""

from __future__ import annotations

import math

from polywheel.detect import AnalysisConfig, analyze

from .independent_car import INTERCITY, METRO, WHEELS, car_recording

CFG = AnalysisConfig(tf_picture=False)


def test_round_metro_on_a_corrugated_rail_without_measured_positions():
    lam = 2 * math.pi * METRO.wheel_radius / 19  # order 19 of these wheels
    rec, _ = car_recording(METRO, speed_kmh=50.0, duration_s=4.0, corrugation={"R": (lam, 0.01)}, seed=4242)
    f = analyze(rec, config=CFG)
    assert f.geometry["wheelbase_m"]["source"] != "measured"  # the case the fallback is for
    assert all(not c.orders for c in f.channels), {c.channel: [o.order for o in c.orders] for c in f.channels}
    for w in ("1R", "2R", "3R", "4R"):
        assert any(e.rule == "rail_common" and round(e.order_estimate or 0) == 19
                   for e in f.channel(f"axlebox_{w}").excluded), w


def test_round_intercity_on_a_corrugated_rail_with_biased_measured_positions():
    """Independent car 30 of ``benchmarks/attribution_families.py``: order 10 of the L rail at 176 km/h.
    The axle delays are measured (the inner axles 4 cm off, both wheelbases long by the same 3 cm, so
    their spread says 1 cm) and the phases miss the track's by 0.8-0.9 rad at the inner axles; the
    one-rail pattern is whole (every L box within 1.3x, the R boxes at a fifth, stated on none)."""
    lam = 2 * math.pi * INTERCITY.wheel_radius / 10
    rec, _ = car_recording(INTERCITY, speed_kmh=176.0, duration_s=2.0, corrugation={"L": (lam, 0.01)}, hum=False,
                           seed=67397768)
    f = analyze(rec, config=CFG)
    assert f.geometry["wheelbase_m"]["source"] == "measured"
    assert all(not c.orders for c in f.channels), {c.channel: [o.order for o in c.orders] for c in f.channels}
    for w in ("1L", "2L", "3L", "4L"):
        assert any(e.rule == "rail_common" and round(e.order_estimate or 0) == 10
                   for e in f.channel(f"axlebox_{w}").excluded), w


def test_one_order_on_every_wheel_of_both_rails_is_kept():
    rec, _ = car_recording(INTERCITY, speed_kmh=140.0, duration_s=4.0, polygons={w: {12: 0.03} for w in WHEELS},
                           seed=4343)
    f = analyze(rec, config=CFG)
    found = {c.channel.removeprefix("axlebox_"): [o.order for o in c.orders] for c in f.channels}
    assert found == {w: [12] for w in WHEELS}, found
