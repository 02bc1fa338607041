"""The line extractors by method name: ``analyze(..., method="order-spectrum" | "eemd-wvd")``.

A registry like :func:`scipy.integrate.solve_ivp`'s methods. Each extractor is a
:class:`polywheel.detect.lines.Extractor`; the order spectrum's lives in
:mod:`polywheel.detect.lines`, the seed's EEMD-WVD ridge in
:mod:`polywheel.detect.eemd_wvd_lines`. This module sits above both, so neither imports
the other.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import TYPE_CHECKING

import numpy as np

from polywheel.detect.eemd_wvd_lines import eemd_wvd_line_table
from polywheel.detect.lines import Extractor, LineTable, order_spectrum_lines

if TYPE_CHECKING:
    from polywheel.detect.config import AnalysisConfig
    from polywheel.detect.orders import AngleSignal, OrderSpectrum
    from polywheel.detect.track_cancel import TrackCancelled

__all__ = ["EXTRACTORS", "register_extractor", "extract_lines"]

#: Line extractors by method name (``analyze(..., method=...)``).
EXTRACTORS: dict[str, Extractor] = {"order-spectrum": order_spectrum_lines, "eemd-wvd": eemd_wvd_line_table}


def register_extractor(name: str, extractor: Extractor | Callable[..., LineTable]) -> None:
    """Make ``extractor`` selectable as ``method=name``.

    Raises
    ------
    ValueError
        If ``name`` is already registered.
    """
    if name in EXTRACTORS:
        raise ValueError(f"line extractor {name!r} is already registered")
    EXTRACTORS[name] = extractor


def extract_lines(
    method: str,
    x: np.ndarray,
    fs: float,
    speed_ms: np.ndarray,
    radius_m: float,
    config: AnalysisConfig,
    *,
    track: TrackCancelled | None = None,
    angle: tuple[AngleSignal, OrderSpectrum, np.ndarray] | None = None,
) -> LineTable:
    """Run the extractor registered as ``method``.

    ``angle`` is ``angle_spectrum(x, fs, speed_ms, radius_m, config)`` when the speed stage
    already computed it (:attr:`polywheel.detect.speed.SpeedEstimate.angle`), so that an
    extractor reading the order spectrum does not resample the record a second time.

    Raises
    ------
    ValueError
        On an unknown method (the message lists the known ones).
    """
    try:
        extractor = EXTRACTORS[method]
    except KeyError:
        raise ValueError(f"unknown line extraction method {method!r} (known: {', '.join(EXTRACTORS)})") from None
    return extractor(x, fs, speed_ms, radius_m, config, track=track, angle=angle)
