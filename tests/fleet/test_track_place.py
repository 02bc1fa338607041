"""The fleet's place rule (issue 13, item 3): a line that follows a route section, not a wheel, is the track's."""

from __future__ import annotations

import math
from datetime import UTC, datetime, timedelta

import pytest
import sqlalchemy as sa

from polywheel.fleet.track_place import apply_track_place, track_place_verdicts

from .old_rows import insert_old_recording

R = 0.46
V_KMH = 300.0
T0 = datetime(2026, 3, 1, 8, 0, tzinfo=UTC)


def _freq(order: float, radius: float = R, speed_kmh: float = V_KMH) -> float:
    return order * speed_kmh / 3.6 / (2 * math.pi * radius)


class _Rows:
    """Synthetic :meth:`Store.observations` rows: one per (wheel, run), findings with ids."""

    def __init__(self) -> None:
        self.rows: list[dict] = []
        self._finding = 0
        self._run = 0

    def run(self, wheel: str, section: str | None, orders: list[int], *, day: float = 0.0,
            radius: float = R) -> list[int]:
        train, pos = wheel.split("/")
        self._run += 1
        ids = []
        found = []
        for n in orders:
            self._finding += 1
            ids.append(self._finding)
            found.append({"order": n, "frequency_hz": _freq(n, radius), "finding_id": self._finding,
                          "track_place_reason": None})
        self.rows.append({"recording_id": self._run, "recorded_at": T0 + timedelta(days=day), "train": train,
                          "car": "1", "wheel_position": pos, "section": section, "status": "judged",
                          "speed_kmh": V_KMH, "orders": found})
        return ids


def _route(rows: _Rows, wheels: list[str], *, on_b: dict[str, list[int]], on_a: dict[str, list[int]],
           days: int = 2) -> dict[str, list[int]]:
    """Each wheel runs A then B every day; returns the finding ids reported on B per wheel."""
    on_b_ids: dict[str, list[int]] = {w: [] for w in wheels}
    for d in range(days):
        for w in wheels:
            rows.run(w, "A", on_a.get(w, []), day=d)
            on_b_ids[w] += rows.run(w, "B", on_b.get(w, []), day=d + 0.01)
    return on_b_ids


WHEELS = ["T01/1L", "T01/1R", "T02/1L", "T02/1R"]


def test_a_line_on_every_wheel_at_one_section_only_is_the_tracks():
    rows = _Rows()
    polygons = {"T01/1L": [20], "T01/1R": [20], "T02/1L": [23], "T02/1R": [20]}  # three share order 20
    on_b = {w: [*p, 17] for w, p in polygons.items()}
    ids_b = _route(rows, WHEELS, on_b=on_b, on_a=polygons)
    result, judged = track_place_verdicts(rows.rows)
    (place,) = result.places
    assert place.section == "B" and place.order == 17 and place.wheels == ("T01/1/1L", "T01/1/1R",
                                                                             "T02/1/1L", "T02/1/1R")
    assert place.wavelength_m == pytest.approx(2 * math.pi * R / 17, rel=1e-9)
    # the order-17 finding of each wheel on each of its two B runs: the second of each run's ids
    phantom = sorted(i for w in WHEELS for i in ids_b[w] if i in _ids_of(rows, 17))
    assert list(place.finding_ids) == phantom and len(phantom) == 8
    assert place.reason == ("wavelength 0.170 m reported on 4 of 4 wheels on section 'B' and on 0 of their "
                            "8 runs elsewhere: corrugation on 'B', not the wheel")
    assert set(judged) == {o["finding_id"] for r in rows.rows for o in r["orders"]}
    assert "8 finding(s)" in "\n".join(result.lines())


def _ids_of(rows: _Rows, order: int) -> set[int]:
    return {o["finding_id"] for r in rows.rows for o in r["orders"] if o["order"] == order}


def test_too_few_wheels_or_trains_give_no_flag():
    rows = _Rows()
    _route(rows, WHEELS, on_b={"T01/1L": [17], "T02/1L": [17]}, on_a={})
    assert track_place_verdicts(rows.rows)[0].places == []  # two wheels of two trains
    rows = _Rows()
    _route(rows, ["T01/1L", "T01/1R", "T01/2L"], on_b={w: [17] for w in ("T01/1L", "T01/1R", "T01/2L")}, on_a={})
    assert track_place_verdicts(rows.rows)[0].places == []  # three wheels of one train
    assert len(track_place_verdicts(rows.rows, min_trains=1)[0].places) == 1


def test_a_wheel_that_shows_the_line_everywhere_is_never_flagged():
    """Four wheels with order 20 on both sections (polygons, one wavelength): nothing is the track's.
    And where one of three place candidates shows it elsewhere too, only two are left: no flag."""
    rows = _Rows()
    _route(rows, WHEELS, on_b={w: [20] for w in WHEELS}, on_a={w: [20] for w in WHEELS})
    assert track_place_verdicts(rows.rows)[0].places == []
    rows = _Rows()
    three = WHEELS[:3]
    _route(rows, three, on_b={w: [17] for w in three}, on_a={"T02/1L": [17]})
    assert track_place_verdicts(rows.rows)[0].places == []
    # with a fourth place-bound wheel the line is the track's, but not on the wheel with the polygon 17
    rows = _Rows()
    ids = _route(rows, WHEELS, on_b={w: [17] for w in WHEELS}, on_a={"T02/1L": [17]})
    (place,) = track_place_verdicts(rows.rows)[0].places
    assert "T02/1/1L" not in place.wheels and not set(ids["T02/1L"]) & set(place.finding_ids)
    assert place.reason.startswith("wavelength 0.170 m reported on 3 of 4 wheels")


def test_wheels_never_seen_elsewhere_and_other_wavelengths():
    rows = _Rows()
    for w in WHEELS:  # only section B in the window for these wheels
        rows.run(w, "B", [17])
    rows.run("T03/1L", "A", [])
    assert track_place_verdicts(rows.rows)[0].places == []
    # a neighbouring order (5.9 % apart in wavelength) is another line
    rows = _Rows()
    _route(rows, WHEELS, on_b={"T01/1L": [17], "T01/1R": [18], "T02/1L": [17], "T02/1R": [18]}, on_a={})
    assert track_place_verdicts(rows.rows)[0].places == []


def test_the_window_and_bad_options():
    rows = _Rows()
    old = _route(rows, WHEELS, on_b={w: [17] for w in WHEELS}, on_a={})
    for w in WHEELS:  # 40 days later: clean runs on both sections
        rows.run(w, "A", [], day=40)
        rows.run(w, "B", [], day=40.01)
    result, judged = track_place_verdicts(rows.rows)
    assert result.places == [] and not set(judged) & {i for v in old.values() for i in v}
    assert len(track_place_verdicts(rows.rows, window_days=45)[0].places) == 1
    for kwargs, text in (({"window_days": 0}, "window_days"), ({"tolerance": 0.5}, "tolerance"),
                         ({"min_wheels": 0}, "min_wheels"), ({"max_elsewhere": 1.0}, "max_elsewhere")):
        with pytest.raises(ValueError, match=text):
            track_place_verdicts(rows.rows, **kwargs)


def _record(digest: str, wheel: str, section: str | None, orders: list[int], when: datetime) -> dict:
    train, pos = wheel.split("/")
    return {
        "content_hash": digest, "settings_hash": "s", "source": f"{digest}.h5", "status": "ok",
        "recorded_at": when.isoformat(), "train": train, "car": "1", "section": section,
        "channels": [{"channel": f"axlebox_{pos}", "wheel_position": pos, "speed_kmh": V_KMH, "status": "judged",
                      "wheel_radius_m": R, "worst_severity": "low", "excluded_lines": [],
                      "orders": [{"order": n, "frequency_hz": _freq(n), "amplitude_mm": 0.005, "roughness_db": 11.0,
                                  "acceleration_ms2": 3.0, "severity": "low"} for n in orders]}],
    }


def test_through_the_store_flags_then_clears_and_history_does_not_rank(store):
    from polywheel.fleet.history import fleet_histories, fleet_status

    run = store.start_run(settings={}, settings_hash="s", engine="local", workers=1, n_total=1, version="0")
    k = 0
    for d in range(2):
        for w in WHEELS:
            for s, orders in (("A", [20]), ("B", [20, 17])):
                k += 1
                assert store.write_result(_record(f"h{k}", w, s, orders, T0 + timedelta(days=d, hours=k)), run_id=run)
    result = apply_track_place(store, settings_hash="s")
    assert result.n_flagged == 8 and result.places[0].section == "B"
    flagged = [o for ob in store.observations() for o in ob["orders"] if o["track_place_reason"]]
    assert {o["order"] for o in flagged} == {17} and len(flagged) == 8
    hist = fleet_histories(store)
    assert all(set(h.trends) == {20} and len(h.trends[20].times) == 4 for h in hist.values())
    assert hist["T01/1/1L"].track_place_flags() == ["track on section B (order 17, 2 finding(s))"]
    status = fleet_status(store)
    assert {e["order"] for e in status["ranking"]} == {20} and len(status["ranking"]) == 4
    assert [w["n_findings"] for w in status["track_place_wheels"]] == [2, 2, 2, 2]
    # later runs show order 17 on section A too: it follows the wheels now, the flags are cleared
    for w in WHEELS:
        for j in range(3):
            k += 1
            store.write_result(_record(f"h{k}", w, "A", [20, 17], T0 + timedelta(days=3 + j, hours=k)), run_id=run)
    assert apply_track_place(store, settings_hash="s").n_flagged == 0
    assert not [o for ob in store.observations() for o in ob["orders"] if o["track_place_reason"]]


def test_migration_7_to_8_keeps_rows_and_stores_places(tmp_path):
    from polywheel.fleet.store import SCHEMA_VERSION, migrate, open_store, store_url

    url = store_url(tmp_path / "v7.db")
    engine = sa.create_engine(url)
    try:
        assert migrate(engine, target=7) == 7  # the schema main's code writes
        with engine.begin() as conn:
            insert_old_recording(conn, calibration_kind="shipped-default", calibration_hash="sha256:c")
            conn.execute(sa.text(
                "INSERT INTO channel_results (id, recording_id, channel, wheel_position, speed_kmh, polygon_detected, "
                "worst_severity, status, n_excluded_lines, wheel_radius_m) VALUES (1, 1, 'axlebox_1L', '1L', 300.0, "
                "true, 'medium', 'judged', 0, 0.46)"))
            conn.execute(sa.text(
                "INSERT INTO findings (id, recording_id, channel_result_id, harmonic_order, frequency_hz, "
                "amplitude_mm, roughness_db, acceleration_ms2, severity, confidence, line_acceleration_ms2) VALUES "
                "(1, 1, 1, 20, 576.6, 0.02, 23.0, 30.0, 'medium', 1.0, 30.0)"))
    finally:
        engine.dispose()
    with open_store(url) as st:
        assert st.schema_version() == SCHEMA_VERSION == 13
        columns = {c["name"]: c for c in sa.inspect(st.engine).get_columns("recordings")}
        assert columns["section"]["nullable"] and columns["section"]["type"].length == 128
        finding_columns = [c["name"] for c in sa.inspect(st.engine).get_columns("findings")]
        # migration 8 added the column after the schema-7 ones (later migrations add theirs after it)
        assert finding_columns.index("track_place_reason") > finding_columns.index("line_acceleration_ms2")
        (obs,) = st.observations()
        assert obs["section"] is None and obs["orders"][0]["track_place_reason"] is None
        assert obs["orders"][0]["amplitude_mm"] == 0.02 and obs["wheel_radius_m"] == 0.46
        assert st.write_result(_record("new", "T01/1L", "B", [20], T0), run_id=1)
        assert [r.section for r in st.recordings()] == [None, "B"]
        with pytest.raises(ValueError, match="at most 128 characters"):
            st.write_result(_record("long", "T01/1L", "x" * 129, [20], T0), run_id=1)


def test_section_from_metadata_and_the_catalog_wins():
    from polywheel.fleet.worker import _run_section

    assert _run_section(None, {"location": "B"}, "f.h5") == ("B", None)
    section, note = _run_section("A", {"section": "B"}, "f.h5")
    assert section == "A" and note == "section: the catalog says 'A', the file's metadata 'B'; the catalog's is used"
    section, note = _run_section(None, {"section": "y" * 200}, "f.h5")
    assert section is None and "at most 128 characters" in note and note.endswith("; not used")


def test_catalog_section_column_and_a_bad_cell(tmp_path):
    from polywheel.fleet.discovery import read_catalog

    (tmp_path / "a.h5").write_bytes(b"")
    cat = tmp_path / "catalog.csv"
    cat.write_text("train,car,location,timestamp,file\nT01,1, B ,2026-01-01T08:00:00Z,a.h5\n", encoding="utf-8")
    (item,) = read_catalog(cat)
    assert item.section == "B"
    cat.write_text(f"train,car,route_section,file\nT01,1,{'z' * 129},a.h5\n", encoding="utf-8")
    with pytest.raises(ValueError, match=r"line 2: section must be a route section label of at most 128"):
        read_catalog(cat)
