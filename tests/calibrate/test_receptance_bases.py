"""The frequency-domain transfer on the simulator's three track bases.

The simulator (:func:`polywheel.dynamics.simulate`) carries the slab's mortar on a rigid foundation,
on a foundation beam on the subgrade, or has no slab (``track_base``). On a soft mortar the
foundation beam's own resonance moves the P2 band by several dB; the frequency-domain model on the
same base must follow the time-domain simulator (an independent way to the same physics: a modal rail
on discrete fasteners, integrated in time) there, where the model on the rigid foundation cannot.
Measured (this commit), the default vehicle on the default slab with its mortar stiffness at 1/64 of
the default, 75 km/h, orders 4-11 (30-85 Hz): the model within 0.55 dB of the simulator on each of
the three bases (0.22 dB on the rigid ones), while the rigid-foundation model is up to 14 dB off the
simulator on the subgrade.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from polywheel.calibration.receptance import TRACK_BASES, transfer_matrix
from polywheel.params import Harmonic, default_parameters

SPEED_KMH = 75.0
ORDERS = (4, 5, 6, 7, 8, 9, 11)
AMP_MM = 0.02


def _soft_mortar():
    p = default_parameters()
    return dataclasses.replace(p, track=dataclasses.replace(p.track, mortar_stiffness=p.track.mortar_stiffness / 64))


def _model_db(params, base: str) -> np.ndarray:
    acc, _ = transfer_matrix(np.asarray(ORDERS, float), np.full(len(ORDERS), SPEED_KMH), params, track_base=base,
                             du=0.024, kmax=60.0)
    return 20 * np.log10(np.abs(acc[:, 0, 0]) * AMP_MM)


def _simulated_db(params, base: str) -> np.ndarray:
    from polywheel.dynamics import Scenario, simulate

    polygons = {"1L": tuple(Harmonic(n, AMP_MM * 1e-3, phase=0.3 * n) for n in ORDERS)}
    rec = simulate(Scenario(speed_kmh=SPEED_KMH, duration=3.0, track_irregularity=None, noise_rms=0.0, seed=1,
                            params=params, track_base=base, polygons=polygons))
    x = rec.channels["axlebox_1L"]
    t = np.arange(x.size) / rec.fs
    f = np.asarray(ORDERS) * SPEED_KMH / 3.6 / (2 * math.pi * params.vehicle.wheel_radius)
    return np.asarray([20 * np.log10(2 * abs(np.mean(x * np.exp(-2j * math.pi * fi * t)))) for fi in f])


def test_the_bases_are_the_simulators():
    from polywheel.dynamics.scenario import TRACK_BASES as SIMULATOR_BASES

    assert TRACK_BASES == SIMULATOR_BASES


@pytest.mark.parametrize("base", TRACK_BASES)
def test_each_base_follows_the_simulator_on_it(base):
    p = _soft_mortar()
    simulated = _simulated_db(p, base)
    assert np.abs(_model_db(p, base) - simulated).max() < 0.8
    if base == "subgrade":  # where the base matters: the rigid foundation's model is far off
        assert np.abs(_model_db(p, "rigid-foundation") - simulated).max() > 4.0


def test_limits_of_the_layers():
    """A subgrade far stiffer than the mortar is the rigid foundation; a mortar far stiffer than the pads
    (a slab that cannot move) is the rigid-slab base."""
    p = default_parameters()
    stiff_ground = dataclasses.replace(p, track=dataclasses.replace(p.track, subgrade_stiffness=1e16))
    assert _model_db(stiff_ground, "subgrade") == pytest.approx(_model_db(p, "rigid-foundation"), abs=0.01)
    locked = dataclasses.replace(p, track=dataclasses.replace(p.track, mortar_stiffness=1e18))
    assert _model_db(locked, "rigid-foundation") == pytest.approx(_model_db(p, "rigid-slab"), abs=0.01)


def test_an_unknown_base_is_named():
    with pytest.raises(ValueError, match="track_base"):
        transfer_matrix([5.0], [100.0], track_base="ballast")


def test_a_simulated_table_on_the_subgrade_is_the_simulators_there():
    """``build_calibration(track_base="subgrade")`` (``calibrate --params --track-base subgrade``) runs the
    simulator on that base: its table follows the subgrade model, not the rigid foundation's."""
    from polywheel.calibration.build import build_calibration

    p = _soft_mortar()
    cal = build_calibration(p, speeds_kmh=[SPEED_KMH], max_order=11, track_base="subgrade", workers=1)
    assert cal.metadata["track_base"] == "subgrade"
    orders = np.arange(1, 12, dtype=float)
    table_db = 20 * np.log10(cal.sensitivity[:, 0])

    def model_db(base: str) -> np.ndarray:
        acc, _ = transfer_matrix(orders, np.full(orders.size, SPEED_KMH), p, track_base=base, du=0.024, kmax=60.0)
        return 20 * np.log10(np.abs(acc[:, 0, 0]))

    assert np.abs(model_db("subgrade") - table_db).max() < 0.8
    assert np.abs(model_db("rigid-foundation") - table_db).max() > 4.0
    with pytest.raises(ValueError, match="track_base"):
        build_calibration(p, speeds_kmh=[SPEED_KMH], max_order=3, track_base="ballast")
