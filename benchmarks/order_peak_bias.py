"""How far off its integer order the order spectrum reads a polygon's line (``order_precision``).

Sinusoids at integer orders (1-30) in white noise, 7-40 wheel revolutions, amplitude 0.3-5x the
noise's RMS, the speed exact, through :func:`polywheel.detect.lines.order_spectrum_lines`; prints
the peak's offset in bins against the amplitude-to-noise ratio, the largest at ratios over 30 (the
reading's own bias, :data:`polywheel.detect.order_precision.PEAK_BIAS_BINS`), and the fraction of
lines beyond :data:`~polywheel.detect.order_precision.OFF_ORDER_SIGMAS` sigmas with and without it.

Usage::

    PYTHONPATH=src python benchmarks/order_peak_bias.py [--draws 300] [--seed 1]
"""

from __future__ import annotations

import argparse
import math

import numpy as np


def main(argv: list[str] | None = None) -> int:
    from polywheel.detect import AnalysisConfig
    from polywheel.detect.lines import order_spectrum_lines
    from polywheel.detect.order_precision import OFF_ORDER_SIGMAS, PEAK_BIAS_BINS

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--draws", type=int, default=300)
    ap.add_argument("--seed", type=int, default=1)
    args = ap.parse_args(argv)
    cfg, radius, fs = AnalysisConfig(tf_picture=False), 0.46, 5000.0
    rng = np.random.default_rng(args.seed)
    rows = []  # (offset in bins, amplitude-to-noise ratio)
    for _ in range(args.draws):
        n, revs, speed = int(rng.integers(1, 31)), float(rng.uniform(7, 40)), float(rng.uniform(10, 90))
        f = n * speed / (2 * math.pi * radius)
        t = np.arange(int(revs * 2 * math.pi * radius / speed * fs)) / fs
        amp = float(np.exp(rng.uniform(math.log(0.3), math.log(5.0))))
        x = amp * np.sin(2 * math.pi * f * t + rng.uniform(0, 2 * math.pi)) + rng.normal(0.0, 1.0, t.size)
        table = order_spectrum_lines(x, fs, np.full(t.size, speed), radius, cfg)
        hit = [c for c in table.candidates if c.nearest == n]
        if hit:
            rows.append((abs(hit[0].order - n) * revs, hit[0].amplitude / hit[0].floor))
    off, snr = np.array(rows).T
    spread = math.sqrt(6.0) / (2 * math.pi) / snr
    print(f"{len(rows)} of {args.draws} lines found; offset (bins) at ratio > 30: max {off[snr > 30].max():.3f}, "
          f"99th percentile {np.percentile(off[snr > 30], 99):.3f}")
    for bias in (0.0, PEAK_BIAS_BINS):
        beyond = float(np.mean(off / np.hypot(spread, bias) > OFF_ORDER_SIGMAS))
        print(f"bias {bias:.2f} bins: {100 * beyond:.1f} % of the lines beyond {OFF_ORDER_SIGMAS:g} sigma")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
