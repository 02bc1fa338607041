"""The report shows each excluded line's rule code, reads settings flat or by stage, writes strict JSON."""

from __future__ import annotations

import dataclasses
import json
import re
import shutil
import subprocess
from html.parser import HTMLParser

import pytest
from _report_support import example_analysis, make_findings

import polywheel.report.html as report_html
from polywheel.detect.findings import Findings, OrderFinding
from polywheel.report import render_html, write_report
from polywheel.report.html import render_markdown


class _ExcludedRows(HTMLParser):
    """The cells of every row of the excluded-lines tables (inside ``<details>``)."""

    def __init__(self):
        super().__init__()
        self.rows: list[list[str]] = []
        self._in_details = False
        self._cell: list[str] | None = None

    def handle_starttag(self, tag, attrs):
        if tag == "details":
            self._in_details = True
        elif tag == "tr" and self._in_details:
            self.rows.append([])
        elif tag == "td" and self._in_details:
            self._cell = []

    def handle_endtag(self, tag):
        if tag == "details":
            self._in_details = False
        elif tag == "td" and self._cell is not None:
            self.rows[-1].append("".join(self._cell).strip())
            self._cell = None

    def handle_data(self, data):
        if self._cell is not None:
            self._cell.append(data)


def _refuse_constant(token: str) -> float:
    raise ValueError(f"not strict JSON: {token}")


def test_fastener_line_of_the_example_carries_its_rule_code():
    recording, findings = example_analysis()
    # fastener passing frequency v / d: 300 km/h over sleepers 0.65 m apart
    f_fastener = (300 / 3.6) / 0.65
    page = render_html(findings, recording=recording)
    parser = _ExcludedRows()
    parser.feed(page)
    # columns: frequency, acceleration, order estimate, rule, reason
    near = [row for row in parser.rows if row and abs(float(row[0]) - f_fastener) < 1.0]
    assert len(near) == len(findings.channels) == 2  # both wheels see the sleepers
    assert all(row[3] == "fastener" and "fastener passing" in row[4] for row in near)
    assert all(len(row) == 5 for row in parser.rows if row)  # header rows have no <td>
    md = render_markdown(findings)
    md_near = [
        line
        for line in md.splitlines()
        if (m := re.match(r"\| \S+ \| ([0-9.]+) \|", line)) and abs(float(m[1]) - f_fastener) < 1.0
    ]
    assert len(md_near) == 2 and all("| `fastener` | fastener passing" in line for line in md_near)


def test_every_excluded_line_shows_its_code_html_and_markdown():
    _, findings = example_analysis()
    codes = [x.rule for c in findings.channels for x in c.excluded]
    assert codes and all(codes)  # the detector names a rule for every line it set aside
    parser = _ExcludedRows()
    parser.feed(render_html(findings))
    assert [row[3] for row in parser.rows if row] == codes
    md = render_markdown(findings)
    assert [m[1] for m in re.finditer(r"\| `([a-z_]+)` \|", md)] == codes


def _nested(findings: Findings, thresholds: list[float], max_order: int) -> Findings:
    """``findings`` with settings nested by stage, as ``analyze`` records them."""
    return dataclasses.replace(
        findings,
        settings={"lines": {"max_order": max_order}, "severity": {"thresholds_db": thresholds}},
    )


def test_thresholds_read_from_nested_findings_settings():
    page = render_html(_nested(make_findings(), [21.0, 28.0, 31.5], 12))
    assert "thresholds [21.0, 28.0, 31.5] dB re 1 µm" in page
    # the analysis' own record: thresholds by stage, as AnalysisConfig.to_dict writes them
    _, findings = example_analysis()
    assert "thresholds [20.0, 27.0, 30.9] dB" in render_html(findings)


def test_flat_settings_given_win_over_findings_settings():
    findings = _nested(make_findings(), [21.0, 28.0, 31.5], 12)
    page = render_html(findings, settings={"severity_thresholds_db": [1.0, 2.0, 3.0]})
    assert "thresholds [1.0, 2.0, 3.0] dB" in page
    # settings given without the thresholds: those of the findings still shown
    assert "thresholds [21.0, 28.0, 31.5] dB" in render_html(findings, settings={"source": "cli"})


@pytest.mark.parametrize(
    ("settings", "expected"),
    [
        (None, 12),  # nested findings.settings
        ({"max_order": 9}, 9),  # flat settings= (AnalysisConfig.to_flat_dict)
        ({"lines": {"max_order": 7}}, 7),  # nested settings= (AnalysisConfig.to_dict)
        ({"source": "cli"}, 12),  # settings= without it: the findings' own
    ],
)
def test_max_order_of_the_order_spectrum_from_flat_or_nested(tmp_path, monkeypatch, settings, expected):
    from _report_support import make_details

    seen: list[int] = []
    real = report_html._order_png

    def spy(detail, channel, max_order, dpi):
        seen.append(max_order)
        return real(detail, channel, max_order, dpi)

    monkeypatch.setattr(report_html, "_order_png", spy)
    write_report(tmp_path / "r", _nested(make_findings(), [20.0, 27.0, 30.9], 12), details=make_details(), settings=settings)
    assert seen == [expected, expected]


def test_findings_json_is_strict_json_with_null_for_nan(tmp_path):
    findings = make_findings()
    first = findings.channels[0]
    odd = OrderFinding(5, 143.9, 0.001, float("-inf"), 0.2, "low", confidence=float("nan"))
    findings = dataclasses.replace(
        findings,
        channels=(dataclasses.replace(first, orders=(*first.orders, odd)), *findings.channels[1:]),
    )
    out = write_report(tmp_path / "r", findings).parent
    text = (out / "findings.json").read_text(encoding="utf-8")
    doc = json.loads(text, parse_constant=_refuse_constant)  # no NaN / Infinity tokens
    five = next(o for o in doc["channels"][0]["orders"] if o["order"] == 5)
    assert five["confidence"] is None and five["roughness_db"] is None
    assert five["amplitude_mm"] == 0.001
    if shutil.which("jq"):
        jq = subprocess.run(
            ["jq", "-e", ".channels[0].orders[] | select(.order == 5) | .confidence == null"],
            input=text, capture_output=True, text=True, check=False,
        )
        assert jq.returncode == 0, jq.stderr


def test_settings_with_no_json_form_refused_before_anything_is_written(tmp_path):
    with pytest.raises(TypeError, match="cannot write object as JSON"):
        write_report(tmp_path / "r", make_findings(), settings={"odd": object()})
    assert list(tmp_path.iterdir()) == []
