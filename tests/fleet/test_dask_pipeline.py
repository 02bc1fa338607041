"""The issue's batch checks on a real ``dask.distributed.LocalCluster`` with the real pipeline.

``polywheel.dynamics.simulate`` → ``polywheel.io.write_recording`` → workers run
``polywheel.io.read_recording`` + ``polywheel.detect.analyze`` → the store, on
SQLite and on PostgreSQL.
"""

from __future__ import annotations

import os
import shutil
import signal
import time
from collections import Counter
from pathlib import Path

import pytest

from polywheel.fleet import DaskEngine, analyze_fleet, default_settings, discover

from .conftest import STORE_KINDS
from .fake_analysis import slow_real_analyze_file

distributed = pytest.importorskip("distributed")


@pytest.fixture(scope="module")
def client():
    cluster = distributed.LocalCluster(
        n_workers=2, processes=True, threads_per_worker=1, dashboard_address=":0"
    )
    cl = distributed.Client(cluster)
    try:
        yield cl
    finally:
        cl.close()
        cluster.close()


@pytest.fixture
def batch(sim_fleet, tmp_path):
    """32 recordings of train T01 (days 0-3: 4 car runs) plus one corrupt file; the truth by wheel."""
    items = [i for i in discover([sim_fleet["catalog"]]) if i.train == "T01" and "day00" in i.path]
    items = [i for i in items if int(i.path.split("day")[1][:3]) < 4]
    assert len(items) == 32
    corrupt = tmp_path / "T01_corrupt.h5"
    shutil.copy(items[0].path, corrupt)
    with open(corrupt, "r+b") as fh:
        fh.seek(0)
        fh.write(b"\0" * 64)  # destroys the HDF5 signature
    truth = {w["wheel"]: w for w in sim_fleet["wheels"]}
    return items, discover([corrupt])[0], truth


@pytest.mark.parametrize("kind", STORE_KINDS)
def test_exactly_once_rerun_and_corrupt(kind, batch, client, store_factory):
    items, corrupt, truth = batch
    store = store_factory(kind)
    engine = DaskEngine(client=client, retries=1)
    settings = default_settings()
    summary = analyze_fleet([*items, corrupt], store, settings=settings, engine=engine)
    assert (summary.done, summary.failed, summary.skipped) == (4, 1, 0)

    recordings = store.recordings()
    assert len(recordings) == 5
    assert Counter(f["path"] for f in store.run_files()) == Counter(
        [i.path for i in items] + [corrupt.path]
    )
    (failed,) = [r for r in recordings if r.status == "failed"]
    assert failed.source == corrupt.path
    assert failed.error.startswith(("UnknownFormatError", "RecordingError", "DataError")), (
        failed.error
    )
    assert Path(corrupt.path).name in failed.error
    assert not failed.retryable

    # Every good recording was really analysed: its own polygon order was found at the right size.
    for obs in store.observations():
        wheel = truth[f"T01/1/{obs['wheel_position']}"]
        day0 = min(r.recorded_at for r in recordings if r.recorded_at is not None).date()
        day = (obs["recorded_at"].date() - day0).days  # results arrive in any order
        orders = {o["order"]: o["amplitude_mm"] for o in obs["orders"]}
        assert wheel["order"] in orders
        expected = wheel["amplitude0_mm"] + wheel["rate_mm_per_day"] * day
        assert orders[wheel["order"]] == pytest.approx(expected, rel=0.1)

    counts = store.counts()
    again = analyze_fleet([*items, corrupt], store, settings=settings, engine=engine)
    assert (again.done, again.failed, again.skipped) == (0, 0, 5)
    assert store.counts() == {**counts, "runs": counts["runs"] + 1}
    if kind == "postgres":
        store.drop_all()


@pytest.mark.parametrize("kind", STORE_KINDS)
def test_killed_worker_loses_no_result(kind, sim_fleet, client, store_factory):
    items = discover([sim_fleet["catalog"]])  # 12 car runs
    store = store_factory(kind)
    client.wait_for_workers(2)
    pids = client.run(os.getpid)  # worker address -> pid
    settings = {**default_settings(), "delay_s": 0.15}
    state = {}

    def on_event(event):
        if event.record is not None:
            state.setdefault("workers_after" if "killed" in state else "workers_before", []).append(
                event.record.get("worker")
            )
        if event.summary.done == 3 and "killed" not in state:
            busy = {addr: tasks for addr, tasks in client.processing().items() if tasks}
            victim = next(iter(busy))  # a worker that is running a task right now
            state["busy_tasks"] = len(busy[victim])
            state["killed"] = pids[victim]
            os.kill(pids[victim], signal.SIGKILL)

    engine = DaskEngine(client=client, retries=1)
    summary = analyze_fleet(
        items,
        store,
        settings=settings,
        engine=engine,
        analyze_recording=slow_real_analyze_file,
        on_event=on_event,
    )
    assert state["busy_tasks"] >= 1
    assert (summary.done, summary.failed) == (12, 0)
    assert len(state["workers_after"]) == 9  # results kept arriving after the kill
    killed = state["killed"]
    # A result the victim finished just before it died may still arrive after the kill
    # (results are gathered in the background); the rest came from live workers.
    assert not any(w.endswith(f":{killed}") for w in state["workers_after"][-6:])
    recordings = store.recordings()
    assert sorted(f["path"] for f in store.run_files()) == sorted(i.path for i in items)
    assert all(r.status == "ok" for r in recordings)
    # The nanny replaced the killed worker.
    client.wait_for_workers(2, timeout=60)
    deadline = time.monotonic() + 30
    while killed in client.run(os.getpid).values() and time.monotonic() < deadline:
        time.sleep(0.2)
    assert killed not in client.run(os.getpid).values()
    if kind == "postgres":
        store.drop_all()


def test_dask_retries_a_failing_task(small_fleet, client, tmp_path, store_factory):
    """``retries=``: a task whose first attempt raises (a worker-side error) is run again."""
    from .fake_analysis import fake_analyze_file

    items = discover([small_fleet])[:6]
    store = store_factory("sqlite")
    flaky = tmp_path / "flaky"
    flaky.mkdir()
    settings = {"flaky_dir": str(flaky)}
    none = analyze_fleet(
        items[:3],
        store,
        settings=settings,
        engine=DaskEngine(client=client, retries=0),
        analyze_recording=fake_analyze_file,
    )
    assert (none.done, none.failed) == (0, 3)
    assert all("RuntimeError: transient failure" in e["error"] for e in none.errors)
    retried = analyze_fleet(
        items,
        store,
        settings=settings,
        engine=DaskEngine(client=client, retries=1),
        analyze_recording=fake_analyze_file,
    )
    # The 3 failed ones (retryable) and 3 new ones, each new one after one failed attempt.
    assert (retried.done, retried.failed, retried.skipped) == (6, 0, 0)
    assert len(list(flaky.iterdir())) == 6
    assert store.counts()["recordings"] == 6


def test_scheduler_address(small_fleet, client, store_factory):
    """``--scheduler tcp://…``: the engine connects its own client to a running scheduler."""
    from .fake_analysis import fake_analyze_file

    address = client.scheduler.address
    assert address.startswith("tcp://")
    items = discover([small_fleet])[:8]
    store = store_factory("sqlite")
    with DaskEngine(address, retries=1) as engine:
        summary = analyze_fleet(
            items, store, settings={}, engine=engine, analyze_recording=fake_analyze_file
        )
        assert engine.client is not client and engine.client.scheduler.address == address
    assert (summary.done, summary.failed) == (8, 0)
    assert client.status == "running"  # closing the engine left the other client alone


def test_bad_scheduler_address():
    with pytest.raises(
        ValueError, match="scheduler must be an address like tcp://host:8786, was 'localhost'"
    ):
        DaskEngine("localhost")
