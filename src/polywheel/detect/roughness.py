"""The wheel's roughness spectrum: one-third-octave wavelength bands, dB re 1 µm, against a limit curve.

A wheel's radius deviation is periodic in its rotation angle, so all of it sits
at the integer orders ``n`` (wavelength ``2 pi R / n``). The record spans a
whole number of revolutions, so the Hann-windowed order spectrum reads each
integer order on its own bin, without leakage from the other orders. Each
order's line is read through the calibration as a continuous function of
order (:meth:`~polywheel.calibration.model.Calibration.amplitude_mm` at the
calibration's order of the same frequency, the same reading as the severity
stage), *every* order, whether or not it passed the detection threshold; the
orders kept as polygons take the size the severity stage gave them.

A band's level is the energy sum of its orders: ``L = 10 log10(sum a_n^2 / 2 / (1 µm)^2)``
(``a_n / sqrt 2`` the rms of a sine of amplitude ``a_n``), so a single
polygon of amplitude ``a`` reads ``20 log10(a / sqrt 2 / 1 µm)`` in its band,
the level of :func:`~polywheel.detect.severity.roughness_level_db`.

- ``floor_db``: the same sum for the noise alone: the running-median floor
  of the order spectrum at each order (``E|A|^2 = median^2 / ln 2`` for a
  Rayleigh amplitude) read through the same calibration. A band whose level
  noise alone would reach in more than 0.1 % of bands (chi-square with two
  degrees of freedom per order, :func:`at_floor_margin_db`: 8.4 dB above the
  floor for one order, 2.6 dB for twenty) is ``at_floor``: its level is an
  upper bound, the wheel's roughness there is not measured.
- ``uncertainty_db``: the calibration's RMS error at the band's orders
  (power-weighted, widened beyond the calibration's table,
  :meth:`~polywheel.calibration.model.Calibration.uncertainty_db`) and the
  scatter of the noise power over the band's ``m`` orders
  (``10 log10(1 + N / (sqrt(m) P))``), in quadrature.
- Lines the rules gave to the track or a neighbour (every rule but
  ``threshold``, which judges a small polygon, and ``observable_band``) are
  left out when they sit on an integer order's bin (within the Hann main
  lobe, :data:`MAIN_LOBE_BINS`: the cross-talk and track lines): that order
  is counted at the noise floor instead, and ``excluded_lines`` says which
  order, which rule and which band. An excluded line between the orders
  (fastener passing at 4.45, a sideband) never enters the on-bin readings.
- Bands: the nominal one-third-octave centres (ISO 266 / IEC 61260 base-10
  preferred numbers), edges ``10^((k -+ 0.5)/10)``, from the band holding
  order 1 (the circumference) to the shortest band whose orders all lie
  below the record's observable band (``0.4 fs``). A band between them that
  holds no integer order of this wheel (1.25 m on a 0.46 m wheel) has no
  level and is listed in ``bands_without_orders_m``.
"""

from __future__ import annotations

import functools
import math
from collections.abc import Iterator, Sequence
from dataclasses import dataclass, replace
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from polywheel._median import median
from polywheel.detect.analysis_cache import keep, kept
from polywheel.detect.limit_curves import LimitCurve, resolve_limit_curve
from polywheel.detect.roughness_types import RoughnessLines, RoughnessSpectrum

if TYPE_CHECKING:
    from polywheel.calibration.model import Calibration
    from polywheel.detect.config import AnalysisConfig
    from polywheel.detect.findings import ChannelFindings, ExcludedLine, OrderFinding
    from polywheel.detect.lines import LineTable

__all__ = [
    "RoughnessLines",
    "RoughnessSpectrum",
    "WHEEL_RULES",
    "AT_FLOOR_PROBABILITY",
    "MAIN_LOBE_BINS",
    "at_floor_margin_db",
    "third_octave_bands",
    "roughness_lines",
    "roughness_spectrum",
    "finish_roughness",
    "PendingRoughness",
    "limit_curve_for",
    "over_limit_line",
]

#: Rules whose excluded lines are still the wheel's (a polygon under the size threshold, a line above
#: the observable band): every other rule's lines are the track's or a neighbour's, left out.
WHEEL_RULES: frozenset[str] = frozenset({"threshold", "observable_band"})
#: A band is ``at_floor`` when noise alone reaches its level in more than this fraction of bands.
AT_FLOOR_PROBABILITY = 1e-3
#: An excluded line this close (bins of the order spectrum: the Hann main lobe) to an integer order
#: is on that order's bin; farther away it does not enter the order's on-bin reading at all.
MAIN_LOBE_BINS = 2.0
#: Preferred mantissas of the one-third-octave series (ISO 266 R10), index k mod 10 of 10^(k/10).
_NOMINAL = (1.0, 1.25, 1.6, 2.0, 2.5, 3.15, 4.0, 5.0, 6.3, 8.0)


def third_octave_bands(longest_m: float, shortest_m: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Nominal centres and exact edges (m) of the base-10 one-third-octave bands covering a range.

    Returns ``(nominal, lower_edge, upper_edge)``, longest band first: every band whose
    exact centre ``10^(k/10)`` lies within ``[shortest_m, longest_m]`` widened by half a band.

    Examples
    --------
    >>> nominal, lo, hi = third_octave_bands(0.44, 0.09)
    >>> nominal.tolist()
    [0.4, 0.315, 0.25, 0.2, 0.16, 0.125, 0.1]
    >>> round(float(lo[4]), 4), round(float(hi[4]), 4)  # the 16 cm band
    (0.1413, 0.1778)
    """
    if not (0 < shortest_m <= longest_m and math.isfinite(longest_m)):
        raise ValueError(f"band range must be 0 < shortest <= longest, was {shortest_m!r}, {longest_m!r}")
    k_hi = math.floor(10 * math.log10(longest_m) + 0.5)
    k_lo = math.ceil(10 * math.log10(shortest_m) - 0.5)
    ks = np.arange(k_hi, k_lo - 1, -1)
    nominal = np.array([round(_NOMINAL[k % 10] * 10.0 ** (k // 10), 6) for k in ks])
    return nominal, 10.0 ** ((ks - 0.5) / 10), 10.0 ** ((ks + 0.5) / 10)


@functools.lru_cache(maxsize=256)
def at_floor_margin_db(n_orders: int) -> float:
    """How far (dB) above its floor noise alone lifts a band of ``n_orders`` orders in
    :data:`AT_FLOOR_PROBABILITY` of bands.

    Each order's noise power is exponential (a complex Gaussian bin), so a band's is
    chi-square with ``2 m`` degrees of freedom over its mean ``2 m``.

    Examples
    --------
    >>> round(at_floor_margin_db(1), 2)  # -ln(1e-3) = 6.91 times the mean power
    8.39
    >>> round(at_floor_margin_db(20), 2)
    2.64
    """
    from scipy.stats import chi2

    m = max(1, int(n_orders))
    return float(10.0 * math.log10(chi2.isf(AT_FLOOR_PROBABILITY, 2 * m) / (2 * m)))


@functools.lru_cache(maxsize=16)
def _cached_curve(spec: str, mtime_ns: int) -> LimitCurve:
    return resolve_limit_curve(spec)


def limit_curve_for(spec: str | None) -> LimitCurve:
    """The limit curve a ``limit_curve`` setting names (cached per file and modification time).

    Raises
    ------
    ValueError
        On an unknown name or a bad file (one line naming it).
    """
    if spec is None or spec == "":
        return resolve_limit_curve(None)
    if not isinstance(spec, str):
        raise ValueError(f"limit_curve must be a curve name or a CSV file's path, was {spec!r}")
    p = Path(spec)
    mtime = p.stat().st_mtime_ns if p.is_file() else 0
    return _cached_curve(str(spec), mtime)


def roughness_lines(
    table: LineTable,
    cal: Calibration,
    radius_m: float,
    mean_speed_kmh: float,
    n_observable: int,
    cfg: AnalysisConfig,
) -> RoughnessLines | None:
    """Every integer order's line of one channel, read through the calibration (``None``: no order observable).

    The orders the track-cancelled view covers are read from it (as the lines are).
    """
    from polywheel.calibration.reading import extrapolated_orders

    spec, floor = table.spectrum, table.floor
    n_revs = spec.n_revs
    n_top = int(n_observable)
    if n_top < 1 or n_revs < 1:
        return None
    if n_top * n_revs >= spec.amplitude.size:  # the lines' spectrum stops at the searched orders
        acc, flo = integer_order_lines(table.signal, n_top, cfg.floor_window_orders)
        n_top = acc.size
        orders = np.arange(1, n_top + 1)
    else:
        orders = np.arange(1, n_top + 1)
        acc = spec.amplitude[orders * n_revs].astype(np.float64)
        flo = floor[orders * n_revs].astype(np.float64)
    cancelled = table.cancelled
    if cancelled is not None:
        for n, (z, f) in cancelled.lines().items():
            if 1 <= n <= n_top:
                acc[n - 1], flo[n - 1] = abs(z), f
    n_cal = np.clip(orders * cal.wheel_radius_m / radius_m, cal.orders[0], cal.orders[-1])
    # the table's reading (Calibration.sensitivity_at) for every order at once: the speed column
    # first (clamped to the table), then linear in order
    sens = np.interp(n_cal, cal.orders.astype(np.float64), cal.sensitivity_column(mean_speed_kmh))
    amp = acc / sens
    if cal.large_amplitude is not None:  # past the linear limit the table's curve inverts the line
        for i in np.flatnonzero(amp > cal.large_amplitude.linear_limit_mm).tolist():
            amp[i] = cal.amplitude_mm(float(acc[i]), float(n_cal[i]), mean_speed_kmh)
    noise = flo / math.sqrt(math.log(2.0)) / sens
    unc = np.array(_uncertainty_db([float(n) * cal.wheel_radius_m / radius_m for n in orders.tolist()], cal,
                                   mean_speed_kmh))
    extra = extrapolated_orders(orders, radius_m, mean_speed_kmh, cal)
    return RoughnessLines(
        orders=orders, amplitude_mm=amp, noise_mm=noise, uncertainty_db=unc, extrapolated=extra,
        radius_m=float(radius_m), tolerance=MAIN_LOBE_BINS / n_revs,
    )


#: The analysis cache's slot of :func:`_uncertainty_db`: the channels of one record read the same orders
#: at one speed.
_UNCERTAINTY_SLOT = "roughness.uncertainty_db"


def _uncertainty_db(orders: list[float], cal: Calibration, speed_kmh: float) -> list[float]:
    """``cal.uncertainty_db_at_orders(orders, speed_kmh)``, the analysis's last one kept (the same values).

    What it reads of the calibration (the provenance it reports, whether its file gives the
    uncertainty, the wheel radius) is part of the key, so a changed calibration is read again.
    """
    key = (tuple(orders), float(speed_kmh), repr(cal.provenance), "uncertainty_db" in cal.metadata,
           cal.wheel_radius_m)
    got = kept(_UNCERTAINTY_SLOT, lambda e: e[0] is cal and e[1] == key)
    if got is not None:
        return got[2]
    values = cal.uncertainty_db_at_orders(orders, speed_kmh)
    keep(_UNCERTAINTY_SLOT, (cal, key, values))
    return values


#: Above ``orders._ORDER_DIRECT_MAX`` angle samples the order spectrum's bins are computed this many
#: at a time (one pass over the record's pieces per block), only their amplitudes kept.
_ROUGHNESS_BIN_BLOCK = 1 << 21


def integer_order_lines(signal: Any, n_top: int, window_orders: float) -> tuple[np.ndarray, np.ndarray]:
    """The order spectrum's amplitude and noise floor at the integer orders ``1..n_top`` of ``signal``.

    The values of ``order_spectrum(signal, max_order=n_top + 2)`` and of its
    :func:`~polywheel.detect.lines.noise_floor` (the running median, ``nearest``
    at the ends) at the bins ``n * n_revs``, without the whole spectrum's
    complex, amplitude and floor arrays: the floor is the median of the window
    around each integer order only, and a long signal's bins are computed a
    block at a time (:data:`_ROUGHNESS_BIN_BLOCK`), the amplitudes of only the
    bins the windows need kept. The orders stop where the spectrum does
    (``n_top`` may shrink).

    Returns
    -------
    (amplitude, floor) : two arrays of the orders ``1..n``, ``n <= n_top``
    """
    from polywheel.detect import orders as _orders
    from polywheel.detect.lines import _MIN_FLOOR_BINS

    n_revs = int(signal.n_revs)
    max_order = n_top + 2.0
    values = signal.values
    long_path = values.size > _orders._ORDER_DIRECT_MAX
    if long_path:
        n_bins = values.size // 2 + 1
        # the kept bins k / n_revs <= max_order, as orders._order_spectrum_band rounds them
        k_max = min(n_bins - 1, int(math.floor(max_order * n_revs)))
        while k_max + 1 < n_bins and (k_max + 1) / n_revs <= max_order:
            k_max += 1
        while k_max >= 0 and k_max / n_revs > max_order:
            k_max -= 1
        amp_all = None
    else:
        amp_all = _orders.order_spectrum(signal, max_order=max_order).amplitude
        k_max = amp_all.size - 1
    n_top = min(n_top, k_max // n_revs)
    size = max(_MIN_FLOOR_BINS, int(round(window_orders / (1.0 / n_revs))) | 1)
    half = size // 2
    lo = max(0, min(n_revs - half, k_max))
    hi = min(k_max, n_top * n_revs + half)
    # (first bin, amplitudes or complex bins) in order of bin
    blocks = [(lo, amp_all[lo : hi + 1])] if amp_all is not None else _band_bins(values, lo, hi)
    tiny = np.finfo(float).tiny
    centres = np.arange(1, n_top + 1) * n_revs
    acc, flo = np.empty(n_top), np.empty(n_top)
    offsets = np.arange(-half, half + 1)
    # a running buffer of amplitudes: bins start .. start + fill - 1, from the next window's start on
    buf = np.empty(min(hi - lo + 1, _ROUGHNESS_BIN_BLOCK + size + 1) if amp_all is None else 0)
    start, fill, i = lo, 0, 0
    for _first, block in blocks:
        if amp_all is not None:
            buf, fill = block, block.size
        else:
            np.abs(block, out=buf[fill : fill + block.size])
            fill += block.size
        del block
        end = start + fill
        # the orders whose whole window is in the buffer: their medians in one call (row by row, the same values)
        j = i + int(np.searchsorted(np.minimum(centres[i:] + half, k_max), end, side="left"))
        if j > i:
            ks = centres[i:j]
            acc[i:j] = buf[ks - start]
            windows = buf[np.clip(ks[:, None] + offsets, 0, k_max) - start]
            np.maximum(median(windows, axis=1), tiny, out=flo[i:j])
            i = j
        if i < n_top and amp_all is None:
            drop = max(0, min(centres[i] - half, end) - start)
            buf[: fill - drop] = buf[drop:fill].copy()
            start, fill = start + drop, fill - drop
    return acc[:i], flo[:i]


def _band_bins(values: np.ndarray, lo: int, hi: int) -> Iterator[tuple[int, np.ndarray]]:
    """The order spectrum of a long angle record at the bins ``lo..hi`` (``orders._order_spectrum_band``'s
    complex values, bin by bin): ``(first bin, bins)``, :data:`_ROUGHNESS_BIN_BLOCK` bins per pass over the
    record's pieces."""
    from polywheel.detect.decimated_dft import band_pieces, decimated_dft, hann_piece

    n = values.size
    pieces = band_pieces(n)
    piece = hann_piece(values, pieces)
    for a in range(lo, hi + 1, _ROUGHNESS_BIN_BLOCK):
        ks = np.arange(a, min(a + _ROUGHNESS_BIN_BLOCK, hi + 1))
        spec, wsum = decimated_dft(piece, n, pieces, ks)
        del ks
        spec *= 2.0
        spec /= wsum
        yield a, spec
        del spec


_BandLayout = tuple[np.ndarray, list[int], list[float], list[np.ndarray], list[tuple[int, ...]], dict[int, float]]
#: The analysis cache's slot of :func:`_band_layout` (the wheels of a car share their orders and radius).
_LAYOUT_SLOT = "roughness.band_layout"


def _band_layout(orders: np.ndarray, radius_m: float) -> _BandLayout:
    """The one-third-octave bands of a wheel's ``orders``: the nominal centres, the covered bands (indices),
    the nominal centres of those with no order, each covered band's orders (indices of ``orders``, and the
    orders themselves), and each covered order's band (nominal centre).

    Within an analysis the last layout is kept (its index arrays read-only) for the next wheel of the
    same orders and radius.
    """
    arr = np.asarray(orders)
    key = (float(radius_m), arr.dtype.str + arr.tobytes().hex())
    got = kept(_LAYOUT_SLOT, lambda e: e[0] == key)
    if got is not None:
        return got[1]
    circumference = 2.0 * math.pi * radius_m
    lam_orders = circumference / orders
    nominal, lo, hi = third_octave_bands(circumference, float(lam_orders[-1]))
    top = int(orders[-1])
    bands: list[int] = []
    empty: list[float] = []
    members: list[np.ndarray] = []
    for b in range(nominal.size):
        inside = np.flatnonzero((lam_orders >= lo[b]) & (lam_orders < hi[b]))
        # a band whose shortest wavelength needs an order above the observable ones is not covered
        if math.floor(circumference / lo[b]) > top:
            continue
        if inside.size == 0:
            empty.append(float(nominal[b]))
            continue
        inside.flags.writeable = False
        bands.append(b)
        members.append(inside)
    nominal.flags.writeable = False
    order_tuples = [tuple(int(n) for n in orders[idx]) for idx in members]
    band_of = {n: float(nominal[b]) for b, ns in zip(bands, order_tuples, strict=True) for n in ns}
    layout = (nominal, bands, empty, members, order_tuples, band_of)
    keep(_LAYOUT_SLOT, (key, layout))
    return layout


def roughness_spectrum(
    lines: RoughnessLines,
    limit: LimitCurve,
    *,
    kept: Sequence[OrderFinding] = (),
    excluded: Sequence[ExcludedLine] = (),
) -> RoughnessSpectrum:
    """The one-third-octave spectrum of one wheel from its lines (see the module docstring).

    Parameters
    ----------
    lines : RoughnessLines
    limit : LimitCurve
    kept : sequence of OrderFinding
        The polygon orders found: their ``amplitude_mm`` replaces the order's plain reading.
    excluded : sequence of ExcludedLine
        The lines the rules excluded; those of rules other than :data:`WHEEL_RULES`
        are left out (the order counted at its noise floor).
    """
    a = lines.amplitude_mm.copy()
    noise = lines.noise_mm
    index = {int(n): i for i, n in enumerate(lines.orders)}
    for o in kept:
        if o.order in index:
            a[index[o.order]] = o.amplitude_mm
    removed: list[tuple[int, str]] = []
    for e in excluded:
        if e.rule in WHEEL_RULES or e.order_estimate is None:
            continue
        n = int(round(e.order_estimate))
        if n in index and abs(e.order_estimate - n) <= lines.tolerance and all(n != r[0] for r in removed):
            a[index[n]] = noise[index[n]]
            removed.append((n, e.rule or "excluded"))
    nominal, bands, empty, members, order_tuples, band_of = _band_layout(lines.orders, lines.radius_m)
    power = (a * 1e3) ** 2 / 2.0  # µm² (rms² of each order's sine)
    npower = (noise * 1e3) ** 2 / 2.0
    tiny = 1e-30
    levels, floors, uncs, at_floor, limits, over, extrap, orders = [], [], [], [], [], [], [], []
    lim = limit.at(nominal[bands]) if bands else np.zeros(0)
    for j, idx in enumerate(members):
        p, nn = float(power[idx].sum()), float(npower[idx].sum())
        level = 10.0 * math.log10(max(p, tiny))
        fl = 10.0 * math.log10(max(nn, tiny))
        w = power[idx] / p if p > 0 else np.full(idx.size, 1.0 / idx.size)
        u_cal = float(np.sqrt(np.sum(w * lines.uncertainty_db[idx] ** 2)))
        u_noise = 10.0 * math.log10(1.0 + nn / (math.sqrt(idx.size) * max(p, tiny)))
        levels.append(round(level, 2))
        floors.append(round(fl, 2))
        uncs.append(round(math.hypot(u_cal, u_noise), 2))
        at_floor.append(bool(level < fl + at_floor_margin_db(idx.size)))
        limit_db = None if not math.isfinite(float(lim[j])) else round(float(lim[j]), 2)
        limits.append(limit_db)
        over.append(None if limit_db is None else round(level - limit_db, 2))
        extrap.append(bool(lines.extrapolated[idx].any()))
        orders.append(order_tuples[j])
    worst = None
    scored = [j for j, x in enumerate(over) if x is not None]
    measured = [j for j in scored if not at_floor[j]]
    # the worst band is a measured one when the record measures any (a band at its floor is an upper bound)
    scored = measured or scored
    if scored:
        j = max(scored, key=lambda k: float(over[k]))  # type: ignore[arg-type]
        worst = {
            "wavelength_m": float(nominal[bands[j]]),
            "level_db": levels[j],
            "limit_db": limits[j],
            "exceedance_db": over[j],
            "uncertainty_db": uncs[j],
            "at_floor": at_floor[j],
            "calibration_extrapolated": extrap[j],
        }
    return RoughnessSpectrum(
        wavelength_m=tuple(float(nominal[b]) for b in bands),
        level_db=tuple(levels),
        uncertainty_db=tuple(uncs),
        floor_db=tuple(floors),
        at_floor=tuple(at_floor),
        limit_db=tuple(limits),
        exceedance_db=tuple(over),
        orders=tuple(orders),
        calibration_extrapolated=tuple(extrap),
        limit_name=limit.name,
        limit_source=limit.source,
        worst_band=worst,
        excluded_lines=tuple(
            {"order": n, "rule": rule, "wavelength_m": band_of.get(n)} for n, rule in sorted(removed)
        ),
        bands_without_orders_m=tuple(empty),
        floor_over_limit_m=tuple(
            float(nominal[bands[j]]) for j in range(len(bands))
            if at_floor[j] and limits[j] is not None and floors[j] > float(limits[j])  # type: ignore[arg-type]
        ),
        lines=lines,
        limit=limit,
    )


@dataclass(frozen=True)
class PendingRoughness:
    """A channel's roughness spectrum still to be built (``analyze`` builds it once, after the record rules,
    with :func:`finish_roughness`): its lines and limit curve, what that reads."""

    lines: RoughnessLines
    limit: LimitCurve


def finish_roughness(cf: ChannelFindings, limit: LimitCurve | None = None) -> ChannelFindings:
    """``cf`` with its roughness spectrum rebuilt from its final orders and excluded lines.

    The record rules (track lines, cross-talk) run after the channel's own stage and may
    exclude more lines or resize the kept ones; the spectrum follows them (a
    :class:`PendingRoughness` is built here for the first time). A channel without a
    spectrum (not judged, or findings read back from JSON) is returned as it is.
    """
    rs = cf.roughness_spectrum
    if rs is None or rs.lines is None:
        return cf
    curve = limit if limit is not None else rs.limit
    assert curve is not None
    return replace(cf, roughness_spectrum=roughness_spectrum(rs.lines, curve, kept=cf.orders, excluded=cf.excluded))


def over_limit_line(findings: Any) -> str | None:
    """The terminal lines (one text) naming the wheels whose roughness spectrum exceeds its limit, ``None`` when none does.

    A second line names the bands whose noise floor lies above the limit: the record cannot show that the
    wheel is under the limit there.

    ``roughness over ISO 3095:2013: 1L 16 cm +22.0 dB (31.0 +-1.0 dB); 2R 8 cm +1.2 dB (at the noise
    floor: an upper bound)``; a band read beyond the calibration says so.
    """
    parts: list[str] = []
    names: list[str] = []
    for c in findings.channels:
        rs = getattr(c, "roughness_spectrum", None)
        if rs is None or not rs.over_limit or rs.worst_band is None:
            continue
        w = rs.worst_band
        notes = []
        if w.get("at_floor"):
            notes.append("at the noise floor: an upper bound")
        if w.get("calibration_extrapolated"):
            notes.append("read beyond the calibration")
        note = f"; {'; '.join(notes)}" if notes else ""
        lam = float(w["wavelength_m"])
        size = f"{lam * 100:g} cm" if lam < 1.0 else f"{lam:g} m"
        parts.append(
            f"{c.wheel_position or c.channel} {size} {float(w['exceedance_db']):+.1f} dB "
            f"({float(w['level_db']):.1f} +-{float(w['uncertainty_db']):.1f} dB{note})"
        )
        if rs.limit_name not in names:
            names.append(rs.limit_name)
    unknown = [
        f"{c.wheel_position or c.channel} {', '.join(f'{x * 100:g} cm' if x < 1 else f'{x:g} m' for x in rs.floor_over_limit_m)}"
        for c in findings.channels
        if (rs := getattr(c, "roughness_spectrum", None)) is not None and rs.floor_over_limit_m
    ]
    out = []
    if parts:
        out.append(f"roughness over {' / '.join(names)} (worst band): " + "; ".join(parts))
    if unknown:
        out.append("roughness limit not verifiable where the noise floor is above it: " + "; ".join(unknown))
    return "\n".join(out) if out else None
