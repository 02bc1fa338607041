"""The calibration model: axle-box acceleration amplitude per mm of out-of-roundness, by order and speed.

The calibration is the seed's Table 2 made ours: the axle-box acceleration
amplitude per mm of out-of-roundness (OOR), by harmonic order and speed,
built with :func:`polywheel.dynamics.simulate` for a given vehicle
(:func:`polywheel.calibration.build.build_calibration`, ``polywheel calibrate``),
fitted to measured wheels (:mod:`polywheel.calibration.fit`) or shipped for
the default vehicle as ``polywheel/data/calibration_default.json``. Its file
format is :mod:`polywheel.calibration.format`.

Conventions
-----------
- ``acceleration_ms2``: peak amplitude ``A`` (m/s²) of the line's harmonic
  component ``A sin(n theta + phi)`` in the axle-box acceleration, measured by
  the angle-domain order spectrum (:mod:`polywheel.detect.orders`), in the
  calibration and in the analysis alike.
- ``amplitude_mm``: amplitude ``a`` of the radius deviation ``a sin(n theta)``.

The model is linear below loss of wheel-rail contact, so ``a = A / s(n, v)``
with ``s`` the table's sensitivity (m/s² per mm), linearly interpolated in
speed (integer orders are table rows; a non-integer order is interpolated).
A simulated table carries how the response bends between its speeds
(:class:`SpeedShape`, from the frequency-domain model of the same vehicle and
track): the straight line between two speeds is corrected by it.

Past loss of contact the axle box responds less than linearly. A calibration
may carry a large-amplitude table (:class:`LargeAmplitudeTable`): for each
(order, speed) cell where it matters, the line amplitude of a single-order
polygon at several OOR amplitudes. Above the table's ``linear_limit_mm`` the
amplitude is read from that curve (monotone cubic interpolation in
acceleration, the curves interpolated across order and speed like the linear
table); below it, and in cells without a curve, ``a = A / s`` as before.

The mm -> dB re 1 µm -> severity class step is the detector's
(:mod:`polywheel.detect.severity`).
"""

from __future__ import annotations

import math
from collections.abc import Iterable
from dataclasses import dataclass, field
from importlib import resources
from pathlib import Path
from typing import Any

import numpy as np
from scipy.interpolate import PchipInterpolator

from polywheel._checks import choice
from polywheel._json import loads as json_loads
from polywheel.calibration.format import FORMAT, dumps, read_document

__all__ = [
    "Calibration",
    "SHIPPED_UNCERTAINTY_DB",
    "SHIPPED_UNCERTAINTY_DB_BY_ORDER",
    "SHIPPED_UNCERTAINTY_DB_BY_SPEED",
    "SIMULATED_UNCERTAINTY_DB",
    "EXTRAPOLATION_DB_PER_OCTAVE",
    "TRACK_BASES",
    "MIN_ELASTICITY",
    "PROVENANCE_KINDS",
    "LargeAmplitudeTable",
    "SpeedShape",
    "default_calibration",
    "load_calibration",
]

#: Smallest faithful elasticity ``d ln A / d ln a`` of a large-amplitude curve: below it a
#: 1 % error in the line amplitude would become more than 5 % in the OOR amplitude.
MIN_ELASTICITY = 0.2


#: Where a calibration comes from (``metadata["provenance"]["kind"]``).
PROVENANCE_KINDS: tuple[str, ...] = ("shipped-default", "simulated", "measured")

#: RMS error (dB) of an amplitude read with the shipped calibration on a vehicle and track it was
#: not built for, inside its table (orders 1-40, 30-400 km/h): ``benchmarks/amplitude_uncertainty.py``
#: (``benchmarks/RESULTS.md``, "Amplitude uncertainty of the shipped calibration, second pass",
#: 2026-12-16): 16 random independent-model vehicles x 9 orders (3-34) + 5 simulator parameter variants
#: + 12 whole cars (METRO, INTERCITY, HIGH_SPEED, HIDDEN presets), speeds 40-400 km/h, 276 amplitudes,
#: RMS 3.3 dB (68 % of |error| under 3.1 dB, 95 % under 6.4 dB, worst +11.4 dB). The stated +- is
#: this RMS (for these errors close to their 68 % quantile).
SHIPPED_UNCERTAINTY_DB = 3.3
#: The same by order band over all speeds ``(highest order of the band, RMS dB)``.
SHIPPED_UNCERTAINTY_DB_BY_ORDER: tuple[tuple[int, float], ...] = ((8, 3.5), (17, 3.9), (25, 3.2), (40, 2.8))
#: The same by speed band and order band ``(highest speed km/h of the band, ((highest order, RMS dB),
#: ...))``, what :meth:`Calibration.uncertainty_db` uses for the shipped calibration: the least
#: transferable lines are those near the P2 resonance that the unsprung mass and the pads move
#: (~40-200 Hz), i.e. the low orders at high speed and orders 9-25 at metro speeds.
SHIPPED_UNCERTAINTY_DB_BY_SPEED: tuple[tuple[float, tuple[tuple[int, float], ...]], ...] = (
    (145.0, ((8, 2.1), (17, 4.5), (25, 3.7), (40, 3.0))),
    (math.inf, ((8, 4.4), (17, 3.2), (25, 2.6), (40, 2.6))),
)
#: RMS error (dB) of a simulated calibration (``polywheel calibrate --params``) on the vehicle its
#: parameters describe: the nominal vehicle read through another model of it (same benchmark: 0.9 dB).
SIMULATED_UNCERTAINTY_DB = 0.9
#: Extra error (dB, added in quadrature) per octave of speed or order outside a calibration's coverage.
#: Measured by the first pass of the same benchmark (RESULTS.md, "Amplitude uncertainty of the shipped
#: calibration", 2026-12-16): the shipped table of then (150-400 km/h) read flat at 60-140 km/h on 8
#: independent-model vehicles, 7.3 dB per octave below its edge; the current table covers 30-400 km/h,
#: so this is not re-measured.
EXTRAPOLATION_DB_PER_OCTAVE = 7.3
#: What can carry the slab in the model a table comes from: the simulator's track bases
#: (``polywheel.dynamics.scenario.TRACK_BASES``, not imported: the detector reads this module, and the
#: simulator's package loads its kernels), which the frequency-domain model also has.
TRACK_BASES = ("rigid-foundation", "subgrade", "rigid-slab")

_SHIPPED_PROVENANCE = {
    "kind": "shipped-default",
    "vehicle": "the seed paper's Table 1 vehicle on its CRTS II slab track",
    "description": "shipped with polywheel (data/calibration_default.json); built with polywheel calibrate "
    "for that vehicle, not for the one recorded",
}


@dataclass(frozen=True, eq=False)
class LargeAmplitudeTable:
    """Line amplitude of single-order polygons past the linear range, by order and speed.

    Parameters
    ----------
    linear_limit_mm : float
        OOR amplitude up to which the linear table is used as it is; each curve
        was measured from this amplitude (the anchor run) and scaled to meet the
        linear table there (``A = s · linear_limit_mm``).
    amplitudes_mm : 1-D array
        OOR amplitudes of the curve points (mm), increasing, all above
        ``linear_limit_mm``.
    acceleration_ms2 : 3-D array (n_orders, n_speeds, n_amplitudes)
        Line amplitude (m/s²) of a polygon of one order and each amplitude;
        NaN over a whole cell where it has no curve (the linear table holds).
    """

    linear_limit_mm: float
    amplitudes_mm: np.ndarray
    acceleration_ms2: np.ndarray

    def __post_init__(self) -> None:
        set_ = object.__setattr__
        lim = float(self.linear_limit_mm)
        amps = np.asarray(self.amplitudes_mm, dtype=np.float64)
        acc = np.asarray(self.acceleration_ms2, dtype=np.float64)
        if not math.isfinite(lim) or lim <= 0:
            raise ValueError(f"linear_limit_mm must be finite and > 0, was {self.linear_limit_mm!r}")
        if amps.ndim != 1 or amps.size < 1 or not np.all(np.isfinite(amps)) or np.any(np.diff(amps) <= 0) \
                or amps[0] <= lim:
            raise ValueError(f"amplitudes_mm must be increasing and above linear_limit_mm ({lim}), got {amps!r}")
        if acc.ndim != 3 or acc.shape[2] != amps.size:
            raise ValueError(
                f"acceleration_ms2 must have shape (n_orders, n_speeds, {amps.size}), got {acc.shape}"
            )
        bad = np.isnan(acc)
        if np.any(bad.any(axis=2) & ~bad.all(axis=2)):
            raise ValueError("acceleration_ms2: a cell must have a whole curve or none (all NaN)")
        if np.any(np.isinf(acc)) or np.any(acc[~bad] <= 0):
            raise ValueError("acceleration_ms2 must be finite and > 0 where a cell has a curve")
        set_(self, "linear_limit_mm", lim)
        set_(self, "amplitudes_mm", amps)
        set_(self, "acceleration_ms2", acc)

    @property
    def has_curve(self) -> np.ndarray:
        """Boolean (n_orders, n_speeds): cells with a curve."""
        return ~np.isnan(self.acceleration_ms2[:, :, 0])

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready dict (``null`` for a cell without a curve)."""
        rows = [
            [None if np.isnan(cell[0]) else np.round(cell, 4).tolist() for cell in row]
            for row in self.acceleration_ms2
        ]
        return {
            "quantity": "peak amplitude of the order-n harmonic of axle-box acceleration (m/s^2) "
            "for a polygon of that single order and each amplitude; null: linear cell",
            "linear_limit_mm": self.linear_limit_mm,
            "amplitudes_mm": self.amplitudes_mm.tolist(),
            "acceleration_ms2": rows,
        }

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> LargeAmplitudeTable:
        """Rebuild from :meth:`to_dict` output.

        Raises
        ------
        ValueError
            If a field is missing or malformed.
        """
        try:
            amps = np.asarray(data["amplitudes_mm"], dtype=np.float64)
            nan = [math.nan] * amps.size
            acc = [[nan if cell is None else cell for cell in row] for row in data["acceleration_ms2"]]
            return cls(float(data["linear_limit_mm"]), amps, np.asarray(acc, dtype=np.float64))
        except KeyError as exc:
            raise ValueError(f"large_amplitude lacks the field {exc.args[0]!r}") from exc
        except (TypeError, ValueError) as exc:
            raise ValueError(f"large_amplitude: {exc}") from exc


@dataclass(frozen=True, eq=False)
class SpeedShape:
    """How the table's line per mm bends between its speeds: a correction (dB) on a finer speed grid.

    A table is simulated at a few speeds; between two of them a straight line misses what the
    response does there (a track's antiresonance a tenth of its frequency wide, read between speeds
    20 % apart). The shape is the frequency-domain model of the table's vehicle and track
    (:func:`polywheel.calibration.speed_grid.speed_shape`) over its own straight line between the
    table's speeds: 0 dB at each table speed, so the table's simulated values are kept there.

    Parameters
    ----------
    speeds_kmh : 1-D array
        The finer speeds, increasing, from the table's first speed to its last (both included).
    db : 2-D array (n_orders, n_speeds)
        The correction (dB) at each of the table's orders and the finer speeds.
    """

    speeds_kmh: np.ndarray
    db: np.ndarray

    def __post_init__(self) -> None:
        set_ = object.__setattr__
        v = np.asarray(self.speeds_kmh, dtype=np.float64)
        d = np.asarray(self.db, dtype=np.float64)
        if v.ndim != 1 or v.size < 2 or np.any(np.diff(v) <= 0):
            raise ValueError(f"speed_shape speeds_kmh must be increasing, at least 2, got {v!r}")
        if d.ndim != 2 or d.shape[1] != v.size or not np.all(np.isfinite(d)):
            raise ValueError(f"speed_shape db must be finite with shape (n_orders, {v.size}), got {d.shape}")
        set_(self, "speeds_kmh", v)
        set_(self, "db", d)

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready dict."""
        return {
            "quantity": "correction (dB) of the table's line per mm between its speeds, from the "
            "frequency-domain model of its vehicle and track; 0 at the table's speeds",
            "speeds_kmh": np.round(self.speeds_kmh, 3).tolist(),
            "db": np.round(self.db, 3).tolist(),
        }

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> SpeedShape:
        """Rebuild from :meth:`to_dict` output.

        Raises
        ------
        ValueError
            If a field is missing or malformed.
        """
        try:
            return cls(np.asarray(data["speeds_kmh"], dtype=np.float64), np.asarray(data["db"], dtype=np.float64))
        except KeyError as exc:
            raise ValueError(f"speed_shape lacks the field {exc.args[0]!r}") from exc
        except (TypeError, ValueError) as exc:
            raise ValueError(f"speed_shape: {exc}") from exc


@dataclass(frozen=True, eq=False)
class Calibration:
    """Axle-box acceleration amplitude per mm of OOR, by order and speed.

    Parameters
    ----------
    orders : 1-D int array
        Harmonic orders (rows), increasing.
    speeds_kmh : 1-D array
        Speeds (columns), increasing, km/h.
    sensitivity : 2-D array (n_orders, n_speeds)
        m/s² of line amplitude per mm of radius-deviation amplitude.
    contact_loss_ms2 : 2-D array or None
        Line amplitude (m/s²) at which the wheel starts to lose contact
        (the linear range ends); ``None`` when unknown.
    wheel_radius_m : float
        Rolling radius the table was built for.
    metadata : dict
        How it was built (model, parameters digest, amplitudes, version).
    large_amplitude : LargeAmplitudeTable or None
        Curves past the linear range (``None``: the table is linear everywhere
        and the amplitude is a lower bound from loss of contact on).
    speed_shape : SpeedShape or None
        How the line per mm bends between the table's speeds (``None``: linear between them).
    """

    orders: np.ndarray
    speeds_kmh: np.ndarray
    sensitivity: np.ndarray
    contact_loss_ms2: np.ndarray | None = None
    wheel_radius_m: float = 0.46
    metadata: dict[str, Any] = field(default_factory=dict)
    large_amplitude: LargeAmplitudeTable | None = None
    speed_shape: SpeedShape | None = None

    def __post_init__(self) -> None:
        set_ = object.__setattr__
        orders = np.asarray(self.orders, dtype=np.int64)
        speeds = np.asarray(self.speeds_kmh, dtype=np.float64)
        sens = np.asarray(self.sensitivity, dtype=np.float64)
        if orders.ndim != 1 or orders.size < 1 or np.any(np.diff(orders) <= 0) or orders[0] < 1:
            raise ValueError(f"calibration orders must be increasing integers >= 1, got {orders!r}")
        if speeds.ndim != 1 or speeds.size < 1 or np.any(np.diff(speeds) <= 0) or speeds[0] <= 0:
            raise ValueError(f"calibration speeds_kmh must be increasing and > 0, got {speeds!r}")
        if sens.shape != (orders.size, speeds.size):
            raise ValueError(
                f"calibration sensitivity must have shape {(orders.size, speeds.size)}, got {sens.shape}"
            )
        if not np.all(np.isfinite(sens)) or np.any(sens <= 0):
            raise ValueError("calibration sensitivity must be finite and > 0 everywhere")
        set_(self, "orders", orders)
        set_(self, "speeds_kmh", speeds)
        set_(self, "sensitivity", sens)
        if self.contact_loss_ms2 is not None:
            cl = np.asarray(self.contact_loss_ms2, dtype=np.float64)
            if cl.shape != sens.shape:
                raise ValueError(f"contact_loss_ms2 must have shape {sens.shape}, got {cl.shape}")
            set_(self, "contact_loss_ms2", cl)
        set_(self, "metadata", dict(self.metadata))
        la = self.large_amplitude
        if la is not None:
            if not isinstance(la, LargeAmplitudeTable):
                raise ValueError(f"large_amplitude must be a LargeAmplitudeTable, got {type(la).__name__}")
            if la.acceleration_ms2.shape[:2] != sens.shape:
                raise ValueError(
                    f"large_amplitude.acceleration_ms2 must cover the table {sens.shape}, "
                    f"got {la.acceleration_ms2.shape[:2]}"
                )
        shape = self.speed_shape
        if shape is not None:
            if not isinstance(shape, SpeedShape):
                raise ValueError(f"speed_shape must be a SpeedShape, got {type(shape).__name__}")
            if shape.db.shape[0] != orders.size or not (
                math.isclose(shape.speeds_kmh[0], speeds[0], rel_tol=1e-6)
                and math.isclose(shape.speeds_kmh[-1], speeds[-1], rel_tol=1e-6)
            ):
                raise ValueError(
                    f"speed_shape must cover the table's {orders.size} orders and its speeds "
                    f"{speeds[0]:g}-{speeds[-1]:g} km/h, got {shape.db.shape[0]} orders at "
                    f"{shape.speeds_kmh[0]:g}-{shape.speeds_kmh[-1]:g} km/h"
                )

    # -- lookup ------------------------------------------------------------
    def _check_order(self, order: float) -> float:
        o = float(order)
        if o < self.orders[0] or o > self.orders[-1]:
            raise ValueError(
                f"order {order!r} outside the calibration ({self.orders[0]}-{self.orders[-1]})"
            )
        return o

    def _interp(self, table: np.ndarray, order: float, speed_kmh: float) -> float:
        # bilinear in order and speed; speed clamped to the table (the caller warns)
        return float(self._interp_cells(table[:, :, None], self._check_order(order), speed_kmh)[0])

    def _interp_cells(self, table: np.ndarray, order: float, speed_kmh: float) -> np.ndarray:
        """Bilinear interpolation of each ``table[:, :, k]`` at once (the order already checked)."""
        i0, i1, wo = _bracket(float(order), self.orders.astype(np.float64))
        j0, j1, wv = _bracket(float(speed_kmh), self.speeds_kmh)
        lo = (1 - wv) * table[i0, j0] + wv * table[i0, j1]
        hi = (1 - wv) * table[i1, j0] + wv * table[i1, j1]
        return np.asarray((1 - wo) * lo + wo * hi)

    def _shape_column(self, speed_kmh: float) -> np.ndarray | None:
        """The :class:`SpeedShape` factor of every table order at ``speed_kmh`` (``None`` without a
        shape; clamped in speed)."""
        shape = self.speed_shape
        if shape is None:
            return None
        j0, j1, w = _bracket(float(speed_kmh), shape.speeds_kmh)
        return np.asarray(10 ** (((1.0 - w) * shape.db[:, j0] + w * shape.db[:, j1]) / 20))

    def _shape_factor(self, order: float, speed_kmh: float) -> float:
        """The :class:`SpeedShape` factor at ``order`` and ``speed_kmh`` (1 without a shape)."""
        column = self._shape_column(speed_kmh)
        return 1.0 if column is None else float(np.interp(order, self.orders.astype(np.float64), column))

    def sensitivity_column(self, speed_kmh: float) -> np.ndarray:
        """m/s² per mm of every table order at ``speed_kmh`` (linear between the table's speeds, bent
        by its :class:`SpeedShape` where it has one; clamped in speed)."""
        j0, j1, w = _bracket(float(speed_kmh), self.speeds_kmh)
        column = (1.0 - w) * self.sensitivity[:, j0] + w * self.sensitivity[:, j1]
        shape = self._shape_column(speed_kmh)
        return np.asarray(column if shape is None else column * shape, dtype=np.float64)

    def sensitivity_at(self, order: float, speed_kmh: float) -> float:
        """m/s² per mm at ``order`` and ``speed_kmh``: :meth:`sensitivity_column` read linearly in order.

        Raises
        ------
        ValueError
            If the order lies outside the table.
        """
        if self.speed_shape is None:
            return self._interp(self.sensitivity, order, speed_kmh)
        o = self._check_order(order)
        return float(np.interp(o, self.orders.astype(np.float64), self.sensitivity_column(speed_kmh)))

    def contact_loss_at(self, order: float, speed_kmh: float) -> float | None:
        """Line amplitude (m/s²) where contact loss starts, or ``None`` if unknown."""
        if self.contact_loss_ms2 is None:
            return None
        return self._interp(self.contact_loss_ms2, order, speed_kmh)

    # -- provenance and uncertainty ----------------------------------------
    @property
    def track_base(self) -> str:
        """What carries the slab in the model the table came from (``metadata["track_base"]``; the rigid
        foundation for a file without one).

        Raises
        ------
        ValueError
            When the file names a base not in :data:`TRACK_BASES`.
        """
        return choice(self.metadata.get("track_base", TRACK_BASES[0]), "calibration track_base", TRACK_BASES)

    @property
    def provenance(self) -> dict[str, Any]:
        """Where the calibration comes from and how far its amplitudes can be trusted.

        Read from ``metadata`` (``provenance``, ``uncertainty_db``, ``cv_error_db``,
        ``coverage``); a calibration without a ``provenance`` counts as
        ``"simulated"`` (built by ``polywheel calibrate --params``) with
        :data:`SIMULATED_UNCERTAINTY_DB`, the shipped one as ``"shipped-default"``
        with :data:`SHIPPED_UNCERTAINTY_DB` unless its file says otherwise.

        Returns
        -------
        dict
            ``kind``, ``vehicle``, ``description``, ``calibrated_for_this_vehicle``
            (True only for ``"measured"``), ``uncertainty_db``, ``cv_error_db``
            (``None`` unless cross-validated) and ``coverage`` (``orders``,
            ``speeds_kmh`` and, when given, ``frequency_hz`` as ``[lo, hi]``).
        """
        kind, u, coverage = self._uncertainty_basis()
        given = self.metadata.get("provenance")
        prov: dict[str, Any] = dict(given) if isinstance(given, dict) else {}
        cv = self.metadata.get("cv_error_db")
        return {
            "kind": kind,
            "vehicle": prov.get("vehicle", "the vehicle of the calibration's parameters"
                                if kind == "simulated" else "not named"),
            "description": prov.get("description", ""),
            "calibrated_for_this_vehicle": kind == "measured",
            # measured from how many wheels; read on a simulation of its own vehicle (polywheel demo)
            **{k: prov[k] for k in ("n_wheels", "n_recordings", "recorded_vehicle") if k in prov},
            "uncertainty_db": u,
            "cv_error_db": None if cv is None else float(cv),
            "coverage": dict(coverage),  # the caller's copy
        }

    def uncertainty_db(self, order: float, speed_kmh: float) -> float:
        """RMS error (dB) of an amplitude read at ``order`` and ``speed_kmh``.

        The calibration's ``uncertainty_db`` inside its coverage (the shipped
        calibration's by speed band and order band,
        :data:`SHIPPED_UNCERTAINTY_DB_BY_SPEED`, unless its file gives one); outside it
        (speed, order or frequency ``order v / (2 pi R)`` beyond the covered
        range, the table read flat or clipped there) widened in quadrature by
        :data:`EXTRAPOLATION_DB_PER_OCTAVE` per octave beyond the range (the
        largest of the three distances). A calibration fitted to measured wheels
        (its ``measured_frequencies_hz``) counts the frequency's distance from the
        nearest measured line instead, inside its range too: between two measured
        lines far apart its table is only their trend, and its cross-validated
        error, read at the measured lines, does not see that.

        Raises
        ------
        ValueError
            If ``order`` or ``speed_kmh`` is not finite and > 0.
        """
        return self.uncertainty_db_at_orders([order], speed_kmh)[0]

    def uncertainty_db_at_orders(self, orders: Iterable[float], speed_kmh: float) -> list[float]:
        """:meth:`uncertainty_db` of each of ``orders`` at one ``speed_kmh`` (the provenance read once).

        Raises
        ------
        ValueError
            If an order or ``speed_kmh`` is not finite and > 0.
        """
        kind, given_base, cov = self._uncertainty_basis()  # provenance's kind, uncertainty_db and coverage
        v = float(speed_kmh)
        speed_ok = math.isfinite(v) and v > 0
        # what does not depend on the order, once
        bands = None
        if speed_ok and kind == "shipped-default" and "uncertainty_db" not in self.metadata:
            bands = next(b for top_kmh, b in SHIPPED_UNCERTAINTY_DB_BY_SPEED if v <= top_kmh)
        speed_octaves = _octaves_outside(v, cov["speeds_kmh"]) if speed_ok else 0.0
        frequency = cov.get("frequency_hz")
        measured = self._measured_frequencies()
        per_order = 2.0 * math.pi * self.wheel_radius_m
        out = []
        for order in orders:
            o = float(order)
            if not (math.isfinite(o) and o > 0 and speed_ok):
                raise ValueError(f"order and speed_kmh must be finite and > 0, were {order!r}, {speed_kmh!r}")
            base = given_base if bands is None else next((u for top, u in bands if o <= top + 0.5), bands[-1][1])
            octaves = max(_octaves_outside(o, cov["orders"]), speed_octaves)
            f = o * v / 3.6 / per_order
            if measured is not None:
                octaves = max(octaves, _octaves_from_nearest(f, measured))
            elif frequency is not None:
                octaves = max(octaves, _octaves_outside(f, frequency))
            out.append(float(math.hypot(base, EXTRAPOLATION_DB_PER_OCTAVE * octaves)))
        return out

    def _measured_frequencies(self) -> np.ndarray | None:
        """The frequencies (Hz, sorted) of the measured lines a ``measured`` calibration was fitted to;
        ``None`` for other calibrations and for files written before they were recorded."""
        given = self.metadata.get("measured_frequencies_hz")
        if not given:
            return None
        freqs = np.sort(np.asarray(given, dtype=np.float64))
        if freqs.ndim != 1 or not np.all(np.isfinite(freqs)) or freqs[0] <= 0:
            raise ValueError("calibration measured_frequencies_hz must be a list of finite frequencies > 0")
        return freqs

    def _uncertainty_basis(self) -> tuple[str, float, dict[str, Any]]:
        """:attr:`provenance`'s ``kind``, ``uncertainty_db`` and ``coverage`` (the metadata's own dict when it
        is complete: read per order without a copy)."""
        meta = self.metadata
        given = meta.get("provenance")
        kind = given.get("kind", "simulated") if isinstance(given, dict) else "simulated"
        if kind not in PROVENANCE_KINDS:
            raise ValueError(f"calibration provenance kind must be one of {PROVENANCE_KINDS}, was {kind!r}")
        fallback = SHIPPED_UNCERTAINTY_DB if kind == "shipped-default" else SIMULATED_UNCERTAINTY_DB
        cv = meta.get("cv_error_db")
        u = meta.get("uncertainty_db", cv if cv is not None else fallback)
        coverage = meta.get("coverage") or {}
        if "orders" not in coverage or "speeds_kmh" not in coverage:
            coverage = dict(coverage)
            coverage.setdefault("orders", [int(self.orders[0]), int(self.orders[-1])])
            coverage.setdefault("speeds_kmh", [float(self.speeds_kmh[0]), float(self.speeds_kmh[-1])])
        return kind, float(u), coverage

    def in_speed_range(self, speed_kmh: float) -> bool:
        """True when ``speed_kmh`` lies within the table's speeds."""
        return bool(self.speeds_kmh[0] <= speed_kmh <= self.speeds_kmh[-1])

    def large_amplitude_curve(self, order: float, speed_kmh: float) -> tuple[np.ndarray, np.ndarray] | None:
        """The large-amplitude curve at ``order`` and ``speed_kmh``, or ``None`` where there is none.

        Cells without a curve count as linear (``A = s a``) when a neighbouring
        cell's curve is interpolated across them.

        Returns
        -------
        (amplitudes_mm, acceleration_ms2) : tuple of 1-D arrays, or None
            The curve's points from the linear limit (the anchor, on the linear
            table) on; ``None`` with no table or no curve in the cells around.

        Raises
        ------
        ValueError
            If the order lies outside the table.
        """
        s = self.sensitivity_at(order, speed_kmh)
        t = self.large_amplitude
        if t is None or self._interp_cells(t.has_curve[:, :, None].astype(np.float64), order, speed_kmh)[0] == 0.0:
            return None
        filled = np.where(
            np.isnan(t.acceleration_ms2), self.sensitivity[:, :, None] * t.amplitudes_mm, t.acceleration_ms2
        )
        acc = self._interp_cells(filled, order, speed_kmh) * self._shape_factor(order, speed_kmh)
        return (
            np.concatenate(([t.linear_limit_mm], t.amplitudes_mm)),
            np.concatenate(([s * t.linear_limit_mm], acc)),
        )

    def amplitude_mm(self, acceleration_ms2: float, order: float, speed_kmh: float) -> float:
        """Invert a line amplitude (m/s²) into the OOR amplitude (mm).

        ``A / s`` in the linear range (up to the large-amplitude table's
        ``linear_limit_mm``, everywhere without a curve); past it, monotone
        cubic (PCHIP) interpolation of the curve in acceleration. Beyond the
        curve's faithful part (see :meth:`amplitude_is_lower_bound`) the
        amplitude is extended from its last faithful point with the linear
        sensitivity, which under-reads a response that is less than linear.

        Raises
        ------
        ValueError
            If ``acceleration_ms2`` is negative or not finite, or the order lies
            outside the table.
        """
        if not math.isfinite(acceleration_ms2) or acceleration_ms2 < 0:
            raise ValueError(f"acceleration_ms2 must be finite and >= 0, was {acceleration_ms2!r}")
        s = self.sensitivity_at(order, speed_kmh)
        curve = self.large_amplitude_curve(order, speed_kmh)
        if curve is None or acceleration_ms2 <= curve[1][0]:
            return acceleration_ms2 / s
        amps, acc = curve
        j, _ = _faithful_part(amps, acc)
        if acceleration_ms2 > acc[j]:
            return float(amps[j] + (acceleration_ms2 - acc[j]) / s)
        spline = PchipInterpolator(np.concatenate(([0.0], acc[: j + 1])), np.concatenate(([0.0], amps[: j + 1])))
        return float(spline(acceleration_ms2))

    def amplitude_is_lower_bound(self, acceleration_ms2: float, order: float, speed_kmh: float) -> bool:
        """True when ``acceleration_ms2`` lies past what the table can invert faithfully.

        Without a large-amplitude curve the table is linear (small-amplitude
        runs): past the loss-of-contact line amplitude the axle box responds
        less than linearly, so the inverted amplitude under-reads. With a
        curve: past its faithful part, the points from the anchor on where
        the curve rises with an elasticity ``d ln A / d ln a`` of at least
        :data:`MIN_ELASTICITY`, and from the lowest acceleration that a
        point beyond that part also reaches (a flat or falling curve: a
        larger polygon could give the same line).
        """
        curve = self.large_amplitude_curve(order, speed_kmh)
        if curve is None:
            limit = self.contact_loss_at(order, speed_kmh)
            return limit is not None and acceleration_ms2 >= limit
        _, ambiguous = _faithful_part(*curve)
        return acceleration_ms2 > ambiguous

    # -- files -------------------------------------------------------------
    def to_dict(self) -> dict[str, Any]:
        """JSON-ready dict (the file format)."""
        return {
            "format": FORMAT,
            "quantity": "peak amplitude of the order-n harmonic of axle-box acceleration "
            "(m/s^2) per mm of radius-deviation amplitude",
            "wheel_radius_m": self.wheel_radius_m,
            "orders": self.orders.tolist(),
            "speeds_kmh": self.speeds_kmh.tolist(),
            "sensitivity_ms2_per_mm": np.round(self.sensitivity, 6).tolist(),
            "contact_loss_ms2": None
            if self.contact_loss_ms2 is None
            else np.round(self.contact_loss_ms2, 4).tolist(),
            "metadata": self.metadata,
        } | ({} if self.large_amplitude is None else {"large_amplitude": self.large_amplitude.to_dict()}) | (
            {} if self.speed_shape is None else {"speed_shape": self.speed_shape.to_dict()})

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> Calibration:
        """Rebuild from :meth:`to_dict` output.

        Raises
        ------
        ValueError
            If the document is not a polywheel calibration.
        """
        if not isinstance(data, dict) or data.get("format") != FORMAT:
            raise ValueError(f"not a polywheel calibration (expected format {FORMAT!r})")
        try:
            return cls(
                orders=np.asarray(data["orders"]),
                speeds_kmh=np.asarray(data["speeds_kmh"]),
                sensitivity=np.asarray(data["sensitivity_ms2_per_mm"]),
                contact_loss_ms2=None
                if data.get("contact_loss_ms2") is None
                else np.asarray(data["contact_loss_ms2"]),
                wheel_radius_m=float(data.get("wheel_radius_m", 0.46)),
                metadata=dict(data.get("metadata", {})),
                large_amplitude=None
                if data.get("large_amplitude") is None
                else LargeAmplitudeTable.from_dict(data["large_amplitude"]),
                speed_shape=None if data.get("speed_shape") is None else SpeedShape.from_dict(data["speed_shape"]),
            )
        except KeyError as exc:
            raise ValueError(f"calibration lacks the field {exc.args[0]!r}") from exc

    def save(self, path: str | Path) -> Path:
        """Write the calibration as JSON to ``path``."""
        path = Path(path)
        path.write_text(dumps(self.to_dict()) + "\n", encoding="utf-8")
        return path


def _bracket(x: float, grid: np.ndarray) -> tuple[int, int, float]:
    """The two grid points around ``x`` and the weight of the second (clamped at the grid's ends)."""
    f = float(np.interp(x, grid, np.arange(grid.size, dtype=np.float64)))
    i = min(int(f), grid.size - 1)
    return i, min(i + 1, grid.size - 1), f - i


def _octaves_outside(x: float, bounds: Any) -> float:
    """How many octaves ``x`` lies outside ``[lo, hi]`` (0 inside)."""
    lo, hi = float(bounds[0]), float(bounds[1])
    if x < lo:
        return math.log2(lo / x)
    if x > hi:
        return math.log2(x / hi)
    return 0.0


def _octaves_from_nearest(x: float, sorted_freqs: np.ndarray) -> float:
    """Octaves from ``x`` to the nearest of ``sorted_freqs`` (all > 0)."""
    i = int(np.searchsorted(sorted_freqs, x))
    near = sorted_freqs[max(i - 1, 0):i + 1]
    return float(np.min(np.abs(np.log2(near / x))))


def _faithful_part(amps: np.ndarray, acc: np.ndarray) -> tuple[int, float]:
    """Last index of a curve's faithful part, and the acceleration from which inversion is ambiguous.

    The faithful part runs from the anchor (index 0) while each segment's
    log-log slope ``d ln A / d ln a`` is at least :data:`MIN_ELASTICITY`.
    """
    j = 0
    for k in range(1, amps.size):
        rises = acc[k] > acc[k - 1]
        if not (rises and math.log(acc[k] / acc[k - 1]) >= MIN_ELASTICITY * math.log(amps[k] / amps[k - 1])):
            break
        j = k
    ambiguous = float(min(acc[j], acc[j + 1 :].min())) if j + 1 < amps.size else float(acc[j])
    return j, ambiguous



def load_calibration(path: str | Path) -> Calibration:
    """Read a calibration file written by :meth:`Calibration.save`.

    Raises
    ------
    FileNotFoundError
        If the file does not exist.
    ValueError
        If it is not valid JSON or not a calibration (the message names the file).
    """
    path = Path(path)
    data = read_document(path)
    try:
        return Calibration.from_dict(data)
    except ValueError as exc:
        raise ValueError(f"{path}: {exc}") from exc


_DEFAULT: Calibration | None = None


def default_calibration() -> Calibration:
    """The shipped calibration for the default vehicle (``data/calibration_default.json``)."""
    global _DEFAULT
    if _DEFAULT is None:
        ref = resources.files("polywheel").joinpath("data/calibration_default.json")
        cal = Calibration.from_dict(json_loads(ref.read_text(encoding="utf-8")))
        if "provenance" not in cal.metadata:
            cal.metadata["provenance"] = dict(_SHIPPED_PROVENANCE)
        _DEFAULT = cal
    return _DEFAULT
