"""Excitations: wheel polygons and roughness; track irregularity, rail roughness, corrugation.

- :func:`characteristic_frequency` ``f = n v / (2 π R)``
- wheel: :func:`radius_deviation`, :func:`axle_polygons`, :func:`harmonics_from_profile`,
  :func:`load_profile`, :func:`roughness_level_db`, :func:`amplitude_from_level_db`
- track: :func:`track_psd`, :func:`roughness_psd`, :func:`track_profile`,
  :class:`Corrugation`, :class:`TrackJoints`, :func:`joint_profile`
"""

from polywheel.excitation.track import (
    ISO3095_LEVELS_DB,
    SPECTRA,
    Corrugation,
    TrackJoints,
    TrackProfile,
    corrugation_profile,
    joint_profile,
    roughness_psd,
    sample_profile,
    track_profile,
    track_psd,
)
from polywheel.excitation.wheel import (
    amplitude_from_level_db,
    axle_polygons,
    characteristic_frequency,
    harmonics_from_levels,
    harmonics_from_profile,
    load_profile,
    order_levels_db,
    radius_deviation,
    roughness_level_db,
)

__all__ = [
    "ISO3095_LEVELS_DB",
    "SPECTRA",
    "Corrugation",
    "TrackJoints",
    "TrackProfile",
    "amplitude_from_level_db",
    "axle_polygons",
    "characteristic_frequency",
    "corrugation_profile",
    "harmonics_from_levels",
    "joint_profile",
    "harmonics_from_profile",
    "load_profile",
    "order_levels_db",
    "radius_deviation",
    "roughness_level_db",
    "roughness_psd",
    "sample_profile",
    "track_profile",
    "track_psd",
]
