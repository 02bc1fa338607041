"""The ``simvar`` family of ``attribution_families.py``: the project's simulator on vehicles and tracks drawn per car.

The ``simulator`` family runs :func:`polywheel.dynamics.simulate` on the default vehicle and track
(the ones every rule was written against). ``simvar`` runs the same simulator with the vehicle, the
track, the irregularity, the roughness and the sensor noise drawn per car from wide, physically
plausible ranges (metro to high speed), from the case's own seeded stream
(``np.random.default_rng([case["seed"], 11])``), so that no rule was tuned on these cars:

- unsprung masses: wheelset mass (and its roll inertia) x0.6-1.6, axle-box mass x0.6-1.6;
- primary stiffness and damping x0.5-2 each, secondary x0.5-2 each (log-uniform);
- car body mass x0.7-1.3, bogie mass and inertias x0.7-1.5;
- wheel radius 0.40-0.47 m, wheelbase 2.0-3.0 m, bogie distance 9-19 m;
- rail CHN60 or UIC54; fastener spacing 0.55-0.70 m, pad stiffness and damping x0.5-2 each
  (log-uniform); mortar stiffness 1.5e9-3e11 N/m^2 (log-uniform); base rigid foundation, subgrade
  (subgrade stiffness x0.5-2) or rigid slab;
- track irregularity class chinese / german-low / german-high; rail roughness on or off;
- sensor noise 0.2-1.0 m/s^2 RMS;
- hum (where the case draws it): one tone at 50, 100, 150 or 300 Hz, 0.2-0.8 m/s^2, in phase on
  all channels (as ``tests/validation/modal_car.py`` adds it; the simulator has none of its own).

The cases themselves (speed, polygons, corrugation, hum, the partial boxes) come from
``attribution_families._draw_case`` like every other family's.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable
from typing import Any

import numpy as np

#: (mass per length kg/m, second moment m^4, area m^2) of the rails drawn from.
RAILS = {"CHN60": (60.64, 3.217e-5, 7.745e-3), "UIC54": (54.77, 2.346e-5, 6.977e-3)}
TRACK_BASES = ("rigid-foundation", "subgrade", "rigid-slab")
IRREGULARITIES = ("chinese", "german-low", "german-high")
HUM_HZ = (50.0, 100.0, 150.0, 300.0)


@dataclasses.dataclass(frozen=True)
class SimvarCar:
    """One drawn car and track: the parameters and the scenario settings the simulator takes."""

    params: Any  # polywheel.params.ParameterSet
    track_base: str
    track_irregularity: str
    rail_roughness: bool
    noise_rms: float
    hum_hz: float
    hum_amplitude: float  # m/s^2
    rail: str

    @property
    def wheel_radius(self) -> float:
        """Nominal rolling radius of every wheel, m."""
        return float(self.params.vehicle.wheel_radius)


def draw_car(case: dict[str, Any]) -> SimvarCar:
    """The vehicle and track of ``case`` (drawn from ``default_rng([case["seed"], 11])``)."""
    from polywheel.params import ParameterSet, TrackParams, VehicleParams

    rng = np.random.default_rng([case["seed"], 11])
    u = rng.uniform

    def logu(lo: float, hi: float) -> float:
        return float(np.exp(rng.uniform(math.log(lo), math.log(hi))))

    v0, t0 = VehicleParams(), TrackParams()
    m_ws, m_box, m_bogie = u(0.6, 1.6), u(0.6, 1.6), u(0.7, 1.5)
    vehicle = dataclasses.replace(
        v0, wheelset_mass=v0.wheelset_mass * m_ws, wheelset_roll_inertia=v0.wheelset_roll_inertia * m_ws,
        axlebox_mass=v0.axlebox_mass * m_box, bogie_mass=v0.bogie_mass * m_bogie,
        bogie_pitch_inertia=v0.bogie_pitch_inertia * m_bogie, bogie_roll_inertia=v0.bogie_roll_inertia * m_bogie,
        car_body_mass=v0.car_body_mass * u(0.7, 1.3),
        primary_stiffness=v0.primary_stiffness * logu(0.5, 2.0), primary_damping=v0.primary_damping * logu(0.5, 2.0),
        secondary_stiffness=v0.secondary_stiffness * logu(0.5, 2.0),
        secondary_damping=v0.secondary_damping * logu(0.5, 2.0),
        wheel_radius=u(0.40, 0.47), half_wheelbase=u(2.0, 3.0) / 2, half_bogie_distance=u(9.0, 19.0) / 2)
    rail = str(rng.choice(sorted(RAILS)))
    mass, second_moment, area = RAILS[rail]
    track = dataclasses.replace(
        t0, rail_mass_per_length=mass, rail_second_moment=second_moment, rail_area=area,
        fastener_spacing=u(0.55, 0.70), fastener_stiffness=t0.fastener_stiffness * logu(0.5, 2.0),
        fastener_damping=t0.fastener_damping * logu(0.5, 2.0), mortar_stiffness=logu(1.5e9, 3e11),
        subgrade_stiffness=t0.subgrade_stiffness * logu(0.5, 2.0))
    return SimvarCar(params=ParameterSet(vehicle=vehicle, track=track),
                     track_base=str(rng.choice(TRACK_BASES)), track_irregularity=str(rng.choice(IRREGULARITIES)),
                     rail_roughness=bool(rng.uniform() < 0.5), noise_rms=u(0.2, 1.0),
                     hum_hz=float(rng.choice(HUM_HZ)), hum_amplitude=u(0.2, 0.8), rail=rail)


def simvar_recording(case: dict[str, Any], observable: Callable[[dict[str, Any], float], None],
                     duration_s: float) -> Any:
    """The case's 8-channel recording on its drawn car; ``observable(case, radius)`` trims
    ``case["polygons"]`` to what the recording can hold (as for the other families)."""
    from polywheel.dynamics import Scenario, simulate
    from polywheel.excitation.track import Corrugation
    from polywheel.params import Harmonic

    car = draw_car(case)
    rng = np.random.default_rng(case["seed"])
    observable(case, car.wheel_radius)
    corr = None
    if case["corr_order"]:
        lam = 2 * math.pi * car.wheel_radius / case["corr_order"]
        corr = Corrugation(wavelength=lam, amplitude=0.01e-3, start=-100.0, length=1e4)
    sc = Scenario(speed_kmh=case["speed_kmh"], duration=duration_s, track_irregularity=car.track_irregularity,
                  rail_roughness=car.rail_roughness, noise_rms=car.noise_rms, seed=case["seed"], params=car.params,
                  track_base=car.track_base,
                  polygons={w: tuple(Harmonic(n, mm * 1e-3, phase=float(rng.uniform(0, 6.28)))
                                     for n, mm in p.items()) for w, p in case["polygons"].items()},
                  corrugation=corr)
    rec = simulate(sc)
    if not case["hum"]:
        return rec
    n = next(iter(rec.channels.values())).size
    t = rec.start_time + np.arange(n) / rec.fs
    tone = car.hum_amplitude * np.sin(2 * math.pi * car.hum_hz * t + rng.uniform(0, 2 * math.pi))
    return dataclasses.replace(rec, channels={k: v + tone for k, v in rec.channels.items()})
