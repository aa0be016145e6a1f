"""The primitive library: a folder of C3D files with an SQLite index (see :mod:`.store`)."""

from __future__ import annotations

from .store import Entry, Library

__all__ = ["Library", "Entry"]
