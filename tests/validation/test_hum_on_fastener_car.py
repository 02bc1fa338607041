"""A polygon is kept when a hum tone sits on the fastener passing line.

Whole cars from the independent generator at a speed (outside ``car_grid``'s)
where the intercity's 83.5 Hz traction-supply tone lies 0.3 Hz (about one bin
of the 4 s record) from the fastener passing line: the tone pulls the line's
peak, so the distance scale ``track_wavelength`` reads from it is off by
0.4 %, and a polygon at its integer order looked "locked to the distance".
The second harmonic of the support line is not pulled; the scale is only
trusted where both agree. Truth is what the generator put in.
"""

from __future__ import annotations

import pytest

from polywheel.detect import AnalysisConfig, analyze

from .car_grid import reported, score
from .independent_car import INTERCITY, car_recording

CFG = AnalysisConfig(tf_picture=False)


@pytest.mark.parametrize(("wheel", "order"), [("3L", 11), ("2R", 17)])
def test_polygon_kept_with_hum_on_the_fastener_line(wheel, order):
    speed_kmh = 179.7  # fastener passing 49.9 m/s / 0.60 m = 83.2 Hz, beside the 83.5 Hz tone
    rec, truth = car_recording(INTERCITY, speed_kmh=speed_kmh, duration_s=4.0, polygons={wheel: {order: 0.03}},
                               hum=True, seed=5151)
    sc = score(reported(analyze(rec, config=CFG)), truth)
    assert not sc.missed and not sc.extra, (sc.missed, sc.extra)
