"""One place decides units for every reader: time units, raw integer counts, unit slips;
and nothing but a regular file is read (issue 15, items 5 and 9)."""

from __future__ import annotations

import os

import h5py
import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq
import pytest
import scipy.io

from polywheel.io import read_recording, require_regular_file
from polywheel.io.channel_map import find_sidecar, load_channel_map
from polywheel.io.errors import (
    ChannelMapError,
    MissingFileError,
    NotRegularFileError,
    TimeAxisError,
    UnitsError,
)
from polywheel.io.units import time_factor

FS = 5120.0
N = 1024
T = np.arange(N) / FS
A = np.sin(2 * np.pi * 300 * T)


@pytest.mark.parametrize(
    ("unit", "seconds"), [("s", 1.0), ("ms", 1e-3), ("us", 1e-6), ("µs", 1e-6), ("min", 60.0), ("h", 3600.0)]
)
def test_time_factors_are_the_definitions(unit, seconds):
    assert time_factor(unit) == seconds


def test_unknown_time_unit_names_column_and_unit():
    with pytest.raises(UnitsError, match=r"unknown time unit 'parsec' in column 'time \[parsec\]'"):
        time_factor("parsec", column="time [parsec]")


def test_parquet_time_in_minutes_is_converted(tmp_path):
    path = tmp_path / "min.parquet"
    pq.write_table(pa.table({"time [min]": 2.0 + T / 60.0, "axlebox_1L": A}), path)
    rec = read_recording(path)
    assert rec.fs == pytest.approx(FS, rel=1e-9)
    assert rec.start_time == pytest.approx(120.0)  # 2 min


def test_hdf5_time_dataset_units_attribute_is_used(tmp_path):
    path = tmp_path / "ms.h5"
    with h5py.File(path, "w") as f:
        f.create_dataset("time", data=T * 1e3).attrs["units"] = "ms"
        f.create_dataset("axlebox_1L", data=A)
    assert read_recording(path).fs == pytest.approx(FS)


def test_hdf5_bare_time_in_ms_is_called_a_unit_slip(tmp_path):
    path = tmp_path / "ms.h5"
    with h5py.File(path, "w") as f:
        f.create_dataset("time", data=T * 1e3)
        f.create_dataset("axlebox_1L", data=A)
    with pytest.raises(TimeAxisError, match=r"time column 'time' has no unit.*look like ms \(5120 Hz\)"):
        read_recording(path)


def test_mat_time_ms_variable_is_milliseconds(tmp_path):
    path = tmp_path / "r.mat"
    scipy.io.savemat(path, {"time_ms": T * 1e3, "axlebox_1L": A})
    assert read_recording(path).fs == pytest.approx(FS)


def test_stated_unit_that_looks_slipped_is_warned_about(tmp_path):
    path = tmp_path / "r.csv"
    lines = ["time [ms],axlebox_1L"] + [f"{float(t)!r},{float(a)!r}" for t, a in zip(T, A, strict=True)]
    path.write_text("\n".join(lines) + "\n", encoding="utf-8")
    rec = read_recording(path)  # the file says ms, so it is read as ms ...
    assert rec.fs == pytest.approx(FS * 1e3)
    (warning,) = rec.provenance["warnings"]  # ... but the rate is called out
    assert "implausibly high" in warning and "in s it would be 5120 Hz" in warning


def test_contradicting_fs_option_hints_at_the_unit(tmp_path):
    path = tmp_path / "r.csv"
    lines = ["time [s],axlebox_1L"] + [f"{float(t) * 1e3!r},{float(a)!r}" for t, a in zip(T, A, strict=True)]
    path.write_text("\n".join(lines) + "\n", encoding="utf-8")
    with pytest.raises(TimeAxisError, match=r"contradicts the time column \(5.12 Hz\).*ms read as s"):
        read_recording(path, fs=FS)


@pytest.mark.parametrize("dtype", ["int16", "int32", "uint16"])
def test_integer_counts_are_scaled_or_refused(tmp_path, dtype):
    counts = (A * 1000).astype(dtype)
    path = tmp_path / "c.h5"
    with h5py.File(path, "w") as f:
        f.attrs["fs"] = FS
        f.create_dataset("axlebox_1L", data=counts)
    with pytest.raises(UnitsError, match=rf"holds integer samples \({dtype}\).*give scale="):
        read_recording(path)
    rec = read_recording(path, scale=0.002, units="g")
    np.testing.assert_allclose(rec.channels["axlebox_1L"], counts * 0.002 * 9.80665)


def test_channel_map_recording_scale_applies_to_every_channel(tmp_path):
    path = tmp_path / "c.mat"
    counts = (A * 1000).astype(np.int16)
    scipy.io.savemat(path, {"fs": FS, "axlebox_1L": counts, "axlebox_1R": -counts})
    (tmp_path / "c.mat.channels.toml").write_text("[recording]\nscale = 0.01\n", encoding="utf-8")
    rec = read_recording(path)
    np.testing.assert_allclose(rec.channels["axlebox_1R"], -counts * 0.01)


def test_reading_does_not_copy_float64_channels_into_the_recording(tmp_path):
    path = tmp_path / "r.h5"
    with h5py.File(path, "w") as f:
        f.attrs["fs"] = FS
        f.create_dataset("axlebox_1L", data=A)
    rec = read_recording(path)
    values = rec.channels["axlebox_1L"]
    assert not values.flags.writeable
    assert rec.select(["axlebox_1L"]).channels["axlebox_1L"] is values  # frozen arrays are shared


# -- not regular files ------------------------------------------------------------


def test_require_regular_file_names_what_it_is(tmp_path):
    fifo = tmp_path / "cat.toml"
    os.mkfifo(fifo)
    with pytest.raises(NotRegularFileError, match=r"cat.toml: catalog entry is a FIFO \(named pipe\), not a regular file"):
        require_regular_file(fifo, what="catalog entry")
    with pytest.raises(NotRegularFileError, match="is a directory"):
        require_regular_file(tmp_path)
    with pytest.raises(NotRegularFileError, match="is a character device"):
        require_regular_file("/dev/null")
    with pytest.raises(MissingFileError, match="no such file"):
        require_regular_file(tmp_path / "absent.csv")
    ok = tmp_path / "ok.csv"
    ok.write_text("x", encoding="utf-8")
    link = tmp_path / "link.csv"
    os.symlink(ok, link)
    assert require_regular_file(link) == link  # a link to a file is fine


def test_fifo_sidecar_is_refused_not_skipped(tmp_path):
    path = tmp_path / "r.csv"
    os.mkfifo(tmp_path / "r.csv.channels.toml")
    assert find_sidecar(path) == tmp_path / "r.csv.channels.toml"


def test_huge_channel_map_is_refused_before_reading(tmp_path):
    big = tmp_path / "map.toml"
    with open(big, "wb") as fh:
        fh.truncate(50 << 20)  # sparse: 50 MiB of zeros
    with pytest.raises(ChannelMapError, match=r"channel map is 50.0 MiB"):
        load_channel_map(big)
