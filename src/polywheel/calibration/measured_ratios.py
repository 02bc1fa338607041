"""Cross-talk ratios measured on the calibration runs, in place of the fitted model's where they cover.

The ``crosstalk`` rule separates a bogie's lines with the calibration's ratios of the line a polygon
puts on the other axle boxes to its own. A model's ratios are poor on a vehicle it was not built
for: on the modal car model and the independent car model their RMS error is 0.13-0.23 of the
source's line (other wheel of the axle), 0.04-0.25 (other axle) and 0.02-0.07 (diagonal), and a
calibration fitted to measured amplitudes does no better (the amplitudes say nothing of the
ratios). Two wheels of one bogie with the same order are then mis-split by several dB.

The runs of ``calibrate --measured`` hold the ratios themselves: a measured order on a wheel that
no other wheel of its bogie carries in that run (no row of that order for them) is a lone source,
and the complex line of that order on each other box of the bogie over the source's is a measured
ratio at the line's frequency. That takes a wheel without a row of an order as free of it (the
measurement file's rows of a run are its wheels' measured orders); a wheel on which the analysis
of the run states that order as its own polygon (``stated``) is not, and its bogie's sample is
left out. Each box's line is its Hann-weighted DFT at that order in the
wheel's angle (:func:`polywheel.detect.orders.dft_complex`), as the rule reads it. A sample is
kept when the source's line stands :data:`MIN_SOURCE_SNR` over the spectrum beside it and no
ratio exceeds :data:`MAX_RATIO` (a wheel with an unmeasured polygon of that order would show one).

A ratio depends on the frequency, not on the speed or the order that make it (a linear vehicle and
track: on the modal car model a line at 61.2 Hz gives the same ratios from order 5 at 120 km/h and
order 3 at 200 km/h). So the samples of each relation (side, axle, diagonal; leading and trailing
axle and either side pooled) are interpolated in frequency: linearly (complex) between the two
samples around a cell's frequency, else the nearest one within :data:`BRACKET_OCTAVES` / 3; a cell
covered neither way keeps the model's ratio. How wide a gap between two samples may be read across
is chosen on the samples themselves (:func:`reach`): each is predicted from its neighbours and
from the model, and a gap width is read while the neighbours predict better than the model. On
our own simulator's vehicles, whose model is the fit's, that can be nowhere.
Measured on modal vehicles 0 and 2 from their 12 calibration runs (68 samples a relation), at 80
random cells, reading gaps of up to 0.15 / 0.4 / 1 octave: RMS error side 0.021 / 0.025 / 0.025 and
0.023 / 0.035 / 0.077, axle 0.06 / 0.073 / 0.072 and 0.009 / 0.012 / 0.018, where the model's is
0.17-0.18 (side) and 0.18-0.27 (axle).
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from polywheel._parallel import ordered_map
from polywheel.calibration.measurements import MeasurementRow
from polywheel.calibration.model import Calibration

__all__ = ["RatioSample", "RelationReach", "measure_ratio_samples", "ratio_at", "reach", "with_measured_ratios",
           "MIN_SOURCE_SNR", "MAX_RATIO", "BRACKET_OCTAVES", "WIDTH_BINS", "MIN_BIN_SAMPLES", "MIN_RATIO_UNCERTAINTY",
           "RELATIONS"]

#: A lone source's line must stand this far over the spectrum beside it (amplitude ratio).
MIN_SOURCE_SNR = 10.0
#: A sample with a ratio above this is left out: the other box carries a line of its own there.
MAX_RATIO = 1.0
#: Two samples around a cell's frequency interpolate it when within this many octaves of each other
#: (wider where :func:`reach` finds the relation's samples read across wider gaps better than the model).
BRACKET_OCTAVES = 0.15
#: Upper edges (octaves) of the gap widths :func:`reach` judges in turn.
WIDTH_BINS = (0.15, 0.3, 0.6, 1.0)
#: A width bin is judged on at least this many predictions.
MIN_BIN_SAMPLES = 3
#: The relations of a box to a source on its bogie (the ``crosstalk`` rule's).
RELATIONS = ("side", "axle", "diagonal")
#: A measured cell's ratio is not stated surer than this (absolute), whatever its samples' agreement.
MIN_RATIO_UNCERTAINTY = 0.02
#: Offsets (bins) beside a line at which the spectrum's floor is read.
_FLOOR_BINS = (-3.5, -2.5, -1.5, 1.5, 2.5, 3.5)


@dataclass(frozen=True)
class RatioSample:
    """One measured ratio: the line of a lone source's order on another box of its bogie over its own."""

    frequency_hz: float
    relation: str
    ratio: complex
    recording: str
    wheel: str
    order: int
    speed_kmh: float
    #: The source's axle in its bogie: 0 leading (axles 1, 3), 1 trailing (2, 4).
    place: int


def _relation(source: Any, box: Any) -> str | None:
    """The relation of ``box`` to ``source`` (WheelPositions) on one bogie
    (:func:`polywheel.detect.rules.crosstalk.relation`), or ``None`` off it or for the source itself."""
    from polywheel.detect.rules.crosstalk import relation

    if (source.axle - 1) // 2 != (box.axle - 1) // 2 or (source.axle, source.side) == (box.axle, box.side):
        return None
    return relation(box, source)


def _measure_one(
    job: tuple[Path, str, list[tuple[str, int]], Mapping[str, Any], Mapping[str, set[int]]],
) -> list[RatioSample]:
    """The samples of one recording: ``job`` is (path, its text, its measured (channel, order)s, reader
    options, channel -> the orders the analysis states as its own)."""
    from polywheel.detect.orders import angle_resample, dft_complex
    from polywheel.io.loading import load_for_analysis

    path, text, measured, options, stated = job
    rec, _warnings = load_for_analysis(path, **options)
    positions = dict(rec.positions)
    speed = rec.speed_series()
    mean_speed = float(np.mean(speed))
    signals: dict[str, Any] = {}

    def radius(name: str) -> float:
        given = rec.wheel_radius
        return float(given[name]) if isinstance(given, Mapping) else float(given)

    def signal(name: str) -> Any:
        if name not in signals:
            signals[name] = angle_resample(np.asarray(rec.channels[name], dtype=np.float64), rec.fs, speed,
                                           radius(name))
        return signals[name]

    carried = {(positions[c].axle, positions[c].side, n) for c, n in measured if c in positions}
    out: list[RatioSample] = []
    for channel, n in measured:
        src = positions.get(channel)
        if src is None:
            continue
        boxes = {name: rel for name, pos in positions.items() if (rel := _relation(src, pos)) is not None}
        if not boxes or any((positions[b].axle, positions[b].side, n) in carried or n in stated.get(b, ())
                            for b in boxes):
            continue  # another wheel of the bogie carries the order (measured, or stated): not a lone source
        sig = signal(channel)
        own = dft_complex(sig, float(n))
        floor = float(np.median([abs(dft_complex(sig, n + d / sig.n_revs)) for d in _FLOOR_BINS]))
        if not abs(own) >= MIN_SOURCE_SNR * floor or abs(own) == 0.0:
            continue
        ratios = {rel: dft_complex(signal(box), n * radius(box) / radius(channel)) / own  # the source's frequency
                  for box, rel in boxes.items()}
        if max(abs(v) for v in ratios.values()) > MAX_RATIO:
            continue
        f = n * mean_speed / (2.0 * math.pi * radius(channel))
        place = (src.axle - 1) % 2
        out += [RatioSample(f, rel, complex(v), text, str(src), int(n), mean_speed * 3.6, place)
                for rel, v in ratios.items()]
    return out


def measure_ratio_samples(
    rows: Sequence[MeasurementRow],
    *,
    config: Any = None,
    source: str | Path = "measurements",
    workers: int = 1,
    read_options: Mapping[str, Any] | None = None,
    stated: Mapping[tuple[Path, str], set[int]] | None = None,
) -> list[RatioSample]:
    """The cross-talk ratios the measured runs show: every lone source's, on every other box of its bogie.

    Parameters
    ----------
    rows : sequence of MeasurementRow
        From :func:`polywheel.calibration.measurements.read_measurements` (checked as
        :func:`~polywheel.calibration.pairs.collect_pairs` checks them).
    config : AnalysisConfig, optional
        For the reader's order range (default ``AnalysisConfig()``).
    source : str or path
        The measurement file, for messages.
    workers : int
        Processes reading recordings.
    read_options : mapping, optional
        Reader options, as :func:`~polywheel.calibration.pairs.collect_pairs` takes them.
    stated : mapping, optional
        (recording, channel) -> the orders the analysis states as that wheel's own polygon
        (``collect_pairs(stated=...)``): a bogie with another wheel stating the order gives no sample.

    Returns
    -------
    list of RatioSample
        In the recordings' order.
    """
    from polywheel.calibration.pairs import _channel_of, _channels, _file_options
    from polywheel.detect.config import AnalysisConfig

    cfg = config or AnalysisConfig()
    paths = list(dict.fromkeys(r.recording for r in rows))
    jobs = []
    for p in paths:
        info = _channels(p, cfg, read_options)
        text = next(r.recording_text for r in rows if r.recording == p)
        measured = []
        for r in rows:
            if r.recording != p:
                continue
            channel = _channel_of(r, info, source)
            resolved = r.resolved(info[channel][1], source)
            assert resolved.order is not None
            measured.append((channel, int(resolved.order)))
        own = {channel: set(orders) for (path, channel), orders in (stated or {}).items() if path == p}
        jobs.append((p, text, measured, _file_options(p, cfg, read_options), own))
    return [s for found in ordered_map(_measure_one, jobs, workers) for s in found]


def _by_relation(samples: Sequence[RatioSample]) -> dict[str, list[RatioSample]]:
    """Relation -> its samples, sorted by frequency."""
    return {rel: sorted((s for s in samples if s.relation == rel), key=lambda s: s.frequency_hz) for rel in RELATIONS}


def _arrays(chosen: Sequence[RatioSample]) -> tuple[np.ndarray, np.ndarray]:
    return (np.array([s.frequency_hz for s in chosen], dtype=float),
            np.array([s.ratio for s in chosen], dtype=complex))


def ratio_at(freqs: np.ndarray, ratios: np.ndarray, f: float,
             max_octaves: float = BRACKET_OCTAVES) -> tuple[complex, float] | None:
    """The measured ratio at ``f`` from samples at ``freqs`` (sorted, > 0) and the width (octaves) of
    the samples it is read between (0 for the nearest one), or ``None`` where none covers it.

    Between the two samples around ``f`` when they lie within ``max_octaves`` of each other (linear,
    complex), else the nearest within :data:`BRACKET_OCTAVES` / 3.
    """
    if freqs.size == 0 or not f > 0:
        return None
    above = int(np.searchsorted(freqs, f))
    if 0 < above < freqs.size:
        lo, hi = float(freqs[above - 1]), float(freqs[above])
        width = math.log2(hi / lo)
        if width <= max_octaves:
            t = (f - lo) / (hi - lo) if hi > lo else 0.0
            return complex(ratios[above - 1] * (1.0 - t) + ratios[above] * t), width
    nearest = int(np.argmin(np.abs(np.log2(freqs / f))))
    if abs(math.log2(freqs[nearest] / f)) <= BRACKET_OCTAVES / 3.0:
        return complex(ratios[nearest]), 0.0
    return None


@dataclass(frozen=True)
class RelationReach:
    """How far one relation's samples are read: the widths accepted and their error (see :func:`reach`)."""

    max_octaves: float  #: 0: the samples are not used (the model's ratios are better even between close ones)
    bin_edges: tuple[float, ...]  #: upper edges (octaves) of the accepted width bins
    bin_rms: tuple[float, ...]  #: RMS error of a ratio read between two samples that far apart, per bin
    model_rms: float | None  #: the model's RMS error at the samples predicted


def reach(chosen: Sequence[RatioSample], model: Sequence[complex]) -> RelationReach:
    """How wide a gap between one relation's samples may be read across, chosen on its samples.

    Each inner sample is predicted from its two neighbours (leave one out: a gap of the width of
    theirs) and from the model (``model``, the fitted calibration's ratio at each sample). The
    widths are binned by :data:`WIDTH_BINS`; in order of width, a bin holding at least
    :data:`MIN_BIN_SAMPLES` predictions is accepted while their RMS error is under the model's at the
    same samples (one holding fewer is judged with the next). The first bin failing ends the reach: a
    gap wider than its lower edge keeps the model.
    """
    freqs, ratios = _arrays(chosen)
    widths, err_interp, err_model = [], [], []
    for i in range(1, freqs.size - 1):
        lo, hi = freqs[i - 1], freqs[i + 1]
        t = (freqs[i] - lo) / (hi - lo) if hi > lo else 0.5
        guess = ratios[i - 1] * (1.0 - t) + ratios[i + 1] * t
        widths.append(math.log2(hi / lo))
        err_interp.append(abs(guess - ratios[i]))
        err_model.append(abs(model[i] - ratios[i]))
    w, ei, em = np.array(widths), np.array(err_interp), np.array(err_model)
    edges: list[float] = []
    rms: list[float] = []
    lower = 0.0
    for upper in WIDTH_BINS:
        inside = (w > lower) & (w <= upper) if lower > 0 else (w <= upper)
        lower = upper
        if inside.sum() < MIN_BIN_SAMPLES:
            continue  # too few gaps this wide to judge: judged with the next wider bin
        r_interp, r_model = math.sqrt(float(np.mean(ei[inside] ** 2))), math.sqrt(float(np.mean(em[inside] ** 2)))
        if not r_interp < r_model:
            break
        edges.append(upper)
        rms.append(round(r_interp, 4))
    model_rms = round(math.sqrt(float(np.mean(em ** 2))), 4) if em.size else None
    return RelationReach(edges[-1] if edges else 0.0, tuple(edges), tuple(rms), model_rms)


def _model_ratio(cal: Calibration, table: Mapping[tuple[int, str], np.ndarray], sample: RatioSample) -> complex:
    """The calibration's ratio (``table``: its :func:`~polywheel.detect.rules.crosstalk.crosstalk_table`)
    in ``sample``'s relation and place at its frequency and speed."""
    from polywheel.detect.rules.crosstalk import table_at

    n_cal = sample.frequency_hz * 2.0 * math.pi * cal.wheel_radius_m / (sample.speed_kmh / 3.6)
    return table_at(table[(sample.place, sample.relation)], n_cal, sample.speed_kmh, cal.speeds_kmh)


def with_measured_ratios(cal: Calibration, samples: Sequence[RatioSample]) -> Calibration:
    """``cal`` with its cross-talk table's cells replaced by the measured ratios where they cover them.

    A cell (order ``n``, speed ``v``) is at frequency ``n v / (2 pi R_cal)``; it is read from the
    samples of each relation within that relation's :func:`reach` (chosen against ``cal``'s own
    ratios at the samples). Without a table or samples ``cal`` is returned as it is. The result's
    ``metadata["crosstalk_measured"]`` says, per relation, how many samples, how far they are read
    (``reach``: the widths accepted and their RMS error, the model's error at the samples), the
    cells replaced, and each cell's ratio uncertainty (``uncertainty[relation]``, n_orders x
    n_speeds: the RMS error of its width's bin where measured, not under
    :data:`MIN_RATIO_UNCERTAINTY`; :data:`~polywheel.detect.rules.crosstalk.RATIO_UNCERTAINTY`
    elsewhere), which the ``crosstalk`` rule reads.
    """
    from polywheel.detect.rules.crosstalk import RATIO_UNCERTAINTY, TABLE_BOXES, crosstalk_table

    ct = cal.metadata.get("crosstalk")
    model = crosstalk_table(cal)
    if not samples or not ct or model is None:
        return cal
    by_rel = _by_relation(samples)
    f = cal.orders[:, None] * cal.speeds_kmh[None, :] / 3.6 / (2.0 * math.pi * cal.wheel_radius_m)
    table = {src: dict(ct[src]) for src in ct}
    cells = dict.fromkeys(RELATIONS, 0)
    reaches: dict[str, dict[str, Any]] = {}
    uncertainty: dict[str, list[list[float]]] = {}
    for rel in RELATIONS:
        chosen = by_rel[rel]
        how = reach(chosen, [_model_ratio(cal, model, s) for s in chosen])
        reaches[rel] = {"max_octaves": how.max_octaves, "bin_edges": list(how.bin_edges),
                        "bin_rms": list(how.bin_rms), "model_rms": how.model_rms}
        sd = np.full(f.shape, RATIO_UNCERTAINTY[rel])
        if how.max_octaves > 0:
            freqs, ratios = _arrays(chosen)
            read = [[ratio_at(freqs, ratios, float(x), how.max_octaves) for x in row] for row in f]
            mask = np.array([[v is not None for v in row] for row in read])
            cells[rel] = int(mask.sum())
            for src, boxes in TABLE_BOXES.items():
                box = boxes[rel]
                re = np.asarray(ct[src][box]["re"], dtype=float).copy()
                im = np.asarray(ct[src][box]["im"], dtype=float).copy()
                for (i, j) in zip(*np.nonzero(mask), strict=True):
                    value = read[i][j]
                    assert value is not None
                    re[i, j], im[i, j] = round(value[0].real, 5), round(value[0].imag, 5)
                    k = min(int(np.searchsorted(how.bin_edges, value[1])), len(how.bin_rms) - 1)
                    sd[i, j] = max(how.bin_rms[k], MIN_RATIO_UNCERTAINTY)
                table[src][box] = {"re": re.tolist(), "im": im.tolist()}
        uncertainty[rel] = sd.round(4).tolist()
    metadata = dict(cal.metadata)
    metadata["crosstalk"] = table
    metadata["crosstalk_measured"] = {
        "samples": {rel: len(by_rel[rel]) for rel in RELATIONS},
        "cells": cells,
        "frequency_hz": [round(float(min(s.frequency_hz for s in samples)), 1),
                         round(float(max(s.frequency_hz for s in samples)), 1)],
        "reach": reaches,
        "uncertainty": uncertainty,
    }
    return dataclasses.replace(cal, metadata=metadata)
