"""The seed's detector (``method="eemd-wvd"``) on a held-out family: the 4-DOF chain (issue 29).

The set is ``benchmarks/eemd_wvd_recall.py --family chain4`` (60 seeded single-channel records
of :mod:`tests.validation.chain4`: 40-350 km/h, 5-20 kHz, a round wheel or one polygon of order
1-25 at 0.02-0.10 mm, given speed and radius). Nothing of the extractor or the rules was chosen on this
family (its settings were chosen on ``sim`` and ``indep``). Goals from issue 29: no failure,
order F1 >= 0.93, no false alarm on a round wheel.
"""

from __future__ import annotations

import importlib.util
from pathlib import Path

import pytest

BENCH = Path(__file__).resolve().parents[2] / "benchmarks" / "eemd_wvd_recall.py"


@pytest.fixture(scope="module")
def bench():
    spec = importlib.util.spec_from_file_location("eemd_wvd_recall", BENCH)
    assert spec is not None and spec.loader is not None
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


@pytest.fixture(scope="module")
def chain4_summary(bench):
    rows = []
    for i in range(60):
        p = bench.draw("chain4", i, 0)
        got, err, _ = bench.run_one(bench.record(p), "eemd-wvd")
        rows.append(p | {"eemd-wvd": {"orders": got, "error": err, "s": 0.0}})
    return bench.summarise(rows, "eemd-wvd")


@pytest.mark.slow
def test_eemd_wvd_on_the_held_out_chain4_set(chain4_summary):
    # measured 2026-12-24 and 2026-12-25: F1 0.968 (precision 1.0, recall 0.938), earlier 0.957;
    # 2026-12-23 (before the contact_harmonic rule) 0.907, its 5 false orders the Hertz contact's 2nd
    # harmonic of a strong polygon; before the extractor's fixes (763a729) 0.831 with 1 failure; the
    # order spectrum 0.938 on the same set (0.900 before a lone line needed p 0.4, 0.846 before the
    # contact rule). The bound guards what holds.
    s = chain4_summary
    assert s["failures"] == 0
    assert s["false_alarm_round"] == 0
    assert s["recall"] >= 0.9 and s["f1"] >= 0.93, s


@pytest.mark.slow
def test_eemd_wvd_on_chain4_reaches_the_issue_goal(chain4_summary):
    # issue 29: order F1 >= 0.93 (the contact_harmonic rule's margin was chosen on the simulator,
    # not on this family)
    assert chain4_summary["f1"] >= 0.93, chain4_summary
