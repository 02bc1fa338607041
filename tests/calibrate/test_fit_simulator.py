"""The fit recovers a vehicle built with other parameters in polywheel's own full simulator.

The simulated vehicle has a 30 % heavier unsprung mass (wheelset, its roll inertia and the axle
boxes) and twice as stiff pads; the fit starts from the default parameters. Truth: the
polygons put in (amplitudes) and the parameter file (parameters).
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from polywheel.calibration.fit import fit_calibration
from polywheel.calibration.measurements import read_measurements
from polywheel.calibration.pairs import collect_pairs
from polywheel.calibration.receptance import PhysicalParameters
from polywheel.detect import analyze
from polywheel.dynamics import Scenario, simulate
from polywheel.io.formats import write_recording
from polywheel.params import Harmonic, default_parameters

RUNS = [  # speed km/h, {wheel: {order: mm}}
    (250.0, {"1L": {5: 0.03, 11: 0.02, 18: 0.015}, "2R": {7: 0.025, 14: 0.02}}),
    (160.0, {"1R": {7: 0.03, 14: 0.02, 22: 0.015}, "3L": {4: 0.03, 9: 0.02}}),
    (320.0, {"2L": {4: 0.04, 9: 0.02, 16: 0.015}, "4R": {6: 0.025, 12: 0.02}}),
    (200.0, {"1L": {6: 0.03, 13: 0.02, 20: 0.015}, "4L": {8: 0.025, 17: 0.015}}),
]
HELD_OUT = [(280.0, {"1L": {3: 0.03, 10: 0.02, 19: 0.015}}), (120.0, {"2R": {8: 0.03, 15: 0.02, 24: 0.015}})]


def _vehicle():
    p = default_parameters()
    v = dataclasses.replace(p.vehicle, wheelset_mass=p.vehicle.wheelset_mass * 1.3,
                            wheelset_roll_inertia=p.vehicle.wheelset_roll_inertia * 1.3,
                            axlebox_mass=p.vehicle.axlebox_mass * 1.3)
    t = dataclasses.replace(p.track, fastener_stiffness=p.track.fastener_stiffness * 2.0)
    return dataclasses.replace(p, vehicle=v, track=t)


def _record(params, speed, polygons, seed):
    sc = Scenario(
        speed_kmh=speed, duration=0.6, seed=seed, params=params, track_irregularity=None,
        polygons={w: tuple(Harmonic(n, mm * 1e-3, phase=0.5 * n) for n, mm in lines.items())
                  for w, lines in polygons.items()},
    )
    return simulate(sc)


@pytest.mark.slow
def test_fit_recovers_amplitudes_and_parameters(tmp_path):
    true = _vehicle()
    rows = ["recording,wheel,order,amplitude_mm"]
    for i, (speed, polygons) in enumerate(RUNS):
        write_recording(_record(true, speed, polygons, i), tmp_path / f"run{i}.csv")
        rows += [f"run{i}.csv,{w},{n},{mm}" for w, lines in polygons.items() for n, mm in lines.items()]
    (tmp_path / "m.csv").write_text("\n".join(rows) + "\n", encoding="utf-8")
    meas, _form = read_measurements(tmp_path / "m.csv")
    pairs = collect_pairs(meas, source="m.csv")
    assert len(pairs) >= 18
    cal, report = fit_calibration(pairs, default_parameters())

    errors = []
    for j, (speed, polygons) in enumerate(HELD_OUT):
        findings = analyze(_record(true, speed, polygons, 10 + j), calibration=cal)
        for w, lines in polygons.items():
            got = {o.order: o.amplitude_mm for o in findings.channel(f"axlebox_{w}").orders}
            errors += [20 * math.log10(got[n] / mm) for n, mm in lines.items() if n in got]
    assert len(errors) >= 5
    assert np.max(np.abs(errors)) < 1.0, errors

    truth = PhysicalParameters.from_parameters(true).as_dict()
    for name in ("unsprung_mass", "pad_stiffness"):
        p = report.parameters[name]
        assert abs(p["value"] - truth[name]) <= 2 * p["uncertainty"], (name, p, truth[name])
