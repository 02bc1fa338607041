"""The work an analysis shares between its channels and stages is kept for that analysis only (issue 28).

Truth: the channels of one car share their time grid, speed and radius, so each reader after the first
finds the grid, the distance run, the spline's knots and the roughness bands already there; two cars at
two speeds share none of it, so two analyses at once give what each gives alone only if neither reads
the other's; and a cache let go leaves no object behind (a weak reference to it dies).
"""

from __future__ import annotations

import gc
import json
import threading
import weakref

import numpy as np
import pytest

import polywheel.detect.analysis_cache as analysis_cache
from polywheel.detect import AnalysisConfig, analyze
from polywheel.detect.analysis_cache import current_cache, keep, kept
from polywheel.detect.geometry.axles import distance_run
from polywheel.detect.orders import angle_resample

from .test_track_cancel import CFG, _rail_recording


def _text(findings) -> str:
    return json.dumps(findings.to_dict(), sort_keys=True, default=str)


def _spied(monkeypatch) -> list[weakref.ref]:
    """Weak references to every cache ``analyze`` opens."""
    made: list[weakref.ref] = []
    real = analysis_cache.AnalysisCache

    class Spied(real):  # type: ignore[misc, valid-type]
        def __init__(self) -> None:
            super().__init__()
            made.append(weakref.ref(self))

    monkeypatch.setattr(analysis_cache, "AnalysisCache", Spied)
    return made


def test_one_cache_per_analysis_read_by_its_channels_and_let_go_at_the_end(monkeypatch):
    made = _spied(monkeypatch)
    hits: dict[str, int] = {}
    real_hit = analysis_cache.AnalysisCache.hit

    def hit(self, slot):
        hits[slot] = hits.get(slot, 0) + 1
        real_hit(self, slot)

    monkeypatch.setattr(analysis_cache.AnalysisCache, "hit", hit)
    rec = _rail_recording(duration=2.0, polygons={"2L": (12, 1.0, 0.3)}, seed=3)
    # the whole records alone resampled (no track-cancelled residuals between them), in two threads
    findings = analyze(rec, config=AnalysisConfig(tf_picture=False, speed_from_fastener=False,
                                                  track_cancellation=False), workers=2)
    assert findings.geometry["wheelbase_m"]["source"] == "measured"
    assert len(made) == 1
    # 8 channels, one speed and radius: the first builds the grids and bands, the others read them (each of
    # the two threads may build its first one: the two start together)
    assert hits["orders.angle_times"] >= 6
    assert hits["transforms.spline_knots_and_points"] >= 6
    assert hits["roughness.band_layout"] >= 6
    assert hits["axles.distance_run"] >= 1  # the spatial spectra's, read by the axle search
    assert current_cache() is None
    gc.collect()
    assert made[0]() is None  # nothing holds the cache (or what it kept) after analyze returns


def test_two_analyses_in_two_threads_give_what_each_gives_alone(monkeypatch):
    cars = [_rail_recording(duration=2.0, polygons={"2L": (12, 1.0, 0.3)}, seed=3),
            _rail_recording(speed_kmh=250.0, duration=2.0, polygons={"3R": (9, 1.0, 0.0)}, seed=5)]
    alone = [_text(analyze(rec, config=CFG)) for rec in cars]
    assert alone[0] != alone[1]
    made = _spied(monkeypatch)
    start = threading.Barrier(2)
    together: list[str | None] = [None, None]
    errors: list[BaseException] = []

    def run(i: int) -> None:
        try:
            start.wait()
            together[i] = _text(analyze(cars[i], config=CFG))
        except BaseException as exc:  # reported below, not lost in the thread
            errors.append(exc)

    threads = [threading.Thread(target=run, args=(i,)) for i in range(2)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    assert not errors
    assert together == alone
    assert len(made) == 2
    gc.collect()
    assert all(ref() is None for ref in made)


def test_nothing_is_kept_outside_an_analysis():
    rng = np.random.default_rng(1)
    v = np.full(4000, 40.0)
    assert current_cache() is None
    keep("orders.angle_times", ("anything",))
    assert kept("orders.angle_times", lambda e: True) is None
    first, second = (angle_resample(rng.standard_normal(v.size), 2000.0, v, 0.46) for _ in range(2))
    assert first.times is not second.times and first.times.tobytes() == second.times.tobytes()
    d = distance_run(v, 2000.0)
    assert d is not None and distance_run(v, 2000.0) is not d
    with analysis_cache.analysis_cache() as cache:
        d = distance_run(v, 2000.0)
        assert distance_run(v.copy(), 2000.0) is d and cache.hits["axles.distance_run"] == 1
    assert len(cache) == 0 and current_cache() is None


@pytest.mark.parametrize("nested", [False, True])
def test_an_analysis_within_an_analysis_has_its_own_cache(nested):
    with analysis_cache.analysis_cache() as outer:
        keep("slot", 1)
        if nested:
            with analysis_cache.analysis_cache() as inner:
                assert kept("slot", lambda e: True) is None
                keep("slot", 2)
                assert inner is not outer
        assert kept("slot", lambda e: True) == 1


def test_a_decorated_function_opens_its_own_cache_at_every_call():
    @analysis_cache.with_analysis_cache
    def caches(again: bool) -> list:
        """The caches seen, this call's first."""
        return [current_cache()] + (caches(False) if again else [])

    first, second = caches(True), caches(False)
    assert all(c is not None for c in first + second)
    assert len({id(c) for c in first + second}) == 3  # a call within a call has its own too
    assert current_cache() is None
    assert caches.__name__ == "caches" and caches.__doc__ == "The caches seen, this call's first."
