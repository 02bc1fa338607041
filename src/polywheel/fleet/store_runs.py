"""The run lifecycle: a ``fleet analyze`` call's row, its counts and heartbeat, and runs whose coordinator died.

A run is ``running`` from :meth:`RunLifecycle.start_run` until the coordinator sets a
final status (:data:`FINAL_RUN_STATUSES`). A coordinator that dies leaves it
``running``: the next run marks it ``aborted`` (:meth:`RunLifecycle.mark_stale_runs`)
when its process is gone (this host: :func:`polywheel._process.pid_alive`) or its
heartbeat is older than :data:`STALE_HEARTBEAT_S` (another host).
"""

from __future__ import annotations

import json
import logging
import os
from typing import Any

import sqlalchemy as sa
from sqlalchemy.engine import Engine

from polywheel._json import dumps as json_dumps
from polywheel._process import pid_alive
from polywheel.fleet.store_schema import _from_db_time, _now, runs_table

__all__ = ["RunLifecycle", "FINAL_RUN_STATUSES", "STALE_HEARTBEAT_S"]

#: The store's logger (one name for all its modules).
log = logging.getLogger("polywheel.fleet.store")


#: Statuses of a run that has ended (``aborted``: its coordinator died; set by the next run).
FINAL_RUN_STATUSES = ("finished", "interrupted", "failed", "aborted")
#: A running run of another host whose heartbeat is older than this (s) is taken as dead.
STALE_HEARTBEAT_S = 600.0


class RunLifecycle:
    """The :class:`polywheel.fleet.store.Store` methods of the ``runs`` table."""

    engine: Engine

    def start_run(
        self,
        *,
        settings: dict[str, Any],
        settings_hash: str,
        engine: str,
        workers: int | None,
        n_total: int,
        version: str,
    ) -> int:
        """Insert a ``running`` run and return its id; its done, skipped and failed counts start at the columns' default, 0."""
        import socket

        with self.engine.begin() as conn:
            result = conn.execute(
                runs_table.insert().values(
                    started_at=_now(),
                    status="running",
                    settings_json=json_dumps(settings, sort_keys=True),
                    settings_hash=settings_hash,
                    polywheel_version=version,
                    engine=engine,
                    workers=workers,
                    n_total=n_total,
                    host=socket.gethostname()[:255],
                    pid=os.getpid(),
                    heartbeat_at=_now(),
                )
            )
            return int(result.inserted_primary_key[0])  # type: ignore[index]

    def update_run(self, run_id: int, **values: Any) -> None:
        """Update a run's counts or status (``finished_at`` set when ``status`` is final).

        Every update is also a heartbeat (``heartbeat_at``): the coordinator is alive.
        """
        if values.get("status") in FINAL_RUN_STATUSES:
            values.setdefault("finished_at", _now())
        values.setdefault("heartbeat_at", _now())
        with self.engine.begin() as conn:
            conn.execute(runs_table.update().where(runs_table.c.id == run_id).values(**values))

    def mark_stale_runs(self, *, stale_after_s: float = STALE_HEARTBEAT_S) -> list[int]:
        """Mark ``aborted`` every ``running`` run whose coordinator is gone; return their ids.

        A run of this host is gone when no process has its pid (or the process
        with that pid started after the run did: the pid was reused). A run of
        another host is gone when its heartbeat is older than ``stale_after_s``.
        """
        import socket

        host = socket.gethostname()[:255]
        now = _now()
        r = runs_table
        with self.engine.connect() as conn:
            rows = conn.execute(
                sa.select(r.c.id, r.c.host, r.c.pid, r.c.started_at, r.c.heartbeat_at).where(
                    r.c.status == "running"
                )
            ).all()
        stale = []
        for run_id, run_host, pid, started_at, heartbeat_at in rows:
            if run_host == host and pid is not None:
                gone = not pid_alive(int(pid), started_before=started_at)
            else:
                last = heartbeat_at or started_at
                gone = last is None or (now - last).total_seconds() > stale_after_s
            if gone:
                stale.append(int(run_id))
        for run_id in stale:
            with self.engine.begin() as conn:
                conn.execute(
                    r.update()
                    .where((r.c.id == run_id) & (r.c.status == "running"))
                    .values(status="aborted", finished_at=now)
                )
            log.warning("run %d: its coordinator is gone; marked aborted", run_id)
        return stale

    def runs(self) -> list[dict[str, Any]]:
        """All runs, oldest first, as dicts (``settings`` decoded)."""
        with self.engine.connect() as conn:
            rows = conn.execute(sa.select(runs_table).order_by(runs_table.c.id)).mappings().all()
        out = []
        for row in rows:
            item = dict(row)
            item["settings"] = json.loads(item.pop("settings_json"))
            item["started_at"] = _from_db_time(item["started_at"])
            item["finished_at"] = _from_db_time(item["finished_at"])
            item["heartbeat_at"] = _from_db_time(item["heartbeat_at"])
            out.append(item)
        return out
