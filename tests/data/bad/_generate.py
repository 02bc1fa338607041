"""Regenerate the bad-input corpus: ``python tests/data/bad/_generate.py``.

Each file holds one problem; ``cases.toml`` lists it with the message fragment
the reader or ``check_for_analysis`` must give.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

HERE = Path(__file__).parent
FS = 5120.0


def rows(
    n: int,
    fs: float = FS,
    speed_kmh: float | None = 300.0,
    wave=None,
    cols=("axlebox_1L", "axlebox_1R"),
):
    t = np.arange(n) / fs
    rng = np.random.default_rng(7)
    lines = [",".join(["time_s"] + (["speed_kmh"] if speed_kmh is not None else []) + list(cols))]
    for i in range(n):
        values = [repr(float(t[i]))]
        if speed_kmh is not None:
            values.append(repr(float(speed_kmh)))
        for j, _ in enumerate(cols):
            v = wave(i, j) if wave else 5.0 * np.sin(2 * np.pi * 300 * t[i] + j) + rng.normal()
            values.append(repr(round(float(v), 4)))
        lines.append(",".join(values))
    return lines


def write(name: str, lines: list[str]) -> None:
    (HERE / name).write_text("\n".join(lines) + "\n", encoding="utf-8")


def main() -> None:
    n = 512
    (HERE / "empty.csv").write_bytes(b"")
    write("unknown.xyz", rows(16))
    lines = rows(n)
    lines[101] = lines[101].rsplit(",", 1)[0] + ",nan"
    write("nan.csv", lines)
    lines = rows(n)
    lines[51] = lines[51].rsplit(",", 1)[0] + ",inf"
    write("inf.csv", lines)
    lines = rows(n)
    lines[7] = lines[7].rsplit(",", 1)[0]
    write("ragged.csv", lines)
    lines = rows(n)
    lines[10] = lines[10].rsplit(",", 1)[0] + ",0x1F?"
    write("nonnumeric.csv", lines)
    lines = rows(n)
    lines[20], lines[21] = lines[21], lines[20]
    write("nonmonotonic.csv", lines)
    lines = rows(n)
    lines[30] = lines[29].split(",", 1)[0] + "," + lines[30].split(",", 1)[1]
    write("duplicated.csv", lines)
    lines = rows(n)
    del lines[200:260]  # a 60-sample gap
    write("irregular.csv", lines)
    write("lowrate.csv", rows(200, fs=1000.0))
    write("short.csv", rows(128))
    lines = rows(n)
    lines[40] = lines[40].replace(",300.0,", ",-12.0,", 1)
    write("negative_speed.csv", lines)
    write("nospeed.csv", rows(n, speed_kmh=None))
    write(
        "clipped.csv",
        rows(n, wave=lambda i, j: float(np.clip(30 * np.sin(2 * np.pi * 300 * i / FS), -20, 20))),
    )
    write("absurd.csv", rows(n, wave=lambda i, j: 3e5 * np.sin(2 * np.pi * 300 * i / FS + j)))
    write(
        "doubled_g.csv",
        ["# units: g"] + rows(n, wave=lambda i, j: 9.80665 + 0.5 * np.sin(i / 3 + j)),
    )
    write("header_only.csv", ["time_s,speed_kmh,axlebox_1L"])
    write("no_header.csv", rows(32)[1:])
    lines = rows(32)
    lines[0] = "time_s,speed_kmh,axlebox_1L,axlebox_1L"
    write("duplicate_column.csv", lines)
    lines = rows(32)
    lines[0] = "time_s,speed,axlebox_1L,axlebox_1R"
    write("speed_no_unit.csv", lines)
    lines = rows(32)
    lines[0] = "time_s,speed_kmh,axlebox_1L [furlong/fortnight^2],axlebox_1R"
    write("bad_units.csv", lines)
    write("no_fs.csv", [",".join(r.split(",")[1:]) for r in rows(64)])
    write("not_hdf5.h5", ["this is not HDF5"])
    (HERE / "truncated.mat").write_bytes(b"MATLAB 5.0 MAT-file, Platform: x" + b"\x00" * 20)
    (HERE / "corrupt.tdms").write_bytes(b"TDSm\x00\x00\x00\x00garbage-garbage-garbage")
    import scipy.io.wavfile

    scipy.io.wavfile.write(
        HERE / "wav_no_scale.wav", 8000, (np.sin(np.arange(800) / 5) * 2e4).astype(np.int16)
    )
    write("bad_sidecar.csv", rows(64))
    (HERE / "bad_sidecar.csv.channels.toml").write_text(
        '[channels]\naxlebox_9Z = "1L"\n', encoding="utf-8"
    )
    _units_cases()
    write("comment_units.csv", ["# fs: 5120", "# units: parsecs"] + rows(64)[0:1] + rows(64)[1:])


def _units_cases() -> None:
    """Files whose units polywheel must refuse or convert (issue 15, item 5)."""
    import h5py
    import pyarrow as pa
    import pyarrow.parquet as pq
    import scipy.io

    n = 2048
    counts = (np.sin(2 * np.pi * 300 * np.arange(n) / FS) * 2000).astype(np.int16)
    with h5py.File(HERE / "int_counts.h5", "w") as f:
        f.attrs["fs"] = FS
        f.attrs["speed_kmh"] = 300.0
        f.create_dataset("axlebox_1L", data=counts)
    scipy.io.savemat(HERE / "int_counts.mat", {"fs": FS, "speed_kmh": 300.0, "axlebox_1L": counts})
    # stamps in minutes, said so: read as minutes, fs = FS (before: taken as seconds)
    t_min = np.arange(n) / FS / 60.0
    table = pa.table(
        {"time [min]": t_min, "speed_kmh": np.full(n, 300.0), "axlebox_1L": counts * 0.01}
    )
    pq.write_table(table, HERE / "time_min.parquet")
    table = pa.table({"time [fortnight]": t_min, "axlebox_1L": counts * 0.01})
    pq.write_table(table, HERE / "time_unknown.parquet")
    # a bare "time" column holding milliseconds: 5.12 Hz if read as seconds
    lines = rows(n)
    lines[0] = lines[0].replace("time_s", "time", 1)
    write(
        "time_ms.csv",
        [lines[0]] + [repr(float(i) * 1000.0 / FS) + "," + r.split(",", 1)[1] for i, r in enumerate(lines[1:])],
    )


if __name__ == "__main__":
    main()
