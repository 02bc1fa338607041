"""``polywheel fleet calibrate``: measured wheels joined with the store, the fit, the re-read amplitudes.

The fleet is simulated by ``fleet simulate-fleet`` (the seed's vehicle); its ``truth.json`` gives
every wheel's true polygon amplitude per day, so the measurement file is the truth. The store is
analysed with a calibration that reads every amplitude 6 dB too high (its sensitivity halved: a
"wrong vehicle"), so that a calibration fitted to the measurements must bring the stored amplitudes
back to the truth, without the recordings (they are moved away before calibrating).
"""

from __future__ import annotations

import json
import math
import shutil
import statistics
from datetime import datetime, timedelta
from pathlib import Path

import numpy as np
import pytest
import sqlalchemy as sa
from tests.conftest import run_polywheel as _run
from tests.fleet.conftest import STORE_KINDS
from tests.fleet.old_rows import insert_old_recording

#: Days and seed of the simulated fleet (one train, one car, 8 wheels: 4 car runs).
DAYS, SEED = 4, 3
#: The wrong calibration reads amplitudes this many dB too high.
WRONG_DB = 20 * math.log10(2.0)


@pytest.fixture(scope="module")
def analysed(tmp_path_factory):
    """The simulated fleet, its truth, a wrong calibration and a store analysed with it (SQLite)."""
    from polywheel.calibration.model import Calibration, default_calibration

    root = tmp_path_factory.mktemp("fleetcal")
    sim = root / "sim"
    res = _run("fleet", "simulate-fleet", "--out", sim, "--trains", "1", "--days", DAYS, "--seed", SEED, "--duration", "1")
    assert res.returncode == 0, res.stderr
    doc = default_calibration().to_dict()
    doc["sensitivity_ms2_per_mm"] = (np.asarray(doc["sensitivity_ms2_per_mm"]) * 0.5).tolist()
    doc.pop("large_amplitude", None)
    doc["contact_loss_ms2"] = None
    doc["metadata"] = {**doc["metadata"], "provenance": {"kind": "simulated", "vehicle": "another vehicle"}}
    wrong = Calibration.from_dict(doc).save(root / "wrong.json")
    store = root / "fleet.db"
    res = _run("fleet", "analyze", sim / "catalog.csv", "--store", store, "--calibration", wrong, "--workers", "2")
    assert res.returncode == 0, res.stderr
    truth = json.loads((sim / "truth.json").read_text())
    measured = root / "measured.csv"
    lines = ["train,car,wheel,date,order,amplitude_mm"]
    start = datetime.fromisoformat(truth["start"])
    for day in range(DAYS):
        for w in truth["wheels"]:
            amp = w["amplitude0_mm"] + w["rate_mm_per_day"] * day
            lines.append(f"{w['train']},{w['car']},{w['position']},{(start + timedelta(days=day)).date()},"
                         f"{w['order']},{amp:.6f}")
    measured.write_text("\n".join(lines) + "\n")
    return {"root": root, "sim": sim, "store": store, "truth": truth, "measured": measured, "wrong": wrong}


@pytest.fixture
def store_copy(analysed, tmp_path):
    """A copy of the analysed store (each test changes its own)."""
    target = tmp_path / "fleet.db"
    shutil.copy(analysed["store"], target)
    return target


@pytest.fixture
def raw_files_away(analysed):
    """The recordings moved away while the test runs (fleet calibrate must not need them)."""
    raw = analysed["sim"] / "T01"
    away = analysed["root"] / "T01.away"
    raw.rename(away)
    try:
        yield
    finally:
        away.rename(raw)


def _errors_db(store_path: Path, truth: dict) -> list[float]:
    """Stored amplitude / true amplitude (dB) of every wheel's true order in every recording."""
    from polywheel.fleet import open_store

    wheels = {w["wheel"]: w for w in truth["wheels"]}
    start = datetime.fromisoformat(truth["start"])
    out = []
    with open_store(store_path, create=False) as st:
        for obs in st.observations():
            w = wheels[f"{obs['train']}/{obs['car']}/{obs['wheel_position']}"]
            day = round((obs["recorded_at"] - start).total_seconds() / 86400)
            true = w["amplitude0_mm"] + w["rate_mm_per_day"] * day
            out += [20 * math.log10(o["amplitude_mm"] / true) for o in obs["orders"] if o["order"] == w["order"]]
    return out


def test_calibrate_rereads_the_stored_amplitudes_closer_to_the_truth_without_the_recordings(
    analysed, store_copy, raw_files_away, tmp_path
):
    from polywheel.fleet import open_store

    before = _errors_db(store_copy, analysed["truth"])
    assert len(before) == 8 * DAYS  # every wheel's order found in every run
    # the wrong calibration: 6 dB high (the detector's own error on its own simulator is small)
    assert abs(statistics.median(before) - WRONG_DB) < 1.0
    # one recording as if stored before schema 7 (no line acceleration): it cannot be re-read
    with open_store(store_copy, create=False) as st:
        old_id = min(r.id for r in st.recordings())
        with st.engine.begin() as conn:
            conn.execute(sa.text("UPDATE findings SET line_acceleration_ms2 = NULL WHERE recording_id = :i"),
                         {"i": old_id})
            old_amps = sorted(a for (a,) in conn.execute(
                sa.text("SELECT amplitude_mm FROM findings WHERE recording_id = :i"), {"i": old_id}))
    measured = tmp_path / "measured.csv"
    measured.write_text(analysed["measured"].read_text() + "T09,1,1L,2026-01-02,20,0.02\n")

    res = _run("fleet", "calibrate", "--store", store_copy, "--measured", measured, "--workers", "2")

    assert res.returncode == 0, res.stderr
    assert "train 'T09' has no judged recording in the store" in res.stderr  # the unmatched row named
    assert "stored before schema 7" in res.stderr  # the old recording's measured orders left out
    assert "stored calibration #1 for vehicle T01" in res.stdout
    # the wrong calibration put some wheels a class too high: the summary counts them
    summary = next(line for line in res.stdout.splitlines() if line.startswith("re-read "))
    assert f"re-read {8 * (DAYS - 1)} stored amplitude(s) of {DAYS - 1} recording(s)" in summary
    assert "changed class" in summary and "->" in summary
    assert "not re-read: 8 amplitude(s) of 1 recording(s) stored before schema 7" in res.stdout
    after = _errors_db(store_copy, analysed["truth"])
    reread = [e for e in after if abs(e - WRONG_DB) > 2.0]  # the old recording's keep their error
    assert len(reread) == 8 * (DAYS - 1)
    # within 1 dB of the truth (6 dB before): the fit's pairs are the truth at the stored lines
    assert statistics.median(abs(e) for e in reread) < 1.0
    with open_store(store_copy, create=False) as st:
        (cal,) = st.calibrations()
        assert cal["vehicle"] == "T01" and cal["trains"] == ["T01"] and cal["kind"] == "measured"
        assert cal["n_pairs"] == 8 * (DAYS - 1) and cal["reread"]["n_not_reread"] == 8
        kinds = {r.id: r for r in st.recordings()}
        obs = st.observations()
        assert {o["calibration_id"] for o in obs if o["recording_id"] != old_id} == {cal["id"]}
        assert {o["calibration_kind"] for o in obs if o["recording_id"] != old_id} == {"measured"}
        assert {o["calibration_kind"] for o in obs if o["recording_id"] == old_id} == {"simulated"}
        assert sorted(f["amplitude_mm"] for o in obs if o["recording_id"] == old_id for f in o["orders"]) == old_amps
        assert len(kinds) == DAYS
    status = json.loads(_run("fleet", "status", "--store", store_copy, "--json").stdout)
    assert {e["calibration_kind"] for e in status["ranking"]} <= {"measured", "simulated"}
    assert "measured" in {e["calibration_kind"] for e in status["ranking"]}
    assert all(e["amplitude_uncertainty_db"] < 1.0 for e in status["ranking"] if e["calibration_kind"] == "measured")


def test_fleet_analyze_uses_the_store_calibration_of_the_train(analysed, store_copy):
    from polywheel.fleet import open_store

    res = _run("fleet", "calibrate", "--store", store_copy, "--measured", analysed["measured"])
    assert res.returncode == 0, res.stderr
    # a new analysis (other settings: no --calibration) reads with the store's calibration of T01
    res = _run("fleet", "analyze", analysed["sim"] / "catalog.csv", "--store", store_copy, "--workers", "2")
    assert res.returncode == 0, res.stderr
    assert "calibration from the store for train(s) T01 (T01, #1, measured" in res.stderr
    with open_store(store_copy, create=False) as st:
        runs = st.runs()
        new = [r for r in st.recordings() if r.run_id == runs[-1]["id"]]
        assert len(new) == DAYS
        obs = [o for o in st.observations(settings_hash=new[0].settings_hash)]
        assert {o["calibration_id"] for o in obs} == {1}
        assert {o["calibration_kind"] for o in obs} == {"measured"}
    from polywheel.fleet.history import fleet_histories

    with open_store(store_copy, create=False) as st:
        hist = fleet_histories(st, settings_hash=new[0].settings_hash)
    wheels = {w["wheel"]: w for w in analysed["truth"]["wheels"]}
    start = datetime.fromisoformat(analysed["truth"]["start"])
    errs = []
    for wid, h in hist.items():
        tr = h.trends[wheels[wid]["order"]]
        for t, a in zip(tr.times, tr.amplitude_mm, strict=True):
            day = round((t - start).total_seconds() / 86400)
            errs.append(abs(20 * math.log10(a / (wheels[wid]["amplitude0_mm"] + wheels[wid]["rate_mm_per_day"] * day))))
        assert set(tr.calibration_kinds()) == {"measured"}
    assert statistics.median(errs) < 1.0


@pytest.mark.parametrize(
    ("rows", "message"),
    [
        (["T09,1,1L,2026-01-02,20,0.02"] * 1, "train 'T09' has no judged recording in the store"),
        (["T01,7,1L,2026-01-02,20,0.02"], "train 'T01' has no car '7' in the store"),
        (["T01,1,9X,2026-01-02,20,0.02"], "unknown wheel '9X'"),
        (["T01,1,1L,2026-03-01,14,0.02"], "no recording within +-14 days (nearest 2026-01-04"),
        (["T01,1,1L,2026-01-02,14,0.02", "T01,1,1R,2026-01-02,24,0.02"], "too few measurements: 2 usable"),
        (["T01,1,1L,2026-01-02,14,-0.02"], "amplitude_mm must be > 0"),
    ],
    ids=["unknown-train", "unknown-car", "unknown-wheel", "outside-window", "too-few", "negative"],
)
def test_bad_measurements_are_exit_2_with_a_clear_message(analysed, store_copy, tmp_path, rows, message):
    measured = tmp_path / "m.csv"
    measured.write_text("train,car,wheel,date,order,amplitude_mm\n" + "\n".join(rows) + "\n")
    res = _run("fleet", "calibrate", "--store", store_copy, "--measured", measured)
    assert res.returncode == 2, res.stdout + res.stderr
    assert message in res.stderr
    assert "Traceback" not in res.stderr
    from polywheel.fleet import open_store

    with open_store(store_copy, create=False) as st:
        assert st.calibrations() == []  # nothing half-written


def test_a_recording_column_is_refused_with_the_way_to_go(analysed, store_copy, tmp_path):
    measured = tmp_path / "m.csv"
    measured.write_text("recording,train,car,wheel,date,order,amplitude_mm\nx.h5,T01,1,1L,2026-01-02,14,0.02\n")
    res = _run("fleet", "calibrate", "--store", store_copy, "--measured", measured)
    assert res.returncode == 2
    assert "polywheel calibrate --measured" in res.stderr


def test_the_window_is_a_choice(analysed, store_copy, tmp_path):
    """A measurement 20 days after the last recording joins with --window-days 30 (not with 14)."""
    from polywheel.fleet import open_store
    from polywheel.fleet.calibration import join_measurements, read_fleet_measurements

    measured = tmp_path / "m.csv"
    measured.write_text("train,car,wheel,date,order,amplitude_mm\nT01,1,2L,2026-01-24,23,0.03\n")
    rows, _ = read_fleet_measurements(measured)
    with open_store(store_copy, create=False) as st:
        narrow = join_measurements(st, rows, window_days=14)
        wide = join_measurements(st, rows, window_days=30)
    assert narrow.pairs == [] and "no recording within +-14 days" in narrow.unmatched[0]
    (pair,) = wide.pairs
    assert pair.wheel == "2L" and pair.order == 23 and pair.amplitude_mm == 0.03
    assert "2026-01-04" in pair.recording  # the nearest recording: the last day


@pytest.mark.parametrize("kind", STORE_KINDS)
def test_migration_6_to_7_keeps_old_rows_which_cannot_be_reread(kind, tmp_path, store_factory):
    from polywheel.calibration.model import default_calibration
    from polywheel.fleet.calibration import reread_amplitudes
    from polywheel.fleet.store import migrate, store_url

    if kind == "sqlite":
        url = store_url(tmp_path / "fleet.db")
    else:
        from tests.fleet.conftest import POSTGRES_URL

        store_factory("postgres").drop_all()
        url = store_url(POSTGRES_URL)
    engine = sa.create_engine(url)
    try:
        assert migrate(engine, target=6) == 6
        with engine.begin() as conn:
            insert_old_recording(conn, calibration_kind="shipped-default")
            conn.execute(sa.text(
                "INSERT INTO channel_results (id, recording_id, channel, wheel_position, speed_kmh, polygon_detected, "
                "worst_severity, status, n_excluded_lines) VALUES (1, 1, 'axlebox_1L', '1L', 300.0, true, 'medium', "
                "'judged', 0)"))
            conn.execute(sa.text(
                "INSERT INTO findings (id, recording_id, channel_result_id, harmonic_order, frequency_hz, "
                "amplitude_mm, roughness_db, acceleration_ms2, severity, confidence) VALUES (1, 1, 1, 20, 576.6, "
                "0.02, 23.0, 30.0, 'medium', 1.0)"))
    finally:
        engine.dispose()
    st = store_factory(kind, fresh=False)
    assert st.schema_version() >= 7
    (obs,) = st.observations()
    assert obs["wheel_radius_m"] is None and obs["calibration_id"] is None
    (old,) = obs["orders"]
    assert old["line_acceleration_ms2"] is None and old["amplitude_mm"] == 0.02
    cal_id = st.add_calibration(vehicle="T01", trains=["T01"], calibration=default_calibration().to_dict(),
                                calibration_hash="sha256:x", kind="measured", uncertainty_db=0.5,
                                cv_error_db=0.5, source="m.csv", n_pairs=12, fit=None)
    result = reread_amplitudes(st, ["T01"], default_calibration(), calibration_id=cal_id, calibration_hash="sha256:x")
    assert (result.n_findings, result.n_not_reread, result.n_recordings_not_reread) == (0, 1, 1)
    assert any("stored before schema 7" in line for line in result.lines())
    (obs,) = st.observations()
    assert obs["orders"][0]["amplitude_mm"] == 0.02 and obs["calibration_kind"] == "shipped-default"
    assert st.calibrations_by_train()["T01"]["reread"]["n_not_reread"] == 1
    if kind == "postgres":
        st.drop_all()


def test_reread_with_the_analysis_calibration_changes_nothing(analysed, store_copy):
    """Reading a stored line acceleration back with the calibration it was read with gives the stored values."""
    from polywheel.calibration.model import load_calibration
    from polywheel.calibration.reread import reread_finding
    from polywheel.detect import AnalysisConfig
    from polywheel.fleet import open_store

    cal = load_calibration(analysed["wrong"])
    with open_store(store_copy, create=False) as st:
        obs = st.observations()
    n = 0
    for o in obs:
        for f in o["orders"]:
            new = reread_finding(f["line_acceleration_ms2"], f["order"], o["speed_kmh"], o["wheel_radius_m"], cal,
                                 AnalysisConfig().severity_thresholds_db, f["separation_uncertainty_db"])
            assert new["amplitude_mm"] == pytest.approx(f["amplitude_mm"], rel=1e-3)
            assert new["severity"] == f["severity"]
            assert new["amplitude_uncertainty_db"] == pytest.approx(f["amplitude_uncertainty_db"], abs=0.01)
            n += 1
    assert n == 8 * DAYS


def test_an_unknown_track_base_is_refused_before_the_store_is_touched(analysed, store_copy):
    res = _run("fleet", "calibrate", "--store", store_copy, "--measured", analysed["measured"], "--track-base", "ballast")
    assert res.returncode == 2 and "--track-base must be one of rigid-foundation, subgrade, rigid-slab" in res.stderr
    from polywheel.fleet import open_store

    with open_store(store_copy, create=False) as st:
        assert st.calibrations() == []


def test_the_track_base_reaches_the_fit(analysed, store_copy):
    from polywheel.fleet import open_store

    res = _run("fleet", "calibrate", "--store", store_copy, "--measured", analysed["measured"], "--track-base", "subgrade")
    assert res.returncode == 0, res.stderr
    with open_store(store_copy, create=False) as st:
        (row,) = st.calibrations(with_document=True)
    assert row["calibration"]["metadata"]["track_base"] == "subgrade"
