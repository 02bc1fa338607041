"""The results store on SQLite and on a real PostgreSQL server."""

from __future__ import annotations

from datetime import UTC, datetime

import pytest
import sqlalchemy as sa

from polywheel.fleet.store import SCHEMA_VERSION, migrate, open_store, store_url

from .conftest import POSTGRES_URL, STORE_KINDS


def _record(content_hash: str, *, status: str = "ok", n_orders: int = 2, **extra):
    orders = [
        {
            "order": 20 + k,
            "frequency_hz": 700.0 + k,
            "amplitude_mm": 0.01 * (k + 1),
            "roughness_db": 17.0 + k,
            "acceleration_ms2": 3.0 + k,
            "severity": "low",
        }
        for k in range(n_orders)
    ]
    return {
        "content_hash": content_hash,
        "settings_hash": "s" * 64,
        "source": f"/data/{content_hash}.h5",
        "status": status,
        "error": None if status == "ok" else "DataError: broken",
        "recorded_at": "2026-01-02T08:00:00+00:00",
        "train": "T01",
        "car": "1",
        "wheel": "2L",
        "channels": []
        if status != "ok"
        else [
            {"channel": "axlebox_2L", "wheel_position": "2L", "speed_kmh": 300.0, "orders": orders}
        ],
        **extra,
    }


def _run(store):
    return store.start_run(
        settings={"a": 1},
        settings_hash="s" * 64,
        engine="local",
        workers=2,
        n_total=1,
        version="0.1.0",
    )


class TestStore:
    def test_basic(self, store):
        assert store.schema_version() == SCHEMA_VERSION
        run = _run(store)
        assert store.write_result(_record("sha256:aa"), run_id=run)
        rec = store.recordings()[0]
        assert (rec.status, rec.train, rec.car, rec.wheel, rec.n_channels) == (
            "ok",
            "T01",
            "1",
            "2L",
            1,
        )
        assert rec.recorded_at == datetime(2026, 1, 2, 8, tzinfo=UTC)
        obs = store.observations()
        assert len(obs) == 1 and obs[0]["wheel_position"] == "2L"
        assert [o["order"] for o in obs[0]["orders"]] == [20, 21]
        assert obs[0]["orders"][1]["amplitude_mm"] == pytest.approx(0.02)
        assert store.counts() == {
            "runs": 1,
            "recordings": 1,
            "channel_results": 1,
            "findings": 2,
            "excluded_lines": 0,
            "run_files": 0,
            "calibrations": 0,
        }

    def test_unique_by_content_and_settings(self, store):
        run = _run(store)
        assert store.write_result(_record("sha256:aa"), run_id=run)
        # The same recording with the same settings again: refused, nothing added.
        assert not store.write_result(_record("sha256:aa"), run_id=run)
        assert store.counts()["recordings"] == 1 and store.counts()["findings"] == 2
        # Other settings: a new row.
        other = _record("sha256:aa")
        other["settings_hash"] = "t" * 64
        assert store.write_result(other, run_id=run)
        assert store.known("s" * 64) == {"sha256:aa": "ok"}

    def test_failed_and_replaced(self, store):
        run = _run(store)
        assert store.write_result(_record("sha256:bb", status="failed", retryable=True), run_id=run)
        assert store.known("s" * 64) == {"sha256:bb": "retryable"}
        assert store.write_result(_record("sha256:bb"), run_id=run, replace_failed=True)
        assert store.known("s" * 64) == {"sha256:bb": "ok"}
        assert store.counts()["recordings"] == 1
        # An ok row is never replaced.
        assert not store.write_result(
            _record("sha256:bb", status="failed"), run_id=run, replace_failed=True
        )
        assert store.recordings()[0].status == "ok"

    def test_a_started_run_has_counted_nothing(self, store):
        _run(store)
        (row,) = store.runs()
        assert row["status"] == "running" and row["n_total"] == 1
        assert (row["n_done"], row["n_skipped"], row["n_failed"]) == (0, 0, 0)

    def test_runs(self, store):
        run = _run(store)
        store.update_run(run, status="finished", n_done=3)
        (row,) = store.runs()
        assert row["status"] == "finished" and row["n_done"] == 3 and row["finished_at"] is not None
        assert row["settings"] == {"a": 1}

    def test_raises(self, store):
        run = _run(store)
        with pytest.raises(ValueError, match="lacks 'content_hash'"):
            store.write_result({"status": "ok"}, run_id=run)
        with pytest.raises(ValueError, match="status must be 'ok' or 'failed', was 'maybe'"):
            store.write_result(_record("sha256:cc", status="maybe"), run_id=run)


def _write_v1_rows(engine) -> None:
    """One run, one recording, one round channel and one polygonised channel, as version 1 wrote them."""
    from polywheel.fleet.store import _V1_TABLES

    _, runs, recordings, channels, findings = _V1_TABLES
    now = datetime(2026, 1, 2, 8)
    with engine.begin() as conn:
        conn.execute(
            runs.insert().values(
                id=1, started_at=now, status="finished", settings_json="{}", settings_hash="s" * 64,
                polywheel_version="0.0.1", engine="local", n_total=1, n_done=1, n_skipped=0,
                n_failed=0,
            )
        )
        conn.execute(
            recordings.insert().values(
                id=1, content_hash="sha256:dd", settings_hash="s" * 64, source="/d.h5",
                status="ok", retryable=False, run_id=1, analysed_at=now, n_channels=2,
            )
        )
        conn.execute(
            channels.insert(),
            [
                {"id": 1, "recording_id": 1, "channel": "a", "polygon_detected": True},
                {"id": 2, "recording_id": 1, "channel": "b", "polygon_detected": False},
            ],
        )
        conn.execute(
            findings.insert().values(
                recording_id=1, channel_result_id=1, harmonic_order=20, frequency_hz=700.0,
                amplitude_mm=0.01, roughness_db=17.0, acceleration_ms2=3.0, severity="low",
            )
        )


@pytest.mark.parametrize("kind", STORE_KINDS)
def test_migration_from_version_1(kind, tmp_path, store_factory):
    """A store at schema version 1 is migrated on open and keeps its rows (and their links)."""
    url = store_url(tmp_path / "old.db") if kind == "sqlite" else POSTGRES_URL
    if kind == "postgres":
        store_factory("postgres").drop_all()
    engine = sa.create_engine(url)
    try:
        assert migrate(engine, target=1) == 1
        assert not sa.inspect(engine).get_indexes("findings")
        _write_v1_rows(engine)
    finally:
        engine.dispose()
    with open_store(url) as st:
        assert st.schema_version() == SCHEMA_VERSION == 13
        assert st.counts() == {
            "runs": 1,
            "recordings": 1,
            "channel_results": 2,
            "findings": 1,
            "excluded_lines": 0,
            "run_files": 0,
            "calibrations": 0,
        }
        names = {ix["name"] for ix in sa.inspect(st.engine).get_indexes("findings")}
        assert "ix_findings_channel_result" in names
        names = {ix["name"] for ix in sa.inspect(st.engine).get_indexes("channel_results")}
        assert "ix_channel_results_recording" in names
        obs = {o["channel"]: o for o in st.observations()}
        assert {k: (o["status"], len(o["orders"])) for k, o in obs.items()} == {
            "a": ("judged", 1),
            "b": ("judged", 0),
        }
        columns = {c["name"]: c for c in sa.inspect(st.engine).get_columns("channel_results")}
        assert columns["polygon_detected"]["nullable"] is True
        # Deleting a recording still cascades through the rebuilt table's foreign keys.
        with st.engine.begin() as conn:
            conn.execute(sa.text("DELETE FROM recordings"))
        assert st.counts()["findings"] == 0 and st.counts()["channel_results"] == 0
        if kind == "postgres":
            st.drop_all()


def test_newer_schema_is_refused(tmp_path):
    path = tmp_path / "new.db"
    with open_store(path) as st, st.engine.begin() as conn:
        conn.execute(sa.text("UPDATE schema_version SET version = 99"))
    with pytest.raises(ValueError, match=f"schema version 99, newer than this polywheel's {SCHEMA_VERSION}"):
        open_store(path)


def test_open_missing_read_only(tmp_path):
    with pytest.raises(ValueError, match="does not exist"):
        open_store(tmp_path / "nope.db", create=False)


class TestStoreUrl:
    def test_basic(self, tmp_path):
        assert store_url(tmp_path / "x.db") == f"sqlite:///{tmp_path / 'x.db'}"
        assert store_url("postgresql://u:p@h/db") == "postgresql+psycopg://u:p@h/db"
        assert store_url("sqlite:///:memory:") == "sqlite:///:memory:"

    @pytest.mark.parametrize("url", ["sqlite://", "sqlite:///:memory:", "sqlite:///file::memory:?cache=shared"])
    def test_in_memory_is_refused(self, url):
        """An in-memory store would report results and throw them away."""
        with pytest.raises(ValueError, match="in-memory database: its results would be lost"):
            open_store(url)

    def test_raises(self):
        with pytest.raises(ValueError, match="store URL must be sqlite:/// or postgresql"):
            store_url("mysql://u@h/db")
        with pytest.raises(ValueError, match="store must be a database URL or a file path, was ''"):
            store_url("  ")


class TestStaleRuns:
    def test_dead_pid_and_stale_heartbeat_are_aborted(self, store):
        import subprocess
        import sys

        live = _run(store)  # this process: alive
        dead_proc = subprocess.Popen([sys.executable, "-c", "pass"])
        dead_proc.wait()
        dead = _run(store)
        store.update_run(dead, pid=dead_proc.pid)
        remote_fresh, remote_stale = _run(store), _run(store)
        store.update_run(remote_fresh, host="elsewhere")
        store.update_run(remote_stale, host="elsewhere", heartbeat_at=datetime(2020, 1, 1))
        finished = _run(store)
        store.update_run(finished, status="finished", pid=dead_proc.pid)
        assert sorted(store.mark_stale_runs()) == sorted([dead, remote_stale])
        status = {r["id"]: r["status"] for r in store.runs()}
        assert status == {
            live: "running",
            dead: "aborted",
            remote_fresh: "running",
            remote_stale: "aborted",
            finished: "finished",
        }

    def test_heartbeat_thread_touches_the_run(self, store):
        import time

        from polywheel.fleet.batch import _Heartbeat

        run = _run(store)
        store.update_run(run, heartbeat_at=datetime(2020, 1, 1))
        beat = _Heartbeat(store, run, interval_s=0.02)
        try:
            for _ in range(500):
                (row,) = store.runs()
                if row["heartbeat_at"].year > 2020:
                    break
                time.sleep(0.01)
        finally:
            beat.stop()
        assert row["heartbeat_at"].year > 2020


#: Excluded lines of the detector's layout (ExcludedLine), with codes of docs/architecture.md.
_EXCLUDED = [
    {"frequency_hz": 150.0, "order_estimate": None, "acceleration_ms2": 0.5,
     "rule": "fastener", "reason": "fastener passing"},
    {"frequency_hz": 412.5, "order_estimate": 14.3, "acceleration_ms2": 0.25,
     "rule": "non_integer", "reason": "non-integer order 14.3"},
    {"frequency_hz": 300.0, "order_estimate": 10.0, "acceleration_ms2": 0.125,
     "rule": "fastener", "reason": "fastener passing (2nd harmonic)"},
    {"frequency_hz": 90.0, "order_estimate": None, "acceleration_ms2": 2.0,
     "rule": "", "reason": "from an analysis without rule codes"},
]


def _with_excluded(content_hash: str, lines=_EXCLUDED, **extra):
    record = _record(content_hash, **extra)
    record["channels"][0]["excluded_lines"] = [dict(e) for e in lines]
    return record


class TestExcludedLines:
    def test_round_trip_with_codes(self, store):
        run = _run(store)
        assert store.write_result(_with_excluded("sha256:e1"), run_id=run)
        assert store.write_result(_with_excluded("sha256:e2", lines=_EXCLUDED[:1]), run_id=run)
        first, second = store.recordings()
        got = store.excluded_lines(recording_id=first.id)
        keys = ("frequency_hz", "order_estimate", "acceleration_ms2", "rule", "reason")
        assert [{k: e[k] for k in keys} for e in got] == _EXCLUDED
        assert {(e["channel"], e["wheel_position"], e["recording_id"]) for e in got} == {
            ("axlebox_2L", "2L", first.id)
        }
        assert len(store.excluded_lines()) == 5
        fasteners = store.excluded_lines(rule="fastener")
        assert [(e["recording_id"], e["frequency_hz"]) for e in fasteners] == [
            (first.id, 150.0),
            (first.id, 300.0),
            (second.id, 150.0),
        ]
        assert [e["reason"] for e in store.excluded_lines(rule="")] == [_EXCLUDED[3]["reason"]]
        assert store.excluded_lines(recording_id=second.id, rule="non_integer") == []
        assert store.counts()["excluded_lines"] == 5
        # The history reads them with the channel they belong to.
        obs = {o["recording_id"]: o for o in store.observations()}
        assert [e["rule"] for e in obs[first.id]["excluded_lines"]] == [e["rule"] for e in _EXCLUDED]
        assert [e["rule"] for e in obs[second.id]["excluded_lines"]] == ["fastener"]

    def test_a_channel_without_excluded_lines_has_none_stored(self, store):
        """Zero lines is a stored answer ([]), unlike a channel of an old store (None)."""
        run = _run(store)
        assert store.write_result(_record("sha256:e3"), run_id=run)
        (obs,) = store.observations()
        assert obs["excluded_lines"] == []

    def test_cascade_on_delete(self, store):
        run = _run(store)
        assert store.write_result(_with_excluded("sha256:e4"), run_id=run)
        assert store.write_result(_with_excluded("sha256:e5"), run_id=run)
        keep, drop = store.recordings()
        with store.engine.begin() as conn:
            conn.execute(sa.text("DELETE FROM recordings WHERE id = :id"), {"id": drop.id})
        assert {e["recording_id"] for e in store.excluded_lines()} == {keep.id}
        assert store.counts()["excluded_lines"] == len(_EXCLUDED)
        # Replacing a failed recording does not leave lines behind either.
        assert store.write_result(_record("sha256:e6", status="failed"), run_id=run)
        assert store.write_result(_with_excluded("sha256:e6"), run_id=run, replace_failed=True)
        assert store.counts()["excluded_lines"] == 2 * len(_EXCLUDED)

    @pytest.mark.parametrize(
        ("line", "message"),
        [
            ({"frequency_hz": float("nan")}, "frequency_hz must be a finite number, was nan"),
            ({"acceleration_ms2": None}, "acceleration_ms2 must be a finite number, was None"),
            ({"order_estimate": float("inf")}, "order_estimate must be a finite number or None"),
            ({"rule": "x" * 40}, "rule must be a code of at most 32 characters"),
            ({"rule": 3}, "rule must be a code of at most 32 characters, was 3"),
            ({"reason": None}, "reason must be text, was None"),
        ],
    )
    def test_bad_line_is_refused_and_nothing_written(self, store, line, message):
        run = _run(store)
        bad = {**_EXCLUDED[0], **line}
        with pytest.raises(ValueError, match="channel 'axlebox_2L': excluded line.*" + message[:30]):
            store.write_result(_with_excluded("sha256:e7", lines=[_EXCLUDED[1], bad]), run_id=run)
        assert store.counts()["recordings"] == 0 and store.counts()["excluded_lines"] == 0


@pytest.mark.parametrize("kind", STORE_KINDS)
def test_migration_from_version_3_keeps_rows_and_adds_the_table(kind, tmp_path, store_factory):
    """A schema-3 store: its rows are kept, ``excluded_lines`` is added empty and indexed, and the
    channels analysed before read as "excluded lines not kept" (None), not as "none excluded"."""
    from polywheel.cli._fleet import _excluded_line
    from polywheel.fleet.history import fleet_histories

    url = store_url(tmp_path / "v3.db") if kind == "sqlite" else POSTGRES_URL
    if kind == "postgres":
        store_factory("postgres").drop_all()
    engine = sa.create_engine(url)
    try:
        assert migrate(engine, target=1) == 1
        _write_v1_rows(engine)
        with engine.begin() as conn:
            conn.execute(sa.text("UPDATE recordings SET train = 'T01', car = '1'"))
            conn.execute(sa.text("UPDATE channel_results SET wheel_position = channel || '1'"))
        assert migrate(engine, target=3) == 3
        assert not sa.inspect(engine).has_table("excluded_lines")
    finally:
        engine.dispose()
    with open_store(url) as st:
        assert st.schema_version() == SCHEMA_VERSION
        assert st.counts() == {
            "runs": 1,
            "recordings": 1,
            "channel_results": 2,
            "findings": 1,
            "excluded_lines": 0,
            "run_files": 0,
            "calibrations": 0,
        }
        inspector = sa.inspect(st.engine)
        columns = {c["name"]: c for c in inspector.get_columns("excluded_lines")}
        assert set(columns) == {
            "id", "channel_result_id", "frequency_hz", "order_estimate", "acceleration_ms2",
            "rule", "reason",
        }
        assert columns["order_estimate"]["nullable"] and not columns["rule"]["nullable"]
        indexes = {ix["name"]: ix["column_names"] for ix in inspector.get_indexes("excluded_lines")}
        assert indexes == {
            "ix_excluded_lines_channel_result": ["channel_result_id"],
            "ix_excluded_lines_rule": ["rule"],
        }
        (fk,) = inspector.get_foreign_keys("excluded_lines")
        assert fk["referred_table"] == "channel_results"
        assert (fk.get("options") or {}).get("ondelete", "").upper() == "CASCADE"
        obs = {o["channel"]: o for o in st.observations()}
        assert {k: (len(o["orders"]), o["excluded_lines"]) for k, o in obs.items()} == {
            "a": (1, None),
            "b": (0, None),
        }
        old = fleet_histories(st)["T01/1/a1"]
        assert old.latest_excluded is None
        assert _excluded_line(old) == (
            "excluded (latest recording): not stored (analysed before the store kept excluded lines)"
        )
        # New results are written with their lines next to the old ones.
        if kind == "postgres":  # the old rows were inserted with explicit ids
            with st.engine.begin() as conn:
                for table in ("runs", "recordings", "channel_results", "findings"):
                    conn.execute(
                        sa.text(
                            f"SELECT setval(pg_get_serial_sequence('{table}', 'id'), "
                            f"(SELECT max(id) FROM {table}))"
                        )
                    )
        run = _run(st)
        assert st.write_result(_with_excluded("sha256:new"), run_id=run)
        assert [e["rule"] for e in st.excluded_lines()] == [e["rule"] for e in _EXCLUDED]
        if kind == "postgres":
            st.drop_all()


def test_migration_5_keeps_old_findings_without_an_uncertainty_and_stores_new_ones(tmp_path):
    url = store_url(tmp_path / "v4.db")
    engine = sa.create_engine(url)
    try:
        assert migrate(engine, target=1) == 1
        _write_v1_rows(engine)
        assert migrate(engine, target=4) == 4
    finally:
        engine.dispose()
    with open_store(url) as st:
        assert st.schema_version() == SCHEMA_VERSION
        (old,) = [o for ob in st.observations() for o in ob["orders"]]
        assert old["amplitude_uncertainty_db"] is None and old["amplitude_range_mm"] is None
        assert old["possible_severities"] == ()
        run = st.start_run(settings={}, settings_hash="s", engine="local", workers=1, n_total=1, version="0")
        st.write_result(run_id=run, record={
            "content_hash": "h2", "settings_hash": "s", "source": "new.csv", "status": "ok",
            "calibration_kind": "shipped-default",
            "channels": [{"channel": "c", "wheel_position": "1L", "speed_kmh": 300.0, "status": "judged",
                          "worst_severity": "medium", "excluded_lines": [],
                          "orders": [{"order": 24, "frequency_hz": 691.9, "amplitude_mm": 0.02,
                                      "roughness_db": 23.0, "acceleration_ms2": 34.0, "severity": "medium",
                                      "confidence": 1.0, "amplitude_uncertainty_db": 3.4,
                                      "amplitude_range_mm": [0.0135, 0.0296],
                                      "possible_severities": ["low", "medium"]}]}],
        })
        new = [o for ob in st.observations() if ob["source"] == "new.csv" for o in ob["orders"]]
        assert new[0]["amplitude_uncertainty_db"] == 3.4
        assert new[0]["amplitude_range_mm"] == (0.0135, 0.0296)
        assert new[0]["possible_severities"] == ("low", "medium")
        with st.engine.connect() as conn:
            kinds = conn.execute(sa.text("SELECT source, calibration_kind FROM recordings ORDER BY id")).all()
        assert [tuple(k) for k in kinds][-1] == ("new.csv", "shipped-default")
        assert kinds[0][1] is None


def test_migration_9_keeps_old_findings_unattributed_and_stores_the_attribution(tmp_path):
    url = store_url(tmp_path / "v8.db")
    engine = sa.create_engine(url)
    try:
        assert migrate(engine, target=1) == 1
        _write_v1_rows(engine)
        assert migrate(engine, target=8) == 8
    finally:
        engine.dispose()
    with open_store(url) as st:
        assert st.schema_version() == SCHEMA_VERSION
        (old,) = [o for ob in st.observations() for o in ob["orders"]]
        assert (old["attribution"], old["possible_wheels"], old["state"]) == (None, (), None)
        run = st.start_run(settings={}, settings_hash="s", engine="local", workers=1, n_total=1, version="0")
        order = {"order": 20, "frequency_hz": 691.9, "amplitude_mm": 0.02, "roughness_db": 23.0,
                 "acceleration_ms2": 34.0, "severity": "low", "confidence": 0.4, "attribution": "unresolved",
                 "possible_wheels": ["1L", "2L"], "state": "tentative"}
        st.write_result(run_id=run, record={
            "content_hash": "h2", "settings_hash": "s", "source": "new.csv", "status": "ok",
            "channels": [{"channel": "c", "wheel_position": "1L", "speed_kmh": 300.0, "status": "judged",
                          "worst_severity": "low", "excluded_lines": [], "orders": [order]}],
        })
        (new,) = [o for ob in st.observations() if ob["source"] == "new.csv" for o in ob["orders"]]
        assert (new["attribution"], new["possible_wheels"], new["state"]) == ("unresolved", ("1L", "2L"),
                                                                               "tentative")
