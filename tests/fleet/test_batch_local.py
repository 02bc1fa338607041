"""Batch mechanics on the local process pool (a small real analysis of our own, see fake_analysis).

These check what does not depend on the detector: exactly-once storage,
idempotent reruns, retry after a killed worker or a transient error, a corrupt
file recorded as failed, resume after an interruption. The same checks on Dask
with the real pipeline are in ``test_dask_pipeline.py``.
"""

from __future__ import annotations

import os
import signal

import pytest

from polywheel.fleet import LocalEngine, analyze_fleet, discover

from .conftest import STORE_KINDS
from .fake_analysis import fake_analyze_file


@pytest.fixture(scope="module")
def engine():
    """One pool of 2 spawned workers for the module (spawning is the slow part)."""
    eng = LocalEngine(2, retries=2)
    yield eng
    eng.close()


def _ok_sources(store):
    return sorted(r.source for r in store.recordings(status="ok"))


def test_exactly_once_and_rerun(store, small_fleet, engine):
    items = discover([small_fleet])
    first = analyze_fleet(items, store, settings={}, engine=engine, analyze_recording=fake_analyze_file)
    assert (first.done, first.skipped, first.failed, first.status) == (32, 0, 0, "finished")
    assert _ok_sources(store) == sorted(i.path for i in items)
    counts = store.counts()
    assert counts["recordings"] == counts["channel_results"] == counts["findings"] == 32
    again = analyze_fleet(items, store, settings={}, engine=engine, analyze_recording=fake_analyze_file)
    assert (again.done, again.skipped, again.failed) == (0, 32, 0)
    assert store.counts() == {**counts, "runs": 2}
    # Other settings are another analysis of the same files.
    other = analyze_fleet(
        items[:3], store, settings={"v": 2}, engine=engine, analyze_recording=fake_analyze_file
    )
    assert other.done == 3 and store.counts()["recordings"] == 35


def test_killed_worker_loses_nothing(small_fleet, tmp_path):
    from polywheel.fleet.store import open_store

    items = discover([small_fleet])
    killed = []
    eng = LocalEngine(2, retries=3, max_in_flight=2)

    def on_event(event):
        if event.summary.done == 4 and not killed:
            pid = eng.worker_pids()[0]
            os.kill(pid, signal.SIGKILL)
            killed.append(pid)

    with open_store(tmp_path / "kill.db") as st:
        try:
            summary = analyze_fleet(
                items,
                st,
                settings={"delay_s": 0.05},
                engine=eng,
                analyze_recording=fake_analyze_file,
                on_event=on_event,
            )
            assert eng.pool_restarts >= 1
            assert killed and killed[0] not in eng.worker_pids()
        finally:
            eng.close()
        assert (summary.done, summary.failed) == (32, 0)
        assert _ok_sources(st) == sorted(i.path for i in items)
        assert st.counts()["recordings"] == 32


def test_transient_error_is_retried(store, small_fleet, tmp_path, engine):
    items = discover([small_fleet])[:6]
    flaky = tmp_path / "flaky"
    flaky.mkdir()
    summary = analyze_fleet(
        items,
        store,
        settings={"flaky_dir": str(flaky)},
        engine=engine,
        analyze_recording=fake_analyze_file,
    )
    # Every file's first attempt raised RuntimeError; the retry succeeded.
    assert len(list(flaky.iterdir())) == 6
    assert (summary.done, summary.failed) == (6, 0)


def test_exhausted_retries_are_analysed_again_next_time(store, small_fleet, tmp_path):
    items = discover([small_fleet])[:4]
    flaky = tmp_path / "flaky"
    flaky.mkdir()
    settings = {"flaky_dir": str(flaky)}
    with LocalEngine(1, retries=0) as eng:
        first = analyze_fleet(
            items, store, settings=settings, engine=eng, analyze_recording=fake_analyze_file
        )
        assert (first.done, first.failed) == (0, 4)
        assert all("RuntimeError: transient failure" in e["error"] for e in first.errors)
        assert all(r.retryable for r in store.recordings())
        second = analyze_fleet(
            items, store, settings=settings, engine=eng, analyze_recording=fake_analyze_file
        )
    assert (second.done, second.failed, second.skipped) == (4, 0, 0)
    assert store.counts()["recordings"] == 4 and len(store.recordings(status="ok")) == 4


def test_corrupt_file_is_failed_rest_succeed(store, small_fleet, engine):
    items = discover([small_fleet])
    broken = items[5].path
    with open(broken, "r+b") as fh:
        fh.write(b"this is not an HDF5 file at all")
    summary = analyze_fleet(
        items, store, settings={}, engine=engine, analyze_recording=fake_analyze_file
    )
    assert (summary.done, summary.failed) == (31, 1)
    (failed,) = store.recordings(status="failed")
    assert failed.source == broken and failed.error and not failed.retryable
    assert broken in failed.error or "HDF5" in failed.error or "Error" in failed.error
    # A rerun skips the failed file too (same content); --retry-failed tries it again.
    again = analyze_fleet(items, store, settings={}, engine=engine, analyze_recording=fake_analyze_file)
    assert (again.done, again.failed, again.skipped) == (0, 0, 32)
    retried = analyze_fleet(
        items, store, settings={}, engine=engine, analyze_recording=fake_analyze_file, retry_failed=True
    )
    assert (retried.done, retried.failed, retried.skipped) == (0, 1, 31)
    assert store.counts()["recordings"] == 32


def test_missing_file_in_catalog(store, small_fleet, engine):
    items = discover([small_fleet])[:3]
    os.remove(items[0].path)
    summary = analyze_fleet(
        items, store, settings={}, engine=engine, analyze_recording=fake_analyze_file
    )
    assert (summary.done, summary.failed) == (2, 1)
    assert "no such file" in summary.errors[0]["error"]


@pytest.mark.parametrize("kind", STORE_KINDS)
def test_interrupt_then_resume(kind, small_fleet, store_factory, engine):
    items = discover([small_fleet])
    store = store_factory(kind)

    def stop_after_five(event):
        if event.summary.done == 5:
            raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        analyze_fleet(
            items,
            store,
            settings={},
            engine=engine,
            analyze_recording=fake_analyze_file,
            on_event=stop_after_five,
        )
    assert store.runs()[-1]["status"] == "interrupted"
    assert store.counts()["recordings"] == 5
    resumed = analyze_fleet(
        items, store, settings={}, engine=engine, analyze_recording=fake_analyze_file
    )
    assert (resumed.done, resumed.skipped) == (27, 5)
    assert _ok_sources(store) == sorted(i.path for i in items)
    if kind == "postgres":
        store.drop_all()
