"""One reader of lines off the boxes' angle signals (:mod:`polywheel.detect.signal_reads`).

``track_fixed`` read its lines with ``dft_complex``, the cross-box rules with ``dft_complex_grid``;
both now read through ``signal_reads``, which uses the grid. The findings stay the same because the
two give the same value bit for bit at each order; each box's signal is built once for all the reads.
"""

from __future__ import annotations

import math

import numpy as np

from polywheel.detect.orders import AngleSignal, dft_complex, dft_complex_grid


def _signal(n_revs: int, spr: int, seed: int, on_grid: bool) -> AngleSignal:
    rng = np.random.default_rng(seed)
    revs = np.arange(n_revs * spr) / spr
    if not on_grid:  # the same angles, not marked as the whole-revolution grid: the per-sample sums
        revs = revs + rng.uniform(-0.1, 0.1, revs.size) / spr
    values = 0.7 * np.cos(2 * math.pi * 12.3 * revs + 0.4) + 0.1 * rng.standard_normal(revs.size)
    return AngleSignal(values, revs if not on_grid else None, revs / 10.0, np.full(revs.size, 36.0), spr, n_revs)


def _definition(sig: AngleSignal, order: float) -> complex:
    """The Hann-weighted DFT at ``order``, summed sample by sample."""
    w = np.hanning(sig.values.size + 1)[:-1]
    x = (sig.values - sig.values.mean()) * w
    return complex(2.0 * np.sum(x * np.exp(-2j * math.pi * order * sig.revs)) / w.sum())


def test_the_grid_reader_gives_the_single_order_reader_value_bit_for_bit():
    for seed, (n_revs, spr, on_grid) in enumerate(((17, 256, True), (40, 64, True), (23, 128, False))):
        sig = _signal(n_revs, spr, seed, on_grid)
        orders = np.sort(np.random.default_rng(seed).uniform(1.0, 30.0, 25))
        got = dft_complex_grid(sig, orders)
        for o, z in zip(orders, got, strict=True):
            assert complex(z) == dft_complex(sig, float(o))
            assert abs(complex(z) - _definition(sig, float(o))) < 1e-12


def _box(n_revs: int, spr: int, seed: int, built: list[str], name: str):
    from polywheel.detect.evidence import ChannelEvidence

    def signal() -> AngleSignal:
        built.append(name)
        return _signal(n_revs, spr, seed, True)

    return ChannelEvidence(lines={}, mean_speed_kmh=36.0, signal=signal, samples=np.zeros(8), n_samples=n_revs * spr,
                           fs=1e4, rev_rate_hz=10.0, refined_orders={}, cancelled_max_order=0, distance_scale=None)


def test_a_box_is_built_once_for_its_reads_and_not_for_none():
    from polywheel.calibration.model import default_calibration
    from polywheel.detect.evidence import RecordEvidence
    from polywheel.detect.signal_reads import lines_at, read_lines

    built: list[str] = []
    chans = {"a": _box(17, 256, 1, built, "a"), "b": _box(17, 256, 2, built, "b")}
    ev = RecordEvidence(channels=chans, positions={}, radii=dict.fromkeys(chans, 0.46), axle_positions={},
                        calibration=default_calibration(), wheelbase_m=2.5)
    read_lines(ev, {"a": [12.3, 12.31, 7.0], "b": []})
    assert built == ["a"]
    got = lines_at(ev, {"a": [12.31, 12.3]})
    assert built == ["a"]  # read already: not built again
    assert abs(got["a"][12.3] - _definition(_signal(17, 256, 1, True), 12.3)) < 1e-12
    assert abs(abs(got["a"][12.3]) - 0.7) < 0.02  # the sinusoid's amplitude, on its order
    lines_at(ev, {"a": [12.3, 20.5]})
    assert built == ["a", "a"]  # an order not read before: one more build for it alone


def test_every_box_of_a_worn_car_is_built_at_most_once(monkeypatch):
    """The simulator's worn car of ``test_worn_radii_rails`` (a bogie pair read by ``track_fixed`` and
    the witnesses read by the attribution, on wheels up to 4 mm apart) with every signal rebuilt on
    each call: no box is built twice, and the findings are those of the signals kept."""
    from tests.detect.test_worn_radii_track import corrugated_worn_car

    from polywheel.detect import AnalysisConfig, analyze
    from polywheel.detect import analysis as analysis_module
    from polywheel.detect.evidence import ChannelEvidence

    rec = corrugated_worn_car(130.2, 14, 1395858, (459.004, 460.337, 461.597, 457.551, 457.714, 460.067,
                                                   461.013, 461.029))
    cfg = AnalysisConfig(tf_picture=False)
    kept = analyze(rec, config=cfg)
    builds: dict[int, int] = {}
    read = ChannelEvidence.angle_signal

    def counted(self: ChannelEvidence) -> AngleSignal:
        if callable(self.signal):
            builds[id(self)] = builds.get(id(self), 0) + 1
        return read(self)

    monkeypatch.setattr(analysis_module, "_KEEP_SIGNAL_MAX", 0)
    monkeypatch.setattr(ChannelEvidence, "angle_signal", counted)
    rebuilt = analyze(rec, config=cfg)
    assert len(builds) >= 4, builds  # boxes were read off their signals (else the test proves nothing)
    assert max(builds.values()) == 1, builds
    assert [c.orders for c in rebuilt.channels] == [c.orders for c in kept.channels]
    assert [c.excluded for c in rebuilt.channels] == [c.excluded for c in kept.channels]
