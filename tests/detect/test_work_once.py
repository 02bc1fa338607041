"""Work once per record (issue 28): one axle-position search per car, one angle resampling and one
order-spectrum transform per channel, however many stages and rules read them.

Truth: the pipeline's own calls, counted on a four-axle car with a common track on each rail
(the track cancellation and the record rules run, and every rule reads the channel's lines).
"""

from __future__ import annotations

from collections import Counter

from polywheel.detect import analyze

from .test_track_cancel import CFG, _rail_recording


def _counted(real, calls: list[int]):
    """``real``, with one entry appended to ``calls`` at each call."""

    def counted(*args, **kwargs):
        calls.append(1)
        return real(*args, **kwargs)

    return counted


def test_one_axle_search_one_resampling_and_one_transform_per_channel(monkeypatch):
    import polywheel.detect.geometry.record as record
    import polywheel.detect.lines as lines
    import polywheel.detect.orders as orders
    import polywheel.detect.rebuilt_records as rebuilt_records
    import polywheel.detect.track_cancel as track_cancel

    rec = _rail_recording(duration=2.0, polygons={"2L": (12, 1.0, 0.3)}, seed=3)
    n = rec.n_samples
    searches: list[int] = []
    search = _counted(record.measure_axle_positions, searches)
    monkeypatch.setattr(record, "measure_axle_positions", search)
    monkeypatch.setattr(track_cancel, "measure_axle_positions", search)
    resampled: list[int] = []
    real_resample = orders.angle_resample

    def resample(x, *args, **kwargs):
        resampled.append(x.size)
        return real_resample(x, *args, **kwargs)

    for mod in (orders, lines, rebuilt_records):  # the local-defect stage imports it from orders when it runs
        monkeypatch.setattr(mod, "angle_resample", resample)
    transforms: Counter[int] = Counter()
    reads: Counter[int] = Counter()
    real_whole = orders._whole_spectrum

    held = []  # the signals themselves: no id reused after one is let go

    def whole(signal):
        held.append(signal)
        reads[id(signal)] += 1
        if signal._spectrum is None:
            transforms[signal.values.size] += 1
        return real_whole(signal)

    monkeypatch.setattr(orders, "_whole_spectrum", whole)
    findings = analyze(rec, config=CFG)
    assert findings.geometry["wheelbase_m"]["source"] == "measured"  # the car's axles were placed
    assert len(searches) == 1
    assert resampled.count(n) == 8  # each whole record once (a track-cancelled residual is shorter)
    full = [size for size in transforms.elements() if size >= 0.99 * max(transforms)]
    assert len(full) == 8 and sum(transforms.values()) == len(reads)  # one transform per signal ...
    assert sum(reads.values()) > len(reads)  # ... read again by the roughness spectrum


def test_one_roughness_spectrum_per_reported_channel(monkeypatch):
    """``analyze`` builds each channel's roughness spectrum once, after the record rules (the channel stage
    leaves its inputs); ``analyze_channel`` alone still returns the spectrum itself."""
    import polywheel.detect.analysis as analysis
    import polywheel.detect.roughness as roughness
    from polywheel.detect import analyze_channel
    from polywheel.detect.roughness_types import RoughnessSpectrum

    rec = _rail_recording(duration=2.0, polygons={"2L": (12, 1.0, 0.3)}, seed=3)
    built: list[int] = []
    counted = _counted(roughness.roughness_spectrum, built)
    monkeypatch.setattr(roughness, "roughness_spectrum", counted)
    monkeypatch.setattr(analysis, "roughness_spectrum", counted)
    findings = analyze(rec, config=CFG)
    spectra = [c.roughness_spectrum for c in findings.channels if c.roughness_spectrum is not None]
    assert spectra and all(isinstance(rs, RoughnessSpectrum) for rs in spectra)
    assert len(built) == len(spectra)
    name = findings.channels[0].channel
    alone, _ = analyze_channel(rec.channels[name], fs=rec.fs, speed_mps=rec.speed_series(), radius_m=0.46,
                               config=CFG, channel=name, want_pictures=False)
    assert isinstance(alone.roughness_spectrum, RoughnessSpectrum)


def test_sizing_reads_the_table_once_per_segment_speed(monkeypatch):
    """A line's segments at one speed read the calibration table once (each segment's reading is the same
    number); segments at their own speeds read it once each, and every segment gets its own speed's value."""
    import numpy as np

    from polywheel.detect import AnalysisConfig, default_calibration
    from polywheel.detect.lines import LineCandidate
    from polywheel.detect.orders import AngleSignal
    from polywheel.detect.sizing import persistence_and_size

    cal = default_calibration()
    n_revs, spr = 48, 64
    revs = np.arange(n_revs * spr) / spr
    values = 0.5 * np.sin(2 * np.pi * 12 * revs) + 0.01 * np.random.default_rng(0).standard_normal(revs.size)
    line = LineCandidate(order=12.0, amplitude=0.5, floor=0.01, nearest=12, tolerance=0.1)
    cfg = AnalysisConfig(tf_picture=False)
    speeds = []
    real = type(cal).sensitivity_at
    monkeypatch.setattr(type(cal), "sensitivity_at", lambda self, o, v: speeds.append(v) or real(self, o, v))
    for speed in (np.full(revs.size, 70.0), np.linspace(60.0, 80.0, revs.size)):
        sig = AngleSignal(values=values, revs=revs, times=revs / 20.0, speed=speed, samples_per_rev=spr,
                          n_revs=n_revs)
        speeds.clear()
        want = cal.amplitude_mm(0.5, 12.0, 3.6 * float(np.mean(speed)))
        inversion = len(speeds)  # the amplitude's own reads
        speeds.clear()
        persistence, amp_mm, _ = persistence_and_size(sig, line, cfg, cal, 0.0)
        segments = n_revs // cfg.segment_revolutions
        seg_speeds = speed[: segments * cfg.segment_revolutions * spr].reshape(segments, -1).mean(axis=1)
        assert segments >= 4 and len(speeds) == len(set(seg_speeds.tolist())) + inversion
        assert persistence == 1.0 and amp_mm == want


def _track_period_searches(monkeypatch, spacings_m: tuple[float, ...]) -> tuple[list[tuple[float, ...]], float]:
    """The exclusions of each comb search ``resolve_geometry`` makes when the record's common lines are
    families at ``spacings_m`` (or at those times the nominal fastener spacing where negative), none a
    support family, and no comb is found; and that nominal spacing."""
    import numpy as np

    import polywheel.detect.geometry.record as record
    from polywheel.detect import AnalysisConfig
    from polywheel.detect.geometry.common_lines import TrackLine

    rec = _rail_recording(duration=1.0, polygons={}, seed=3)
    cfg, sources = AnalysisConfig(tf_picture=False, speed_from_fastener=False).with_geometry(rec.metadata)
    l0 = float(cfg.geometry.fastener_spacing_m)
    spaced = [s if s > 0 else -s * l0 for s in spacings_m]
    k = np.arange(64) / 10.0
    monkeypatch.setattr(record, "spatial_spectra", lambda *a, **kw: (k, np.ones(k.size), 0.0))
    monkeypatch.setattr(record, "track_lines", lambda *a, **kw: [
        TrackLine(spacing_m=s, frequency_hz=25.0 / s, snr=8.0, harmonic_snr=1.0, resolution=1e-3) for s in spaced])
    monkeypatch.setattr(record, "fastener_line", lambda lines: None)
    monkeypatch.setattr(record, "lone_support_line", lambda *a, **kw: None)
    monkeypatch.setattr(record, "measure_axle_positions", lambda *a, **kw: {})
    searches: list[tuple[float, ...]] = []

    def track_period(k, ratio, *, exclude_spacings_m=(), range_m=record.PERIOD_RANGE_M):
        searches.append(tuple(exclude_spacings_m))
        return None

    monkeypatch.setattr(record, "track_period", track_period)
    speed = np.full(rec.n_samples, 25.0)
    record.resolve_geometry(rec, speed, cfg, sources)
    return searches, l0


def test_one_comb_search_for_the_support_line_where_its_answer_is_the_same(monkeypatch):
    """No support family and no comb: the lone support line's comb search against the nominal spacing is
    the first search where that one excluded the nominal spacing alone (a common line at 5 m), so it is not
    made again; the track period's own search (its spacings in force) follows."""
    searches, l0 = _track_period_searches(monkeypatch, (5.0,))
    assert searches == [(l0,), (l0,)]
    # a family at twice the spacing: the first search left it out too; the second, against l0 alone, is made
    searches, l0 = _track_period_searches(monkeypatch, (5.0, -2.0))
    assert searches == [(l0, 2 * l0), (l0,), (l0, 2 * l0)]
