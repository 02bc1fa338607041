"""Read a workshop measurement file (wheel out-of-roundness by order, or a roughness spectrum).

Two forms, one per file (``polywheel calibrate --measured FILE``):

- amplitude form: columns ``recording,wheel,order,amplitude_mm`` (peak radius-deviation
  amplitude of the order's harmonic, mm, as a trammel or a lathe's measuring run gives it);
- spectrum form: columns ``recording,wheel,wavelength_m,level_db`` (roughness level, dB re
  1 µm RMS, by wavelength, as an EN 15610-style device gives it); a wavelength becomes the order
  ``2 pi R / wavelength`` of the wheel's rolling radius ``R`` in its recording.

``recording`` is a path relative to the measurement file's folder; ``wheel`` a position
``1L`` .. ``4R`` or a channel name of that recording. One row per measured order: an order
without a row is unknown (not zero). Optional columns: ``date``, ``train``, ``car``.
"""

from __future__ import annotations

import csv
import math
from dataclasses import dataclass
from pathlib import Path

__all__ = [
    "MeasurementRow",
    "read_measurements",
    "parse_number",
    "check_repeated_measurements",
    "MAX_ORDER",
    "ORDER_TOLERANCE",
    "AMPLITUDE_COLUMNS",
    "SPECTRUM_COLUMNS",
]

#: Highest harmonic order a measurement may give (the calibration table's last row).
MAX_ORDER = 40

#: A spectrum wavelength must lie within this many orders of an integer order of the wheel.
ORDER_TOLERANCE = 0.15

_BASE = ("recording", "wheel")
#: Columns of the amplitude form and of the spectrum form.
AMPLITUDE_COLUMNS = ("order", "amplitude_mm")
SPECTRUM_COLUMNS = ("wavelength_m", "level_db")
_OPTIONAL = ("date", "train", "car")


@dataclass(frozen=True)
class MeasurementRow:
    """One measured order of one wheel.

    ``order`` is an int for the amplitude form; for the spectrum form it is ``None`` until
    the wheel's radius is known (:meth:`resolved`), and ``wavelength_m``/``level_db`` hold the row.
    """

    line: int
    recording: Path
    recording_text: str
    wheel: str
    order: int | None
    amplitude_mm: float | None
    wavelength_m: float | None = None
    level_db: float | None = None
    date: str = ""
    train: str = ""
    car: str = ""

    def where(self, source: str | Path) -> str:
        """``FILE line N`` for messages."""
        return f"{source} line {self.line}"

    def resolved(self, radius_m: float, source: str | Path) -> MeasurementRow:
        """The row with its order and amplitude (mm), the spectrum form turned into an order of ``radius_m``.

        Raises
        ------
        ValueError
            If the wavelength is not near an integer order of the wheel, or that order is out of range.
        """
        if self.order is not None:
            return self
        from dataclasses import replace

        from polywheel.detect.severity import amplitude_from_level_db

        assert self.wavelength_m is not None and self.level_db is not None
        exact = 2 * math.pi * radius_m / self.wavelength_m
        order = round(exact)
        if abs(exact - order) > ORDER_TOLERANCE or order < 1:
            raise ValueError(
                f"{self.where(source)}: wavelength {self.wavelength_m:g} m is order {exact:.2f} of the wheel "
                f"(radius {radius_m:g} m), not an integer order (within {ORDER_TOLERANCE})"
            )
        if order > MAX_ORDER:
            raise ValueError(
                f"{self.where(source)}: wavelength {self.wavelength_m:g} m is order {order}, out of range 1-{MAX_ORDER}"
            )
        return replace(self, order=order, amplitude_mm=amplitude_from_level_db(self.level_db))


def parse_number(text: str, name: str, where: str) -> float:
    """``float(text)`` of a finite number, else a ValueError naming the column ``name`` at ``where``."""
    try:
        value = float(text)
    except ValueError:
        raise ValueError(f"{where}: {name} must be a number, was {text!r}") from None
    if not math.isfinite(value):
        raise ValueError(f"{where}: {name} must be finite, was {text!r}")
    return value


def read_measurements(path: str | Path) -> tuple[list[MeasurementRow], str]:
    """Read and check a measurement file.

    Returns
    -------
    (rows, form)
        The rows (file order) and ``"amplitude"`` or ``"spectrum"``.

    Raises
    ------
    FileNotFoundError
        If the file or a recording it names does not exist.
    ValueError
        On a missing or unknown column, both forms (or units) mixed, an empty value, a
        negative or zero amplitude, an order out of range, a duplicate row, a recording
        listed with two trains or cars, or the same wheel measured twice on one date with
        different values. The message names the file and line.
    """
    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"measurement file not found: {path}")
    with path.open(newline="", encoding="utf-8-sig") as fh:
        reader = csv.DictReader(fh)
        header = [h.strip() for h in (reader.fieldnames or [])]
        raw_rows = list(reader)
    if not header:
        raise ValueError(f"{path}: empty measurement file (expected a header recording,wheel,order,amplitude_mm)")
    has_amp = any(c in header for c in AMPLITUDE_COLUMNS)
    has_spec = any(c in header for c in SPECTRUM_COLUMNS)
    if has_amp and has_spec:
        raise ValueError(
            f"{path}: mixed forms: give either order,amplitude_mm or wavelength_m,level_db, not both "
            f"(columns {', '.join(header)})"
        )
    form = "spectrum" if has_spec else "amplitude"
    need = _BASE + (SPECTRUM_COLUMNS if form == "spectrum" else AMPLITUDE_COLUMNS)
    unknown = [c for c in header if c not in need + _OPTIONAL]
    if unknown:
        raise ValueError(
            f"{path}: unknown column {', '.join(repr(c) for c in unknown)} (known: {','.join(need + _OPTIONAL)}; "
            "amplitudes in mm, wavelengths in m, levels in dB re 1 um)"
        )
    missing = [c for c in need if c not in header]
    if missing:
        raise ValueError(f"{path}: missing column {', '.join(missing)} (the header needs {','.join(need)})")
    if not raw_rows:
        raise ValueError(f"{path}: no measurement rows")
    rows: list[MeasurementRow] = []
    seen: dict[tuple[str, str, str], int] = {}
    vehicle_of: dict[str, tuple[str, str, int]] = {}
    for i, raw in enumerate(raw_rows, start=2):
        where = f"{path} line {i}"
        values = {k.strip(): (v or "").strip() for k, v in raw.items() if k is not None}
        if None in raw:
            raise ValueError(f"{where}: more values than columns")
        for c in need:
            if not values.get(c):
                raise ValueError(f"{where}: empty {c}")
        rec_text = values["recording"]
        rec = (path.parent / rec_text)
        if not rec.is_file():
            raise FileNotFoundError(f"{where}: recording not found: {rec}")
        order: int | None = None
        amplitude: float | None = None
        wavelength = level = None
        if form == "amplitude":
            o = parse_number(values["order"], "order", where)
            if o != int(o) or not 1 <= o <= MAX_ORDER:
                raise ValueError(f"{where}: order {values['order']} out of range (an integer 1-{MAX_ORDER})")
            order = int(o)
            amplitude = parse_number(values["amplitude_mm"], "amplitude_mm", where)
            if amplitude <= 0:
                raise ValueError(
                    f"{where}: amplitude_mm must be > 0, was {values['amplitude_mm']} "
                    "(leave out an order that was not measured)"
                )
            key_order = str(order)
        else:
            wavelength = parse_number(values["wavelength_m"], "wavelength_m", where)
            if wavelength <= 0:
                raise ValueError(f"{where}: wavelength_m must be > 0, was {values['wavelength_m']}")
            level = parse_number(values["level_db"], "level_db", where)
            key_order = f"{wavelength:.6g}"
        key = (str(rec.resolve()), values["wheel"], key_order)
        if key in seen:
            raise ValueError(
                f"{where}: duplicate row: recording {rec_text}, wheel {values['wheel']}, "
                f"{'order' if form == 'amplitude' else 'wavelength'} {key_order} already on line {seen[key]}"
            )
        seen[key] = i
        train, car = values.get("train", ""), values.get("car", "")
        prev = vehicle_of.setdefault(key[0], (train, car, i))
        if (train, car) != prev[:2]:
            raise ValueError(
                f"{where}: inconsistent: recording {rec_text} is train {train!r} car {car!r} here "
                f"but train {prev[0]!r} car {prev[1]!r} on line {prev[2]}"
            )
        rows.append(MeasurementRow(
            line=i, recording=rec, recording_text=rec_text, wheel=values["wheel"], order=order,
            amplitude_mm=amplitude, wavelength_m=wavelength, level_db=level,
            date=values.get("date", ""), train=train, car=car,
        ))
    check_repeated_measurements(rows, path)
    return rows, form


#: Two measurements of one wheel, order and date may differ by this much (dB) before they are inconsistent.
INCONSISTENT_DB = 6.0


def check_repeated_measurements(rows: list[MeasurementRow], path: Path) -> None:
    """The same wheel (train, car, wheel), order and date measured twice must agree within INCONSISTENT_DB."""
    first: dict[tuple[str, str, str, str, str], MeasurementRow] = {}
    for r in rows:
        if not (r.train or r.car) or not r.date:
            continue
        key = (r.train, r.car, r.wheel, r.date, str(r.order if r.order is not None else r.wavelength_m))
        prev = first.setdefault(key, r)
        if prev is r:
            continue
        a = prev.amplitude_mm if prev.amplitude_mm is not None else 10 ** ((prev.level_db or 0.0) / 20)
        b = r.amplitude_mm if r.amplitude_mm is not None else 10 ** ((r.level_db or 0.0) / 20)
        if abs(20 * math.log10(b / a)) > INCONSISTENT_DB:
            raise ValueError(
                f"{path} line {r.line}: inconsistent: train {r.train!r} car {r.car!r} wheel {r.wheel} "
                f"on {r.date} measured {b:g} here and {a:g} on line {prev.line} "
                f"(more than {INCONSISTENT_DB:g} dB apart)"
            )
