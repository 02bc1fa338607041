"""`polywheel fleet analyze`'s warnings summary through a real fleet run (issue 17 item 1).

Three one-channel recordings whose headers say m/s^2, analysed with ``--units g`` (the flag
overrides the file: a warning per recording), one of them too short for the low orders: the
summary groups the warnings by kind (one line per kind, counted, with an example) instead of
one line per recording, and ``-q`` hides it. Truth: what each file was made to provoke.
"""

from __future__ import annotations

import os
import shutil
import subprocess
import sys

import numpy as np


def _polywheel(*args):
    exe = shutil.which("polywheel")
    cmd = [exe, *args] if exe else [sys.executable, "-m", "polywheel", *args]
    env = {k: v for k, v in os.environ.items() if k != "POLYWHEEL_CONFIG"}
    return subprocess.run(cmd, capture_output=True, text=True, timeout=600, env=env)


def _write(path, seconds, seed):
    fs, v, radius = 5000.0, 200 / 3.6, 0.46
    t = np.arange(int(seconds * fs)) / fs
    a = 0.5 * np.sin(12 * v * t / radius) + np.random.default_rng(seed).normal(0, 0.05, t.size)
    np.savetxt(path, np.column_stack([t, np.full(t.size, 200.0), a]), delimiter=",",
               header="time_s,speed_kmh,axlebox_1L [m/s^2]", comments="")


def test_units_override_warnings_are_grouped(tmp_path):
    folder = tmp_path / "recs"
    folder.mkdir()
    for i, seconds in enumerate((3.0, 3.0, 0.4)):  # run2: 7 wheel revolutions
        _write(folder / f"run{i}.csv", seconds, i)
    store = str(tmp_path / "s.db")
    res = _polywheel("fleet", "analyze", str(folder), "--units", "g", "--store", store, "--workers", "1")
    assert res.returncode == 0, res.stderr
    assert "3 car run(s) from 3 file(s): 3 analysed" in res.stdout
    lines = [line for line in res.stderr.splitlines() if line.startswith("warning: ")]
    assert lines, res.stderr
    head = lines[0]
    assert head.startswith("warning: ") and "warning(s) in 3 recording(s), by kind:" in head
    kinds = [line for line in lines[1:] if "units 'g' given override" in line]
    assert len(kinds) == 1, lines  # one line for the kind, not one per recording
    assert "(3 recording(s)" in kinds[0] and "e.g. " in kinds[0]
    (short,) = [line for line in lines[1:] if "order 1 needs at least" in line]
    assert "1 x record of 7 wheel revolutions" in short and short.endswith("e.g. " + str(folder / "run2.csv") + ")")
    assert len(lines) <= 12  # a few lines however many recordings

    quiet = _polywheel("fleet", "analyze", str(folder), "--units", "g", "--store", str(tmp_path / "q.db"),
                       "--workers", "1", "-q")
    assert quiet.returncode == 0 and "by kind" not in quiet.stderr and "given override" not in quiet.stderr
