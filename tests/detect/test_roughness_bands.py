"""The roughness spectrum's band arithmetic, limit curves and CLI flag (no simulator: analytic inputs).

Truths: a sine of amplitude ``a`` has the rms ``a / sqrt 2``, so its band reads
``20 log10(a / sqrt 2 / 1 µm)``; two orders in one band add in power; the
one-third-octave edges are ``10^((k -+ 1/2) / 10)`` (IEC 61260 base 10); noise
power of one complex bin is exponential, so ``P(X > t E X) = exp(-t)``.
"""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
from typer.testing import CliRunner

from polywheel.cli import app
from polywheel.detect import default_calibration
from polywheel.detect.findings import ExcludedLine, OrderFinding
from polywheel.detect.limit_curves import (
    ISO3095_2013,
    LIMIT_CURVES,
    load_limit_curve,
    resolve_limit_curve,
)
from polywheel.detect.roughness import (
    RoughnessLines,
    at_floor_margin_db,
    roughness_spectrum,
    third_octave_bands,
)

from ._synth import synth

R = 0.46
N_TOP = 100  # 2.89 m / 100 = 2.9 cm


def _lines(amplitudes_mm: dict[int, float], noise_mm: float = 1e-6) -> RoughnessLines:
    orders = np.arange(1, N_TOP + 1)
    a = np.array([amplitudes_mm.get(int(n), 0.0) for n in orders])
    return RoughnessLines(
        orders=orders, amplitude_mm=np.maximum(a, noise_mm), noise_mm=np.full(N_TOP, noise_mm),
        uncertainty_db=np.full(N_TOP, 2.0), extrapolated=np.zeros(N_TOP, dtype=bool), radius_m=R,
        tolerance=0.04,
    )


def _db(a_mm: float) -> float:
    return 20 * math.log10(a_mm * 1e3 / math.sqrt(2))


def test_band_edges_are_the_base_ten_third_octaves():
    nominal, lo, hi = third_octave_bands(3.0, 0.0032)
    assert nominal[:4].tolist() == [3.15, 2.5, 2.0, 1.6] and nominal[-1] == pytest.approx(0.00315)
    assert np.allclose(hi / lo, 10 ** 0.1)
    assert np.allclose(nominal, np.sqrt(lo * hi), rtol=0.01)  # ISO 266 rounds the exact centres by < 1 %


def test_single_order_reads_its_sine_level_and_the_others_the_floor():
    rs = roughness_spectrum(_lines({20: 0.05}), ISO3095_2013)
    i = rs.band(0.16)
    assert rs.orders[i] == (17, 18, 19, 20)  # 0.1700 .. 0.1445 m: within 0.1413-0.1778 m
    assert rs.level_db[i] == pytest.approx(_db(0.05), abs=0.01) == pytest.approx(30.97, abs=0.01)
    assert not rs.at_floor[i]
    # the other bands hold only noise: level = floor, said as such
    others = [j for j in range(len(rs.wavelength_m)) if j != i]
    assert all(rs.at_floor[j] and rs.level_db[j] == pytest.approx(rs.floor_db[j], abs=0.01) for j in others)
    assert rs.worst_band["wavelength_m"] == 0.16 and rs.worst_band["exceedance_db"] == pytest.approx(30.97 - 9.0, abs=0.01)
    # 1.25 m and 2.0 / 2.5 m hold no order of a 0.46 m wheel (orders 1 = 2.89 m, 2 = 1.45 m)
    assert set(rs.bands_without_orders_m) == {2.5, 2.0, 1.25}


def test_two_orders_in_one_band_add_in_power():
    # 0.03 and 0.04 mm: 0.05 mm of power
    rs = roughness_spectrum(_lines({18: 0.03, 19: 0.04}), ISO3095_2013)
    assert rs.level_db[rs.band(0.16)] == pytest.approx(_db(0.05), abs=0.01)


def test_kept_polygon_takes_its_sized_amplitude():
    kept = OrderFinding(order=20, frequency_hz=480.0, amplitude_mm=0.08, roughness_db=_db(0.08),
                        acceleration_ms2=1.0, severity="critical")
    rs = roughness_spectrum(_lines({20: 0.05}), ISO3095_2013, kept=[kept])
    assert rs.level_db[rs.band(0.16)] == pytest.approx(_db(0.08), abs=0.01)


def test_neighbour_line_is_left_out_and_said_a_small_polygon_is_not():
    lines = _lines({20: 0.05, 36: 0.01})
    crosstalk = ExcludedLine(frequency_hz=480.0, acceleration_ms2=1.0, reason="cross-talk", order_estimate=20.01,
                             rule="crosstalk")
    small = ExcludedLine(frequency_hz=864.0, acceleration_ms2=0.1, reason="below threshold", order_estimate=36.0,
                         rule="threshold")
    between = ExcludedLine(frequency_hz=100.0, acceleration_ms2=1.0, reason="fastener", order_estimate=4.45,
                           rule="fastener")
    rs = roughness_spectrum(lines, ISO3095_2013, excluded=[crosstalk, small, between])
    assert rs.excluded_lines == ({"order": 20, "rule": "crosstalk", "wavelength_m": 0.16},)
    assert rs.at_floor[rs.band(0.16)]
    assert rs.level_db[rs.band(0.08)] == pytest.approx(_db(0.01), abs=0.01)  # order 36: 8.0 cm, the wheel's


def test_at_floor_margin_is_the_chi_square_quantile():
    assert 10 ** (at_floor_margin_db(1) / 10) == pytest.approx(-math.log(1e-3), rel=1e-9)  # exp tail
    assert at_floor_margin_db(20) < at_floor_margin_db(5) < at_floor_margin_db(1)


def test_iso3095_points_and_names():
    assert ISO3095_2013.at(0.40) == pytest.approx(17.1) and ISO3095_2013.at(0.10) == pytest.approx(4.9)
    assert ISO3095_2013.at(0.00315) == pytest.approx(-11.0) and ISO3095_2013.at(0.04) == pytest.approx(-3.2)
    assert resolve_limit_curve(None) is ISO3095_2013 and resolve_limit_curve("ISO3095") is ISO3095_2013
    assert np.array_equal(LIMIT_CURVES["tsi-2007"].level_db, ISO3095_2013.level_db)
    with pytest.raises(ValueError, match="neither a shipped curve"):
        resolve_limit_curve("en15610")


def test_user_curve_is_read_in_log_wavelength(tmp_path):
    path = tmp_path / "wheel.csv"
    path.write_text("# operator's wheel limit\nwavelength_m,level_db\n0.01,0\n1.0,20\n")
    curve = load_limit_curve(path)
    assert curve.name == "wheel.csv"
    assert curve.at(0.1) == pytest.approx(10.0)  # half-way in log wavelength
    assert curve.at(0.16) == pytest.approx(10 + 10 * math.log10(1.6))
    assert math.isnan(float(curve.at(2.0)))


@pytest.mark.parametrize(
    ("text", "message"),
    [
        ("lambda,level\n0.1,1\n0.2,2\n", "header must name the columns"),
        ("wavelength_m,level_db\n0.1,one\n0.2,2\n", "row 2"),
        ("wavelength_m,level_db\n0.1,1\n", "at least 2 points"),
        ("wavelength_m,level_db\n0.1,1\n0.1,2\n", "given twice"),
        ("wavelength_m,level_db\n-0.1,1\n0.2,2\n", "must be > 0"),
        ("", "empty"),
    ],
)
def test_bad_user_curve_is_one_line_naming_the_file(tmp_path, text, message):
    path = tmp_path / "bad.csv"
    path.write_text(text)
    with pytest.raises(ValueError, match=message) as err:
        load_limit_curve(path)
    assert str(path) in str(err.value) and "\n" not in str(err.value)


@pytest.fixture(scope="module")
def polygon_csv(tmp_path_factory):
    # analytic record: order 20 at the default calibration's sensitivity x 0.03 mm, 300 km/h
    s = default_calibration().sensitivity_at(20, 300.0)
    rec = synth(harmonics={20: 0.03 * s / 1000.0}, speed_kmh=300.0, duration=2.0)
    x = rec.channels["axlebox_1L"]
    path = tmp_path_factory.mktemp("csv") / "rec.csv"
    data = np.column_stack([np.arange(x.size) / rec.fs, np.asarray(rec.speed_series()) * 3.6, x])
    np.savetxt(path, data, delimiter=",", header="time_s,speed_kmh,axlebox_1L", comments="", fmt="%.9g")
    return path


def test_cli_limit_curve_replaces_the_default(polygon_csv, tmp_path):
    runner = CliRunner()
    default = runner.invoke(app, ["analyze", str(polygon_csv), "--json", "-"])
    assert default.exit_code == 0, default.output
    rs = json.loads(default.stdout)["channels"][0]["roughness_spectrum"]
    assert rs["limit_name"] == "ISO 3095:2013"
    i = rs["wavelength_m"].index(0.16)
    assert rs["level_db"][i] == pytest.approx(_db(0.03), abs=1.0)  # 26.5 dB, the line's 0.03 mm
    curve = tmp_path / "flat.csv"
    curve.write_text("wavelength_m,level_db\n0.01,40\n1.0,40\n")
    res = runner.invoke(app, ["analyze", str(polygon_csv), "--limit-curve", str(curve), "--json", "-"])
    assert res.exit_code == 0, res.output
    rs = json.loads(res.stdout)["channels"][0]["roughness_spectrum"]
    assert rs["limit_name"] == "flat.csv" and rs["limit_db"][i] == 40.0 and not rs["over_limit"]
    # the terminal says which wheel is over the default limit, and not under the lenient one
    text = runner.invoke(app, ["analyze", str(polygon_csv)]).stdout
    assert "roughness over ISO 3095:2013 (worst band): 1L 16 cm +" in text
    lenient = runner.invoke(app, ["analyze", str(polygon_csv), "--limit-curve", str(curve)]).stdout
    assert "roughness over" not in lenient


def test_cli_bad_limit_curve_exits_2(polygon_csv, tmp_path):
    bad = tmp_path / "bad.csv"
    bad.write_text("wavelength_m,level_db\n0.1,1\n")
    res = CliRunner().invoke(app, ["analyze", str(polygon_csv), "--limit-curve", str(bad)])
    assert res.exit_code == 2 and "limit curve" in res.output and "at least 2 points" in res.output
    res = CliRunner().invoke(app, ["analyze", str(polygon_csv), "--limit-curve", str(tmp_path / "none.csv")])
    assert res.exit_code == 2 and "no such file" in res.output


def test_config_limit_curve(polygon_csv, tmp_path):
    cfg = tmp_path / "run.toml"
    cfg.write_text('[analysis]\nlimit_curve = "tsi-2007"\n')
    res = CliRunner().invoke(app, ["analyze", str(polygon_csv), "--config", str(cfg), "--json", "-"])
    assert res.exit_code == 0, res.output
    assert json.loads(res.stdout)["channels"][0]["roughness_spectrum"]["limit_name"].startswith("TSI Noise 2007")
    cfg.write_text("[analysis]\nlimit_curve = 5\n")
    res = CliRunner().invoke(app, ["analyze", str(polygon_csv), "--config", str(cfg)])
    assert res.exit_code == 2 and "limit_curve must be a curve name or a CSV file's path, was 5" in res.output


def test_floor_above_the_limit_is_not_verifiable_not_over():
    # noise of 0.01 mm per order: every band's floor is far above the ISO 3095 limit, no band measured
    rs = roughness_spectrum(_lines({}, noise_mm=0.01), ISO3095_2013)
    assert all(rs.at_floor) and not rs.over_limit
    limited = [lam for lam, lim in zip(rs.wavelength_m, rs.limit_db, strict=True) if lim is not None]
    assert rs.floor_over_limit_m == tuple(limited)  # 0.4 m down to 4 cm: a floor of 17 dB and more
    from types import SimpleNamespace

    from polywheel.detect.roughness import over_limit_line

    ch = SimpleNamespace(roughness_spectrum=rs, wheel_position="1L", channel="axlebox_1L")
    text = over_limit_line(SimpleNamespace(channels=[ch]))
    assert text.startswith("roughness limit not verifiable where the noise floor is above it: 1L 40 cm, 31.5 cm")


def test_uncertainty_read_again_when_the_calibration_changes():
    """The channels of a record read one uncertainty per order (the last reading is kept): a calibration whose
    stated uncertainty changed, or another speed, is read again, not given the kept values."""
    import dataclasses

    from polywheel.detect.analysis_cache import analysis_cache
    from polywheel.detect.roughness import _uncertainty_db

    with analysis_cache():  # kept within an analysis
        cal = dataclasses.replace(default_calibration(), metadata=dict(default_calibration().metadata))
        orders = [1.0, 5.0, 12.0, 30.0]
        assert _uncertainty_db(orders, cal, 80.0) == cal.uncertainty_db_at_orders(orders, 80.0)
        first = _uncertainty_db(orders, cal, 250.0)
        assert first == cal.uncertainty_db_at_orders(orders, 250.0) != cal.uncertainty_db_at_orders(orders, 80.0)
        cal.metadata["uncertainty_db"] = 7.5
        cal.metadata.setdefault("provenance", {"kind": "simulated"})
        changed = _uncertainty_db(orders, cal, 250.0)
        assert changed == cal.uncertainty_db_at_orders(orders, 250.0)
        assert min(changed) >= 7.5 and changed != first


def test_band_layout_of_one_wheel_is_not_another_wheels():
    """The band layout is kept for the next wheel of the same orders and radius: a wheel of another radius
    or order range gets its own bands (the orders of each band are those whose wavelength lies inside it)."""
    from polywheel.detect.analysis_cache import analysis_cache
    from polywheel.detect.roughness import _band_layout

    with analysis_cache():  # kept within an analysis
        for radius, top in ((0.46, 120), (0.46, 120), (0.42, 120), (0.46, 60)):
            orders = np.arange(1, top + 1)
            nominal, bands, empty, members, tuples, band_of = _band_layout(orders, radius)
            _, lo, hi = third_octave_bands(2 * math.pi * radius, 2 * math.pi * radius / top)
            for b, idx, ns in zip(bands, members, tuples, strict=True):
                lam = 2 * math.pi * radius / orders[idx]
                assert np.all((lam >= lo[b]) & (lam < hi[b])) and ns == tuple(orders[idx].tolist())
                assert all(band_of[n] == nominal[b] for n in ns)
            assert sorted(band_of) == sorted(n for ns in tuples for n in ns)
