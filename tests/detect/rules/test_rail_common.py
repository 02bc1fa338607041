"""``rail_common``: an order on every axle box of one rail, alike, and none of the other, is the rail's.

Hand-made findings whose answer follows from the rule's definition (see the
module docstring): the full one-rail pattern is excluded on that rail, and
every incomplete one (both rails, a wheel without it, unlike sizes, a
wheelset's other wheel not seen, two wheel sizes) is kept.
"""

from __future__ import annotations

import numpy as np

from polywheel.detect import AnalysisConfig
from polywheel.detect.evidence import ChannelEvidence, RecordEvidence
from polywheel.detect.findings import ChannelFindings, OrderFinding
from polywheel.detect.rules import rule
from polywheel.io.recording import WheelPosition

from .._synth import flat_calibration

CFG = AnalysisConfig(tf_picture=False)
R = 0.40
WHEELS = ("1L", "1R", "2L", "2R", "3L", "3R", "4L", "4R")


def _finding(order: int, mm: float) -> OrderFinding:
    return OrderFinding(order=order, frequency_hz=10.0 * order, amplitude_mm=mm, roughness_db=20.0,
                        acceleration_ms2=100 * mm, severity="low")


def _run(orders: dict[str, dict[int, float]], wheels=WHEELS, radii=None, measured=False):
    names = [f"axlebox_{w}" for w in wheels]
    results = [ChannelFindings(channel=n, speed_kmh=40.0, wheel_radius_m=R,
                               orders=tuple(_finding(k, mm) for k, mm in orders.get(n[-2:], {}).items()))
               for n in names]
    ev = {n: ChannelEvidence(lines={}, mean_speed_kmh=40.0, signal=None,  # type: ignore[arg-type]
                             samples=np.zeros(8), fs=10_000.0, rev_rate_hz=4.4, refined_orders={},
                             cancelled_max_order=0, distance_scale=1.0) for n in names}
    positions = {n: WheelPosition(axle=int(n[-2]), side=n[-1]) for n in names}
    radii = {n: (radii or {}).get(n[-2:], R) for n in names}
    record = RecordEvidence(channels=ev, positions=positions, radii=radii,
                            axle_positions={n: 1.0 * int(n[-2]) for n in names} if measured else {},
                            calibration=flat_calibration(), wheelbase_m=2.5)
    out = rule("rail_common").apply(results, record, config=CFG)
    kept = {c.channel[-2:]: sorted(o.order for o in c.orders) for c in out}
    dropped = {c.channel[-2:]: sorted(round(e.order_estimate or 0) for e in c.excluded if e.rule == "rail_common")
               for c in out}
    return kept, dropped


def test_one_rail_pattern_is_the_rails():
    kept, dropped = _run({"1L": {14: 0.008}, "2L": {14: 0.006}, "3L": {14: 0.009}, "4L": {14: 0.005},
                          "4R": {6: 0.05}})
    assert all(dropped[w] == [14] and kept[w] == [] for w in ("1L", "2L", "3L", "4L"))
    assert kept["4R"] == [6] and not any(dropped[w] for w in ("1R", "2R", "3R", "4R"))


def test_three_live_axle_boxes_are_enough():
    wheels = ("1L", "1R", "2L", "2R", "3L", "3R", "4R")  # 4L dead / not analysed
    kept, dropped = _run({"1L": {14: 0.008}, "2L": {14: 0.008}, "3L": {14: 0.008}}, wheels=wheels)
    assert dropped["1L"] == dropped["2L"] == dropped["3L"] == [14]


def test_both_rails_are_polygons():
    kept, dropped = _run({w: {14: 0.03} for w in WHEELS})
    assert all(kept[w] == [14] for w in WHEELS) and not any(dropped.values())


def test_incomplete_patterns_are_kept():
    three = {"1L": {14: 0.008}, "2L": {14: 0.008}, "3L": {14: 0.008}}  # 4L round
    unlike = {"1L": {14: 0.03}, "2L": {14: 0.005}, "3L": {14: 0.005}, "4L": {14: 0.005}}
    two_sizes = {w: {14: 0.008} for w in ("1L", "2L", "3L", "4L")}
    for orders, kw in ((three, {}), (unlike, {}), (two_sizes, {"radii": {"4L": 0.38}}),
                       (two_sizes, {"wheels": ("1L", "1R", "2L", "2R", "3L", "3R", "4L")})):
        kept, dropped = _run(orders, **kw)
        assert not any(dropped.values()), (orders, kw)


def test_measured_positions_do_not_keep_the_pattern():
    """A line track_fixed's phases did not place on the track is still the rail's when the pattern is whole:
    measured positions carry a bias their spread does not show (the independent intercity car: both
    wheelbases read 3 cm long, the inner axles 4 cm off, 0.9 rad at order 10, with a spread of 1 cm)."""
    two_sizes = {w: {14: 0.008} for w in ("1L", "2L", "3L", "4L")}
    kept, dropped = _run(two_sizes, measured=True)
    assert all(dropped[w] == [14] and kept[w] == [] for w in ("1L", "2L", "3L", "4L"))


def test_the_other_rails_cross_talk_goes_with_the_rails_line():
    # every R box at 0.012-0.013 mm, every L box at 0.0041-0.0044 mm (under 1/2.5 of the R rail's smallest)
    rails = {**{f"{a}R": {13: 0.012 + 0.0003 * a} for a in range(1, 5)},
             **{f"{a}L": {13: 0.0040 + 0.0001 * a} for a in range(1, 5)}}
    kept, dropped = _run(rails)
    assert all(dropped[w] == [13] and kept[w] == [] for w in WHEELS)
    # the L wheels carrying it at more than 1/2.5 of the R rail's smallest: polygons there, or both rails' line
    rails.update({f"{a}L": {13: 0.006} for a in range(1, 5)})
    kept, dropped = _run(rails)
    assert all(kept[w] == [13] for w in WHEELS) and not any(dropped.values())


def test_worn_wheels_of_a_rail_read_one_track_wavelength_at_one_whole_order():
    """Radii 0.398-0.404 m (1.5 % apart, beyond one wheel size's 0.5 %): a track wavelength at order 14
    of the mean reads at orders 13.9-14.1 on them, stated "order 14" on every box, so the pattern is the rail's
    (issue 22, worn wheels); at 0.38 m beside 0.40 m it would read at 13.5, another whole order (kept)."""
    worn = {"1L": 0.400, "2L": 0.404, "3L": 0.398, "4L": 0.402}
    kept, dropped = _run({w: {14: 0.008} for w in worn}, radii=worn)
    assert all(dropped[w] == [14] and kept[w] == [] for w in worn)
