"""The primitive library: a folder of C3D files with an SQLite index.

Layout of a library folder::

    index.sqlite            the index (name, tags, labels, n_frames, rate, units, source, checksum)
    primitives/NAME.c3d     the motion, written atomically
    primitives/NAME.json    the same record as the index row (so the index can be rebuilt)

Consistency: an ``add`` takes SQLite's write lock (``BEGIN IMMEDIATE``) before checking the name, then
writes the C3D and the JSON side file atomically (temporary file + rename) and commits; two processes
adding at once are serialised by the lock and lose nothing. A corrupt index is moved aside
(``index.sqlite.corrupt``) and rebuilt from the side files. A file deleted behind the index's back is
reported by :meth:`Library.check` and :meth:`Library.list` (status ``"missing"``) and loading it raises
an error naming it.
"""

from __future__ import annotations

import contextlib
import hashlib
import json
import os
import re
import sqlite3
import time
from dataclasses import asdict, dataclass
from pathlib import Path

from ..errors import FactorcapError, InputError
from ..io import atomic_text
from ..motion import Motion

__all__ = ["Library", "Entry"]

_SCHEMA = """CREATE TABLE IF NOT EXISTS primitives (
    name TEXT PRIMARY KEY, tags TEXT NOT NULL, labels TEXT NOT NULL, n_frames INTEGER NOT NULL,
    rate REAL NOT NULL, units TEXT NOT NULL, up_axis TEXT NOT NULL, source TEXT, file TEXT NOT NULL,
    checksum TEXT NOT NULL, added REAL NOT NULL)"""
_NAME = re.compile(r"^[A-Za-z0-9][A-Za-z0-9_.\-]{0,99}$")


@dataclass
class Entry:
    """One primitive of the library (one index row)."""

    name: str
    tags: list
    labels: list
    n_frames: int
    rate: float
    units: str
    up_axis: str
    source: str | None
    file: str
    checksum: str
    added: float
    status: str = "ok"


def _sha256(path: Path) -> str:
    h = hashlib.sha256()
    with open(path, "rb") as fh:
        for block in iter(lambda: fh.read(1 << 20), b""):
            h.update(block)
    return h.hexdigest()


class Library:
    """A primitive library in folder ``root`` (created when ``create``).

    Parameters
    ----------
    root : path-like
    create : bool
        Create the folder and index if absent (else a missing folder is an error).
    """

    def __init__(self, root, create: bool = True):
        self.root = Path(root)
        if not self.root.is_dir():
            if not create:
                raise InputError("no primitive library here; create it with `factorcap library add`",
                                 self.root)
            self.root.mkdir(parents=True, exist_ok=True)
        (self.root / "primitives").mkdir(exist_ok=True)
        self.index_path = self.root / "index.sqlite"
        self.recovered = False
        self._open()

    # -- the index ---------------------------------------------------------------------------
    def _connect(self):
        con = sqlite3.connect(self.index_path, timeout=60.0, isolation_level=None)
        con.execute("PRAGMA busy_timeout = 60000")
        return con

    def _open(self):
        try:
            with self._connect() as con:
                con.execute(_SCHEMA)
                ok = con.execute("PRAGMA quick_check").fetchone()[0]
                if ok != "ok":
                    raise sqlite3.DatabaseError(ok)
                con.execute("SELECT count(*) FROM primitives").fetchone()
        except sqlite3.DatabaseError:
            self._recover()

    def _recover(self):
        """Move a corrupt index aside and rebuild it from the side files."""
        bad = self.index_path.with_name(f"index.sqlite.corrupt-{int(time.time() * 1000)}")
        if self.index_path.exists():
            os.replace(self.index_path, bad)
        self.recovered = True
        self.rebuild()

    def rebuild(self) -> int:
        """Recreate the index from ``primitives/*.json`` whose C3D exists; returns the count."""
        rows = []
        for side in sorted((self.root / "primitives").glob("*.json")):
            try:
                rec = json.loads(side.read_text(encoding="utf-8"))
                rec.pop("status", None)
                e = Entry(**rec)
            except (ValueError, TypeError):
                continue
            if (self.root / e.file).exists():
                rows.append(e)
        tmp = self.index_path.with_name(f".index.sqlite.{os.getpid()}.tmp")
        if tmp.exists():
            tmp.unlink()
        con = sqlite3.connect(tmp, isolation_level=None)
        try:
            con.execute(_SCHEMA)
            con.execute("BEGIN")
            for e in rows:
                con.execute("INSERT OR REPLACE INTO primitives VALUES (?,?,?,?,?,?,?,?,?,?,?)",
                            self._row(e))
            con.execute("COMMIT")
        finally:
            con.close()
        os.replace(tmp, self.index_path)
        return len(rows)

    @staticmethod
    def _row(e: Entry):
        return (e.name, json.dumps(e.tags), json.dumps(e.labels), e.n_frames, e.rate, e.units,
                e.up_axis, e.source, e.file, e.checksum, e.added)

    @staticmethod
    def _entry(row) -> Entry:
        return Entry(row[0], json.loads(row[1]), json.loads(row[2]), int(row[3]), float(row[4]), row[5],
                     row[6], row[7], row[8], row[9], float(row[10]))

    # -- operations --------------------------------------------------------------------------
    def add(self, motion: Motion, name: str, tags=(), source: str | None = None,
            replace: bool = False) -> Entry:
        """Store ``motion`` as primitive ``name`` (letters, digits, ``_ . -``); returns its entry.

        Raises
        ------
        FactorcapError
            If the name is taken (and not ``replace``) or not a valid name.
        """
        from ..io import write_motion

        if not _NAME.match(name):
            raise FactorcapError(f"primitive name {name!r} must be 1-100 letters, digits, '_', '.' "
                                 "or '-', starting with a letter or digit")
        if motion.n_points == 0 or motion.n_frames == 0:
            raise FactorcapError(f"primitive {name!r} has {motion.n_frames} frames and "
                                 f"{motion.n_points} points; a primitive needs both")
        rel = f"primitives/{name}.c3d"
        with self._transaction() as con:
            row = con.execute("SELECT name FROM primitives WHERE name = ?", (name,)).fetchone()
            if row and not replace:
                raise FactorcapError(f"a primitive named {name!r} is already in the library "
                                     f"{self.root}; choose another --name or remove it first")
            path = self.root / rel
            write_motion(motion, path)
            e = Entry(name, sorted({str(t) for t in tags}), list(motion.labels), motion.n_frames,
                      motion.rate, motion.units, motion.up_axis, source, rel, _sha256(path),
                      time.time())
            with atomic_text(path.with_suffix(".json")) as fh:
                json.dump(asdict(e), fh, indent=1)
            con.execute("INSERT OR REPLACE INTO primitives VALUES (?,?,?,?,?,?,?,?,?,?,?)",
                        self._row(e))
        return e

    @contextlib.contextmanager
    def _transaction(self):
        """An exclusive write transaction: committed if the block succeeds, rolled back if not."""
        con = self._connect()
        try:
            con.execute("BEGIN IMMEDIATE")
            try:
                yield con
                con.execute("COMMIT")
            except BaseException:
                con.execute("ROLLBACK")
                raise
        finally:
            con.close()

    def _status(self, e: Entry, verify: bool) -> Entry:
        path = self.root / e.file
        if not path.exists():
            e.status = "missing"
        elif verify and _sha256(path) != e.checksum:
            e.status = "changed"
        return e

    def list(self, tag: str | None = None, verify: bool = False) -> list[Entry]:
        """All entries (sorted by name), optionally only those with ``tag``; ``status`` is ``"ok"``,
        ``"missing"`` (file deleted behind the index) or, with ``verify``, ``"changed"``."""
        with self._connect() as con:
            rows = con.execute("SELECT * FROM primitives ORDER BY name").fetchall()
        out = [self._status(self._entry(r), verify) for r in rows]
        return [e for e in out if tag is None or tag in e.tags]

    def get(self, name: str) -> Entry:
        """The entry of ``name``; a clear error if absent."""
        with self._connect() as con:
            row = con.execute("SELECT * FROM primitives WHERE name = ?", (name,)).fetchone()
        if row is None:
            names = [e.name for e in self.list()]
            raise FactorcapError(f"no primitive named {name!r} in the library {self.root}; it has: "
                                 + (", ".join(names[:20]) or "(nothing)"))
        return self._status(self._entry(row), verify=True)

    def load(self, name: str) -> Motion:
        """Read primitive ``name``; errors name a deleted or changed file."""
        from ..io import read_motion

        e = self.get(name)
        if e.status == "missing":
            raise InputError(f"primitive {name!r} was deleted behind the library index; remove it "
                             f"with `factorcap library remove {name}` or add it again",
                             self.root / e.file)
        if e.status == "changed":
            raise InputError(f"primitive {name!r} was changed outside the library (checksum "
                             "differs); add it again with --replace", self.root / e.file)
        m = read_motion(self.root / e.file)
        m.metadata["library_name"] = name
        return m

    def remove(self, name: str) -> None:
        """Remove ``name`` from the index and delete its files (a missing file is not an error)."""
        with self._transaction() as con:
            row = con.execute("SELECT file FROM primitives WHERE name = ?", (name,)).fetchone()
            if row is None:
                raise FactorcapError(f"no primitive named {name!r} in the library {self.root}")
            con.execute("DELETE FROM primitives WHERE name = ?", (name,))
        for p in (self.root / row[0], (self.root / row[0]).with_suffix(".json")):
            if p.exists():
                p.unlink()

    def check(self) -> list[str]:
        """Problems found (one line each): files missing or changed, files not in the index."""
        problems = []
        entries = self.list(verify=True)
        known = {e.file for e in entries}
        for e in entries:
            if e.status != "ok":
                problems.append(f"{e.name}: file {e.file} is {e.status}")
        for p in sorted((self.root / "primitives").glob("*.c3d")):
            rel = f"primitives/{p.name}"
            if rel not in known:
                problems.append(f"{rel}: not in the index (run rebuild)")
        return problems
