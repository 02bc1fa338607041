"""``track_fixed``'s phase test widened by the measured positions' error, and ``rail_common`` after it.

Hand-made evidence with known axle positions: a track line's phases are
``o p_true / R`` on each axle; positions measured ``dx`` off move the phase
the rule predicts by ``o dx / R`` (the module docstring). The lines are given
directly (the DFT of the angle record is replaced by the known complex
amplitudes), so the deviations follow from the positions alone.
"""

from __future__ import annotations

import numpy as np
import pytest

from polywheel.detect import AnalysisConfig, signal_reads
from polywheel.detect.evidence import ChannelEvidence, RecordEvidence
from polywheel.detect.findings import ChannelFindings, OrderFinding
from polywheel.detect.rules import rail_common, rule, track_fixed
from polywheel.io.recording import WheelPosition

from .._synth import flat_calibration

CFG = AnalysisConfig(tf_picture=False)
R = 0.44
ORDER = 17
WHEELS = ("1L", "1R", "2L", "2R", "3L", "3R", "4L", "4R")
#: Along-track axle positions (m) of a 2.8 m wheelbase, 15 m bogie-centre car, axle 1 leading.
TRUE_X = {1: 10.0, 2: 7.2, 3: -5.0, 4: -7.8}
#: Measured positions' errors (m) on the left rail: deviations from their mean up to 16.75 mm,
#: 17 * 0.01675 / 0.44 = 0.647 rad at order 17, beyond the fixed 0.6 rad.
ERRORS_L = {1: 0.0, 2: 0.012, 3: -0.015, 4: 0.010}


def _run(lines_l: dict[int, complex], uncertainty_m: float, rules: tuple[str, ...] = ("track_fixed",),
         errors_l: dict[int, float] = ERRORS_L):
    names = [f"axlebox_{w}" for w in WHEELS]
    lines = {n: lines_l.get(int(n[-2]), 0j) if n.endswith("L") else 0j for n in names}
    results = [
        ChannelFindings(channel=n, speed_kmh=250.0, wheel_radius_m=R, orders=(
            OrderFinding(order=ORDER, frequency_hz=ORDER * 25.0, amplitude_mm=1e3 * abs(lines[n]) / 100,
                         roughness_db=20.0, acceleration_ms2=abs(lines[n]), severity="low"),
        ) if n.endswith("L") else ())
        for n in names
    ]
    ev = {n: ChannelEvidence(lines={ORDER: (lines[n], 0.0)}, mean_speed_kmh=250.0,
                             signal=lambda n=n: n,  # type: ignore[arg-type,return-value]
                             samples=np.zeros(8), fs=10_000.0, rev_rate_hz=25.0, refined_orders={ORDER: float(ORDER)},
                             cancelled_max_order=0, distance_scale=1.0) for n in names}
    measured = {n: TRUE_X[int(n[-2])] + (errors_l[int(n[-2])] if n.endswith("L") else 0.0) for n in names}
    record = RecordEvidence(channels=ev, positions={n: WheelPosition(axle=int(n[-2]), side=n[-1]) for n in names},
                            radii=dict.fromkeys(names, R), axle_positions=measured,
                            calibration=flat_calibration(), wheelbase_m=2.8,
                            axle_position_uncertainty_m=uncertainty_m)
    for code in rules:
        results = rule(code).apply(results, record, config=CFG)
    # the measured-positions case only (its reason names the axle delays; the two-axle case is another test)
    return {c.channel[-2:]: sorted({e.rule for e in c.excluded if e.order_estimate is not None
                                    and round(e.order_estimate) == ORDER
                                    and (e.rule != "track_fixed" or "axle delays" in e.reason)}) for c in results}


@pytest.fixture(autouse=True)
def _known_lines(monkeypatch):
    """The line of channel ``n`` at any order is ``_LINES[n]`` (the angle record stands for its DFT)."""
    monkeypatch.setattr(signal_reads, "dft_complex_grid",
                        lambda sig, orders: np.full(len(orders), _LINES[sig], dtype=np.complex128))


_LINES: dict[str, complex] = {}


def _set_lines(lines_l: dict[int, complex]) -> dict[int, complex]:
    _LINES.clear()
    _LINES.update({f"axlebox_{w}": (lines_l.get(int(w[0]), 0j) if w.endswith("L") else 0j) for w in WHEELS})
    return lines_l


def _track_line() -> dict[int, complex]:
    """Corrugation of the left rail at order 17: the phase ``o x / R`` on each axle, sizes alike."""
    sizes = {1: 0.9, 2: 0.5, 3: 0.9, 4: 0.45}
    return _set_lines({a: sizes[a] * np.exp(1j * (0.4 + ORDER * x / R)) for a, x in TRUE_X.items()})


def _max_deviation(lines_l: dict[int, complex], positions: dict[int, float]) -> float:
    z = np.array([lines_l[a] * np.exp(-1j * ORDER * positions[a] / R) for a in sorted(lines_l)])
    return float(np.max(np.abs(np.angle(z * np.exp(-1j * np.angle(np.sum(z / np.abs(z))))))))


def test_track_line_within_the_widened_tolerance_is_the_tracks():
    lines = _track_line()
    measured = {a: x + ERRORS_L[a] for a, x in TRUE_X.items()}
    deviation = _max_deviation(lines, measured)
    assert 0.6 < deviation < np.hypot(0.6, ORDER * 0.02 / R)  # the fixed tolerance alone misses it
    kept_exact = _run(lines, 0.0)  # positions taken as exact: the 0.6 rad of before
    assert not any(kept_exact.values())
    widened = _run(lines, 0.02)  # 17 * 0.02 / 0.44 = 0.77 rad: still judged by the phases, tolerance 0.98 rad
    assert all(widened[w] == ["track_fixed"] for w in ("1L", "2L", "3L", "4L"))
    assert not any(widened[w] for w in ("1R", "2R", "3R", "4R"))


def test_polygons_with_their_own_phases_are_kept_on_a_well_measured_rail():
    rng = np.random.default_rng(20261216)
    phases = rng.uniform(0.0, 2 * np.pi, 4)
    lines = _set_lines({a: s * np.exp(1j * p) for a, s, p in zip(TRUE_X, (0.8, 0.4, 0.6, 0.5), phases, strict=True)})
    measured = {a: x + ERRORS_L[a] for a, x in TRUE_X.items()}
    # beyond hypot(0.6, MAX_POSITION_PHASE_RAD) = 1.17 rad: the phases are the wheels' own
    assert _max_deviation(lines, measured) > track_fixed.phase_tolerance(0.6, track_fixed.MAX_POSITION_PHASE_RAD)
    out = _run(lines, 0.01, rules=("track_fixed", "rail_common"))
    assert not any(out.values())  # neither the phases nor the one-rail pattern (the phases decide)


def test_a_track_line_on_biased_positions_falls_to_the_one_rail_pattern():
    """Both wheelbases read 2.5 cm long (the inner axles off, the outer not): the spread of the four
    lengths says nothing of it, and the phases miss the track's by 0.97 rad, past the test's 0.71 rad
    but within the 1.17 rad past which they would be the wheels' own; the one-rail pattern decides."""
    lines = _track_line()
    biased = {1: 0.0, 2: -0.025, 3: 0.025, 4: 0.0}
    deviation = _max_deviation(lines, {a: x + biased[a] for a, x in TRUE_X.items()})
    assert np.hypot(0.6, ORDER * 0.01 / R) < deviation < track_fixed.phase_tolerance(0.6, 1.0)
    assert not any(_run(lines, 0.01, errors_l=biased).values())  # not the track's by the phases
    out = _run(lines, 0.01, rules=("track_fixed", "rail_common"), errors_l=biased)
    assert all(out[w] == ["rail_common"] for w in ("1L", "2L", "3L", "4L"))
    assert not any(out[w] for w in ("1R", "2R", "3R", "4R"))

def test_positions_too_coarse_for_the_order_leave_the_line_to_rail_common():
    rng = np.random.default_rng(7)
    phases = rng.uniform(0.0, 2 * np.pi, 4)
    lines = _set_lines({a: s * np.exp(1j * p) for a, s, p in zip(TRUE_X, (0.8, 0.4, 0.6, 0.5), phases, strict=True)})
    # 17 * 0.03 / 0.44 = 1.16 rad > MAX_POSITION_PHASE_RAD: the phases say nothing at this order
    assert track_fixed.position_phase_error(ORDER, R, 1.0, 0.03) > track_fixed.MAX_POSITION_PHASE_RAD
    only_phases = _run(lines, 0.03)
    assert not any(only_phases.values())
    out = _run(lines, 0.03, rules=("track_fixed", rail_common.CODE))
    assert all(out[w] == ["rail_common"] for w in ("1L", "2L", "3L", "4L"))
    assert not any(out[w] for w in ("1R", "2R", "3R", "4R"))


def test_tolerance_adds_the_two_shares_in_quadrature():
    assert track_fixed.phase_tolerance(0.6, 0.8) == pytest.approx(1.0)
    assert track_fixed.position_phase_error(17, 0.44, 1.0, 0.017) == pytest.approx(17 * 0.017 / 0.44)
