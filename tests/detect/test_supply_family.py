"""A supply's hum family is no track line (issue 22, single channel).

``supply_family`` on spatial spectra of sines in white noise at a steady 29.1 m/s: a family whose
fundamental is the third harmonic of the 16.7 Hz railway supply (50 Hz) is hum when the supply's
16.7 or 33.3 Hz stands in the record too; the same family alone is not judged, nor a family at 4 x
16.7 Hz beside a 50 Hz line (the public grid's, no evidence of 16.7 Hz), nor any family once the
speed changes.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from polywheel.detect.geometry.common_lines import spatial_spectra, supply_family, track_lines

FS = 5000.0
V = 29.1  # m/s


def _spectra(tones: dict[float, float], fundamental_hz: float = 50.0, seed: int = 0):
    t = np.arange(int(2.0 * FS)) / FS
    rng = np.random.default_rng(seed)
    x = rng.normal(0.0, 0.3, t.size) + sum(a * np.sin(2 * math.pi * f * t + 1.0) for f, a in tones.items())
    speed = np.full(t.size, V)
    spectra = spatial_spectra([x], FS, speed)
    (family,) = [t for t in track_lines([x], FS, speed, spectra=spectra) if abs(t.frequency_hz - fundamental_hz) < 0.5]
    return family, spectra


@pytest.mark.parametrize("witness", [50.0 / 3.0, 100.0 / 3.0])
def test_a_family_on_a_supply_harmonic_with_the_base_in_the_record_is_hum(witness):
    family, spectra = _spectra({50.0: 2.5, 100.2: 2.0, witness: 2.0})  # 100.2 Hz: a polygon's line
    assert supply_family(family, spectra)
    assert not supply_family(family, spectra, speed_spread=0.01)  # a changing speed smears the tones


def test_the_family_without_the_bases_other_harmonics_is_not_judged():
    family, spectra = _spectra({50.0: 2.5, 100.2: 2.0})
    assert not supply_family(family, spectra)


def test_a_higher_supplys_line_is_no_witness():
    # a family at 66.7 Hz (4 x 16.7) beside a 50 Hz line: 50 Hz is 3 x 16.7 Hz, but the public grid's own
    family, spectra = _spectra({200.0 / 3.0: 2.5, 133.6: 2.0, 50.0: 2.0}, fundamental_hz=200.0 / 3.0)
    assert not supply_family(family, spectra)
