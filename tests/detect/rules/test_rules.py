"""Each exclusion rule fires on a line a round wheel makes and not on a polygon (matched by code).

Per-line and per-channel rules are run directly on hand-made lines in the
context of a short synthetic record; cross-channel rules on hand-made
findings and evidence whose answer follows from the rule's definition.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pytest

from polywheel.detect import AnalysisConfig
from polywheel.detect.config import SECTIONS
from polywheel.detect.evidence import ChannelContext, ChannelEvidence, RecordEvidence
from polywheel.detect.findings import ChannelFindings, OrderFinding
from polywheel.detect.lines import LineCandidate, order_spectrum_lines
from polywheel.detect.rules import RULE_CODES, RULES, Rule, rule, threshold
from polywheel.io.recording import WheelPosition

from .._synth import flat_calibration, synth

CFG = AnalysisConfig(tf_picture=False)
CAL = flat_calibration()
R = 0.46
V = 300.0 / 3.6
F_REV = V / (2 * math.pi * R)


def _ctx(*, candidates=(), others=(), speed_kmh=300.0, fast_orders=(4.45, 8.9), observable_order=25):
    rec = synth(harmonics={}, speed_kmh=speed_kmh, duration=1.0, fastener=0.0, resonance=None)
    x = rec.channels["axlebox_1L"]
    v = np.asarray(rec.speed_series(), dtype=float)
    table = order_spectrum_lines(x, rec.fs, v, R, CFG)
    table.candidates, table.others = list(candidates), list(others)
    return ChannelContext(samples=x, fs=rec.fs, speed_mps=v, radius_m=R, table=table,
                          fast_orders=np.asarray(fast_orders), observable_order=observable_order,
                          observable_hz=0.4 * rec.fs, calibration=CAL)


def _line(order, nearest=None, amplitude=5.0, tolerance=0.1, **kw):
    return LineCandidate(order=order, amplitude=amplitude, floor=0.1,
                         nearest=round(order) if nearest is None else nearest, tolerance=tolerance, **kw)


def _check(code, line, ctx, cfg=CFG):
    return rule(code).apply(line, ctx, config=cfg)


def test_observable_band():
    ctx = _ctx(observable_order=20)
    assert _check("observable_band", _line(22.0), ctx) is not None
    assert _check("observable_band", _line(18.0), ctx) is None


def test_fastener():
    ctx = _ctx(others=[_line(4.45, nearest=4, amplitude=2.0)])  # the comb's fundamental on the channel
    assert "harmonic 2" in _check("fastener", _line(8.89, nearest=9), ctx)
    assert _check("fastener", _line(9.0, nearest=9), ctx) is None
    # no line of the comb but this one (a track that shows no fastener line): standing 14 dB and more over
    # the comb's harmonics beside it (the record's floor here), it is no fastener line
    assert _check("fastener", _line(8.89, nearest=9), _ctx()) is None


def test_sideband():
    line = _line(15.84, nearest=16, amplitude=5.0)
    strong = _ctx(candidates=[_line(20.0, amplitude=30.0), line], fast_orders=(4.16, 8.32))
    assert "order 15.84 = the line at order 20.00 (30 m/s²) - fastener passing 4.16" in _check("sideband", line, strong)
    weak = _ctx(candidates=[_line(20.0, amplitude=5.0), line], fast_orders=(4.16, 8.32))
    assert _check("sideband", line, weak) is None


def test_sideband_of_a_line_away_from_integers_names_the_strongest_real_parent():
    from polywheel.detect.rules import sideband

    # 14.5 is 11 + 3.5 and 18 - 3.5: of the two parents the stronger is named, at its measured order
    other = _line(14.5, nearest=14, amplitude=2.0)
    weak_11 = _line(11.02, nearest=11, amplitude=1.0)
    weak_11.reason = "fastener passing"
    strong_18 = _line(18.03, nearest=18, amplitude=9.0)
    ctx = _ctx(candidates=[weak_11, strong_18], fast_orders=(3.5, 7.0), others=[other])
    reason = sideband.check_other(other, ctx)
    assert reason is not None and "the line at order 18.03 (9 m/s²) - fastener passing 3.50" in reason
    ctx = _ctx(candidates=[weak_11], fast_orders=(3.5, 7.0), others=[other])
    assert "the line at order 11.02 (1 m/s², itself excluded: fastener passing) + fastener passing 3.50" in \
        sideband.check_other(other, ctx)


def _ramp_ctx(**synth_kw):
    rec = synth(speed_kmh=(285.0, 315.0), duration=2.0, **synth_kw)
    x = rec.channels["axlebox_1L"]
    x = x - x.mean()
    v = np.asarray(rec.speed_series(), dtype=float)
    table = order_spectrum_lines(x, rec.fs, v, R, CFG)
    return ChannelContext(samples=x, fs=rec.fs, speed_mps=v, radius_m=R, table=table, fast_orders=np.array([4.45]),
                          observable_order=25, observable_hz=4000.0, calibration=CAL)


def test_fixed_frequency_on_a_ramp_but_not_a_polygon():
    # a 577 Hz tone on a 285-315 km/h ramp crosses order 20 mid-record: sharp in time, smeared in order
    ctx = _ramp_ctx(harmonics={}, fixed_lines={577.0: 60.0})
    tone = _line(577.0 / float(np.mean(ctx.rev_rate_hz)), nearest=20, amplitude=5.0)
    assert _check("fixed_frequency", tone, ctx) is not None
    ctx = _ramp_ctx(harmonics={20: 0.02})
    polygon = next(c for c in ctx.table.candidates if c.nearest == 20)
    assert _check("fixed_frequency", polygon, ctx) is None


def test_resonance_is_a_warning_at_constant_speed_only():
    ctx = _ctx()
    cfg = CFG.replace(resonances_hz=(round(20 * F_REV, 1),))
    line = _line(20.0)
    assert rule("resonance").warning_only
    assert any("known resonance" in n for n in _check("resonance", line, ctx, cfg))
    assert _check("resonance", line, ctx, CFG.replace(resonances_hz=())) == []
    ramp = _ctx(speed_kmh=(250.0, 350.0))
    assert _check("resonance", line, ramp, cfg) == []


def test_corrugation_stretch():
    ctx = _ctx()
    assert _check("corrugation_stretch", _line(20.0, persistence=0.4), ctx) is not None
    assert _check("corrugation_stretch", _line(20.0, persistence=1.0), ctx) is None


def test_threshold():
    ctx = _ctx()
    assert _check("threshold", _line(20.0, amplitude_mm=0.001), ctx) is not None
    assert _check("threshold", _line(20.0, amplitude_mm=0.02), ctx) is None


def test_non_integer_names_fastener_and_sideband_by_their_codes():
    ctx = _ctx(candidates=[_line(20.0, amplitude=30.0)],
               others=[_line(12.5, tolerance=0.05), _line(8.9, tolerance=0.05), _line(15.55, tolerance=0.05)])
    codes = {e.order_estimate: e.rule for e in rule("non_integer").apply(ctx, config=CFG)}
    assert codes == {12.5: "non_integer", 8.9: "fastener", 15.55: "sideband"}
    assert rule("non_integer").apply(_ctx(candidates=[_line(20.0)]), config=CFG) == []


# -- cross-channel rules ----------------------------------------------------------
def _finding(order, acc=5.0, mm=0.02):
    return OrderFinding(order=order, frequency_hz=round(order * F_REV, 3), amplitude_mm=mm, roughness_db=26.0,
                        acceleration_ms2=acc, severity="medium", confidence=0.99, persistence=1.0)


def _channel(name, *orders):
    return ChannelFindings(channel=name, speed_kmh=300.0, wheel_radius_m=R, orders=tuple(orders))


def _evidence(lines, *, samples=None, calibration=CAL):
    names = list(lines)
    evs = {
        n: ChannelEvidence(lines=lines[n], mean_speed_kmh=300.0, signal=None,  # type: ignore[arg-type]
                           samples=np.zeros(8) if samples is None else samples[n], fs=10_000.0, rev_rate_hz=F_REV,
                           refined_orders={k: float(k) for k in lines[n]}, cancelled_max_order=0, distance_scale=1.0)
        for n in names
    }
    positions = {n: WheelPosition(axle=int(n[-2]), side=n[-1]) for n in names}
    return RecordEvidence(channels=evs, positions=positions, radii=dict.fromkeys(names, R), axle_positions={},
                          calibration=calibration, wheelbase_m=2.5)


def _codes(results):
    return {c.channel: [e.rule for e in c.excluded] for c in results}


def test_track_fixed_two_axles_of_a_rail():
    n = 3
    y_f = 2.0 + 1.0j
    track = {"axlebox_1L": {n: (y_f, 0.01)}, "axlebox_2L": {n: (y_f * np.exp(-1j * n * 2.5 / R), 0.01)}}
    results = [_channel("axlebox_1L", _finding(n)), _channel("axlebox_2L", _finding(n))]
    out = rule("track_fixed").apply(results, _evidence(track), config=CFG)
    assert _codes(out) == {"axlebox_1L": ["track_fixed"], "axlebox_2L": ["track_fixed"]}
    polygons = {"axlebox_1L": {n: (y_f, 0.01)}, "axlebox_2L": {n: (y_f * np.exp(2.0j), 0.01)}}
    out = rule("track_fixed").apply(results, _evidence(polygons), config=CFG)
    assert all(c.orders and not c.excluded for c in out)


def _tone_samples(names, phases):
    t = np.arange(4096) / 10_000.0
    return {n: 3.0 * np.cos(2 * math.pi * 20 * F_REV * t + p) for n, p in zip(names, phases, strict=True)}


def test_common_mode():
    names = ["axlebox_1L", "axlebox_1R", "axlebox_2L", "axlebox_2R"]
    results = [_channel(n, _finding(20)) for n in names]
    lines = {n: {20: (1.0 + 0j, 0.01)} for n in names}
    same = _evidence(lines, samples=_tone_samples(names, [0.3] * 4))
    assert all(codes == ["common_mode"] for codes in _codes(rule("common_mode").apply(results, same, config=CFG)).values())
    own = _evidence(lines, samples=_tone_samples(names, [0.3, 2.0, 4.0, 5.5]))
    assert all(not codes for codes in _codes(rule("common_mode").apply(results, own, config=CFG)).values())
    three = _evidence({n: lines[n] for n in names[:3]}, samples=_tone_samples(names[:3], [0.3] * 3))
    assert all(not codes for codes in _codes(rule("common_mode").apply(results[:3], three, config=CFG)).values())


def test_common_mode_amplitudes_read_until_they_spread():
    """The channels' time amplitudes of a line are read until two spread beyond the ratio (the line is then
    not common to all, whatever the others): a tone four times weaker on the second channel stops there,
    one alike on all is read on all (the dot product of each record with the phasor)."""
    from polywheel.detect.rules.common_mode import _amplitudes_alike

    names = ["axlebox_1L", "axlebox_1R", "axlebox_2L", "axlebox_2R"]
    lines = {n: {20: (1.0 + 0j, 0.01)} for n in names}
    t = np.arange(4096) / 10_000.0
    phasor = np.exp(-2j * math.pi * 20 * F_REV * t) * np.hanning(t.size + 1)[:-1]
    alike = _evidence(lines, samples=_tone_samples(names, [0.3, 2.0, 4.0, 5.5])).channels
    z = _amplitudes_alike(names, alike, phasor, 1.5)
    want = np.array([np.dot(alike[n].time_samples(), phasor) for n in names])
    assert z is not None and z.tobytes() == want.tobytes()
    samples = _tone_samples(names, [0.3] * 4)
    samples["axlebox_1R"] = samples["axlebox_1R"] / 4.0
    read = []
    spread = _evidence(lines, samples=samples).channels
    for n in names:
        ev = spread[n]
        spread[n] = type(ev)(**{**ev.__dict__, "samples": (lambda n=n: read.append(n) or samples[n])})
    assert _amplitudes_alike(names, spread, phasor, 1.5) is None
    assert read == names[:2]


def _crosstalk_calibration(ratio=0.2):
    table = {"re": np.full((40, 2), ratio).tolist(), "im": np.zeros((40, 2)).tolist()}
    ct = {src: {f"axlebox_{b}": table for b in boxes} for src, boxes in (("1L", ("1R", "2L", "2R")),
                                                                         ("2L", ("2R", "1L", "1R")))}
    cal = flat_calibration()
    cal.metadata["crosstalk"] = ct
    return cal


def test_crosstalk_separation():
    names = ["axlebox_1L", "axlebox_1R", "axlebox_2L", "axlebox_2R"]
    results = [_channel(n, _finding(20)) for n in names]
    one_source = {n: {20: (1.0 if n == "axlebox_1L" else 0.2, 1e-3)} for n in names}
    out = rule("crosstalk").apply(results, _evidence(one_source, calibration=_crosstalk_calibration()), config=CFG)
    assert _codes(out) == {"axlebox_1L": [], "axlebox_1R": ["crosstalk"], "axlebox_2L": ["crosstalk"],
                           "axlebox_2R": ["crosstalk"]}
    four_sources = {n: {20: (1.0 + 0j, 1e-3)} for n in names}
    out = rule("crosstalk").apply(results, _evidence(four_sources, calibration=_crosstalk_calibration()), config=CFG)
    assert all(c.orders and not c.excluded for c in out)


def test_crosstalk_separation_reads_a_line_off_its_whole_order_where_it_peaks():
    # the pattern of test_crosstalk_separation, its peak two bins above order 20 on every box (a worn
    # wheel given the nominal radius): at the whole order the boxes hold only leakage, which the
    # separation would read as no source at all
    names = ["axlebox_1L", "axlebox_1R", "axlebox_2L", "axlebox_2R"]
    results = [_channel(n, _finding(20)) for n in names]
    at = 20.1  # 20 revolutions: 0.05 of an order a bin

    def evidence(peak):
        evs = {n: ChannelEvidence(lines={20: (0.002 * np.exp(1j * k), 1e-3)}, mean_speed_kmh=300.0,
                                  signal=None, samples=np.zeros(8), n_samples=20_000, fs=10_000.0,  # type: ignore[arg-type]
                                  rev_rate_hz=10.0, refined_orders={20: peak}, cancelled_max_order=0,
                                  distance_scale=1.0,
                                  off_bin_lines={at: 1.0 + 0j if n == "axlebox_1L" else 0.2 + 0j})
               for k, n in enumerate(names)}
        return RecordEvidence(channels=evs, positions={n: WheelPosition(axle=int(n[-2]), side=n[-1]) for n in names},
                              radii=dict.fromkeys(names, R), axle_positions={},
                              calibration=_crosstalk_calibration(), wheelbase_m=2.5)

    worn = CFG.replace(radius_uncertainty=0.005)  # radii given to 0.5 %: 20.1 is where a polygon of order 20 can be
    out = rule("crosstalk").apply(results, evidence(at), config=worn)
    assert _codes(out) == {"axlebox_1L": [], "axlebox_1R": ["crosstalk"], "axlebox_2L": ["crosstalk"],
                           "axlebox_2R": ["crosstalk"]}
    # radii exact (radius_uncertainty 0): 20.1 is no place for a polygon of order 20; the line is judged at
    # 20 (here: leakage only), and so is one peaking within half a bin of the order
    for peak, cfg in ((at, CFG.replace(radius_uncertainty=0.0)), (20.02, worn)):
        assert all(c.excluded for c in rule("crosstalk").apply(results, evidence(peak), config=cfg))
    # a second worn wheel, 2L, with a polygon of its own peaking four bins lower: each is separated at
    # its own frequency (read at 1L's peak, 2L's line would be 1L's copy there)
    ev = evidence(at)
    ev.channels["axlebox_2L"].refined_orders[20] = 19.9
    for n, e in ev.channels.items():
        e.off_bin_lines[19.9] = 0.8 + 0j if n == "axlebox_2L" else 0.16 + 0j
    results[2] = _channel("axlebox_2L", _finding(20, acc=4.0))
    out = rule("crosstalk").apply(results, ev, config=worn)
    assert _codes(out) == {"axlebox_1L": [], "axlebox_1R": ["crosstalk"], "axlebox_2L": [],
                           "axlebox_2R": ["crosstalk"]}


def test_crosstalk_residue():
    results = [_channel("axlebox_1L", _finding(20, acc=5.0)), _channel("axlebox_1R", _finding(20, acc=0.1))]
    ev = _evidence({"axlebox_1L": {}, "axlebox_1R": {}})
    assert _codes(rule("crosstalk_residue").apply(results, ev, config=CFG)) == {"axlebox_1L": [],
                                                                        "axlebox_1R": ["crosstalk_residue"]}
    results[1] = _channel("axlebox_1R", _finding(20, acc=2.0))
    assert _codes(rule("crosstalk_residue").apply(results, ev, config=CFG)) == {"axlebox_1L": [], "axlebox_1R": []}



def test_crosstalk_residue_on_wheels_of_two_sizes_compares_the_measured_frequencies():
    # 1R and 2R (one rail of a bogie) 0.36 % apart in radius, read at one speed: 2R's order-30 polygon
    # reaches 1R's box at 2R's frequency, which 1R reads at order 30 R_1R / R_2R = 29.89; a polygon of
    # 1R's own sits at 30.00, three bins and many sigmas away in a 2 s record, when the radii given are
    # exact (radius_uncertainty 0; the default 0.006 puts 30.00 within its sigma of 29.89)
    exact = CFG.replace(radius_uncertainty=0.0)
    r2 = R * 1.0036
    f_rev = {"axlebox_1R": F_REV, "axlebox_2R": F_REV * R / r2}

    def evidence(refined_1r):
        evs = {n: ChannelEvidence(lines={30: (complex(a), 0.01)}, mean_speed_kmh=300.0, signal=None,  # type: ignore[arg-type]
                                  samples=np.zeros(8), n_samples=20_000, fs=10_000.0, rev_rate_hz=f_rev[n],
                                  refined_orders={30: o}, cancelled_max_order=0, distance_scale=1.0)
               for n, a, o in (("axlebox_1R", 1.0, refined_1r), ("axlebox_2R", 5.0, 30.0))}
        return RecordEvidence(channels=evs, positions={n: WheelPosition(axle=int(n[-2]), side="R") for n in evs},
                              radii={"axlebox_1R": R, "axlebox_2R": r2}, axle_positions={}, calibration=CAL,
                              wheelbase_m=2.5)

    def line(name, acc):
        return OrderFinding(order=30, frequency_hz=round(30 * f_rev[name], 3), amplitude_mm=0.02, roughness_db=26.0,
                            acceleration_ms2=acc, severity="medium")

    results = [_channel("axlebox_1R", line("axlebox_1R", 1.0)), _channel("axlebox_2R", line("axlebox_2R", 5.0))]
    copy = rule("crosstalk_residue").apply(results, evidence(30.0 * R / r2), config=exact)
    assert _codes(copy) == {"axlebox_1R": ["crosstalk_residue"], "axlebox_2R": []}
    own = rule("crosstalk_residue").apply(results, evidence(30.0), config=exact)
    assert _codes(own) == {"axlebox_1R": [], "axlebox_2R": []}


# -- the registry -------------------------------------------------------------------
def test_registry_order_and_unique_codes():
    assert RULE_CODES == (
        "observable_band", "sideband", "fastener", "track_period", "fixed_frequency", "mains_hum", "contact_harmonic",
        "resonance",
        "corrugation_stretch",
        "threshold", "track_wavelength", "non_integer", "track_fixed", "common_mode", "crosstalk", "crosstalk_residue",
        "rail_common", "contact_tone",
    )
    assert len(set(RULE_CODES)) == len(RULE_CODES)
    scopes = [r.scope for r in RULES]
    assert scopes == sorted(scopes, key=["line", "sized_line", "channel", "record"].index)
    with pytest.raises(KeyError, match="no exclusion rule 'nope'"):
        rule("nope")


def test_every_code_is_documented():
    doc = (Path(__file__).resolve().parents[3] / "docs" / "architecture.md").read_text(encoding="utf-8")
    for code in RULE_CODES:
        assert f"`{code}`" in doc, code


def test_every_rule_gets_only_its_declared_section():
    for r in RULES:
        section, needs = r.arguments(CFG)
        if r.section is None:
            assert section == ()
        else:
            assert r.section in SECTIONS, r.code
            assert section == (CFG.section_config(r.section),)
            assert r.code in r.section or r.section in ("rules.track_fixed", "rules.crosstalk"), r.code
        assert set(needs) == set(r.needs) and all(hasattr(CFG, n) for n in r.needs)
        # a rule never reads a stage through the section it did not declare
        assert not any(n in SECTIONS.get(r.section or "", {}).values() for n in r.needs), r.code


def test_the_registry_passes_the_section_and_the_needs():
    seen = []

    def fake(line, ctx, settings, *, detection_snr):
        seen.append((line, ctx, settings, detection_snr))
        return "fake reason"

    fake_rule = Rule("fake", "line", fake, "test", order=999, settings=threshold.Settings, needs=("detection_snr",))
    cfg = AnalysisConfig.from_dict({"rules": {"threshold": {"min_amplitude_mm": 0.01}}, "detection_snr": 6.0})
    assert fake_rule.apply("L", "C", config=cfg) == "fake reason"
    assert seen == [("L", "C", threshold.Settings(min_amplitude_mm=0.01), 6.0)]

    @dataclass(frozen=True)
    class NoTable:
        x: float = 1.0

    with pytest.raises(TypeError, match="was not declared with setting"):
        Rule("bad", "line", fake, "test", order=998, settings=NoTable)


def test_a_rule_follows_its_section():
    line = _line(20.0)
    line.amplitude_mm = 0.005
    ctx = _ctx()
    assert _check("threshold", line, ctx) is None  # 0.005 mm >= default 0.003 mm
    strict = AnalysisConfig.from_dict({"rules": {"threshold": {"min_amplitude_mm": 0.01}}, "tf_picture": False})
    assert "0.0050 mm < 0.01 mm" in _check("threshold", line, ctx, strict)
