"""``fit_calibration(track_base=...)``: the model fitted carries its slab on the base named.

Pairs made by the frequency-domain model on a soft mortar over the subgrade (where the foundation
beam's resonance moves the P2 band by several dB, ``test_receptance_bases.py``) are fitted on the
subgrade base and on the rigid foundation: on its own base the fit's leave-one-recording-out error
is the pairs' scatter, on the other it cannot be, and the table and the file say which base it is.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from polywheel.calibration.fit import fit_calibration
from polywheel.calibration.receptance import WHEEL_NAMES, transfer_matrix
from polywheel.params import default_parameters

RADIUS = 0.46
SCATTER_DB = 0.2


def _soft_mortar():
    p = default_parameters()
    return dataclasses.replace(p, track=dataclasses.replace(p.track, mortar_stiffness=p.track.mortar_stiffness / 64))


@pytest.fixture(scope="module")
def pairs():
    rng = np.random.default_rng(4)
    cells = []
    for r in range(10):
        speed = float(rng.uniform(60.0, 200.0))
        for order in rng.choice(np.arange(3, 25), size=6, replace=False):
            cells.append((f"run{r}", int(order), speed, WHEEL_NAMES[int(rng.integers(0, 8))]))
    acc, _ = transfer_matrix(np.asarray([c[1] for c in cells], float), np.asarray([c[2] for c in cells], float),
                             _soft_mortar(), track_base="subgrade", du=0.024, kmax=60.0)
    out = []
    for i, (rec, order, speed, wheel) in enumerate(cells):
        j = WHEEL_NAMES.index(wheel)
        db = rng.normal(0.0, SCATTER_DB)
        out.append((rec, wheel, order, speed, RADIUS, abs(acc[i, j, j]) * 0.02 * 10 ** (db / 20), 0.02))
    return out


def test_the_fit_on_the_right_base_leaves_only_the_scatter(pairs):
    names = ("unsprung_mass", "pad_stiffness")
    on_base, rep_base = fit_calibration(pairs, _soft_mortar(), fit_parameters=names, correction=False,
                                        track_base="subgrade")
    _, rep_rigid = fit_calibration(pairs, _soft_mortar(), fit_parameters=names, correction=False)
    assert rep_base.cv_error_db < 2 * SCATTER_DB < rep_rigid.cv_error_db
    assert on_base.metadata["track_base"] == rep_base.track_base == "subgrade"
    assert rep_rigid.track_base == "rigid-foundation"
    # the table is the subgrade model's: order 7 at 120 km/h (about 81 Hz, near the moved P2 band)
    acc, _ = transfer_matrix([7.0], [120.0], _soft_mortar(), track_base="subgrade", du=0.024, kmax=60.0)
    assert 20 * math.log10(on_base.sensitivity_at(7, 120.0) / abs(acc[0, 0, 0])) == pytest.approx(0.0, abs=0.5)


def test_an_unknown_base_is_refused(pairs):
    with pytest.raises(ValueError, match="track_base must be one of"):
        fit_calibration(pairs, track_base="ballast")


def test_a_parameter_at_its_bound_names_the_track_base(pairs, monkeypatch):
    """With the bounds drawn in so that the fit stops at one, the warning points to --track-base when
    the model is on the rigid foundation (a missing resonance is the common cause), not otherwise."""
    from polywheel.calibration import fit

    monkeypatch.setattr(fit, "BOUND_FACTOR", 1.05)
    names = ("unsprung_mass", "pad_stiffness")
    _, rigid = fit_calibration(pairs, _soft_mortar(), fit_parameters=names, correction=False)
    at_bound = [w for w in rigid.warnings if "stopped at its bound" in w]
    assert at_bound and all("--track-base subgrade" in w for w in at_bound)
    _, sub = fit_calibration(pairs, _soft_mortar(), fit_parameters=names, correction=False, track_base="subgrade")
    assert not any("--track-base" in w for w in sub.warnings)
