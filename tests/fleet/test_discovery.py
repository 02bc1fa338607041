"""Finding recordings: files, directories, globs, catalogs."""

from __future__ import annotations

from pathlib import Path

import pytest

from polywheel.fleet.discovery import discover, is_catalog, read_catalog

from .conftest import write_small_fleet


class TestDiscover:
    def test_catalog(self, tmp_path):
        catalog = write_small_fleet(tmp_path / "f", 10)
        items = discover([catalog])
        assert len(items) == 10
        first = [i for i in items if i.path.endswith("T01_1L_000.h5")][0]
        assert (first.train, first.car, first.wheel) == ("T01", "1", "1L")
        assert first.recorded_at == "2026-01-01T08:00:00+00:00"

    def test_directory_uses_catalog_metadata(self, tmp_path):
        write_small_fleet(tmp_path / "f", 10)
        items = discover([tmp_path / "f"])
        # The catalog is read as a catalog, not as a recording; each file once, with its metadata.
        assert len(items) == 10
        assert all(i.train is not None and i.catalog is not None for i in items)

    def test_directory_without_catalog_and_glob(self, tmp_path):
        catalog = write_small_fleet(tmp_path / "f", 6)
        catalog.unlink()
        items = discover([tmp_path / "f"])
        assert len(items) == 6 and all(i.train is None for i in items)
        assert len(discover([tmp_path / "f"], glob="*_1L_*.h5")) == 1
        assert len(discover([str(tmp_path / "f" / "T01_1*.h5")])) == 2

    def test_duplicates_listed_once(self, tmp_path):
        catalog = write_small_fleet(tmp_path / "f", 4)
        one = tmp_path / "f" / "T01_1L_000.h5"
        assert len(discover([one, one, catalog])) == 4

    def test_raises(self, tmp_path):
        with pytest.raises(ValueError, match="does not exist"):
            discover([tmp_path / "missing"])
        with pytest.raises(ValueError, match="matches no file"):
            discover([str(tmp_path / "*.h5")])
        (tmp_path / "empty").mkdir()
        with pytest.raises(ValueError, match="holds no recording"):
            discover([tmp_path / "empty"])
        with pytest.raises(ValueError, match="no paths given"):
            discover([])


class TestCatalog:
    def test_aliases_and_relative_paths(self, tmp_path):
        path = tmp_path / "cat.csv"
        path.write_text("Train,Axle Box,Time,Path\nT9,3r,2026-02-01 10:00,sub/a.h5\n\n")
        (item,) = read_catalog(path)
        assert item.train == "T9" and item.wheel == "3R" and item.car is None
        assert item.path == str((tmp_path / "sub" / "a.h5").absolute())
        assert item.recorded_at == "2026-02-01T10:00:00+00:00"
        assert is_catalog(path)

    def test_raises(self, tmp_path):
        path = tmp_path / "cat.csv"
        path.write_text("train,timestamp,file\nT1,yesterday,a.h5\n")
        with pytest.raises(
            ValueError, match=r"line 2: timestamp must be an ISO-8601 time, was 'yesterday'"
        ):
            read_catalog(path)
        path.write_text("train,wheel,file\nT1,9X,a.h5\n")
        with pytest.raises(ValueError, match=r"line 2: wheel must be like '2L'.*'9X'"):
            read_catalog(path)
        path.write_text("train,file\nT1,\n")
        with pytest.raises(ValueError, match="line 2: empty file name"):
            read_catalog(path)
        path.write_text("a,b\n1,2\n")
        assert not is_catalog(path)
        with pytest.raises(ValueError, match="has no 'file' column"):
            read_catalog(path)


def test_catalog_confined_to_its_folder(tmp_path):
    """Entries inside the (symlinked) catalog folder pass; '..' and absolute paths outside do not."""
    real = tmp_path / "real"
    (real / "sub").mkdir(parents=True)
    (real / "sub" / "a.h5").write_bytes(b"x")
    (tmp_path / "other.h5").write_bytes(b"y")
    link = tmp_path / "link"
    link.symlink_to(real, target_is_directory=True)
    ok = link / "ok.csv"
    ok.write_text("file\nsub/a.h5\nsub/../sub/a.h5\n")
    assert [Path(i.path).name for i in read_catalog(ok)] == ["a.h5", "a.h5"]
    for name in ("../other.h5", str(tmp_path / "other.h5")):
        bad = real / "bad.csv"
        bad.write_text(f"file\n{name}\n")
        with pytest.raises(ValueError, match=r"line 2: file .* is outside the catalog's folder"):
            read_catalog(bad)
        assert len(read_catalog(bad, allow_outside=True)) == 1


def test_catalog_messages_quote_only_an_excerpt(tmp_path):
    catalog = tmp_path / "c.csv"
    secret = "sk-LIVE-" + "x" * 60
    catalog.write_text(f"file,wheel\na.h5,{secret}\n")
    with pytest.raises(ValueError, match="wheel must be like '2L'") as info:
        read_catalog(catalog)
    assert secret not in str(info.value) and secret[:24] in str(info.value)
