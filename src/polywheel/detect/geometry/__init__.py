"""The geometry of a record, in one place: track lines, the track's period, axle positions.

What the analysis knows of the vehicle and the track it ran on, given or measured:

- :mod:`~polywheel.detect.geometry.common_lines`: the lines every axle box shares
  (fastener / sleeper passing), on a grid of distance run, and the vehicle geometry read
  from the axle positions;
- :mod:`~polywheel.detect.geometry.period`: the track's long period (slab length,
  rail-joint spacing) from the comb of lines the channels share;
- :mod:`~polywheel.detect.geometry.axles`: the axle positions of the car, measured by
  cross-correlating the long waves of the axle boxes of one rail;
- :mod:`~polywheel.detect.geometry.record`: all of it resolved once per recording, beside
  what the config and the recording's metadata give
  (:meth:`polywheel.detect.AnalysisConfig.with_geometry`), into ``Findings.geometry``.

The names below are loaded on first use (the package imports nothing until then).
"""

from __future__ import annotations

from polywheel._lazy import lazy_attributes

_WHERE = {
    "FASTENER_RANGE_M": "common_lines",
    "TrackLine": "common_lines",
    "spatial_spectra": "common_lines",
    "track_lines": "common_lines",
    "fastener_line": "common_lines",
    "lone_support_line": "common_lines",
    "vehicle_geometry": "common_lines",
    "geometry_entry": "common_lines",
    "PERIOD_RANGE_M": "period",
    "TrackPeriod": "period",
    "track_period": "period",
    "comb_harmonic": "period",
    "MIN_AXLES": "axles",
    "VEHICLE_RANGES": "axles",
    "axle_positions": "axles",
    "measure_axle_positions": "axles",
    "ResolvedGeometry": "record",
    "resolve_geometry": "record",
}

__all__ = sorted(_WHERE)

__getattr__, __dir__ = lazy_attributes(__name__, {k: f"{__name__}.{m}" for k, m in _WHERE.items()}, __all__)
