"""Frequency-domain vehicle-track transfer: axle-box acceleration per mm of wheel OOR.

The same system as :func:`polywheel.dynamics.simulate` (``model="full"``),
linearised about the static equilibrium and solved at one frequency at a
time instead of integrated in time:

- vehicle: the simulator's 17-DOF rigid car (car body, bogies, wheelsets
  bounce and roll, axle boxes on the axle ends, primary and secondary
  suspension), its dynamic stiffness ``K - Ω² M + iΩ C``;
- contact: the Hertz spring linearised at the static wheel load,
  ``k_H = 1.5 P0^(1/3) / G``;
- track, one infinite rail per side: a Timoshenko (or Euler) beam on the
  fastener pads *smeared* over their spacing (``k_f / l_s``), over the slab
  (an Euler beam, one rail's share) on the CA mortar on a rigid foundation
  (or on a foundation beam on the subgrade, or no slab: the simulator's three
  ``track_base``);
  the moving-load receptance between wheels ``d`` apart is
  ``α(Ω, v, d) = (1/2π) ∫ e^{ikd} / D(k, Ω - k v) dk`` (load moving at ``v``,
  its own frequency ``Ω``), integrated numerically on a sinh-graded
  wavenumber grid with the beam's asymptotic tail added.

A polygon ``a sin(nθ)`` on one wheel is a displacement ``a`` at
``Ω = n v / R`` in the contact spring of that wheel; the eight contact forces
solve ``(I/k_H + G_vehicle + A_track) P = a e_w`` and the axle-box
acceleration is ``Ω²`` times the vehicle's displacement there.

What it leaves out (the residuals of the comparison with the full simulator,
``tests/calibrate/test_receptance.py``): the discrete fasteners (the
pinned-pinned resonance near 945 Hz and the parametric fastener excitation)
and the truncation of the simulator's rail modes.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from polywheel._checks import choice, positive
from polywheel.calibration.model import TRACK_BASES
from polywheel.params import ParameterSet, default_parameters

__all__ = [
    "TRACK_BASES",
    "PhysicalParameters",
    "FIT_PARAMETER_UNITS",
    "transfer",
    "transfer_matrix",
    "sensitivity_table",
    "WHEEL_NAMES",
    "TABLE_GRID",
]

#: The wavenumber grid of the tables built from this model (the fit's and the speed shape's): a 12
#: times finer, twice longer grid changes the table by < 0.005 dB at orders 1-40, 30-400 km/h.
TABLE_GRID: dict[str, Any] = {"du": 0.024, "kmax": 60.0}
#: Wheel order of the vehicle model (the simulator's): axle 1 (leading) .. 4, left then right.
WHEEL_NAMES: tuple[str, ...] = ("1L", "1R", "2L", "2R", "3L", "3R", "4L", "4R")

#: Unit of each fitted physical quantity.
FIT_PARAMETER_UNITS: dict[str, str] = {
    "unsprung_mass": "kg (wheelset with its two axle boxes)",
    "contact_stiffness": "N/m (linearised Hertz, per wheel)",
    "pad_stiffness": "N/m (per fastener)",
    "pad_damping": "N s/m (per fastener)",
    "rail_mass": "kg/m (per rail)",
    "slab_mass": "kg/m (one rail's share of the slab)",
    "mortar_stiffness": "N/m^2 (per rail)",
    "primary_stiffness": "N/m (per axle box)",
}


@dataclass(frozen=True)
class PhysicalParameters:
    """The few physical quantities that set the transfer (SI units, see :data:`FIT_PARAMETER_UNITS`).

    Everything else (geometry, car body, bogies, rail bending and shear
    stiffness, slab bending, mortar damping) is read from the
    :class:`~polywheel.params.ParameterSet` it is combined with.
    """

    unsprung_mass: float
    contact_stiffness: float
    pad_stiffness: float
    pad_damping: float
    rail_mass: float
    slab_mass: float
    mortar_stiffness: float
    primary_stiffness: float

    def __post_init__(self) -> None:
        for f in dataclasses.fields(self):
            positive(getattr(self, f.name), f"PhysicalParameters.{f.name}")

    @classmethod
    def from_parameters(cls, params: ParameterSet | None = None) -> PhysicalParameters:
        """The values a parameter set implies (contact stiffness at its static wheel load)."""
        p = params or default_parameters()
        v, t = p.vehicle, p.track
        g = p.contact.hertz_constant(v.wheel_radius)
        return cls(
            unsprung_mass=v.wheelset_mass + 2 * v.axlebox_mass,
            contact_stiffness=1.5 * v.static_wheel_load ** (1.0 / 3.0) / g,
            pad_stiffness=t.fastener_stiffness,
            pad_damping=t.fastener_damping,
            rail_mass=t.rail_mass_per_length,
            slab_mass=t.slab_density * t.slab_width / 2.0 * t.slab_thickness,
            mortar_stiffness=t.mortar_stiffness,
            primary_stiffness=v.primary_stiffness,
        )

    def to_parameters(self, params: ParameterSet | None = None) -> ParameterSet:
        """The parameter set with these values written in (the inverse of :meth:`from_parameters`).

        The unsprung mass scales the wheelset mass, its roll inertia and the axle-box mass alike
        (which changes the static wheel load); the pad values are the fastener's, the rail mass
        its mass per length, the slab mass its density. The contact stiffness is written as
        ``contact.hertz_constant_override = 1.5 P0^(1/3) / k_H`` at the new static wheel load
        ``P0``, only where the tread's own constant does not already give it.
        ``PhysicalParameters.from_parameters(phys.to_parameters(p))`` is ``phys``.
        """
        p = params or default_parameters()
        v, t = p.vehicle, p.track
        scale = self.unsprung_mass / (v.wheelset_mass + 2 * v.axlebox_mass)
        vehicle = dataclasses.replace(
            v,
            wheelset_mass=v.wheelset_mass * scale,
            wheelset_roll_inertia=v.wheelset_roll_inertia * scale,
            axlebox_mass=v.axlebox_mass * scale,
            primary_stiffness=self.primary_stiffness,
        )
        track = dataclasses.replace(
            t,
            fastener_stiffness=self.pad_stiffness,
            fastener_damping=self.pad_damping,
            rail_mass_per_length=self.rail_mass,
            slab_density=self.slab_mass / (t.slab_width / 2.0 * t.slab_thickness),
            mortar_stiffness=self.mortar_stiffness,
        )
        contact = p.contact
        implied = 1.5 * vehicle.static_wheel_load ** (1.0 / 3.0) / contact.hertz_constant(vehicle.wheel_radius)
        if not math.isclose(implied, self.contact_stiffness, rel_tol=1e-9):
            g = 1.5 * vehicle.static_wheel_load ** (1.0 / 3.0) / self.contact_stiffness
            contact = dataclasses.replace(contact, hertz_constant_override=g)
        return dataclasses.replace(p, vehicle=vehicle, track=track, contact=contact)

    def as_dict(self) -> dict[str, float]:
        """Plain dict, name -> value."""
        return {f.name: float(getattr(self, f.name)) for f in dataclasses.fields(self)}


def _vehicle_matrices(params: ParameterSet, phys: PhysicalParameters):
    """The simulator's rigid-car matrices, with the unsprung mass and primary stiffness of ``phys``."""
    from polywheel.dynamics.coupled import vehicle_matrices

    v = params.vehicle
    base_unsprung = v.wheelset_mass + 2 * v.axlebox_mass
    scale = phys.unsprung_mass / base_unsprung
    vehicle = dataclasses.replace(
        v,
        wheelset_mass=v.wheelset_mass * scale,
        wheelset_roll_inertia=v.wheelset_roll_inertia * scale,
        axlebox_mass=v.axlebox_mass * scale,
        primary_stiffness=phys.primary_stiffness,
    )
    m, k, c, _fg, tw, tb, wheel_x, _dofs = vehicle_matrices(dataclasses.replace(params, vehicle=vehicle))
    return m, k, c, tw, tb, wheel_x


def _wavenumbers(du: float, kmax: float) -> tuple[np.ndarray, np.ndarray]:
    """Sinh-graded grid on [-kmax, kmax] (fine near 0, where the rail's waves are) and trapezoid weights."""
    umax = math.asinh(kmax)
    u = np.arange(-umax, umax + du / 2, du)
    k = np.sinh(u)
    w = np.cosh(u) * du
    w[0] *= 0.5
    w[-1] *= 0.5
    return k, w


def _support_stiffness(k: np.ndarray, omega: np.ndarray, params: ParameterSet, phys: PhysicalParameters,
                       track_base: str) -> np.ndarray:
    """Dynamic stiffness (force per length per displacement) under one rail: the smeared pads over the
    slab (one rail's share, an Euler beam) on the mortar, over a rigid foundation, over a foundation beam
    on the subgrade (``"subgrade"``), or the pads on a rigid base (``"rigid-slab"``): the simulator's three
    track bases. Each layer is in series with what is under it."""
    t = params.track
    kp = (phys.pad_stiffness + 1j * omega * phys.pad_damping) / t.fastener_spacing
    if track_base == "rigid-slab":
        return kp
    mortar = phys.mortar_stiffness + 1j * omega * t.mortar_damping
    if track_base == "subgrade":
        half = t.foundation_width / 2.0
        eib = t.foundation_youngs_modulus * half * t.foundation_thickness**3 / 12.0
        db = (eib * k**4 - t.foundation_density * half * t.foundation_thickness * omega**2
              + t.subgrade_stiffness + 1j * omega * t.subgrade_damping)
        mortar = mortar * db / (mortar + db)
    eis = t.slab_youngs_modulus * (t.slab_width / 2.0) * t.slab_thickness**3 / 12.0
    ds = eis * k**4 - phys.slab_mass * omega**2 + mortar
    return kp * ds / (kp + ds)


def _track_dynamic_stiffness(k: np.ndarray, omega: np.ndarray, params: ParameterSet, phys: PhysicalParameters,
                             rail_theory: str, track_base: str = "rigid-foundation") -> np.ndarray:
    """``D(k, ω)`` of one rail on its support (:func:`_support_stiffness`; force per length per displacement)."""
    t = params.track
    support = _support_stiffness(k, omega, params, phys, track_base)
    ei = t.rail_youngs_modulus * t.rail_second_moment * (1.0 + 1j * t.rail_loss_factor * np.sign(omega))
    m = phys.rail_mass
    if rail_theory == "euler":
        return ei * k**4 - m * omega**2 + support
    kga = t.rail_shear_coefficient * t.rail_shear_modulus * t.rail_area
    rhoi = t.rail_density * t.rail_second_moment
    return kga * k**2 - m * omega**2 + support - (kga * k) ** 2 / (ei * k**2 + kga - rhoi * omega**2)


def _rail_receptances(omega: np.ndarray, speed: np.ndarray, phase: np.ndarray, params: ParameterSet,
                      phys: PhysicalParameters, rail_theory: str, grid: tuple[np.ndarray, np.ndarray],
                      at_zero: np.ndarray, track_base: str = "rigid-foundation") -> np.ndarray:
    """Moving-load receptances ``α(Ω, v, d)`` (m/N), shape (n_cells, n_distances).

    ``phase`` is ``exp(i k d)`` (n_distances, n_k) for the distances ``d`` (response point minus
    load point); ``at_zero`` marks ``d = 0``.
    """
    k, w = grid
    d = _track_dynamic_stiffness(k[None, :], omega[:, None] - k[None, :] * speed[:, None], params, phys,
                                 rail_theory, track_base)
    out = (w[None, :] / d) @ phase.T / (2 * math.pi)
    if rail_theory != "euler":  # beyond the grid D ~ kGA k^2 (shear): the tail 2 / (2 pi kGA K) at d = 0
        t = params.track
        kga = t.rail_shear_coefficient * t.rail_shear_modulus * t.rail_area
        out = out + np.where(at_zero, 1.0 / (math.pi * kga * k[-1]), 0.0)[None, :]
    return out


def transfer_matrix(
    orders: Sequence[float] | np.ndarray,
    speeds_kmh: Sequence[float] | np.ndarray,
    params: ParameterSet | None = None,
    phys: PhysicalParameters | None = None,
    *,
    radius_m: float | Sequence[float] | np.ndarray | None = None,
    rail_theory: str = "timoshenko",
    track_base: str = "rigid-foundation",
    du: float = 0.004,
    kmax: float = 80.0,
) -> tuple[np.ndarray, np.ndarray]:
    """Axle-box acceleration and contact force per mm of OOR, for a polygon on each wheel in turn.

    Parameters
    ----------
    orders, speeds_kmh : 1-D arrays of the same length
        The cells (harmonic order, speed in km/h) to evaluate.
    params : ParameterSet, optional
        Vehicle and track (default: the seed's Table 1).
    phys : PhysicalParameters, optional
        The fitted quantities (default: those ``params`` implies).
    radius_m : float or 1-D array, optional
        Rolling radius per cell (default ``params.vehicle.wheel_radius``).
    rail_theory : {"timoshenko", "euler"}
        Rail beam theory.
    track_base : {"rigid-foundation", "subgrade", "rigid-slab"}
        What carries the slab, as the simulator's ``track_base``: the mortar on a rigid foundation,
        on a foundation beam on the subgrade (``params.track``'s ``foundation_*`` and ``subgrade_*``),
        or no slab (the pads on a rigid base).
    du, kmax : float
        Wavenumber grid: step in ``asinh(k)`` and the largest wavenumber (rad/m).

    Returns
    -------
    acceleration : ndarray, complex, shape (n_cells, 8, 8)
        ``[c, box, source]``: line acceleration (m/s² per mm) on axle box ``box`` for a
        polygon on wheel ``source`` (both in :data:`WHEEL_NAMES` order); ``abs`` is the
        peak amplitude.
    force : ndarray, complex, shape (n_cells, 8, 8)
        ``[c, wheel, source]``: contact-force line (N per mm).

    Raises
    ------
    ValueError
        On orders, speeds or radii that are not positive, arrays of different lengths, an unknown theory.
    """
    p = params or default_parameters()
    ph = phys or PhysicalParameters.from_parameters(p)
    n = np.atleast_1d(np.asarray(orders, dtype=np.float64))
    vk = np.atleast_1d(np.asarray(speeds_kmh, dtype=np.float64))
    if n.shape != vk.shape or n.ndim != 1:
        raise ValueError(f"orders and speeds_kmh must be 1-D of one length, got {n.shape} and {vk.shape}")
    if np.any(~np.isfinite(n)) or np.any(n <= 0) or np.any(~np.isfinite(vk)) or np.any(vk <= 0):
        raise ValueError("orders and speeds_kmh must be finite and > 0")
    if rail_theory not in ("timoshenko", "euler"):
        raise ValueError(f"rail_theory must be 'timoshenko' or 'euler', was {rail_theory!r}")
    choice(track_base, "track_base", TRACK_BASES)
    radius = np.broadcast_to(
        np.asarray(p.vehicle.wheel_radius if radius_m is None else radius_m, dtype=np.float64), n.shape
    )
    if np.any(~np.isfinite(radius)) or np.any(radius <= 0):
        raise ValueError("radius_m must be finite and > 0")
    m, kv, cv, tw, tb, wheel_x = _vehicle_matrices(p, ph)
    left = np.arange(0, 8, 2)
    right = left + 1
    xs = wheel_x[left]
    dist = (xs[:, None] - xs[None, :]).ravel()  # response (row) minus load (column)
    uniq, inv = np.unique(dist, return_inverse=True)
    k, w = _wavenumbers(du, kmax)
    phase = np.exp(1j * np.outer(uniq, k))
    speed = vk / 3.6
    omega = n * speed / radius
    z = kv[None] - omega[:, None, None] ** 2 * np.diag(m)[None] + 1j * omega[:, None, None] * cv[None]
    zinv_tw = np.linalg.solve(z, np.broadcast_to(tw.T, (n.size, *tw.T.shape)).astype(np.complex128))
    gv = tw[None] @ zinv_tw
    alpha = _rail_receptances(omega, speed, phase, p, ph, rail_theory, (k, w), uniq == 0.0, track_base)
    alpha = alpha[:, inv].reshape(n.size, 4, 4)
    a = np.zeros((n.size, 8, 8), dtype=np.complex128)
    a[:, left[:, None], left[None, :]] = alpha
    a[:, right[:, None], right[None, :]] = alpha
    system = np.eye(8)[None] / ph.contact_stiffness + gv + a
    force = np.linalg.solve(system, np.broadcast_to(np.eye(8) * 1e-3, system.shape).astype(np.complex128))
    box_disp = -(tb[None] @ (zinv_tw @ force))  # the contact forces push the wheels up
    return -(omega[:, None, None] ** 2) * box_disp, force


def transfer(
    orders: Sequence[float] | np.ndarray,
    speeds_kmh: Sequence[float] | np.ndarray,
    params: ParameterSet | None = None,
    phys: PhysicalParameters | None = None,
    *,
    source: str = "1L",
    **kwargs: Any,
) -> np.ndarray:
    """Complex axle-box acceleration (m/s² per mm) on every box, shape (n_cells, 8), for a polygon on ``source``.

    Keyword arguments as :func:`transfer_matrix`.

    Raises
    ------
    ValueError
        On an unknown source, or what :func:`transfer_matrix` refuses.
    """
    if source not in WHEEL_NAMES:
        raise ValueError(f"source must be one of {', '.join(WHEEL_NAMES)}, was {source!r}")
    acc, _ = transfer_matrix(orders, speeds_kmh, params, phys, **kwargs)
    return acc[:, :, WHEEL_NAMES.index(source)]


def sensitivity_table(
    orders: Sequence[int] | np.ndarray,
    speeds_kmh: Sequence[float] | np.ndarray,
    params: ParameterSet | None = None,
    phys: PhysicalParameters | None = None,
    **kwargs: Any,
) -> tuple[np.ndarray, np.ndarray, dict[str, dict[str, np.ndarray]]]:
    """The calibration table (m/s² per mm, wheel 1L), its force table and the cross-talk ratios on the grid.

    Returns
    -------
    sensitivity : ndarray (n_orders, n_speeds)
        ``|transfer|`` on the source's own axle box (wheel 1L).
    force_per_mm : ndarray (n_orders, n_speeds)
        Contact-force line of wheel 1L (N per mm).
    crosstalk : dict
        ``crosstalk[src][channel]``: complex ratio (n_orders, n_speeds) of the line on
        ``channel`` to that on the source's box, for sources 1L and 2L (the leading and
        trailing axle of a bogie), as :func:`polywheel.calibration.build.build_calibration`.
    """
    o = np.asarray(orders, dtype=np.float64)
    s = np.asarray(speeds_kmh, dtype=np.float64)
    oo, ss = np.meshgrid(o, s, indexing="ij")
    acc, force = transfer_matrix(oo.ravel(), ss.ravel(), params, phys, **kwargs)
    crosstalk: dict[str, dict[str, np.ndarray]] = {}
    for src in ("1L", "2L"):
        j = WHEEL_NAMES.index(src)
        own = acc[:, j, j]
        crosstalk[src] = {
            f"axlebox_{name}": (acc[:, i, j] / own).reshape(oo.shape)
            for i, name in enumerate(WHEEL_NAMES) if i != j
        }
    return np.abs(acc[:, 0, 0]).reshape(oo.shape), np.abs(force[:, 0, 0]).reshape(oo.shape), crosstalk
