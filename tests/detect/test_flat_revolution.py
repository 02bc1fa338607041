"""The revolution average kept with a flat (the report's plot, impact marked) and a second flat on one wheel."""

from __future__ import annotations

import math

import numpy as np
import pytest

from polywheel.detect.local_defects import REVOLUTION_POINTS, find_local_defect

SPR, NREV, FS, R = 1024, 12, 10_000.0, 0.46
V = 80 / 3.6
PULSE = 80.0 * np.exp(-np.arange(60) / 10.0) * np.cos(np.arange(60) * 0.9)


def _record(angles_deg: tuple[float, ...], gains: tuple[float, ...], seed: int) -> np.ndarray:
    """Impacts at ``angles_deg`` every revolution (the pulse times ``gains``) in unit white noise."""
    x = np.random.default_rng(seed).normal(0.0, 1.0, SPR * NREV)
    for angle, gain in zip(angles_deg, gains, strict=True):
        k0 = int(angle / 360 * SPR)
        for r in range(NREV):
            x[r * SPR + k0: r * SPR + k0 + 60] += gain * PULSE
    return x


def _find(x):
    return find_local_defect(x, SPR, NREV, fs=FS, speed_mps=V, radius_m=R, static_load_n=62e3,
                             unsprung_mass_kg=800.0)[0]


def test_revolution_average_is_kept_and_the_plot_marks_the_impact():
    from polywheel.report.local_defects import local_defects_html, revolution_figure, revolution_png

    f = _find(_record((100.0,), (1.0,), 1))
    assert f is not None and f.second_impact is None
    y = np.asarray(f.revolution_ms2)
    assert y.size == REVOLUTION_POINTS
    # the trace's largest |x| is the pulse's first cycle: 100 deg and < 3 deg after (the pulse starts there)
    peak_deg = 360.0 * int(np.argmax(np.abs(y))) / y.size
    assert 99.0 <= peak_deg <= 103.0
    assert abs(peak_deg - f.angle_deg) <= 1.0
    # block maxima keep the peak: the pulse's 80 m/s^2 (+ noise / sqrt(12)), as the finding's impact
    assert abs(float(np.max(np.abs(y))) - f.impact_ms2) <= 0.01 * f.impact_ms2
    ax = revolution_figure(f, "t").axes[0]
    marked = [line.get_xdata()[0] for line in ax.lines if line.get_color() == "#c62828"]
    assert marked and all(m == f.angle_deg for m in marked)
    png = revolution_png(f, "t")
    assert png is not None and png[:8] == b"\x89PNG\r\n\x1a\n"
    # the JSON stays as it was: the trace is for the report only
    assert "revolution_ms2" not in f.to_dict()

    from polywheel.detect.findings import ChannelFindings, Findings

    page = local_defects_html(Findings(channels=(ChannelFindings("axlebox_2L", 80.0, R, wheel_position="2L",
                                                                 local_defects=(f,)),)),
                              {"revolution:axlebox_2L": "data:image/png;base64,AAAA"})
    assert '<figure class="flat-revolution" data-channel="axlebox_2L">' in page and "data:image/png;base64,AAAA" in page


def test_two_flats_on_one_wheel_the_second_is_seen_sized_and_said():
    f = _find(_record((100.0, 230.0), (1.0, 0.8), 2))
    assert f is not None and f.second_impact is not None
    assert abs(f.angle_deg - 101.0) <= 3.0 and abs(f.second_impact[0] - 231.0) <= 3.0
    # the same pulse shape at both angles (0.8 of it the second time): one centroid, so one length, each from its arc
    s = f.second_flat
    assert s is not None and s.length_mm is not None and f.length_mm is not None
    assert s.length_mm == pytest.approx(f.length_mm, rel=0.03)
    assert s.separation_deg == pytest.approx(129.0, abs=3.0)
    line = f.line("wheel 2L")
    assert f"SECOND FLAT {s.length_mm:.0f} mm long" in line and "at 230 deg" in line and "NOT sized" not in line
    # a much fainter second bump (a tenth) is not a second flat
    g = _find(_record((100.0, 230.0), (1.0, 0.1), 3))
    assert g is not None and g.second_impact is None and "SECOND" not in g.line("2L")
    assert not math.isnan(g.impact_ms2)


def test_two_simulated_flats_on_one_wheel_second_seen_one_flat_alone_not():
    from polywheel.detect import analyze
    from polywheel.dynamics import Scenario, simulate
    from polywheel.excitation.local_defects import LocalDefect, defect_profile

    out = {}
    for name, defects in (("two", [LocalDefect("new_flat", 0.06, angle_rad=0.5),
                                   LocalDefect("new_flat", 0.055, angle_rad=2.6)]),
                          ("one", [LocalDefect("new_flat", 0.06, angle_rad=0.5)])):
        sc = Scenario(speed_kmh=80.0, duration=0.9, model="wheelset", seed=7,
                      wheel_profiles={"2L": defect_profile(defects, R)})
        (c,) = analyze(simulate(sc)).channels
        out[name] = c.local_defects[0]
    # the flats' centres at 29 and 149 deg; each impact a few degrees after its centre (the trailing edge); either
    # may hit harder (the graded one)
    second = out["two"].second_impact
    assert second is not None
    low, high = sorted((out["two"].angle_deg, second[0]))
    assert 25.0 <= low <= 50.0 and 145.0 <= high <= 170.0
    assert out["one"].second_impact is None and out["one"].second_flat is None
    # each flat sized from its own arc: within 15 % of the simulated 60 and 55 mm (the sizing's median error on
    # one flat is ~7 % on this simulator), each range holding its length
    true = {29.0: 60.0, 149.0: 55.0}
    s = out["two"].second_flat
    assert s is not None and s.length_mm is not None and s.length_range_mm is not None
    for angle, length, rng in ((out["two"].angle_deg, out["two"].length_mm, out["two"].length_range_mm),
                               (s.angle_deg, s.length_mm, s.length_range_mm)):
        want = true[min(true, key=lambda a: abs(a - angle))]
        assert length == pytest.approx(want, rel=0.15) and rng[0] <= want <= rng[1]
    # both > 50.8 mm (2 in): the two-spot rule of 49 CFR 215.103 is named
    assert any("two flats on the wheel" in e for e in out["two"].exceeded)


def test_report_folder_embeds_the_revolution_plot(tmp_path):
    from polywheel.detect.findings import ChannelFindings, Findings
    from polywheel.report.html import write_report

    f = _find(_record((100.0,), (1.0,), 4))
    findings = Findings(channels=(ChannelFindings("axlebox_2L", 80.0, R, wheel_position="2L", local_defects=(f,)),))
    index = write_report(tmp_path / "rep", findings)
    page = index.read_text(encoding="utf-8")
    start = page.index('<figure class="flat-revolution" data-channel="axlebox_2L">')
    assert 'src="data:image/png;base64,' in page[start:start + 400]  # self-contained, as the other plots
    assert (tmp_path / "rep" / "00_axlebox_2L_revolution.png").read_bytes()[:4] == b"\x89PNG"


def test_noise_by_order_read_only_when_enough_orders_pass_the_white_noise(monkeypatch):
    """Each order's noise is at least the white noise's, so a record with fewer than ``MIN_COMB_ORDERS``
    orders over ``COMB_SNR`` times it has no comb: white noise with one polygon line gives no finding without
    the per-revolution spectra; an impact every revolution (a comb of many orders) still reads them and is
    found, as the whole average gives it."""
    import polywheel.detect.local_defects as ld

    calls: list[int] = []
    real = ld._noise_by_order

    def counted(*args):
        calls.append(1)
        return real(*args)

    monkeypatch.setattr(ld, "_noise_by_order", counted)
    rng = np.random.default_rng(2)
    polygon = rng.normal(0.0, 1.0, SPR * NREV) + 3.0 * np.sin(2 * np.pi * 9 * np.arange(SPR * NREV) / SPR)
    assert _find(polygon) is None and not calls
    flat = _find(_record((100.0,), (1.0,), 1))
    assert calls == [1] and flat is not None
    avg = ld.revolution_average(_record((100.0,), (1.0,), 1), SPR, NREV)
    assert avg.noise_by_order.size == SPR // 2 + 1 and np.all(avg.noise_by_order >= 0)
