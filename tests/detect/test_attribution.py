"""Attribution (:mod:`polywheel.detect.attribution`) on the simulator's whole car (truth: the scenario).

One run: a 0.05 mm order-20 polygon on 2L, every other wheel round. Its
cross-talk reaches the round 1L (the issue's "order 20, 0.014 mm" on 1L).
"""

from __future__ import annotations

import functools
import math

import pytest

from polywheel.detect import AnalysisConfig, analyze
from polywheel.detect.attribution import (
    FEATURES,
    AttributionModel,
    copy_of_partner,
    is_ambiguous,
    is_improbable,
    on_its_rail,
    probability,
    rail_witnesses,
)
from polywheel.dynamics import Scenario, simulate
from polywheel.params import Harmonic

CFG = AnalysisConfig(tf_picture=False)


@functools.lru_cache(maxsize=1)
def _car():
    sc = Scenario(speed_kmh=300.0, duration=1.5, polygons={"2L": (Harmonic(20, 0.05e-3, phase=0.3),)},
                  track_irregularity="chinese", noise_rms=0.5, seed=4)
    return simulate(sc)


def _orders(findings, channel):
    return {o.order: o for o in findings.channel(channel).orders}


def test_channel_selects_what_is_reported_not_the_evidence():
    rec = _car()
    whole = analyze(rec, config=CFG)
    chosen = analyze(rec, config=CFG, channels=["axlebox_1L"])
    assert [c.channel for c in chosen.channels] == ["axlebox_1L"]
    # the round 1L: its line at order 20 is 2L's, which the other axle boxes of the file show
    assert _orders(chosen, "axlebox_1L") == {} == _orders(whole, "axlebox_1L")
    assert any(e.order_estimate == pytest.approx(20, abs=0.1) for e in chosen.channel("axlebox_1L").excluded)
    assert any("analysed as evidence" in w for w in chosen.warnings)
    o = _orders(whole, "axlebox_2L")[20]
    assert (o.attribution, o.state) == ("wheel", "confirmed") and o.amplitude_mm == pytest.approx(0.05, rel=0.1)


@pytest.mark.parametrize("files", [["axlebox_1L"], ["axlebox_1L", "axlebox_1R"]], ids=["one box", "one wheelset"])
def test_line_of_an_unrecorded_neighbour_is_unresolved(files):
    # a file holding only 1L (or wheelset 1): 2L is not in it, so 2L's cross-talk cannot be told
    # from 1L's own polygon; it must not be stated as 1L's, and 2L must be named
    f = analyze(_car().select(files), config=CFG)
    for o in f.channel("axlebox_1L").orders:
        assert o.attribution == "unresolved", o
        assert o.possible_wheels[0] == "1L" and "2L" in o.possible_wheels
        assert "unrecorded_wheel" in o.unresolved_because
    assert 20 in _orders(f, "axlebox_1L")  # still shown (recall of a recorded wheel's polygon needs it)


def test_no_position_means_unresolved_said_once():
    rec = _car().select(["axlebox_2L"])
    from polywheel.io import Recording

    anon = Recording(channels={"sensor_a": rec.channels["axlebox_2L"]}, fs=rec.fs, speed=rec.speed,
                     wheel_radius=float(rec.wheel_radius["axlebox_2L"]))
    f = analyze(anon, config=CFG)
    (o,) = [o for o in f.channels[0].orders if o.order == 20]
    assert o.attribution == "unresolved" and o.possible_wheels == () and o.unresolved_because[0] == "no_position"
    assert sum("no wheel position" in w for w in f.warnings) == 1


def test_channels_without_a_position_are_evidence_for_the_one_asked_for_too():
    # issue 22, deliver 2: --channel selects what is reported, not the evidence; boxes without a
    # position were dropped from the evidence, so `--channel ch3` of such a file lost the
    # cross-channel rules (common_mode "1 channel analysed") and the candidates its line names
    import numpy as np

    from polywheel.detect.attribution import evidence_channels
    from polywheel.io import Recording

    rec = Recording(channels={n: np.zeros(8) for n in ("ch0", "ch1", "axlebox_1L", "mic")}, fs=8.0, speed=1.0)
    assert evidence_channels(rec, ["ch1"]) == ["ch1", "ch0", "axlebox_1L", "mic"]
    assert evidence_channels(rec, ["ch1"], reference="mic") == ["ch1", "ch0", "axlebox_1L"]
    car = _car()
    anon = Recording(channels={f"ch{i}": car.channels[n] for i, n in enumerate(car.channel_names)},
                     fs=car.fs, speed=car.speed, wheel_radius=0.46)
    whole, chosen = analyze(anon, config=CFG), analyze(anon, config=CFG, channels=["ch2"])
    assert chosen.channel("ch2").orders == whole.channel("ch2").orders
    # every line unresolved, and no channel name offered as a wheel (possible_wheels named "ch3", "ch2")
    stated = [o for c in whole.channels for o in c.orders]
    assert stated and all(o.attribution == "unresolved" and o.possible_wheels == () for o in stated)
    assert set(chosen.skipped_rules) == set(whole.skipped_rules) and "common_mode" not in chosen.skipped_rules


def test_probability_is_a_logistic_map():
    m = AttributionModel(intercept=0.0, weights=(0.0,) * len(FEATURES))
    x = [1.0] * (len(FEATURES) - 1)
    assert probability([*x, 0.0], m) == 0.5
    m = AttributionModel(intercept=1.0, weights=(0.0,) * len(FEATURES), unresolved_intercept=-1.0,
                         unresolved_scale=0.5)
    assert probability([*x, 0.0], m) == pytest.approx(1 / (1 + math.exp(-1.0)))
    # an unresolved line: its score 1 rescaled to -1 + 0.5 x 1
    assert probability([*x, 1.0], m) == pytest.approx(1 / (1 + math.exp(0.5)))
    with pytest.raises(ValueError, match="weights"):
        AttributionModel(weights=(1.0,))


def test_phase_lock_is_one_in_and_against_phase_and_minus_one_in_quadrature():
    from polywheel.detect.attribution import phase_lock

    big = 1e6  # a line far above its floor: its phase is known
    assert phase_lock(0.5 + 0j, 1.0 + 0j, big) == pytest.approx(1.0)  # bounce: in phase
    assert phase_lock(-0.5 + 0j, 2.0j, big) == pytest.approx(-1.0)  # a quarter turn apart
    assert phase_lock(-0.5j, 1.0j, big) == pytest.approx(1.0)  # roll: anti-phase
    assert phase_lock(0.5 * complex(math.cos(0.4), math.sin(0.4)), 1.0, big) == pytest.approx(math.cos(0.8))
    # an uncertain phase weighs less: 1 - 1/SNR^2; at SNR 1 not at all
    assert phase_lock(0.5 + 0j, 1.0 + 0j, 2.0) == pytest.approx(0.75)
    assert phase_lock(0.5 + 0j, 1.0 + 0j, 1.0) == 0.0
    assert phase_lock(0j, 1.0 + 0j, big) == 0.0


def _x(dominance: float = 0.0, rail_alike: float = 0.0, snr_margin: float = 3.0,
       size_margin: float = 2.0) -> tuple[float, ...]:
    x = dict.fromkeys(FEATURES, 0.0) | {"size_margin": size_margin, "snr_margin": snr_margin, "dominance": dominance,
                                        "rail_alike": rail_alike, "beside": 3.0, "persistence": 1.0}
    return tuple(x[k] for k in FEATURES)


def test_a_line_alike_on_every_box_of_its_rail_is_unresolved_even_where_strongest():
    model = AttributionModel()
    strongest = _x(dominance=0.01, rail_alike=1.0)  # the strongest box of the rail, the others alike
    assert probability(strongest, model) > model.resolve_at  # probable by its amplitudes alone ...
    assert is_ambiguous(strongest, model, rail_boxes=3)  # ... but the rail's pattern leaves its source open
    assert on_its_rail(strongest, model, rail_boxes=3)
    # two of the three others alike: a polygon and its copies, or two polygons; not the rail's pattern
    assert not is_ambiguous(_x(dominance=0.01, rail_alike=2 / 3), model, rail_boxes=3)
    # one other box of the rail recorded: too few for a rail's pattern (rail_common's MIN_AXLES boxes)
    assert not is_ambiguous(strongest, model, rail_boxes=1)
    assert not is_ambiguous(strongest, AttributionModel(rail_alike_at=1.5), rail_boxes=3)  # switched off
    with pytest.raises(ValueError, match="rail_alike_at"):
        AttributionModel(rail_alike_at=0.0)


def test_a_line_far_under_its_axle_partners_is_unresolved_whatever_its_probability():
    model = AttributionModel(copy_ratio_at=1 / 3)
    x = _x(dominance=math.log(0.25), snr_margin=6.0)  # a quarter of the partner's, clear of every threshold
    assert probability(x, model) > model.resolve_at  # probable by its own evidence ...
    assert is_ambiguous(x, model, partner=math.log(0.25))  # ... but a copy of the partner's polygon
    assert copy_of_partner(math.log(1 / 3), model)  # at the ratio: the rule holds
    assert not is_ambiguous(x, model, partner=math.log(0.5))  # half the partner's: two polygons
    assert not is_ambiguous(x, model, partner=None)  # no partner recorded (that case is "unrecorded")
    assert not is_ambiguous(x, AttributionModel(copy_ratio_at=0.0), partner=math.log(0.25))  # off
    for bad in (-0.1, 1.0):
        with pytest.raises(ValueError, match="copy_ratio_at"):
            AttributionModel(copy_ratio_at=bad)


#: Weights of an earlier fit: the rules below are tested on probabilities they give, not on the shipped
#: weights (refitted as the families grow).
_EARLIER_FIT = {"intercept": -3.040, "weights": (0.617, 0.741, 1.624, -0.206, 0.0, -0.028, -0.824, 0.462, -0.319, 0.0)}


def test_the_strongest_line_below_even_odds_is_unresolved_and_a_stronger_neighbour_keeps_resolve_at():
    model = AttributionModel(resolve_at=0.3, **_EARLIER_FIT)
    weak = _x(dominance=0.5, size_margin=0.5, snr_margin=0.2)  # no box shows it stronger, weak margins
    assert probability(weak, model) < 0.5  # more likely not this wheel's polygon than it is ...
    assert is_improbable(weak, model) and is_ambiguous(weak, model)  # ... so not stated "wheel"
    assert not is_ambiguous(weak, AttributionModel(resolve_at=0.3, wheel_at=0.0, **_EARLIER_FIT))  # the rule off
    # stronger on a neighbour: resolve_at decides, not wheel_at
    near = _x(dominance=-0.1, snr_margin=0.0)
    assert 0.3 < probability(near, model) < 0.5
    assert not is_ambiguous(near, model) and is_ambiguous(near, AttributionModel(resolve_at=0.55, **_EARLIER_FIT))
    # ... except at order 1, where a line a recorded box shows stronger is never this wheel's firmly
    assert is_ambiguous(near, model, order=1) and not is_ambiguous(near, model, order=2)
    assert not is_ambiguous(near, AttributionModel(resolve_at=0.3, strongest_up_to_order=0, **_EARLIER_FIT), order=1)
    strongest = _x(dominance=0.1, snr_margin=2.0)
    assert not is_ambiguous(strongest, model, order=1)  # the strongest box's order-1 line: its probability decides
    for bad in (-0.1, 1.1):
        with pytest.raises(ValueError, match="wheel_at"):
            AttributionModel(wheel_at=bad)
    with pytest.raises(ValueError, match="strongest_up_to_order"):
        AttributionModel(strongest_up_to_order=-1)


def _rail_evidence(rates: dict[str, float], amps: dict[str, float], n: int = 23):
    """Four R axle boxes of one wheel size holding order ``n`` at ``amps`` (floor 0.01 m/s^2), each
    analysed at its revolution rate ``rates`` (Hz)."""
    import numpy as np

    from polywheel.calibration.model import default_calibration
    from polywheel.detect.evidence import ChannelEvidence, RecordEvidence
    from polywheel.io.recording import WheelPosition

    chans = {f"axlebox_{w}": ChannelEvidence(
        lines={n: (complex(amps[w]), 0.01)}, mean_speed_kmh=3.6 * rates[w] * 2 * math.pi * 0.46, signal=lambda: None,
        samples=np.zeros(8), n_samples=20000, fs=1e4, rev_rate_hz=rates[w], refined_orders={n: float(n)}, cancelled_max_order=0,
        distance_scale=None) for w in rates}
    return RecordEvidence(channels=chans, positions={k: WheelPosition(int(k[-2]), "R") for k in chans},
                          radii=dict.fromkeys(chans, 0.46), axle_positions={}, calibration=default_calibration(),
                          wheelbase_m=2.5)


def test_the_rails_pattern_is_read_only_on_boxes_analysed_at_the_lines_speed():
    from polywheel.detect.findings import OrderFinding

    o = OrderFinding(order=23, frequency_hz=506.0, amplitude_mm=0.008, roughness_db=0.0, acceleration_ms2=7.0,
                     severity="low")
    amps = {"1R": 7.0, "2R": 4.3, "3R": 6.9, "4R": 0.014}  # car 44's R boxes: 4R shows nothing at order 23
    ev = _rail_evidence({"1R": 22.0, "2R": 22.0, "3R": 22.0, "4R": 22.0}, amps)
    # every box at one speed: 4R looked at the line's frequency and saw nothing; two of three alike
    assert rail_witnesses(o, "axlebox_1R", ev, CFG) == (pytest.approx(2 / 3), 3)
    # 4R analysed 2.8 % slower: its order 23 is 14 Hz below the line; it is no witness
    ev = _rail_evidence({"1R": 22.0, "2R": 22.0, "3R": 22.0, "4R": 22.0 * 0.972}, amps)
    assert rail_witnesses(o, "axlebox_1R", ev, CFG) == (1.0, 2)
    x = _x(dominance=0.0, rail_alike=2 / 3)  # the feature counts every box of the wheel size
    model = AttributionModel()
    assert not on_its_rail(x, model, rail_boxes=3)
    assert on_its_rail(x, model, rail_boxes=2, rail_alike=1.0) and is_ambiguous(x, model, rail_boxes=2, rail_alike=1.0)
    assert not on_its_rail(x, model, rail_boxes=1, rail_alike=1.0)  # one other box: not a rail's pattern


def _car_evidence(lines: dict[str, complex], n: int = 6, floor: float = 0.01):
    """Axle boxes ``lines`` (wheel label -> complex line at order ``n``) of one wheel size and speed."""
    import numpy as np

    from polywheel.calibration.model import default_calibration
    from polywheel.detect.evidence import ChannelEvidence, RecordEvidence
    from polywheel.io.recording import WheelPosition

    chans = {f"axlebox_{w}": ChannelEvidence(
        lines={n: (z, floor)}, mean_speed_kmh=80.0, signal=lambda: None, samples=np.zeros(8), n_samples=20000, fs=1e4,
        rev_rate_hz=7.7, refined_orders={n: float(n)}, cancelled_max_order=0, distance_scale=None)
        for w, z in lines.items()}
    return RecordEvidence(channels=chans, positions={k: WheelPosition(int(k[-2]), k[-1]) for k in chans},
                          radii=dict.fromkeys(chans, 0.46), axle_positions={}, calibration=default_calibration(),
                          wheelbase_m=2.5)


def test_a_partner_ratio_repeated_on_a_wheelset_of_the_other_bogie_is_a_copy():
    import cmath

    from polywheel.detect.attribution import on_shared_path, shared_partner_path
    from polywheel.detect.findings import OrderFinding

    o = OrderFinding(order=6, frequency_hz=46.0, amplitude_mm=0.02, roughness_db=0.0, acceleration_ms2=0.6,
                     severity="low")
    path = 0.6 * cmath.exp(-0.5j)  # the wheelset's path from one wheel to its partner's box
    lines = {"2L": 1.0 + 0j, "2R": path * 1.0, "3R": 0.8j, "3L": path * 0.8j * 1.05,  # two polygons, two copies
             "1L": 0.5 + 0j, "1R": 0.5 * path,  # wheelset 1 (this bogie) repeats the pattern: left out
             "4L": 0.1 * path, "4R": 0.1 + 0j}  # wheelset 4: under path_source_at
    model = AttributionModel()
    ev = _car_evidence(lines)
    d = shared_partner_path(o, "axlebox_2R", ev, CFG, model)
    assert d == pytest.approx(abs(path - path * 1.05) / abs(path))  # 3L / 3R, not wheelset 1 of its own bogie
    assert on_shared_path(d, model) and on_shared_path(shared_partner_path(o, "axlebox_3L", ev, CFG, model), model)
    assert shared_partner_path(o, "axlebox_2L", ev, CFG, model) is None  # the stronger of its wheelset
    # a line of 2R's own beside 2L's: its ratio to 2L's is the other wheelset's by chance only
    own = _car_evidence(lines | {"2R": 0.6 * cmath.exp(2.0j)})
    assert not on_shared_path(shared_partner_path(o, "axlebox_2R", own, CFG, model), model)
    # the other bogie's wheelset too weak to carry a source (under path_source_at of 2L's line): no witness
    weak = _car_evidence(lines | {"3R": 0.2j, "3L": path * 0.2j})
    assert shared_partner_path(o, "axlebox_2R", weak, CFG, model) is None
    # one bogie recorded: no other wheelset to compare with
    bogie = _car_evidence({w: z for w, z in lines.items() if w[0] in "12"})
    assert shared_partner_path(o, "axlebox_2R", bogie, CFG, model) is None
    x = _x(dominance=math.log(0.6), snr_margin=6.0)  # probable by its own evidence, over copy_ratio_at
    assert not is_ambiguous(x, model, partner=math.log(0.6)) and is_ambiguous(x, model, partner=math.log(0.6), path=d)
    assert not is_ambiguous(x, AttributionModel(path_match_at=0.0), partner=math.log(0.6), path=d)  # off
    with pytest.raises(ValueError, match="path_match_at"):
        AttributionModel(path_match_at=-0.1)
