"""The fit recovers vehicles built with other parameters in polywheel's own full simulator.

Issue 12's check: measured wheels of vehicles built with other ``--params`` (unsprung mass
+-30 %, contact and pad stiffness x0.5-2; the contact set through
``contact.hertz_constant_override``), the fit starting from the default parameters: the
amplitudes of held-out runs within 1 dB and the fitted parameters within their stated
uncertainty. Four vehicles cover the grid's corners (mass 0.7/1.3, contact 0.5/1/2, pads
0.5/2). Where the measurements do not reach the frequencies a quantity acts at (the contact
below about 500 Hz), the fit must say it is not identified, with a wide uncertainty that
holds the truth, rather than a tight wrong value. Truth: the polygons put in (amplitudes) and the
parameter set (parameters). Records 0.6 s, 4 fitted runs and 2 held-out runs per vehicle.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest
from typer.testing import CliRunner

from polywheel.calibration.measurements import read_measurements
from polywheel.calibration.receptance import PhysicalParameters
from polywheel.calibration.workflow import calibrate_measured
from polywheel.detect import analyze
from polywheel.dynamics import Scenario, simulate
from polywheel.io.formats import write_recording
from polywheel.params import Harmonic, default_parameters

RUNS = [  # speed km/h, {wheel: {order: mm}}: 62-492 Hz
    (250.0, {"1L": {5: 0.03, 11: 0.02, 18: 0.015}, "2R": {7: 0.025, 14: 0.02}}),
    (160.0, {"1R": {7: 0.03, 14: 0.02, 22: 0.015}, "3L": {4: 0.03, 9: 0.02}}),
    (320.0, {"2L": {4: 0.04, 9: 0.02, 16: 0.015}, "4R": {6: 0.025, 12: 0.02}}),
    (200.0, {"1L": {6: 0.03, 13: 0.02, 20: 0.015}, "4L": {8: 0.025, 17: 0.015}}),
]
HELD_OUT = [(280.0, {"1L": {3: 0.03, 10: 0.02, 19: 0.015}}), (120.0, {"2R": {8: 0.03, 15: 0.02, 24: 0.015}})]
RUNS_HIGH = [  # up to 721 Hz, where the contact stiffness acts
    (250.0, {"1L": {5: 0.03, 11: 0.02, 24: 0.015}, "2R": {7: 0.025, 17: 0.02}}),
    (160.0, {"1R": {7: 0.03, 14: 0.02, 22: 0.015}, "3L": {4: 0.03, 9: 0.02}}),
    (320.0, {"2L": {4: 0.04, 13: 0.02, 23: 0.015}, "4R": {6: 0.025, 19: 0.02}}),
    (300.0, {"1L": {6: 0.03, 16: 0.02, 25: 0.015}, "4L": {8: 0.025, 21: 0.015}}),
]
HELD_OUT_HIGH = [(280.0, {"1L": {3: 0.03, 10: 0.02, 22: 0.015}}), (120.0, {"2R": {8: 0.03, 15: 0.02, 24: 0.015}})]

#: (name, unsprung mass factor, contact stiffness factor, pad stiffness factor, runs, held out, contact identified)
VEHICLES = [
    ("heavy-stiff-pads", 1.3, 1.0, 2.0, RUNS, HELD_OUT, False),
    ("light-soft", 0.7, 0.5, 0.5, RUNS, HELD_OUT, False),
    ("light-soft-contact-stiff-pads", 0.7, 0.5, 2.0, RUNS_HIGH, HELD_OUT_HIGH, True),
    ("heavy-stiff-contact-soft-pads", 1.3, 2.0, 0.5, RUNS_HIGH, HELD_OUT_HIGH, None),
]


def _vehicle(mass: float, contact: float, pad: float):
    p = default_parameters()
    v = dataclasses.replace(p.vehicle, wheelset_mass=p.vehicle.wheelset_mass * mass,
                            wheelset_roll_inertia=p.vehicle.wheelset_roll_inertia * mass,
                            axlebox_mass=p.vehicle.axlebox_mass * mass)
    t = dataclasses.replace(p.track, fastener_stiffness=p.track.fastener_stiffness * pad)
    c = dataclasses.replace(p.contact, hertz_constant_override=p.contact.hertz_constant(p.vehicle.wheel_radius) / contact)
    return dataclasses.replace(p, vehicle=v, track=t, contact=c)


def _record(params, speed, polygons, seed):
    sc = Scenario(
        speed_kmh=speed, duration=0.6, seed=seed, params=params, track_irregularity=None,
        polygons={w: tuple(Harmonic(n, mm * 1e-3, phase=0.5 * n) for n, mm in lines.items())
                  for w, lines in polygons.items()},
    )
    return simulate(sc)


def _write_runs(folder, true, runs):
    rows = ["recording,wheel,order,amplitude_mm"]
    for i, (speed, polygons) in enumerate(runs):
        write_recording(_record(true, speed, polygons, i), folder / f"run{i}.csv")
        rows += [f"run{i}.csv,{w},{n},{mm}" for w, lines in polygons.items() for n, mm in lines.items()]
    (folder / "m.csv").write_text("\n".join(rows) + "\n", encoding="utf-8")
    return folder / "m.csv"


def _held_out_errors(true, cal, held_out):
    errors = []
    for j, (speed, polygons) in enumerate(held_out):
        findings = analyze(_record(true, speed, polygons, 10 + j), calibration=cal)
        for w, lines in polygons.items():
            got = {o.order: o.amplitude_mm for o in findings.channel(f"axlebox_{w}").orders}
            errors += [20 * math.log10(got[n] / mm) for n, mm in lines.items() if n in got]
    return errors


@pytest.mark.slow
@pytest.mark.parametrize("name, mass, contact, pad, runs, held_out, contact_identified",
                         VEHICLES, ids=[v[0] for v in VEHICLES])
def test_fit_recovers_amplitudes_and_parameters(tmp_path, name, mass, contact, pad, runs, held_out,
                                                contact_identified):
    true = _vehicle(mass, contact, pad)
    meas, _form = read_measurements(_write_runs(tmp_path, true, runs))
    left_out: list[str] = []
    res = calibrate_measured(meas, default_parameters(), source="m.csv", warn=left_out.append)
    assert not left_out and len(res.pairs) >= 18

    errors = _held_out_errors(true, res.calibration, held_out)
    assert len(errors) >= 5
    assert np.max(np.abs(errors)) < 1.0, errors

    truth = PhysicalParameters.from_parameters(true).as_dict()
    report = res.report
    for pname, p in report.parameters.items():
        if p["fitted"]:  # within the stated uncertainty (2 standard uncertainties of the log)
            assert abs(math.log(p["value"] / truth[pname])) <= 2 * p["relative_uncertainty"], (pname, p, truth[pname])
    for pname in ("unsprung_mass", "pad_stiffness"):
        assert report.parameters[pname]["identified"], report.parameters[pname]
    c = report.parameters["contact_stiffness"]
    if contact_identified is not None:
        assert c["identified"] is contact_identified, c
    if not c["identified"]:  # says so, with a wide uncertainty (the truth inside it, above), in the warnings too
        assert c["relative_uncertainty"] > 0.25
        assert any("not identified" in w and "contact_stiffness" in w for w in report.warnings)
    passes = res.calibration.metadata["crosstalk_pass"]
    # the simulator's vehicles are the fit's own model: the cross-talk passes settle (two were needed on
    # each: after one the ratios still moved by more than the 0.01 tolerance, and a warning said so)
    assert passes["summary"] and passes["settled"]
    assert not any("not settled" in w for w in report.warnings)


@pytest.mark.slow
def test_cli_check_and_fitted_params(tmp_path):
    """Through the command: --check simulates the fitted vehicle, --fitted-params is read by --params."""
    from polywheel.calibration.model import load_calibration
    from polywheel.cli import app
    from polywheel.params import load_parameters

    true = _vehicle(0.7, 0.5, 2.0)
    meas = _write_runs(tmp_path, true, RUNS_HIGH)
    runner = CliRunner()
    res = runner.invoke(app, ["calibrate", "--measured", str(meas), "--out", str(tmp_path / "cal.json"),
                              "--fitted-params", str(tmp_path / "fitted.toml"), "--check", "--workers", "2"])
    assert res.exit_code == 0, res.output
    assert "check with the full simulator" in res.output
    cal = load_calibration(tmp_path / "cal.json")
    check = cal.metadata["check"]
    assert len(check["cells"]) >= 6 and check["runs"] <= 12
    lo, hi = cal.metadata["coverage"]["frequency_hz"]
    freqs = [c["frequency_hz"] for c in check["cells"]]
    assert min(freqs) < lo * 1.3 and max(freqs) > hi * 0.8  # spans the measured range
    # the full simulator agrees with the fitted table within the receptance model's own error there
    assert check["max_abs_db"] < 1.1
    for c in check["cells"]:  # (the stored difference is rounded to 0.001 dB: not judged at the boundary)
        if abs(abs(c["difference_db"]) - check["uncertainty_db"]) > 0.0005:
            assert c["exceeds"] is (abs(c["difference_db"]) > check["uncertainty_db"])
    fitted = load_parameters(tmp_path / "fitted.toml")
    phys = PhysicalParameters.from_parameters(fitted).as_dict()
    for pname, p in cal.metadata["fit"]["parameters"].items():
        assert phys[pname] == pytest.approx(p["value"], rel=1e-9)
    # the fitted file drives the simulator: polywheel simulate --params reads it
    out = tmp_path / "sim.csv"
    res = runner.invoke(app, ["simulate", "--params", str(tmp_path / "fitted.toml"), "--out", str(out),
                              "--duration", "0.2", "--speed-kmh", "200"])
    assert res.exit_code == 0 and out.is_file(), res.output
    # never replaces a file polywheel did not write
    (tmp_path / "mine.toml").write_text("[vehicle]\n", encoding="utf-8")
    res = runner.invoke(app, ["calibrate", "--measured", str(meas), "--out", str(tmp_path / "cal2.json"),
                              "--fitted-params", str(tmp_path / "mine.toml")])
    assert res.exit_code == 2 and "refusing to replace" in res.output
    assert (tmp_path / "mine.toml").read_text() == "[vehicle]\n" and not (tmp_path / "cal2.json").exists()
