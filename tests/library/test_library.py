"""The primitive library: round trip, concurrency (two processes), corrupt index, deleted files."""

import multiprocessing as mp

import numpy as np
import pytest

from factorcap import Motion
from factorcap.cli import main
from factorcap.errors import FactorcapError, InputError
from factorcap.library import Library


def _motion(seed=0, n=30):
    rng = np.random.default_rng(seed)
    return Motion(rng.normal(size=(n, 4, 3)) * 100, ["A", "B", "C", "D"], 100.0, "mm", "+Y")


def test_add_list_load_remove(tmp_path):
    lib = Library(tmp_path / "lib")
    m = _motion()
    e = lib.add(m, "walk", tags=["gait", "x"], source="test")
    assert e.n_frames == 30 and e.tags == ["gait", "x"] and len(e.checksum) == 64
    assert [x.name for x in lib.list(tag="gait")] == ["walk"] and lib.list(tag="nope") == []
    back = lib.load("walk")
    np.testing.assert_allclose(back.points, m.points, atol=1e-3)
    with pytest.raises(FactorcapError, match="already in the library"):
        lib.add(m, "walk")
    with pytest.raises(FactorcapError, match="must be 1-100 letters"):
        lib.add(m, "../evil")
    lib.remove("walk")
    assert lib.list() == [] and not list((tmp_path / "lib" / "primitives").iterdir())
    with pytest.raises(FactorcapError, match="no primitive named"):
        lib.load("walk")


def _adder(root, k):
    lib = Library(root)
    for i in range(5):
        lib.add(_motion(k * 10 + i), f"p{k}_{i}")


def test_two_processes_adding_lose_nothing(tmp_path):
    root = tmp_path / "lib"
    Library(root)
    ctx = mp.get_context("spawn")
    procs = [ctx.Process(target=_adder, args=(root, k)) for k in range(2)]
    for p in procs:
        p.start()
    for p in procs:
        p.join(60)
    assert all(p.exitcode == 0 for p in procs)
    names = [e.name for e in Library(root).list()]
    assert names == sorted(f"p{k}_{i}" for k in range(2) for i in range(5))
    assert Library(root).check() == []


def test_corrupt_index_is_rebuilt(tmp_path):
    root = tmp_path / "lib"
    lib = Library(root)
    lib.add(_motion(1), "one", tags=["t"])
    lib.add(_motion(2), "two")
    (root / "index.sqlite").write_bytes(b"this is not a database" * 50)
    lib2 = Library(root)
    assert lib2.recovered
    assert [(e.name, e.tags) for e in lib2.list()] == [("one", ["t"]), ("two", [])]
    assert list(root.glob("index.sqlite.corrupt-*"))
    lib2.load("two")


def test_file_deleted_behind_the_index(tmp_path, capsys):
    root = tmp_path / "lib"
    lib = Library(root)
    lib.add(_motion(), "gone")
    (root / "primitives" / "gone.c3d").unlink()
    assert lib.list()[0].status == "missing"
    assert lib.check() == ["gone: file primitives/gone.c3d is missing"]
    with pytest.raises(InputError, match="deleted behind the library index"):
        lib.load("gone")
    assert main(["library", "list", "--library", str(root)]) == 0
    assert "MISSING" in capsys.readouterr().out
    lib.remove("gone")
    assert lib.list() == []


def test_cli_library(tmp_path, capsys):
    from factorcap.io import write_motion

    f = tmp_path / "m.trc"
    write_motion(_motion(n=50), f)
    lib = str(tmp_path / "lib")
    assert main(["library", "add", str(f), "--name", "cut", "--frames", "10:40", "--tags", "a,b",
                 "--library", lib]) == 0
    assert main(["library", "show", "cut", "--library", lib]) == 0
    out = capsys.readouterr().out
    assert "n_frames: 30" in out and "tags: a, b" in out
    assert main(["library", "add", str(f), "--frames", "40:10", "--library", lib]) == 2
    assert "empty" in capsys.readouterr().err
    assert main(["library", "remove", "cut", "--library", lib]) == 0
    assert main(["library", "list", "--library", str(tmp_path / "none")]) == 2
