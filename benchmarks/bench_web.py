"""Web benchmark: the fleet page's API response for a large store.

Run: ``python benchmarks/bench_web.py [--wheels 1000] [--days 100]``

Builds a synthetic SQLite store (``--wheels`` wheels, 125 trains × 8 axle
boxes for 1,000, one recording per wheel per day, one or two polygon orders
per channel) with bulk inserts straight into the store's tables (the write
path is not what is measured), then times with the FastAPI TestClient:

- ``cold``: the first ``/api/wheels`` after opening, which reads every
  observation and fits every trend (``fleet_histories``);
- ``warm``: ``/api/wheels`` again with the store unchanged (the snapshot is
  reused; the store's fingerprint is still queried each time) — the page
  reload the target "≤ 200 ms" is about;
- ``changed``: after one new recording is written (the snapshot is rebuilt).
"""

from __future__ import annotations

import argparse
import statistics
import tempfile
import time
import warnings
from datetime import datetime, timedelta
from pathlib import Path

import numpy as np
import sqlalchemy as sa


def build_store(path: Path, wheels: int, days: int, seed: int = 0) -> None:
    from polywheel.fleet.store import (
        channel_results_table,
        findings_table,
        open_store,
        recordings_table,
    )

    rng = np.random.default_rng(seed)
    positions = ("1L", "1R", "2L", "2R", "3L", "3R", "4L", "4R")
    start = datetime(2026, 1, 1, 8)
    with open_store(path) as st:
        run = st.start_run(settings={"config": {}}, settings_hash="h" * 64, engine="local",
                           workers=1, n_total=wheels * days, version="bench")  # fmt: skip
        recs, chans, finds = [], [], []
        rid = cid = 0
        for w in range(wheels):
            train, pos = f"T{w // 8 + 1:03d}", positions[w % 8]
            rate = rng.uniform(0.0001, 0.0005)
            a0 = rng.uniform(0.003, 0.02)
            order = int(rng.integers(8, 26))
            for d in range(days):
                rid += 1
                cid += 1
                recs.append({"id": rid, "content_hash": f"sha256:{rid}", "settings_hash": "h" * 64,
                             "source": f"/data/{train}/{d}/{pos}.h5",
                             "recorded_at": start + timedelta(days=d), "train": train, "car": "1",
                             "wheel": pos, "status": "ok", "error": None, "retryable": False,
                             "run_id": run, "analysed_at": start, "n_channels": 1})  # fmt: skip
                amp = a0 + rate * d + rng.normal(0, 0.0005)
                db = 20 * np.log10(max(amp, 1e-6) * 1e3 / np.sqrt(2))
                chans.append({"id": cid, "recording_id": rid, "channel": f"axlebox_{pos}",
                              "wheel_position": pos, "speed_kmh": 300.0, "polygon_detected": True,
                              "worst_severity": "medium"})  # fmt: skip
                finds.append({"recording_id": rid, "channel_result_id": cid,
                              "harmonic_order": order, "frequency_hz": 30.0 * order,
                              "amplitude_mm": float(amp), "roughness_db": float(db),
                              "acceleration_ms2": 5.0, "severity": "medium", "confidence": 1.0})  # fmt: skip
        with st.engine.begin() as conn:
            conn.execute(recordings_table.insert(), recs)
            conn.execute(channel_results_table.insert(), chans)
            conn.execute(findings_table.insert(), finds)
        st.update_run(run, status="finished", n_done=len(recs))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--wheels", type=int, default=1000)
    parser.add_argument("--days", type=int, default=100)
    parser.add_argument("--repeat", type=int, default=20)
    args = parser.parse_args()
    with warnings.catch_warnings():
        warnings.filterwarnings("ignore", message=".*httpx2.*")
        from fastapi.testclient import TestClient
    from polywheel.fleet.store import open_store
    from polywheel.web import create_app

    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "bench.db"
        t = time.perf_counter()
        build_store(path, args.wheels, args.days)
        print(
            f"store: {args.wheels} wheels x {args.days} days built in {time.perf_counter() - t:.1f} s"
        )
        app = create_app(str(path))
        client = TestClient(app)
        t = time.perf_counter()
        r = client.get("/api/wheels")
        cold = time.perf_counter() - t
        assert r.status_code == 200 and len(r.json()) == args.wheels
        warm = []
        for _ in range(args.repeat):
            t = time.perf_counter()
            r = client.get("/api/wheels")
            warm.append(time.perf_counter() - t)
        page = []
        for _ in range(5):
            t = time.perf_counter()
            client.get("/")
            page.append(time.perf_counter() - t)
        with open_store(path) as st, st.engine.begin() as conn:
            conn.execute(sa.text("UPDATE runs SET n_done = n_done + 1"))
        t = time.perf_counter()
        client.get("/api/wheels")
        changed = time.perf_counter() - t
        app.state.store.close()
    print(f"/api/wheels cold    {cold * 1e3:8.0f} ms (every trend fitted)")
    print(f"/api/wheels warm    {statistics.median(warm) * 1e3:8.1f} ms median of {args.repeat} "
          f"(max {max(warm) * 1e3:.1f} ms)")  # fmt: skip
    print(f"fleet page warm     {statistics.median(page) * 1e3:8.1f} ms median of 5")
    print(f"/api/wheels changed {changed * 1e3:8.0f} ms (store changed: snapshot rebuilt)")


if __name__ == "__main__":
    main()
