"""Rows as older store schemas held them, written with SQL literals (for the migration tests)."""

from __future__ import annotations

from typing import Any

import sqlalchemy as sa


def _literal(value: Any) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, str):
        return "'" + value.replace("'", "''") + "'"
    return repr(value)


def insert_row(conn: Any, table: str, **values: Any) -> None:
    """``INSERT INTO table`` one row of ``values`` (column: Python value), as SQL literals."""
    conn.execute(sa.text(f"INSERT INTO {table} ({', '.join(values)}) VALUES ({', '.join(map(_literal, values.values()))})"))


def insert_old_recording(conn: Any, **recording_columns: Any) -> None:
    """A finished run (id 1) and its one recording (id 1: ``old.h5``, train T01, car 1, one channel),
    with ``recording_columns`` added to the recording (the columns its schema version has)."""
    insert_row(conn, "runs", id=1, started_at="2026-01-01 00:00:00", status="finished", settings_json="{}",
               settings_hash="s", polywheel_version="0", engine="local", n_total=1, n_done=1, n_skipped=0, n_failed=0)
    insert_row(conn, "recordings", id=1, content_hash="h", settings_hash="s", source="old.h5",
               recorded_at="2026-01-01 08:00:00", train="T01", car="1", status="ok", retryable=False, run_id=1,
               analysed_at="2026-01-01 09:00:00", n_channels=1, **recording_columns)
