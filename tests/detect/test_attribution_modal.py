"""Issue 22's failure classes on the third generator family (tests/validation/modal_car.py).

The truth is what the generator put in: one polygonal wheel (or none, with
corrugation on one rail). The cases are drawn by
``benchmarks/attribution_families.py`` (modal cars 8, 28 and 35 of its seeded
draw; the shipped weights saw them among 159 cars).
"""

from __future__ import annotations

import functools
import math

import numpy as np
import pytest
from tests.validation.modal_car import modal_car_recording, random_car

from polywheel.detect import AnalysisConfig, analyze

CFG = AnalysisConfig(tf_picture=False)


@functools.lru_cache(maxsize=4)
def _car(seed: int, speed_kmh: float, polygons: tuple = (), corrugation: tuple = ()):
    car = random_car(np.random.default_rng(seed))
    corr = None
    if corrugation:
        rail, order = corrugation
        corr = {rail: (2 * math.pi * car.wheel_radius / order, 0.01)}
    poly = {w: {n: mm} for w, n, mm in polygons}
    rec, _ = modal_car_recording(car, speed_kmh=speed_kmh, duration_s=2.0, polygons=poly, corrugation=corr,
                                 hum=False, seed=seed)
    return rec


def _stated(findings):
    return {(c.channel.removeprefix("axlebox_"), int(o.order)): o for c in findings.channels for o in c.orders}


_TRAVEL = pytest.mark.parametrize(("seed", "speed", "wheel", "order", "mm", "copy"), [
    (407138659, 69.9, "4L", 8, 0.0667, "4R"),  # the axle partner shows it at 0.65x
    (1917793372, 215.5, "4L", 3, 0.0341, "4R"),  # at 0.72x
], ids=["order 8 at 70 km/h", "order 3 at 215 km/h"])


@_TRAVEL
def test_channel_selects_what_is_reported_not_the_evidence(seed, speed, wheel, order, mm, copy):
    rec = _car(seed, speed, ((wheel, order, mm),))
    whole = analyze(rec, config=CFG)
    alone = analyze(rec, config=CFG, channels=[f"axlebox_{copy}"])
    assert alone.channels == (whole.channel(f"axlebox_{copy}"),)
    o = _stated(whole)[(wheel, order)]
    assert (o.attribution, o.state) == ("wheel", "confirmed") and o.confidence >= 0.8


@pytest.mark.xfail(strict=True, reason="issue 22 class 1 open: the copy/source ratio is the path's transfer ratio "
                   "(0.56 at -27 deg; 0.63 at +87 deg): copies reach 0.5-1x near the wheelset and frame resonances, "
                   "where the path is not mass-like and its phase is not in or against phase; phase_locked lowers "
                   "the first's confidence a little, the second's not, and these records do not measure the path "
                   "(the boxes' broadband coherence is under the noise at 50-150 Hz); the axle partner's rule "
                   "(copy_ratio_at 0.4) takes copies under 0.4 of the partner's, and these are 0.65x and 0.72x; the "
                   "shared path (shared_partner_path) needs a wheelset of the other bogie with its own polygon, "
                   "and these cars have one")
@_TRAVEL
def test_a_travelling_low_order_polygon_is_not_stated_firmly_on_its_neighbour(seed, speed, wheel, order, mm, copy):
    o = _stated(analyze(_car(seed, speed, ((wheel, order, mm),)), config=CFG)).get((copy, order))
    assert o is None or o.attribution == "unresolved" and wheel in o.possible_wheels


def test_one_rails_corrugation_on_an_integer_order_is_stated_on_no_wheel():
    """Class 2: the R rail's order 13 on every R box (within 0.86-1.16x of each other) and on the L boxes
    at 0.24-0.32x of them, the wheelsets' cross-talk; the axle delays are measured, but the phases do not
    place the line on the track (track_fixed), so ``rail_common``'s pattern decides."""
    f = analyze(_car(653402022, 55.5, (), ("R", 13)), config=CFG)
    assert not _stated(f), _stated(f)
    for c in f.channels:
        assert any(e.rule == "rail_common" and round(e.order_estimate or 0) == 13 for e in c.excluded), c.channel
        reason = next(e.reason for e in c.excluded if e.rule == "rail_common")
        assert ("cross-talk of the R rail's line" in reason) == c.channel.endswith("L"), reason

def test_a_box_read_at_another_speed_is_no_witness_against_its_rails_corrugation():
    """Modal car 44 of the draw: corrugation of order 23 on rail R at 230 km/h (506 Hz), every wheel
    round. The generator's sleepers are 0.669 m apart; given the nominal 0.65 m (a user's word for the
    track), the fastener-line check "corrects" the speed on 4R alone by -2.8 %: 4R reads order 23 at
    492 Hz, sees nothing there, and the corrugation is on 3 of the 4 R boxes only. A box whose orders
    are not at the others' frequencies is no witness: the line is alike on every other R box, the
    rail's, and it is stated on no wheel as its polygon; a warning names the box read at another speed.
    With no spacing given, no round wheel's line corrects the speed, and nothing is stated."""
    assert not any(c.orders for c in analyze(_car(1055914521, 230.4, (), ("R", 23)), config=CFG).channels)
    f = analyze(_car(1055914521, 230.4, (), ("R", 23)), config=CFG.replace(fastener_spacing_m=0.65))
    box = f.channel("axlebox_4R")
    assert abs(box.speed_kmh - 230.4) > 0.02 * 230.4  # the cause: 4R alone analysed at another speed
    assert all(abs(c.speed_kmh - 230.4) < 0.1 for c in f.channels if c.channel != "axlebox_4R")
    stated = _stated(f)
    assert {("1R", 23), ("2R", 23), ("3R", 23)} <= set(stated)
    assert all(o.attribution == "unresolved" and o.state == "tentative" for o in stated.values()), stated
    assert set(stated[("1R", 23)].possible_wheels) >= {"1R", "2R", "3R"}
    # none is a wheel's polygon: left among k alike wheels, none claims more than 1/k (it claimed 0.74-0.88)
    assert all(o.confidence <= 1 / len(o.possible_wheels) + 5e-4 for o in stated.values()), stated
    assert any("axlebox_4R at 224" in w and "different speeds" in w for w in f.warnings), f.warnings


def test_a_copy_far_under_its_axle_partners_line_is_unresolved_and_names_the_partner():
    """Modal car 105 of the draw: order 3 on 4L (0.064 mm) and on 3R (0.042 mm) at 246 km/h; 4R is
    round. The wheelset carries 4L's line to 4R at the path's ratio, which the generator's own transfer
    (``car_transfer``, computed apart from the recording) puts under 1/3 at this frequency. The copy is
    probable as 4R's polygon by its own evidence (size, SNR), so the dominance alone leaves it "wheel";
    the axle partner's rule (``copy_ratio_at``) states it unresolved with 4L named."""
    from tests.validation.modal_car import WHEELS, car_transfer

    from polywheel.detect.attribution import DEFAULT_MODEL

    seed, speed = 1152394960, 246.4
    car = random_car(np.random.default_rng(seed))
    h = car_transfer(np.array([3 * speed / 3.6 / (2 * math.pi * car.wheel_radius)]), car)[0]
    t = abs(h[WHEELS.index("4R"), WHEELS.index("4L")] / h[WHEELS.index("4L"), WHEELS.index("4L")])
    assert 0.1 < t < DEFAULT_MODEL.copy_ratio_at
    stated = _stated(analyze(_car(seed, speed, (("4L", 3, 0.064), ("3R", 3, 0.0418))), config=CFG))
    source, copy = stated[("4L", 3)], stated[("4R", 3)]
    assert source.attribution == "wheel"  # (its size is the simulator calibration's, not this family's)
    assert copy.amplitude_mm < DEFAULT_MODEL.copy_ratio_at * source.amplitude_mm
    assert copy.attribution == "unresolved" and copy.state == "tentative", copy
    assert copy.possible_wheels[0] == "4R" and "4L" in copy.possible_wheels
    # the rule leaves it among the named wheels: no more than an even share (its probability was 0.79)
    assert copy.confidence <= 1 / len(copy.possible_wheels) + 5e-4


def test_a_box_file_states_a_neighbours_line_unresolved_and_names_it():
    rec = _car(407138659, 69.9, (("4L", 8, 0.0667),))
    f = analyze(rec.select(["axlebox_4R"]), config=CFG)
    o = _stated(f)[("4R", 8)]
    assert o.attribution == "unresolved" and o.possible_wheels[0] == "4R" and "4L" in o.possible_wheels
    # the file cannot tell: the wheels not in it could be the source (its state follows its probability)
    assert "unrecorded_wheel" in o.unresolved_because


def test_terminal_says_whose_line_it_may_be(tmp_path):
    """`polywheel analyze FILE --channel axlebox_4R` (whole-car file) and a file of 4R alone."""
    from typer.testing import CliRunner

    from polywheel.cli import app
    from polywheel.io import write_recording

    rec = _car(407138659, 69.9, (("4L", 8, 0.0667),))
    whole = write_recording(rec, tmp_path / "car.h5")
    res = CliRunner().invoke(app, ["analyze", str(whole), "--channel", "axlebox_4R"])
    assert res.exit_code == 0, res.output
    assert "analysed as evidence" in res.output
    box = write_recording(rec.select(["axlebox_4R"]), tmp_path / "box.h5")
    res = CliRunner().invoke(app, ["analyze", str(box)])
    assert res.exit_code == 0, res.output
    line = next(t for t in res.output.splitlines() if "order 8" in t)
    assert "unresolved: 4R" in line and "4L" in line and "a wheel not in the file may put it here" in line


def test_the_copy_on_the_axle_partner_keeps_the_paths_phase(monkeypatch):
    """The angle-domain lines keep their phase per wheel revolution: the copy/source ratio of a
    travelling line is the generator's own transfer ratio H(4R <- 4L) / H(4L <- 4L) at the line's
    frequency (``modal_car.car_transfer``, computed apart from the recording), and the
    ``phase_locked`` evidence is cos(2 arg) of that ratio."""
    from tests.validation.modal_car import WHEELS, car_transfer

    import polywheel.detect.analysis as analysis
    from polywheel.detect.attribution import FEATURES

    seen = {}
    real = analysis.attribute

    def spy(results, evidence, cfg):
        seen["evidence"] = evidence
        return real(results, evidence, cfg)

    monkeypatch.setattr(analysis, "attribute", spy)
    seed, speed = 407138659, 69.9
    f = analyze(_car(seed, speed, (("4L", 8, 0.0667),)), config=CFG)
    lines = seen["evidence"].channels
    q = lines["axlebox_4R"].lines[8][0] / lines["axlebox_4L"].lines[8][0]
    car = random_car(np.random.default_rng(seed))
    h = car_transfer(np.array([8 * speed / 3.6 / (2 * math.pi * car.wheel_radius)]), car)[0]
    t = h[WHEELS.index("4R"), WHEELS.index("4L")] / h[WHEELS.index("4L"), WHEELS.index("4L")]
    assert abs(q) == pytest.approx(abs(t), rel=0.15)
    assert abs(np.angle(q / t)) < math.radians(10)
    x = f.attribution_features[("axlebox_4R", 8)]
    assert x[FEATURES.index("phase_locked")] == pytest.approx(math.cos(2 * np.angle(t)), abs=0.2)
    assert f.attribution_features[("axlebox_4L", 8)][FEATURES.index("phase_locked")] == 0.0  # the strongest


def test_a_copy_on_a_wheelset_of_another_radius_sits_at_the_source_wheels_order():
    """A line's order scale against each wheel's own radius: 4L's order 8 reaches wheelset 3
    (3 % smaller wheels) at 8 x 0.97 = 7.76 of that wheel's revolutions, off its integer orders,
    and is not stated there (phases drift between wheelsets of different radii)."""
    car = random_car(np.random.default_rng(0))
    r = car.wheel_radius
    speed = 60.0 * 2 * math.pi * r / 8 * 3.6  # order 8 at 60 Hz, near this car's frame bending (72 Hz)
    rec, _ = modal_car_recording(car, speed_kmh=speed, duration_s=2.0, polygons={"4L": {8: 0.05}},
                                 radii={"3L": 0.97 * r, "3R": 0.97 * r}, hum=False, seed=3)
    f = analyze(rec, config=CFG)
    stated = _stated(f)
    assert ("4L", 8) in stated and ("3L", 8) not in stated and ("3R", 8) not in stated
    near = [e.order_estimate for e in f.channel("axlebox_3L").excluded
            if e.order_estimate is not None and abs(e.order_estimate - 7.76) < 0.05]
    assert near, "the copy is read at 8 x 0.97 on 3L"


def test_the_strongest_line_of_its_order_is_not_stated_wheel_below_even_odds():
    """Modal car 15 of the draw: order 5 on 2R (0.0205 mm) at 65 km/h, every other wheel round. 1R
    shows a weak line at order 3 (19 Hz, under 1.3x its detection level, no other box showing it above
    detection); no recorded box shows it stronger, so no neighbour's rule asks about it, and its own
    evidence gives it a probability under 1/2 of being 1R's polygon. Stated "wheel", it would
    contradict its own confidence: it is unresolved (tentative, 1R named), and 2R's polygon stays."""
    from polywheel.detect.attribution import DEFAULT_MODEL

    stated = _stated(analyze(_car(215006003, 65.4, (("2R", 5, 0.0205),)), config=CFG))
    assert (stated[("2R", 5)].attribution, stated[("2R", 5)].state) == ("wheel", "confirmed")
    weak = stated.get(("1R", 3))
    assert weak is None or weak.attribution == "unresolved" and weak.state == "tentative", weak
    if weak is not None:
        assert weak.confidence < DEFAULT_MODEL.wheel_at and weak.possible_wheels[0] == "1R"
    assert [k for k, o in stated.items() if o.attribution == "wheel"] == [("2R", 5)]


def test_a_partner_copy_repeated_in_the_other_bogie_is_unresolved_and_names_the_partner():
    """Modal car 110 of the draw: order 6 on 2L, 3R, 4L and 4R at 79 km/h (49 Hz); 2R and 3L are round.
    The generator's own transfer (``car_transfer``, apart from the recording) carries a polygon to the
    partner's box at one ratio on wheelsets 2 and 3 (the car is symmetric), 0.51 at -23 deg: the copies
    on 2R and 3L are 0.6x of their partners', over ``copy_ratio_at``, and each is probable by its own
    evidence. Their two ratios agree, which two polygons beside their partners' would only by chance:
    both are stated unresolved with the partner named first; the four polygons stay "wheel"."""
    from tests.validation.modal_car import WHEELS, car_transfer

    seed, speed = 431553028, 79.1
    car = random_car(np.random.default_rng(seed))
    h = car_transfer(np.array([6 * speed / 3.6 / (2 * math.pi * car.wheel_radius)]), car)[0]
    i = WHEELS.index
    t2, t3 = h[i("2R"), i("2L")] / h[i("2L"), i("2L")], h[i("3L"), i("3R")] / h[i("3R"), i("3R")]
    assert abs(t2 - t3) < 0.05 * abs(t2) and 0.4 < abs(t2) < 0.7  # one path, over a third
    poly = (("3R", 6, 0.0516), ("4L", 6, 0.0447), ("4R", 6, 0.0651), ("2L", 6, 0.0296))
    stated = _stated(analyze(_car(seed, speed, poly), config=CFG))
    for copy, source in (("3L", "3R"), ("2R", "2L")):
        o = stated[(copy, 6)]
        assert (o.attribution, o.state) == ("unresolved", "tentative"), o
        assert o.possible_wheels[:2] == (copy, source)
        assert o.confidence <= 1 / len(o.possible_wheels) + 5e-4  # an even share at most (was 0.60-0.85)
    assert all(stated[(w, 6)].attribution == "wheel" for w, _, _ in poly)
