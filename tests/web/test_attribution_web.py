"""Whose polygon a stored order is, in the web view (issue 22: "unresolved" with its candidates and
"tentative" alike in JSON, terminal, HTML report, store and web view).

The store is written directly, so no simulation runs; the page must show what the store holds,
and a row stored before attribution (NULL) must not be shown as the wheel's.
"""

from __future__ import annotations

import html

import pytest
import sqlalchemy as sa

from polywheel.fleet.store import open_store, store_url

from .conftest import make_client


def _order(order: int, **attributed) -> dict:
    return {"order": order, "frequency_hz": 30.8, "amplitude_mm": 0.0207, "roughness_db": 23.3,
            "acceleration_ms2": 1.24, "severity": "medium", "confidence": 0.32, **attributed}


@pytest.fixture(scope="module")
def store_path(tmp_path_factory):
    path = tmp_path_factory.mktemp("attribution") / "s.db"
    orders = [_order(4, attribution="unresolved", possible_wheels=["2R", "2L", "1R"], state="tentative",
                     unresolved_because=["rail", "stronger_elsewhere"]),
              _order(7)]  # the second as an older writer stored it: no attribution, no reasons
    record = {
        "content_hash": "sha256:b0", "settings_hash": "s" * 64, "source": "/data/b0.h5", "status": "ok",
        "error": None, "recorded_at": "2026-01-02T08:00:00+00:00", "train": "T01", "car": "1", "wheel": None,
        "channels": [{"channel": "axlebox_2R", "wheel_position": "2R", "speed_kmh": 80.0, "orders": orders}],
    }
    with open_store(store_url(path)) as st:
        run = st.start_run(settings={}, settings_hash="s" * 64, engine="local", workers=1, n_total=1, version="0")
        st.write_result(record, run_id=run)
    return path


def test_the_recording_page_and_api_show_unresolved_with_its_candidates_and_tentative(store_path):
    from polywheel.web import create_app

    application = create_app(str(store_path))
    try:
        client = make_client(application)
        api = client.get("/api/recordings/1").json()
        got = [(o["order"], o["attribution"], o["possible_wheels"], o["state"], o["confidence"],
                o["unresolved_because"]) for o in api["channels"][0]["orders"]]
        assert got == [(4, "unresolved", ["2R", "2L", "1R"], "tentative", 0.32, ["rail", "stronger_elsewhere"]),
                       (7, None, [], None, 0.32, [])]
        # the words, as the terminal and the HTML report say them: the rail is this wheel's (2R: right)
        words = ("alike on every axle box of the right rail: may be that rail's corrugation; "
                 "stronger on another axle box: may be that wheel's polygon")
        assert [o["unresolved_words"] for o in api["channels"][0]["orders"]] == [words, ""]
        page = client.get("/recordings/1/report").text
        table = html.unescape(
            page[page.index('id="orders-table"'):page.index("</table>", page.index('id="orders-table"'))])
        assert f'<b>unresolved</b>: 2R / 2L / 1R <small class="why">({words})</small></td>' in table
        assert "<td>tentative</td>" in table
        assert "not attributed</td>" in table  # the NULL row is not shown as the wheel's, nor with reasons
    finally:
        application.state.store.close()


def test_a_reason_this_polywheel_has_no_words_for_is_shown_as_its_code(tmp_path):
    """A code a newer polywheel wrote (same schema) is shown as it is: not dropped, not an error."""
    from polywheel.web import create_app

    path = tmp_path / "s.db"
    record = {
        "content_hash": "sha256:b1", "settings_hash": "s" * 64, "source": "/data/b1.h5", "status": "ok",
        "channels": [{"channel": "axlebox_1L", "wheel_position": "1L", "speed_kmh": 80.0,
                      "orders": [_order(4, attribution="unresolved", possible_wheels=["1L", "1R"],
                                        unresolved_because=["weak"])]}],
    }
    with open_store(store_url(path)) as st:
        run = st.start_run(settings={}, settings_hash="s" * 64, engine="local", workers=1, n_total=1, version="0")
        st.write_result(record, run_id=run)
        with st.engine.begin() as conn:
            conn.execute(sa.text("UPDATE findings SET unresolved_because = 'weak,newer_reason'"))
    application = create_app(str(path))
    try:
        client = make_client(application)
        (order,) = client.get("/api/recordings/1").json()["channels"][0]["orders"]
        assert order["unresolved_because"] == ["weak", "newer_reason"]
        assert order["unresolved_words"] == "weak for a polygon: may be noise or a resonance; newer_reason"
        page = client.get("/recordings/1/report")
        assert page.status_code == 200
        assert "(weak for a polygon: may be noise or a resonance; newer_reason)</small>" in page.text
    finally:
        application.state.store.close()
