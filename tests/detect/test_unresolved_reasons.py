"""Why an order is stated ``unresolved`` is kept with it and said in words (issue 22, deliver 1).

A line that may not be this wheel's polygon is weighed against its alternatives; the user is told
which wheels may carry it and also what else it may be: the axle partner's polygon, a neighbour's
travelling, a wheel not in the file, the track, a resonance, noise.
"""

from __future__ import annotations

import json

import pytest

from polywheel.detect.attribution import attribute
from polywheel.detect.findings import UNRESOLVED_REASONS, ChannelFindings, Findings, OrderFinding
from polywheel.detect.unresolved import unresolved_reasons
from polywheel.report.text import UNRESOLVED_WORDS, attribution_text, unresolved_text

from .test_attribution import CFG, _car_evidence


def _order(acceleration: float, **kw) -> OrderFinding:
    return OrderFinding(order=6, frequency_hz=46.0, amplitude_mm=0.05 * acceleration, roughness_db=0.0,
                        acceleration_ms2=acceleration, severity="low", **kw)


def _attributed(lines: dict[str, complex], stated: set[str]) -> dict[str, OrderFinding]:
    """Every box of ``lines`` recorded, an order-6 line stated on those of ``stated``."""
    results = [ChannelFindings(channel=f"axlebox_{w}", speed_kmh=80.0, wheel_radius_m=0.46, wheel_position=w,
                               orders=(_order(abs(z)),) if w in stated else ()) for w, z in lines.items()]
    out = attribute(results, _car_evidence(lines), CFG)
    return {c.channel.removeprefix("axlebox_"): o for c in out.channels for o in c.orders}


QUIET = {w: 0.02 + 0j for w in ("2L", "2R", "3L", "3R", "4L", "4R")}


def test_a_copy_on_the_axle_partner_says_so_and_the_source_says_nothing():
    got = _attributed({"1L": 1.0 + 0j, "1R": 0.2 + 0j, **QUIET}, {"1L", "1R"})
    assert (got["1L"].attribution, got["1L"].unresolved_because) == ("wheel", ())
    copy = got["1R"]
    assert copy.attribution == "unresolved" and copy.possible_wheels[:2] == ("1R", "1L")
    assert copy.unresolved_because[0] == "partner_copy"  # a fifth of 1L's: the wheelset's copy
    assert "axle partner" in attribution_text(copy)


def test_a_line_on_one_box_of_a_partial_file_names_the_unrecorded_wheel_as_the_reason():
    lines = {"1L": 1.0 + 0j, "1R": 0.3 + 0j}  # one wheelset in the file: wheelset 2 could be the source
    got = _attributed(lines, {"1L"})
    assert "unrecorded_wheel" in got["1L"].unresolved_because
    assert "not in the file" in unresolved_text(got["1L"])


def test_reasons_keep_their_order_and_the_terminal_shows_the_first():
    because = unresolved_reasons(improbable=True, stronger_elsewhere=True, rail=True, unrecorded_wheel=True)
    assert because == ("rail", "unrecorded_wheel", "stronger_elsewhere")
    o = _order(1.0, attribution="unresolved", possible_wheels=("3R", "1R", "2R"), unresolved_because=because)
    assert unresolved_text(o).startswith("alike on every axle box of the right rail")
    assert unresolved_text(o).count(";") == 2
    assert attribution_text(o).endswith("may be that rail's corrugation (+2 more)")
    assert set(UNRESOLVED_WORDS) == set(UNRESOLVED_REASONS)  # every code has its words


def test_reasons_survive_json_and_bad_ones_are_refused():
    o = _order(1.0, attribution="unresolved", possible_wheels=("1R", "1L"), unresolved_because=["partner_copy"])
    assert o.unresolved_because == ("partner_copy",)
    f = Findings(channels=(ChannelFindings(channel="axlebox_1R", speed_kmh=80.0, wheel_radius_m=0.46,
                                           wheel_position="1R", orders=(o,)),))
    back = Findings.from_dict(json.loads(json.dumps(f.to_dict())))
    assert back.channels[0].orders[0].unresolved_because == ("partner_copy",)
    old = f.to_dict()
    del old["channels"][0]["orders"][0]["unresolved_because"]  # findings written before the reasons
    assert Findings.from_dict(old).channels[0].orders[0].unresolved_because == ()
    with pytest.raises(ValueError, match="unresolved_because must be among"):
        _order(1.0, attribution="unresolved", unresolved_because=("because",))
    with pytest.raises(ValueError, match="attributed 'wheel'"):
        _order(1.0, unresolved_because=("weak",))
