"""A small *real* analysis used only for batch mechanics that do not depend on the detector.

It gets the run's recording (read by the worker with the real :func:`polywheel.io.read_recording`) and reports,
per channel, the strongest spectral line as "order 20" with an amplitude
proportional to its height. Deterministic; ``settings["delay_s"]`` slows it
down (so a worker can be killed while it works); ``settings["flaky_dir"]``
makes the first attempt on every file raise ``RuntimeError`` (a transient
worker error the engines must retry).
"""

from __future__ import annotations

import os
import time
from pathlib import Path
from typing import Any

import numpy as np


def fake_analyze_file(recording: Any, settings: dict[str, Any]) -> dict[str, Any]:
    """The fake analysis of a car run's (combined) recording."""
    path = str(recording.provenance.get("source"))
    flaky = settings.get("flaky_dir")
    if flaky:
        marker = Path(flaky) / (Path(path).name + ".tried")
        if not marker.exists():
            marker.write_text(str(os.getpid()))
            raise RuntimeError(f"transient failure on {path}")
    time.sleep(float(settings.get("delay_s", 0.0)))
    channels = []
    for name, values in recording.channels.items():
        spectrum = np.abs(np.fft.rfft(values)) * 2 / values.size
        k = int(np.argmax(spectrum[1:]) + 1)
        amplitude = float(spectrum[k])
        position = recording.positions.get(name)
        channels.append(
            {
                "channel": name,
                "wheel_position": None if position is None else str(position),
                "speed_kmh": 300.0,
                "wheel_radius_m": 0.46,
                "orders": [
                    {
                        "order": 20,
                        "frequency_hz": k * recording.fs / values.size,
                        "amplitude_mm": amplitude / 1000.0,
                        "roughness_db": 20 * np.log10(amplitude / np.sqrt(2)),
                        "acceleration_ms2": amplitude,
                        "severity": "low",
                    }
                ],
            }
        )
    return {"channels": channels, "metadata": dict(recording.metadata)}


def slow_real_analyze_file(recording: Any, settings: dict[str, Any]) -> dict[str, Any]:
    """The real pipeline (:func:`polywheel.fleet.worker.default_analyze_recording`), ``settings["delay_s"]`` slower.

    Only so that a worker is surely busy when a test kills it; the result is the real one.
    """
    from polywheel.fleet.worker import default_analyze_recording

    time.sleep(float(settings.get("delay_s", 0.0)))
    return default_analyze_recording(recording, {k: v for k, v in settings.items() if k != "delay_s"})
