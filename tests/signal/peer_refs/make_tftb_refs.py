"""Regenerate the stored tftb reference outputs (``tftb_refs.npz``) in an isolated environment.

tftb 0.2.0 (the newest release) pins NumPy < 2, while polywheel runs on NumPy 2. So the
peer is not a test dependency: its outputs for the test signals are computed once, in a
venv of its own, and stored beside this script with the versions that made them. The tests
in ``tests/signal/test_signal_peers.py`` compare polywheel with the stored arrays, and with
tftb itself as well wherever tftb happens to be importable (CI's oldest-NumPy job).

Usage (needs only this file; the signal is built here, not imported from polywheel)::

    python -m venv /tmp/tftb-venv
    /tmp/tftb-venv/bin/pip install "tftb==0.2.0" "numpy<2" "scipy<2" matplotlib
    /tmp/tftb-venv/bin/python tests/signal/peer_refs/make_tftb_refs.py
"""

from __future__ import annotations

import json
from importlib.metadata import version
from pathlib import Path

import matplotlib

matplotlib.use("Agg")  # tftb imports pyplot

import numpy as np  # noqa: E402
import scipy.signal  # noqa: E402
from tftb.processing import PseudoWignerVilleDistribution, WignerVilleDistribution  # noqa: E402

FS = 10_000.0
HERE = Path(__file__).resolve().parent


def test_signal(n: int = 256) -> np.ndarray:
    """Two tones (690 Hz, 2900 Hz) in white noise, the analytic signal of which tftb gets."""
    rng = np.random.default_rng(0)
    t = np.arange(n) / FS
    return np.cos(2 * np.pi * 690 * t) + 0.5 * np.cos(2 * np.pi * 2900 * t) + 0.3 * rng.standard_normal(n)


def main() -> None:
    x = test_signal()
    z = scipy.signal.hilbert(x)
    wvd, _, wvd_f = WignerVilleDistribution(z).run()
    pwvd, _, pwvd_f = PseudoWignerVilleDistribution(z).run()
    np.savez_compressed(HERE / "tftb_refs.npz", x=x, wvd=wvd, wvd_f=wvd_f, pwvd=pwvd, pwvd_f=pwvd_f)
    made_with = {p: version(p) for p in ("tftb", "numpy", "scipy")}
    (HERE / "tftb_refs.json").write_text(json.dumps(made_with, indent=2) + "\n")
    print(f"tftb_refs.npz written with {made_with}")


if __name__ == "__main__":
    main()
