"""The cross-talk separation's share of an amplitude's uncertainty in the store
(``findings.separation_uncertainty_db``, schema 13): migrated, written, read back, kept by a re-read."""

from __future__ import annotations

import math

from polywheel.calibration.model import default_calibration
from polywheel.calibration.reread import reread_stored
from polywheel.detect.findings import ChannelFindings, OrderFinding
from polywheel.fleet.store import SCHEMA_VERSION, open_store, store_url
from polywheel.fleet.worker import analyze_task

from .test_store_unresolved import old_store_with_a_finding
from .test_worker import _item

THRESHOLDS = (20.0, 30.0, 40.0)


def test_migration_13_keeps_old_findings_without_a_separation_share(tmp_path):
    url = old_store_with_a_finding(tmp_path, 12, "separation_uncertainty_db")
    with open_store(url) as st:
        assert st.schema_version() == SCHEMA_VERSION == 13
        (old,) = [o for ob in st.observations() for o in ob["orders"]]
        assert old["separation_uncertainty_db"] is None


def _separated_analysis(separation_db: float):
    """Order 8 separated from a same-order neighbour (its uncertainty holds the separation's share)
    and order 20 not, with their line accelerations, as :class:`ChannelFindings` writes them."""
    total = round(math.hypot(2.0, separation_db), 2)
    separated = OrderFinding(order=8, frequency_hz=230.0, amplitude_mm=0.03, roughness_db=26.5, acceleration_ms2=4.0,
                             severity="medium", amplitude_uncertainty_db=total, amplitude_range_mm=(0.02, 0.045),
                             possible_severities=("medium",), line_acceleration_ms2=4.0,
                             separation_uncertainty_db=separation_db)
    alone = OrderFinding(order=20, frequency_hz=576.6, amplitude_mm=0.02, roughness_db=23.0, acceleration_ms2=9.0,
                         severity="medium", amplitude_uncertainty_db=2.0, amplitude_range_mm=(0.016, 0.025),
                         possible_severities=("medium",), line_acceleration_ms2=9.0)
    channel = ChannelFindings(channel="axlebox_2L", speed_kmh=300.0, wheel_radius_m=0.46,
                              orders=(separated, alone), wheel_position="2L")

    def analyze_file(recording, settings):
        return {"channels": [channel.to_dict()]}

    return analyze_file


def test_written_read_back_and_kept_when_a_new_calibration_rereads_the_amplitudes(tmp_path):
    record = analyze_task(_item(tmp_path / "r.h5"), {}, "s" * 64, analyze_recording=_separated_analysis(3.0))
    assert record["status"] == "ok", record.get("error")
    record["recorded_at"] = "2026-01-01T08:00:00+00:00"
    record["train"] = "T1"
    with open_store(store_url(tmp_path / "fleet.db")) as st:
        run = st.start_run(settings={}, settings_hash="s" * 64, engine="local", workers=1, n_total=1, version="0")
        assert st.write_result(record, run_id=run)
        orders = {o["order"]: o for ob in st.observations() for o in ob["orders"]}
        rows = st.reread_findings(["T1"])
    assert orders[8]["separation_uncertainty_db"] == 3.0
    assert orders[20]["separation_uncertainty_db"] is None
    cal = default_calibration()
    updates, _, _ = reread_stored(rows, cal, lambda row: THRESHOLDS)
    new = {u["finding_id"]: u for u in updates}
    by_order = {r["order"]: new[r["finding_id"]] for r in rows}
    # the calibration's part is read anew, the separation's kept: in quadrature
    assert by_order[8]["amplitude_uncertainty_db"] == round(
        math.hypot(cal.uncertainty_db(8 * cal.wheel_radius_m / 0.46, 300.0), 3.0), 2)
    assert by_order[20]["amplitude_uncertainty_db"] == round(cal.uncertainty_db(20 * cal.wheel_radius_m / 0.46, 300.0), 2)
