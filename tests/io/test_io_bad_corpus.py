"""Every case of tests/data/bad gives its documented message (and, via the CLI, exit 2 and no output).

Cases with ``make`` are things git cannot hold (a FIFO, a symbolic-link loop, a
folder, a channel map on /dev/zero, a file of one very long line): the test
makes them in a temporary folder.
"""

from __future__ import annotations

import os
import shutil
import tomllib
from pathlib import Path

import pytest

from polywheel.io import read_recording
from polywheel.io.errors import RecordingError
from polywheel.io.validate import check_for_analysis

BAD = Path(__file__).resolve().parents[1] / "data" / "bad"
CASES = tomllib.loads((BAD / "cases.toml").read_text(encoding="utf-8"))["case"]
MAKES = {"fifo", "directory", "symlink_loop", "dangling_symlink", "dev_zero_map", "fifo_sidecar", "one_line"}


def _make(case: dict, folder: Path) -> tuple[Path, dict, Path]:
    """The recording to read, the read options, and the path the message must start with."""
    options = dict(case.get("options", {}))
    make = case.get("make")
    if make is None:
        path = BAD / case["file"]
        return path, options, path
    assert make in MAKES, make
    folder.mkdir(exist_ok=True)
    path = folder / case["file"]
    named = path
    if make == "fifo":
        os.mkfifo(path)
    elif make == "directory":
        path.mkdir()
    elif make == "symlink_loop":
        os.symlink(path.name, path)
    elif make == "dangling_symlink":
        os.symlink("nowhere.csv", path)
    elif make in ("dev_zero_map", "fifo_sidecar"):
        shutil.copy(BAD / "nospeed.csv", path)
        if make == "dev_zero_map":
            options["channel_map"] = "/dev/zero"
            named = Path("/dev/zero")
        else:
            named = path.with_name(path.name + ".channels.toml")
            os.mkfifo(named)
    elif make == "one_line":
        with open(path, "wb") as fh:
            fh.write(b"time_s," * (3 << 18))  # 5.25 MiB, no line break
    return path, options, named


def test_corpus_is_complete():
    listed = {c["file"] for c in CASES if "make" not in c}
    present = {
        p.name
        for p in BAD.iterdir()
        if not p.name.startswith("_")
        and p.name != "cases.toml"
        and not p.name.endswith(".channels.toml")
    }
    assert present <= listed, f"files without a case: {sorted(present - listed)}"
    assert len(CASES) >= 40


@pytest.mark.parametrize("case", CASES, ids=[c["file"] for c in CASES])
def test_bad_file_gives_its_message(case, tmp_path):
    path, options, named = _make(case, tmp_path / "in")
    if case["stage"] == "converted":
        recording = read_recording(path, **options)
        assert recording.fs == pytest.approx(case["fs"], rel=1e-9)
        return
    with pytest.raises(RecordingError) as info:
        recording = read_recording(path, **options)
        if case["stage"] == "analysis":
            check_for_analysis(recording)
    message = str(info.value)
    assert case["fragment"] in message
    assert isinstance(info.value, ValueError)
    assert message.startswith(str(named))  # names the file
    assert "\n" not in message
    if case["stage"] == "analysis":
        assert read_recording(path).n_samples > 0  # reading alone works; the analysis check refuses


def _analyze_available() -> bool:
    try:
        from typer.testing import CliRunner

        from polywheel.cli import app
    except ImportError:
        return False
    result = CliRunner().invoke(app, ["analyze", "--help"])
    return result.exit_code == 0 and "--report" in result.output


READ_CASES = [c for c in CASES if c["stage"] == "read" and "scale" not in c.get("options", {})]
ANALYSIS_CASES = [c for c in CASES if c["stage"] == "analysis"]


@pytest.mark.skipif(
    not _analyze_available(), reason="`polywheel analyze --report` not available yet"
)
@pytest.mark.parametrize("case", READ_CASES, ids=[c["file"] for c in READ_CASES])
def test_cli_exits_2_and_writes_nothing(case, tmp_path):
    _run_cli(case, tmp_path)


@pytest.mark.skipif(
    not _analyze_available(), reason="`polywheel analyze --report` not available yet"
)
@pytest.mark.parametrize("case", ANALYSIS_CASES, ids=[c["file"] for c in ANALYSIS_CASES])
def test_cli_analysis_stage_exits_2_and_writes_nothing(case, tmp_path):
    _run_cli(case, tmp_path)


def _run_cli(case, tmp_path):
    from typer.testing import CliRunner

    from polywheel.cli import app
    from polywheel.cli._common import cli_message

    path, options, _ = _make(case, tmp_path / "in")
    out = tmp_path / "out"
    out.mkdir()
    args = ["analyze", str(path), "--report", str(out / "report"), "--json", str(out / "findings.json")]
    if "channel_map" in options:
        args += ["--channel-map", str(options["channel_map"])]
    result = CliRunner().invoke(app, args)
    assert result.exit_code == 2, result.output
    assert cli_message(case["fragment"]) in result.output  # the CLI names its flags (--scale, not scale=)
    assert "Traceback" not in result.output
    assert list(out.iterdir()) == []
