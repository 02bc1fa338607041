"""The typed-in Tables 2 and 3 (package data files) against the seed paper's own text."""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np
import pytest

from polywheel.paper import published as pub

SEED = Path(__file__).resolve().parents[3] / "shared" / "seed" / "000_d8d581e03e9c46c0.txt"


class TestSpotChecks:
    """Numbers read by eye from the seed (Tables 2-3 and the running text)."""

    @pytest.mark.parametrize(
        ("order", "speed", "value"),
        [
            (25, 200, 1421),
            (25, 350, 2115),
            (4, 200, 198),
            (4, 350, 285),
            (23, 350, 2034),
            (6, 350, 415),
            (1, 200, 108),
            (13, 300, 872),
            (20, 275, 1450),
            (10, 250, 394),
        ],
    )
    def test_table2_cells(self, order: int, speed: int, value: float) -> None:
        assert pub.table2(order, speed) == value

    @pytest.mark.parametrize(
        ("amp", "speed", "value"),
        [
            (0.12, 200, 6.12),
            (0.12, 350, 10.22),
            (0.01, 200, 0.38),
            (0.01, 350, 1.05),
            (0.03, 350, 3.73),
            (0.06, 275, 5.28),
            (0.10, 300, 8.11),
        ],
    )
    def test_table3_cells(self, amp: float, speed: int, value: float) -> None:
        assert pub.table3(amp, speed) == pytest.approx(value, abs=1e-12)

    def test_text_ratios_follow_from_table2(self) -> None:
        # The text: 7.2x (order 25 / order 4 at 200), 1.44x and 1.49x (350 / 200),
        # 4.9x (order 23 / order 6 at 350) -- all rounded in the paper.
        q = pub.TEXT_QUOTES
        assert pub.table2(25, 200) / pub.table2(4, 200) == pytest.approx(
            q["table2_ratio_order25_to_order4_at_200kmh"], abs=0.05)
        assert pub.table2(4, 350) / pub.table2(4, 200) == pytest.approx(
            q["table2_ratio_350_to_200_order4"], abs=0.005)
        assert pub.table2(25, 350) / pub.table2(25, 200) == pytest.approx(
            q["table2_ratio_350_to_200_order25"], abs=0.005)
        assert pub.table2(23, 350) / pub.table2(6, 350) == pytest.approx(
            q["table2_ratio_order23_to_order6_at_350kmh"], abs=0.05)

    def test_table3_range_quoted_in_text(self) -> None:
        col200 = pub.TABLE3[:, pub.SPEEDS_KMH.index(200)]
        col350 = pub.TABLE3[:, pub.SPEEDS_KMH.index(350)]
        assert col200.min() == pub.TEXT_QUOTES["table3_200kmh_min"]
        assert col200.max() == pub.TEXT_QUOTES["table3_200kmh_max"]
        assert col350.min() == pub.TEXT_QUOTES["table3_350kmh_min"]
        assert col350.max() == pub.TEXT_QUOTES["table3_350kmh_max"]

    def test_fig8_frequency_is_the_wavelength_fixing_formula(self) -> None:
        # f = n v / (2 pi R) = 24 * (300/3.6) / (2 pi 0.46) = 691.98 Hz; the paper
        # truncates to 691.9.
        f = 24 * (300 / 3.6) / (2 * np.pi * 0.46)
        assert pub.FIG8_FREQUENCY_HZ <= f < pub.FIG8_FREQUENCY_HZ + 0.1

    def test_shapes_and_read_only(self) -> None:
        assert pub.TABLE2.shape == (25, 7)
        assert pub.TABLE3.shape == (12, 7)
        with pytest.raises(ValueError):
            pub.TABLE2[0, 0] = 1.0

    def test_raises(self) -> None:
        with pytest.raises(ValueError, match="order"):
            pub.table2(26, 200)
        with pytest.raises(ValueError, match="speed_kmh"):
            pub.table2(1, 210)
        with pytest.raises(ValueError, match="amplitude_mm"):
            pub.table3(0.015, 200)

    def test_a_damaged_table_file_is_refused(self, tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
        # the data file with a speed column missing, and with a row too few
        monkeypatch.setattr(pub.resources, "files", lambda package: tmp_path)
        (tmp_path / "short.csv").write_text("order,200,225\n1,108,122\n", encoding="utf-8")
        with pytest.raises(RuntimeError, match=r"short.csv: not a table of order 1..25 by speeds"):
            pub._read_table("short.csv", "order", pub.ORDERS)
        rows = "".join(f"{a:.2f},1,2,3,4,5,6,7\n" for a in pub.AMPLITUDES_MM[:-1])
        (tmp_path / "few.csv").write_text("amplitude_mm,200,225,250,275,300,325,350\n" + rows, encoding="utf-8")
        with pytest.raises(RuntimeError, match="the installed polywheel is damaged"):
            pub._read_table("few.csv", "amplitude_mm", pub.AMPLITUDES_MM)


def _seed_rows(text: str, first: str, n: int) -> np.ndarray:
    lines = text.splitlines()
    start = next(i for i, line in enumerate(lines) if line.startswith(first))
    rows = []
    for line in lines[start : start + n]:
        cells = re.split(r"\s+", line.strip())
        rows.append([float(c) for c in cells[1:]])
    return np.array(rows)


@pytest.mark.skipif(not SEED.exists(), reason="seed text not found beside the repository")
class TestAgainstSeedText:
    """Every cell, parsed from the seed's text file (independent of the typing)."""

    def test_table2_whole(self) -> None:
        text = SEED.read_text(encoding="utf-8")
        section = text[text.index("Table 2. Growth per unit OOR amplitude"):]
        table = _seed_rows(section, "1\t108", 25)
        np.testing.assert_array_equal(table, pub.TABLE2)

    def test_table3_whole(self) -> None:
        text = SEED.read_text(encoding="utf-8")
        section = text[text.index("Table 3. Growth per harmonic order"):]
        table = _seed_rows(section, "0.01\t", 12)
        np.testing.assert_array_equal(table, pub.TABLE3)
