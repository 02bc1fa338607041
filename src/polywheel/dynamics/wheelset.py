"""Flexible wheelsets: the axle as an Euler-Bernoulli beam carrying the wheels.

Optional (``simulate(..., flexible_wheelsets=True)``): each wheelset gets the
first vertical bending modes of a free-free axle beam with the wheels (mass
and rotary inertia) and the axle boxes lumped on it, on top of its rigid
bounce and roll. The default :class:`AxleParams` are typical values for a
high-speed axle, not from the paper (whose wheelset came from an ANSYS model
it does not give); they make the wheel masses add up with the axle to the
paper's 1.5 t wheelset.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from polywheel._checks import positive

__all__ = ["AxleParams", "axle_modes", "beam_fe"]


@dataclass(frozen=True)
class AxleParams:
    """Axle beam and what it carries (SI units; typical values, see the module notes)."""

    diameter: float = 0.20  # m, axle body
    length: float = 2.2  # m, end to end (journals beyond the axle boxes)
    youngs_modulus: float = 2.06e11
    density: float = 7850.0
    wheel_mass: float = 480.0  # kg each; with the 543 kg axle ~1.5 t
    wheel_rotary_inertia: float = 25.0  # kg m^2 about the track-longitudinal axis (~ m r^2 / 4)
    damping_ratio: float = 0.02
    n_modes: int = 4

    def __post_init__(self) -> None:
        for name in ("diameter", "length", "youngs_modulus", "density", "wheel_mass", "wheel_rotary_inertia"):
            positive(getattr(self, name), f"AxleParams.{name}")
        if not (0 <= self.damping_ratio < 1):
            raise ValueError(f"AxleParams.damping_ratio must be in [0, 1), was {self.damping_ratio!r}")
        if not isinstance(self.n_modes, int) or not 1 <= self.n_modes <= 6:
            raise ValueError(f"AxleParams.n_modes must be an integer 1-6, was {self.n_modes!r}")


def beam_fe(nodes: np.ndarray, ei: float, rho_a: float) -> tuple[np.ndarray, np.ndarray]:
    """Consistent-mass Euler-Bernoulli FE matrices (DOFs w, θ per node) on the node positions.

    Raises
    ------
    ValueError
        On fewer than two nodes or nodes not increasing.
    """
    x = np.asarray(nodes, dtype=np.float64)
    if x.ndim != 1 or x.size < 2 or np.any(np.diff(x) <= 0):
        raise ValueError("`nodes` must be at least two increasing positions")
    n = x.size
    k = np.zeros((2 * n, 2 * n))
    m = np.zeros((2 * n, 2 * n))
    for e in range(n - 1):
        h = x[e + 1] - x[e]
        ke = ei / h**3 * np.array(
            [[12, 6 * h, -12, 6 * h], [6 * h, 4 * h * h, -6 * h, 2 * h * h],
             [-12, -6 * h, 12, -6 * h], [6 * h, 2 * h * h, -6 * h, 4 * h * h]]
        )
        me = rho_a * h / 420 * np.array(
            [[156, 22 * h, 54, -13 * h], [22 * h, 4 * h * h, 13 * h, -3 * h * h],
             [54, 13 * h, 156, -22 * h], [-13 * h, -3 * h * h, -22 * h, 4 * h * h]]
        )
        idx = slice(2 * e, 2 * e + 4)
        k[idx, idx] += ke
        m[idx, idx] += me
    return k, m


def axle_modes(
    axle: AxleParams, *, wheel_y: float, box_y: float, box_mass: float
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """First flexible modes of the free-free axle with wheels and axle boxes lumped on it.

    Parameters
    ----------
    axle : AxleParams
        The axle.
    wheel_y, box_y : float
        Lateral positions (m) of the wheel contact points and the axle boxes (±).
    box_mass : float
        Axle-box mass (kg) at each ±box_y.

    Returns
    -------
    freqs_hz : (n_modes,)
        Natural frequencies (Hz), lowest first (rigid bounce and roll excluded).
    at_wheels : (n_modes, 2)
        Mass-normalised mode shapes at the left (+y) and right (−y) wheel.
    at_boxes : (n_modes, 2)
        … at the left and right axle box.

    Raises
    ------
    ValueError
        If the wheels or boxes are not on the axle.
    """
    from scipy.linalg import eigh

    half = axle.length / 2
    if not (0 < wheel_y < half and 0 < box_y < half):
        raise ValueError(f"wheels (±{wheel_y} m) and axle boxes (±{box_y} m) must lie on the axle (±{half} m)")
    base = np.linspace(-half, half, 45)
    nodes = np.unique(np.concatenate([base, [-box_y, -wheel_y, wheel_y, box_y]]))
    area = math.pi * axle.diameter**2 / 4
    ei = axle.youngs_modulus * math.pi * axle.diameter**4 / 64
    k, m = beam_fe(nodes, ei, axle.density * area)
    for y, mass, rot in ((wheel_y, axle.wheel_mass, axle.wheel_rotary_inertia), (box_y, box_mass, 0.0)):
        for sign in (1.0, -1.0):
            j = int(np.argmin(np.abs(nodes - sign * y)))
            m[2 * j, 2 * j] += mass
            m[2 * j + 1, 2 * j + 1] += rot
    vals, vecs = eigh(k, m)
    keep = slice(2, 2 + axle.n_modes)  # the two rigid-body modes come first
    freqs = np.sqrt(np.clip(vals[keep], 0.0, None)) / (2 * math.pi)
    shapes = vecs[:, keep]  # eigh normalises to shapes.T m shapes = I

    def at(y: float) -> np.ndarray:
        return np.array([shapes[2 * int(np.argmin(np.abs(nodes - s * y))), :] for s in (1.0, -1.0)]).T

    return freqs, at(wheel_y), at(box_y)
