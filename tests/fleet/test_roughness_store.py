"""The roughness spectrum in the store (schema 9): per recording and wheel, over time, in ``fleet status``.

The spectra are built from analytic order readings (a 0.05 mm order-20 sine reads
``20 log10(50 µm / sqrt 2) = 30.97 dB`` in the 16 cm band, 21.97 dB over the ISO 3095
limit of 9.0 dB there), so what the store gives back can be checked against them.
"""

from __future__ import annotations

from datetime import UTC, datetime, timedelta

import numpy as np
import pytest
import sqlalchemy as sa

from polywheel.detect.limit_curves import ISO3095_2013
from polywheel.detect.roughness import RoughnessLines, roughness_spectrum
from polywheel.fleet.history import fleet_status
from polywheel.fleet.store import SCHEMA_VERSION, migrate, open_store, store_url

from .old_rows import insert_old_recording

T0 = datetime(2026, 1, 1, 8, tzinfo=UTC)


def _spectrum(a20_mm: float) -> dict:
    n = np.arange(1, 101)
    a = np.where(n == 20, a20_mm, 1e-6)
    lines = RoughnessLines(orders=n, amplitude_mm=a, noise_mm=np.full(100, 1e-6), uncertainty_db=np.full(100, 2.0),
                           extrapolated=np.zeros(100, dtype=bool), radius_m=0.46, tolerance=0.04)
    return roughness_spectrum(lines, ISO3095_2013).to_dict()


def _record(digest: str, when: datetime, a20_mm: float | None) -> dict:
    channel = {"channel": "axlebox_2L", "wheel_position": "2L", "speed_kmh": 250.0, "status": "judged",
               "wheel_radius_m": 0.46, "excluded_lines": [], "worst_severity": "critical",
               "orders": [{"order": 20, "frequency_hz": 480.0, "amplitude_mm": a20_mm or 0.0, "roughness_db": 30.0,
                           "acceleration_ms2": 3.0, "severity": "critical"}]}
    if a20_mm is not None:
        channel["roughness_spectrum"] = _spectrum(a20_mm)
    return {"content_hash": digest, "settings_hash": "s", "source": f"{digest}.h5", "status": "ok",
            "recorded_at": when.isoformat(), "train": "T01", "car": "1", "channels": [channel]}


def test_spectra_over_time_and_the_status_column(store):
    run = store.start_run(settings={}, settings_hash="s", engine="local", workers=1, n_total=3, version="0")
    # written out of time order; the first has no spectrum (findings made before it existed)
    for digest, day, a in (("c", 2, 0.08), ("a", 0, None), ("b", 1, 0.05)):
        assert store.write_result(_record(digest, T0 + timedelta(days=day), a), run_id=run)
    got = store.roughness_spectra("T01", "1", "2L")
    assert [g["source"] for g in got] == ["b.h5", "c.h5"]  # oldest first, none without a spectrum
    levels = [g["spectrum"]["level_db"][g["spectrum"]["wavelength_m"].index(0.16)] for g in got]
    assert levels == pytest.approx([30.97, 35.05], abs=0.01)  # 20 log10(50 / sqrt 2), 20 log10(80 / sqrt 2)
    assert got[1]["recorded_at"] == T0 + timedelta(days=2)
    assert store.roughness_spectra("T01", "1", "1L") == [] and store.roughness_spectra("T01", "2", "2L") == []
    (entry,) = fleet_status(store)["ranking"]
    # the latest recording's worst band, dB over the limit (35.05 - 9.0)
    assert entry["roughness_worst_band"] == pytest.approx({"wavelength_m": 0.16, "exceedance_db": 26.05}, abs=0.01)


def test_migration_8_to_9_keeps_rows_without_a_spectrum(tmp_path):
    url = store_url(tmp_path / "v8.db")
    engine = sa.create_engine(url)
    try:
        assert migrate(engine, target=8) == 8
        with engine.begin() as conn:
            insert_old_recording(conn)
            conn.execute(sa.text(
                "INSERT INTO channel_results (id, recording_id, channel, wheel_position, speed_kmh, polygon_detected, "
                "status, n_excluded_lines) VALUES (1, 1, 'axlebox_2L', '2L', 250.0, false, 'judged', 0)"))
    finally:
        engine.dispose()
    with open_store(url) as st:
        assert st.schema_version() == SCHEMA_VERSION == 13
        (obs,) = st.observations()
        assert obs["roughness_worst_wavelength_m"] is None and obs["roughness_worst_exceedance_db"] is None
        assert st.roughness_spectra("T01", "1", "2L") == []
        assert st.write_result(_record("new", T0 + timedelta(days=5), 0.05), run_id=1)
        assert [g["source"] for g in st.roughness_spectra("T01", "1", "2L")] == ["new.h5"]


def test_fleet_status_table_has_the_worst_band_column(tmp_path):
    from typer.testing import CliRunner

    from polywheel.cli import app

    path = tmp_path / "s.db"
    with open_store(path) as st:
        run = st.start_run(settings={}, settings_hash="s", engine="local", workers=1, n_total=1, version="0")
        assert st.write_result(_record("a", T0, 0.05), run_id=run)
    res = CliRunner().invoke(app, ["fleet", "status", "--store", str(path)], env={"COLUMNS": "250"})
    assert res.exit_code == 0, res.output
    assert "worst band vs limit" in res.output and "16 cm +22.0 dB" in res.output
