"""The example recording shipped with polywheel (made by our own simulator).

``example_polygon.csv``: one second of a CRH-type car at 300 km/h on the
default slab track with rail roughness, sampled at 5120 Hz; axle box 1L sits
on a wheel with a 20th-order polygon of 0.03 mm (plus a 0.01 mm 7th order),
1R on a round wheel. Accelerations are rounded to 1e-4 m/s² (a 16-bit-ish
sensor), which keeps the file small.

>>> from polywheel.examples import example_recording
>>> rec = example_recording()                     # doctest: +SKIP
>>> rec.fs, rec.channel_names                     # doctest: +SKIP
(5120.0, ['axlebox_1L', 'axlebox_1R'])
"""

from __future__ import annotations

from importlib import resources
from pathlib import Path
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from polywheel.io import Recording

__all__ = ["EXAMPLE_NAME", "example_path", "example_recording", "make_example", "EXAMPLE_SCENARIO"]

EXAMPLE_NAME = "example_polygon.csv"

#: How the example was made (see :func:`make_example`).
EXAMPLE_SCENARIO: dict[str, Any] = {
    "speed_kmh": 300.0,
    "duration": 1.0,
    "fs": 5120.0,
    "polygons": {"1L": [(20, 0.03e-3), (7, 0.01e-3)]},
    "wheels": ("1L", "1R"),
    "model": "full",  # the model the default calibration was built with
    "rail_roughness": True,
    "seed": 2026,
    "quantum_ms2": 1e-4,
}


def example_path() -> Path:
    """Path of the shipped example recording (CSV)."""
    return Path(str(resources.files("polywheel") / "data" / EXAMPLE_NAME))


def example_recording() -> Recording:
    """The shipped example as a :class:`~polywheel.io.Recording`."""
    from polywheel.io import read_recording

    return read_recording(example_path())


def make_example(path: str | Path | None = None) -> Path:
    """Simulate the example recording and write it (default: the shipped location).

    Needs :func:`polywheel.dynamics.simulate`; takes a few seconds.
    """
    import numpy as np

    from polywheel.dynamics import Scenario, simulate
    from polywheel.io import Recording, write_recording
    from polywheel.params import Harmonic

    s = EXAMPLE_SCENARIO
    scenario = Scenario(
        speed_kmh=s["speed_kmh"],
        duration=s["duration"],
        fs=s["fs"],
        polygons={
            w: tuple(Harmonic(order=n, amplitude=a) for n, a in hs)
            for w, hs in s["polygons"].items()
        },
        wheels=s["wheels"],
        model=s["model"],
        rail_roughness=s["rail_roughness"],
        seed=s["seed"],
    )
    rec = simulate(scenario)
    q = s["quantum_ms2"]
    channels = {name: np.round(values / q) * q for name, values in rec.channels.items()}
    channels = {name: np.array([float(f"{v:.4f}") for v in x]) for name, x in channels.items()}
    metadata = dict(rec.metadata)
    metadata.update(
        {
            "description": "polywheel example: 20th-order polygon 0.03 mm (+ 7th 0.01 mm) on 1L, 1R round",
            "example_scenario": {
                k: (list(v) if isinstance(v, tuple) else v) for k, v in s.items() if k != "polygons"
            },
            "polygons_mm": {
                w: {str(n): round(a * 1e3, 6) for n, a in hs} for w, hs in s["polygons"].items()
            },
        }
    )
    out = Recording(
        channels=channels,
        fs=rec.fs,
        speed=rec.speed,
        wheel_radius=rec.wheel_radius,
        positions={k: v for k, v in rec.positions.items() if v is not None},
        metadata=metadata,
        provenance={"simulation": "polywheel.examples.make_example"},
        start_time=rec.start_time,
    )
    return write_recording(out, path if path is not None else example_path())
