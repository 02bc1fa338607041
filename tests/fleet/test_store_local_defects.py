"""Schema 9: the wheel flats of each channel (``local_defects``), written with the analysis and read back."""

from __future__ import annotations

import sqlalchemy as sa

from polywheel.detect.local_defects import LocalDefectFinding
from polywheel.fleet.store import SCHEMA_VERSION, migrate, open_store, store_url

FLAT = LocalDefectFinding("flat", 57.0, (49.0, 67.0), None, (0.33, 1.22), 191.0, 291.0, 294.0, "condemn",
                          ("length > 30 mm", "impact > 200 kN"), "TB/T 1335 (China)", 0.95, "ambiguous", ("2R",),
                          (1, 2, 3))


def _record(content_hash: str) -> dict:
    return {
        "content_hash": content_hash, "settings_hash": "s" * 64, "source": f"/data/{content_hash}.h5",
        "status": "ok", "error": None, "recorded_at": "2026-01-02T08:00:00+00:00", "train": "T01", "car": "1",
        "wheel": None,
        "channels": [{"channel": "axlebox_2L", "wheel_position": "2L", "speed_kmh": 100.0, "orders": [],
                      "local_defects": [FLAT.to_dict()]},
                     {"channel": "axlebox_2R", "wheel_position": "2R", "speed_kmh": 100.0, "orders": []}],
    }


def test_flat_stored_and_read_back_and_a_schema_8_store_migrated(tmp_path):
    url = store_url(tmp_path / "s.db")
    engine = sa.create_engine(url)
    try:
        assert migrate(engine, target=8) == 8
        assert not sa.inspect(engine).has_table("local_defects")
    finally:
        engine.dispose()
    with open_store(url) as st:
        assert st.schema_version() == SCHEMA_VERSION == 13
        run = st.start_run(settings={}, settings_hash="s" * 64, engine="local", workers=1, n_total=1, version="0")
        assert st.write_result(_record("sha256:aa"), run_id=run)
        rows = st.local_defects()
        assert len(rows) == 1
        row = rows[0]
        assert (row["wheel_position"], row["kind"], row["length_mm"], row["length_lo_mm"], row["length_hi_mm"]) == (
            "2L", "flat", 57.0, 49.0, 67.0)
        assert (row["severity"], row["exceeded"], row["possible_wheels"]) == (
            "condemn", "length > 30 mm; impact > 200 kN", "2R")
        assert row["impact_force_kn"] == 294.0 and row["angle_deg"] == 191.0
        # the flat goes with its recording
        with st.engine.begin() as conn:
            conn.execute(sa.text("PRAGMA foreign_keys=ON"))
            conn.execute(sa.text("DELETE FROM recordings"))
        assert st.local_defects() == []


def test_flat_alarms_on_first_sight_and_its_growth_is_shown(tmp_path):
    from dataclasses import replace

    from polywheel.fleet.flats import flat_status

    with open_store(store_url(tmp_path / "s.db")) as st:
        run = st.start_run(settings={}, settings_hash="s" * 64, engine="local", workers=1, n_total=3, version="0")
        clean = _record("sha256:a0")
        clean["channels"][0]["local_defects"] = []
        assert st.write_result(clean, run_id=run)
        assert flat_status(st) == []
        first = _record("sha256:a1")
        first["recorded_at"] = "2026-01-03T08:00:00+00:00"
        st.write_result(first, run_id=run)
        (entry,) = flat_status(st)
        assert entry["wheel"] == "T01/1/2L" and entry["new"] and entry["growth_mm"] is None
        later = _record("sha256:a2")
        later["recorded_at"] = "2026-01-05T08:00:00+00:00"
        later["channels"][0]["local_defects"] = [replace(FLAT, length_mm=63.0).to_dict()]
        st.write_result(later, run_id=run)
        (entry,) = flat_status(st)
        assert not entry["new"] and entry["growth_mm"] == 6.0 and entry["length_mm"] == 63.0
        assert [mm for _, mm in entry["lengths"]] == [57.0, 63.0]
