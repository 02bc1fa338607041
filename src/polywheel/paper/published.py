"""The seed paper's published numbers, typed in once (Tables 2 and 3 as package data files).

Source: the seed paper (*Railway Polygonized Wheel Detection Based on Numerical
Time-Frequency Analysis of Axle-Box Acceleration*), Section 4.1.1,
Tables 2 and 3, and the values quoted in its text (Sections 4.1 and 4.2).
Nothing here is computed; every number is read from the paper.

- :data:`TABLE2` -- growth per unit OOR amplitude of the maximum vertical
  axle-box acceleration, m·s⁻²·mm⁻¹, rows = harmonic order 1..25, columns =
  :data:`SPEEDS_KMH` (file :data:`TABLE2_FILE`).
- :data:`TABLE3` -- growth per harmonic order of the maximum vertical axle-box
  acceleration, m·s⁻²·order⁻¹, rows = :data:`AMPLITUDES_MM`, columns =
  :data:`SPEEDS_KMH` (file :data:`TABLE3_FILE`).
"""

from __future__ import annotations

import csv
import io
from importlib import resources

import numpy as np

__all__ = [
    "SPEEDS_KMH",
    "ORDERS",
    "AMPLITUDES_MM",
    "TABLE2",
    "TABLE3",
    "TEXT_QUOTES",
    "FIG8_FREQUENCY_HZ",
    "FIG11_LINES_HZ",
    "FIG11_ORDERS",
    "table2",
    "table3",
]

#: Train speeds of Tables 2 and 3 (km/h).
SPEEDS_KMH: tuple[int, ...] = (200, 225, 250, 275, 300, 325, 350)

#: Harmonic orders of Table 2.
ORDERS: tuple[int, ...] = tuple(range(1, 26))

#: OOR amplitudes of Table 3 (mm).
AMPLITUDES_MM: tuple[float, ...] = (
    0.01, 0.02, 0.03, 0.04, 0.05, 0.06, 0.07, 0.08, 0.09, 0.10, 0.11, 0.12,
)

#: The package data files of Tables 2 and 3 (in ``polywheel.data``): a header
#: ``<row label>,200,...,350`` (km/h), then one row per order or amplitude.
TABLE2_FILE = "paper_table2.csv"
TABLE3_FILE = "paper_table3.csv"


def _read_table(name: str, row_label: str, rows: tuple[float, ...]) -> np.ndarray:
    """The table in package data file ``name`` as a read-only float64 array, rows ``rows``, columns the speeds."""
    text = resources.files("polywheel.data").joinpath(name).read_text(encoding="utf-8")
    header, *body = csv.reader(io.StringIO(text))
    if (
        header != [row_label, *map(str, SPEEDS_KMH)]
        or any(len(r) != len(header) for r in body)  # a blank or short row too
        or [float(r[0]) for r in body] != [float(r) for r in rows]
    ):
        raise RuntimeError(
            f"package data {name}: not a table of {row_label} {rows[0]}..{rows[-1]} by speeds {SPEEDS_KMH} km/h "
            "(the installed polywheel is damaged)"
        )
    table = np.array([[float(c) for c in r[1:]] for r in body], dtype=np.float64)
    table.setflags(write=False)
    return table


#: Table 2 as a read-only float64 array, shape (25, 7).
TABLE2: np.ndarray = _read_table(TABLE2_FILE, "order", ORDERS)

#: Table 3 as a read-only float64 array, shape (12, 7).
TABLE3: np.ndarray = _read_table(TABLE3_FILE, "amplitude_mm", AMPLITUDES_MM)

#: The quantitative claims of the running text (Section 4.1.1 and 4.2), verbatim numbers.
TEXT_QUOTES: dict[str, float] = {
    # "for the 25th-order polygonized wheel is 1421 ... which is 7.2 times ... a 4th-order"
    "table2_ratio_order25_to_order4_at_200kmh": 7.2,
    # "reaching 285 and 2115 for the 4th and 25th orders ... 1.44 and 1.49 times greater than at 200"
    "table2_ratio_350_to_200_order4": 1.44,
    "table2_ratio_350_to_200_order25": 1.49,
    # "23rd-order ... is 2034 ..., which is 4.9 times that for a 6th-order"
    "table2_ratio_order23_to_order6_at_350kmh": 4.9,
    # Table 3: "increases from 0.38 to 6.12 at 200 and from 1.05 to 10.22 at 350"
    "table3_200kmh_min": 0.38,
    "table3_200kmh_max": 6.12,
    "table3_350kmh_min": 1.05,
    "table3_350kmh_max": 10.22,
}

#: Theoretical characteristic frequency of the 24th order at 300 km/h, R = 0.46 m (Sec. 4.2), Hz.
FIG8_FREQUENCY_HZ: float = 691.9

#: Orders and line frequencies (Hz) of the real polygonised wheel of Fig. 11 (the paper's ref. 27).
FIG11_ORDERS: tuple[int, ...] = (1, 23, 24)
FIG11_LINES_HZ: tuple[float, ...] = (31.0, 710.0, 740.0)


def table2(order: int, speed_kmh: int) -> float:
    """Published Table 2 value (m·s⁻²·mm⁻¹) for ``order`` and ``speed_kmh``.

    Raises
    ------
    ValueError
        If ``order`` is not in 1..25 or ``speed_kmh`` is not a column of the table.
    """
    if order not in ORDERS:
        raise ValueError(f"order must be an integer in 1..25, was {order!r}")
    if speed_kmh not in SPEEDS_KMH:
        raise ValueError(f"speed_kmh must be one of {SPEEDS_KMH}, was {speed_kmh!r}")
    return float(TABLE2[ORDERS.index(order), SPEEDS_KMH.index(speed_kmh)])


def table3(amplitude_mm: float, speed_kmh: int) -> float:
    """Published Table 3 value (m·s⁻²·order⁻¹) for ``amplitude_mm`` and ``speed_kmh``.

    Raises
    ------
    ValueError
        If ``amplitude_mm`` is not a row (0.01..0.12 mm) or ``speed_kmh`` not a column.
    """
    matches = [i for i, a in enumerate(AMPLITUDES_MM) if abs(a - amplitude_mm) < 1e-9]
    if not matches:
        raise ValueError(f"amplitude_mm must be one of {AMPLITUDES_MM}, was {amplitude_mm!r}")
    if speed_kmh not in SPEEDS_KMH:
        raise ValueError(f"speed_kmh must be one of {SPEEDS_KMH}, was {speed_kmh!r}")
    return float(TABLE3[matches[0], SPEEDS_KMH.index(speed_kmh)])
