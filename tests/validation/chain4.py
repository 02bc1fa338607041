"""A 4-DOF vehicle chain on a rail, integrated in time: a third generator family.

Shares no code with ``polywheel.dynamics`` or ``independent.py`` (which is linear and in the
frequency domain). Vertical, one wheel, ``z`` up:

- car body ``m_c`` on the secondary suspension ``k_s, c_s``; bogie share ``m_b`` on the primary
  ``k_p, c_p``; axle box ``m_a`` on the bearing ``k_ab, c_ab``; wheel ``m_w``;
- **nonlinear Hertz contact** ``F = C_H max(d, 0)^1.5``, ``d = z_r + h(x) + r(theta) - z_w``
  (loss of contact possible), ``C_H`` set from the linearised stiffness at the static load;
- the rail a single mode ``m_r`` on a foundation ``k_f (1 + m cos(2 pi x / l_s)), c_f``: the
  stiffness modulated at the sleeper spacing (parametric sleeper-passing excitation);
- inputs: wheel polygon ``r = sum a_n cos(n theta + phi_n)``, rail roughness ``h(x)``
  (random, wavenumber spectrum ``~ 1 / k^2`` from 0.02 to 5 m, plus a short-wave white part),
  speed constant or a linear ramp; white sensor noise.

Integration: classical RK4 at ``dt = 1 / max(4 fs, 40 kHz)`` (the stiffest mode, wheel on the
Hertz spring against the rail mass, is near 450 Hz; the linearised
chain's axle-box response peaks at about 3.4 m/s² per µm there, 0.13 at 50 Hz), then the axle box's acceleration is
decimated to ``fs`` (FIR anti-alias). The first ``settle`` seconds are dropped.
Everything is seeded.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
import scipy.signal

try:
    from numba import njit
except ImportError:  # pragma: no cover
    def njit(*a, **k):  # type: ignore[no-redef]
        return (lambda f: f) if not a or not callable(a[0]) else a[0]

__all__ = ["Chain", "ChainSignal", "generate", "recording"]


@dataclass(frozen=True)
class Chain:
    """Parameters (SI) of one wheel's chain."""

    m_c: float = 7000.0  # kg, car body share of one wheel
    m_b: float = 600.0  # kg, bogie frame share
    m_a: float = 60.0  # kg, axle box
    m_w: float = 700.0  # kg, half wheelset
    k_s: float = 0.3e6
    c_s: float = 2.0e4
    k_p: float = 1.0e6
    c_p: float = 1.0e4
    k_ab: float = 4.0e8  # N/m, bearing
    c_ab: float = 2.0e5
    k_hertz: float = 1.4e9  # N/m, linearised at the static load
    m_r: float = 200.0  # kg, rail modal mass
    k_f: float = 2.0e8  # N/m
    c_f: float = 6.0e5  # N s/m
    sleeper: float = 0.6  # m
    sleeper_modulation: float = 0.05


@dataclass
class ChainSignal:
    """What :func:`generate` returns."""

    acc: np.ndarray
    fs: float
    speed_mps: np.ndarray
    truth_mm: dict[int, float] = field(default_factory=dict)
    contact_loss: float = 0.0  # fraction of steps without contact


@njit(cache=True)
def _integrate(p, xs, hs, revs, poly_n, poly_a, poly_phi, dt, n_steps, v0, acc_v):  # pragma: no cover - numba
    m_c, m_b, m_a, m_w, k_s, c_s, k_p, c_p, k_ab, c_ab, c_h, m_r, k_f, c_f, ls, mod, g = p
    w_tot = (m_c + m_b + m_a + m_w) * g
    # static state (relative springs carry their loads)
    zr = -w_tot / k_f
    d0 = (w_tot / c_h) ** (2.0 / 3.0)
    zw = zr + d0
    za = zw - (m_c + m_b + m_a) * g / k_ab
    zb = za - (m_c + m_b) * g / k_p
    zc = zb - m_c * g / k_s
    y = np.array([zc, zb, za, zw, zr, 0.0, 0.0, 0.0, 0.0, 0.0])
    out = np.empty(n_steps)
    lost = 0
    dxs = xs[1] - xs[0]

    def rhs(yy, x, theta):
        zc, zb, za, zw, zr, vc, vb, va, vw, vr = yy
        j = int(x / dxs)
        fr = x / dxs - j
        h = hs[j] * (1.0 - fr) + hs[j + 1] * fr
        r = 0.0
        for i in range(poly_n.size):
            r += poly_a[i] * math.cos(poly_n[i] * theta + poly_phi[i])
        d = zr + h + r - zw
        f = c_h * d**1.5 if d > 0.0 else 0.0
        fs_ = k_s * (zb - zc) + c_s * (vb - vc)
        fp = k_p * (za - zb) + c_p * (va - vb)
        fab = k_ab * (zw - za) + c_ab * (vw - va)
        kf = k_f * (1.0 + mod * math.cos(2.0 * math.pi * x / ls))
        ac = (fs_ - m_c * g) / m_c
        ab = (fp - fs_ - m_b * g) / m_b
        aa = (fab - fp - m_a * g) / m_a
        aw = (f - fab - m_w * g) / m_w
        ar = (-f - kf * zr - c_f * vr) / m_r
        return np.array([vc, vb, va, vw, vr, ac, ab, aa, aw, ar]), d

    x = 0.0
    theta = 0.0
    for k in range(n_steps):
        v = v0 + acc_v * k * dt
        vm = v + 0.5 * acc_v * dt
        ve = v + acc_v * dt
        k1, d = rhs(y, x, theta)
        if d <= 0.0:
            lost += 1
        xm = x + 0.5 * dt * (v + vm) * 0.5
        tm = xm * revs
        k2, _ = rhs(y + 0.5 * dt * k1, xm, tm)
        k3, _ = rhs(y + 0.5 * dt * k2, xm, tm)
        xe = x + dt * 0.5 * (v + ve)
        k4, _ = rhs(y + dt * k3, xe, xe * revs)
        y = y + dt / 6.0 * (k1 + 2.0 * k2 + 2.0 * k3 + k4)
        x = xe
        theta = x * revs
        acc_box, _ = rhs(y, x, theta)
        out[k] = acc_box[7]
    return out, lost


def _roughness(length: float, dx: float, rms_long_mm: float, rms_short_mm: float, rng) -> np.ndarray:
    n = int(length / dx) + 2
    k = np.fft.rfftfreq(n, dx)  # cycles / m
    spec = rng.normal(size=k.size) + 1j * rng.normal(size=k.size)
    band = (k >= 1 / 5.0) & (k <= 1 / 0.02)
    long = np.zeros_like(k)
    long[band] = 1.0 / k[band]  # amplitude ~ 1/k (PSD ~ 1/k^2)
    h = np.fft.irfft(spec * long, n)
    h *= rms_long_mm * 1e-3 / max(float(np.std(h)), 1e-30)
    short = rng.normal(size=n)
    short = scipy.signal.lfilter([1.0], [1.0, -0.5], short)  # mild colour
    short *= rms_short_mm * 1e-3 / max(float(np.std(short)), 1e-30)
    return h + short


def generate(
    *,
    speed_kmh: float | tuple[float, float] = 250.0,
    duration: float = 2.0,
    fs: float = 10_000.0,
    radius: float = 0.46,
    polygon_mm: dict[int, float] | None = None,
    rough_long_mm: float = 0.05,
    rough_short_mm: float = 0.002,
    corrugation: tuple[float, float] | None = None,
    noise_rms: float = 1.0,
    settle: float = 0.3,
    seed: int = 0,
    chain: Chain = Chain(),
) -> ChainSignal:
    """Axle-box acceleration of the 4-DOF chain (see the module docstring).

    ``speed_kmh``: a constant or ``(start, end)`` of a linear ramp over the kept record.
    ``corrugation``: ``(wavelength m, amplitude mm)`` of a sinusoid added to the rail roughness over
    the whole track (its phase from a stream of its own, so the other draws do not change).
    """
    rng = np.random.default_rng(seed)
    v0_kmh, v1_kmh = (speed_kmh, speed_kmh) if np.isscalar(speed_kmh) else speed_kmh  # type: ignore[misc]
    fs_sim = max(4.0 * fs, 40_000.0)
    q = int(math.ceil(fs_sim / fs))
    fs_sim = q * fs
    dt = 1.0 / fs_sim
    total = duration + settle
    n_steps = int(round(total * fs_sim))
    v0, v1 = v0_kmh / 3.6, v1_kmh / 3.6
    acc_v = (v1 - v0) / duration
    v_start = v0 - acc_v * settle
    length = (max(v0, v1, v_start) + 1.0) * total + 10.0
    dx = 0.001
    hs = _roughness(length, dx, rough_long_mm, rough_short_mm, rng)
    xs = np.arange(hs.size) * dx
    if corrugation is not None:
        lam, a_mm = corrugation
        if not (lam > 0 and a_mm >= 0):
            raise ValueError(f"corrugation must be (wavelength m > 0, amplitude mm >= 0), was {corrugation!r}")
        hs = hs + a_mm * 1e-3 * np.cos(2 * math.pi * xs / lam + np.random.default_rng((seed, 1)).uniform(0, 2 * math.pi))
    orders = sorted((polygon_mm or {}).items())
    poly_n = np.array([float(n) for n, _ in orders], dtype=np.float64)
    poly_a = np.array([a * 1e-3 for _, a in orders], dtype=np.float64)
    poly_phi = rng.uniform(0, 2 * math.pi, size=len(orders))
    c = chain
    w_tot = (c.m_c + c.m_b + c.m_a + c.m_w) * 9.81
    d0 = 1.5 * w_tot / c.k_hertz  # k = 1.5 F / d for F = C d^1.5
    c_h = w_tot / d0**1.5
    p = (c.m_c, c.m_b, c.m_a, c.m_w, c.k_s, c.c_s, c.k_p, c.c_p, c.k_ab, c.c_ab, c_h, c.m_r, c.k_f, c.c_f,
         c.sleeper, c.sleeper_modulation, 9.81)
    raw, lost = _integrate(np.array(p), xs, hs, 1.0 / radius, poly_n, poly_a, poly_phi, dt, n_steps, v_start, acc_v)
    acc = scipy.signal.resample_poly(raw, 1, q)
    keep = int(round(settle * fs))
    acc = acc[keep : keep + int(round(duration * fs))]
    acc = acc - acc.mean() + noise_rms * rng.normal(size=acc.size)
    t = np.arange(acc.size) / fs
    v = v0 + acc_v * t
    return ChainSignal(acc=acc, fs=fs, speed_mps=v, truth_mm=dict(polygon_mm or {}), contact_loss=lost / n_steps)


def recording(sig: ChainSignal, *, radius: float = 0.46, name: str = "axlebox_1L"):
    """A :class:`polywheel.io.Recording` of ``sig`` with its speed per sample."""
    from polywheel.io import Recording

    return Recording(channels={name: sig.acc}, fs=sig.fs, speed=sig.speed_mps, wheel_radius=radius)
