"""Why a stored finding is "unresolved" (issue 22: attribution alike in JSON, terminal, HTML report,
store and web view): ``findings.unresolved_because`` (schema 12) on the fleet path.

An old store (schema 11) is migrated and its rows read back with no reasons (not known); an order
with reasons goes through the worker's record and the store and reads back with the same codes in
the same order; a record with a code the store cannot hold is refused before anything is written.
"""

from __future__ import annotations

import pytest
import sqlalchemy as sa

from polywheel.detect.findings import ChannelFindings, OrderFinding
from polywheel.fleet.store import SCHEMA_VERSION, migrate, open_store, store_url
from polywheel.fleet.worker import analyze_task

from .old_rows import insert_old_recording
from .test_worker import _item


def _write_v11_rows(engine) -> None:
    """One recording with one unresolved finding, as schema 11 stored it (no reasons column)."""
    with engine.begin() as conn:
        insert_old_recording(conn)
        conn.execute(sa.text(
            "INSERT INTO channel_results (id, recording_id, channel, wheel_position, speed_kmh, polygon_detected, "
            "worst_severity, status, n_excluded_lines) VALUES (1, 1, 'axlebox_2L', '2L', 300.0, true, 'medium', "
            "'judged', 0)"))
        conn.execute(sa.text(
            "INSERT INTO findings (id, recording_id, channel_result_id, harmonic_order, frequency_hz, "
            "amplitude_mm, roughness_db, acceleration_ms2, severity, confidence, attribution, possible_wheels, "
            "state) VALUES (1, 1, 1, 20, 576.6, 0.02, 23.0, 30.0, 'medium', 0.4, 'unresolved', '2L,1L', "
            "'tentative')"))


def old_store_with_a_finding(tmp_path, version: int, new_column: str) -> str:
    """The URL of a store at schema ``version`` (which lacks ``findings.new_column``) holding the
    schema-11 rows of :func:`_write_v11_rows`."""
    url = store_url(tmp_path / f"v{version}.db")
    engine = sa.create_engine(url)
    try:
        assert migrate(engine, target=version) == version
        assert new_column not in {c["name"] for c in sa.inspect(engine).get_columns("findings")}
        _write_v11_rows(engine)
    finally:
        engine.dispose()
    return url


def test_migration_12_keeps_old_findings_without_reasons(tmp_path):
    url = old_store_with_a_finding(tmp_path, 11, "unresolved_because")
    with open_store(url) as st:
        assert st.schema_version() == SCHEMA_VERSION == 13
        columns = {c["name"]: c for c in sa.inspect(st.engine).get_columns("findings")}
        assert columns["unresolved_because"]["nullable"]
        with st.engine.connect() as conn:
            assert conn.execute(sa.text("SELECT unresolved_because FROM findings")).scalar_one() is None
        (old,) = [o for ob in st.observations() for o in ob["orders"]]
        # the schema-11 attribution is kept; why it was unresolved is not known (no reasons, not "none")
        assert (old["attribution"], old["possible_wheels"], old["state"]) == ("unresolved", ("2L", "1L"),
                                                                               "tentative")
        assert old["unresolved_because"] == ()


def _reasoned_analysis(because: tuple[str, ...]):
    """An analysis that states order 20 unresolved for ``because`` and order 7 as the wheel's,
    as :class:`polywheel.detect.findings.ChannelFindings` writes them (its JSON layout)."""
    unresolved = OrderFinding(order=20, frequency_hz=576.6, amplitude_mm=0.08, roughness_db=35.0,
                              acceleration_ms2=30.0, severity="high", confidence=0.4, attribution="unresolved",
                              possible_wheels=("2L", "1L", "2R"), state="tentative", unresolved_because=because)
    own = OrderFinding(order=7, frequency_hz=201.8, amplitude_mm=0.03, roughness_db=26.5, acceleration_ms2=5.0,
                       severity="medium", confidence=0.9)
    channel = ChannelFindings(channel="axlebox_2L", speed_kmh=300.0, wheel_radius_m=0.46,
                              orders=(unresolved, own), wheel_position="2L")

    def analyze_file(recording, settings):
        return {"channels": [channel.to_dict()]}

    return analyze_file


def test_reasons_written_through_the_fleet_path_read_back_with_the_same_codes(tmp_path):
    because = ("rail", "partner_copy", "weak")  # in UNRESOLVED_REASONS' order, as the detector lists them
    record = analyze_task(_item(tmp_path / "r.h5"), {}, "s" * 64, analyze_recording=_reasoned_analysis(because))
    assert record["status"] == "ok", record.get("error")
    record["recorded_at"] = "2026-01-01T08:00:00+00:00"
    with open_store(store_url(tmp_path / "fleet.db")) as st:
        run = st.start_run(settings={}, settings_hash="s" * 64, engine="local", workers=1, n_total=1, version="0")
        assert st.write_result(record, run_id=run)
        orders = {o["order"]: o for ob in st.observations() for o in ob["orders"]}
        with st.engine.connect() as conn:
            stored = dict(conn.execute(sa.text("SELECT harmonic_order, unresolved_because FROM findings")).all())
    assert orders[20]["unresolved_because"] == because
    assert (orders[20]["attribution"], orders[20]["possible_wheels"]) == ("unresolved", ("2L", "1L", "2R"))
    assert orders[7]["unresolved_because"] == () and orders[7]["attribution"] == "wheel"
    assert stored == {20: "rail,partner_copy,weak", 7: None}


@pytest.mark.parametrize("because, message", [
    (["rail", "no_such_reason"], r"order 20: unresolved_because must be among .*'no_such_reason'"),
    ("rail", r"order 20: unresolved_because must be a list of codes, was 'rail'"),
])
def test_a_record_with_reasons_the_store_cannot_hold_is_refused(tmp_path, because, message):
    order = {"order": 20, "frequency_hz": 576.6, "amplitude_mm": 0.02, "roughness_db": 23.0,
             "acceleration_ms2": 30.0, "severity": "medium", "attribution": "unresolved",
             "possible_wheels": ["2L", "1L"], "unresolved_because": because}
    record = {"content_hash": "h", "settings_hash": "s", "source": "r.h5", "status": "ok",
              "channels": [{"channel": "axlebox_2L", "wheel_position": "2L", "speed_kmh": 300.0,
                            "orders": [order]}]}
    with open_store(store_url(tmp_path / "fleet.db")) as st:
        run = st.start_run(settings={}, settings_hash="s", engine="local", workers=1, n_total=1, version="0")
        with pytest.raises(ValueError, match=message):
            st.write_result(record, run_id=run)
        assert st.counts()["recordings"] == 0
