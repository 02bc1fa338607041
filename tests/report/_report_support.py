"""Hand-made findings, details and recording for the report tests (the Findings contract, not the detector)."""

from __future__ import annotations

import numpy as np

from polywheel.detect.findings import (
    ChannelAnalysis,
    ChannelFindings,
    ExcludedLine,
    Findings,
    OrderFinding,
)
from polywheel.io import Recording

__all__ = ["make_findings", "make_details", "make_recording", "example_analysis"]


def make_findings() -> Findings:
    return Findings(
        channels=(
            ChannelFindings(
                channel="axlebox_1L",
                speed_kmh=300.0,
                wheel_radius_m=0.46,
                wheel_position="1L",
                orders=(
                    # 23.0 dB +- 3.4 dB reaches 19.6 dB: low is possible too
                    OrderFinding(24, 691.9, 0.02, 23.0, 34.1, "medium", 0.9, 1.0,
                                 amplitude_uncertainty_db=3.4, amplitude_range_mm=(0.0135, 0.0296),
                                 possible_severities=("low", "medium")),
                    OrderFinding(3, 86.5, 0.12, 41.6, 2.0, "critical"),
                ),
                excluded=(ExcludedLine(577.0, 3.2, "fastener passing", 20.0, rule="fastener"),),
                warnings=("order 24 near a resonance",),
            ),
            ChannelFindings(
                channel="axlebox_1R <&>", speed_kmh=300.0, wheel_radius_m=0.46, wheel_position="1R"
            ),
        ),
        settings={
            "max_order": 25,
            "severity_thresholds_db": [20.0, 27.0, 30.9],
            "nested": {"ensemble": 100},
        },
        source="run1.csv",
        version="0.1.0",
        warnings=("speed varies",),
        calibration={"kind": "shipped-default", "vehicle": "seed Table 1", "calibrated_for_this_vehicle": False,
                     "uncertainty_db": 4.4, "cv_error_db": None},
    )


def make_details() -> dict[str, ChannelAnalysis]:
    t = np.linspace(0, 1, 64)
    f = np.linspace(0, 1000, 128)
    f1 = (300 / 3.6) / (2 * np.pi * 0.46)
    picture = np.exp(-((f[:, None] - 24 * f1) ** 2) / 200) * np.ones((1, t.size))
    orders = np.linspace(0, 26, 521)
    spectrum = np.exp(-((orders - 24) ** 2) / 0.01) + 0.01
    return {
        "axlebox_1L": ChannelAnalysis(
            channel="axlebox_1L",
            times=t,
            frequencies=f,
            eemd_wvd=picture,
            wvd=picture - 0.1,
            order_axis=orders,
            order_spectrum=spectrum,
            harmonic_frequencies_hz=f1 * np.arange(1, 26),
            kept_imfs=(1, 2),
        ),
        "axlebox_1R <&>": ChannelAnalysis(
            channel="axlebox_1R <&>", times=t, frequencies=f, eemd_wvd=picture
        ),
    }


def make_recording() -> Recording:
    rng = np.random.default_rng(0)
    return Recording(
        channels={"axlebox_1L": rng.normal(size=20000), "axlebox_1R <&>": rng.normal(size=20000)},
        fs=5120.0,
        speed=300 / 3.6,
    )


def example_analysis() -> tuple[Recording, Findings]:
    """The shipped example recording and what the detector finds in it (no time-frequency pictures)."""
    from polywheel.detect.analysis import analyze
    from polywheel.detect.config import AnalysisConfig
    from polywheel.examples import example_recording

    recording = example_recording()
    return recording, analyze(recording, config=AnalysisConfig(tf_picture=False))
