"""A cache of detections per video, so that an interrupted run resumes and a rerun detects nothing.

Each video has a folder ``<root>/<content>-<settings>/`` named by the SHA-256 of the file's bytes
and of the detection settings (detector, its version and options, frame step): renaming or moving
a video keeps its cache, changing one byte of it or one setting starts a new one. The folder holds
``info.json`` (the video's name, frame count, the settings) and chunks ``frames_<first>_<last>.npz``
(frame indices and keypoints of up to ``chunk`` consecutive detections), each written to a
temporary file and renamed, so an interruption loses at most the chunk being detected. The inputs
are never touched.
"""

from __future__ import annotations

import hashlib
import json
import os
import tempfile
from pathlib import Path

import numpy as np

__all__ = ["DetectionCache", "default_cache_dir", "file_digest"]


def default_cache_dir() -> Path:
    """``$FACTORCAP_CACHE`` or ``$XDG_CACHE_HOME/factorcap`` (``~/.cache/factorcap``), ``/detect``."""
    root = os.environ.get("FACTORCAP_CACHE")
    if root:
        return Path(root) / "detect"
    base = os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache"
    return Path(base) / "factorcap" / "detect"


def file_digest(path, block: int = 1 << 20) -> str:
    """SHA-256 (hex) of a file's bytes."""
    h = hashlib.sha256()
    with open(path, "rb") as fh:
        while chunk := fh.read(block):
            h.update(chunk)
    return h.hexdigest()


def _atomic_save(path: Path, write) -> None:
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    os.close(fd)
    try:
        write(tmp)
        os.replace(tmp, path)
    finally:
        if os.path.exists(tmp):
            os.unlink(tmp)


class DetectionCache:
    """Detections of one video under one set of settings.

    Parameters
    ----------
    root : path-like or None
        Cache folder (created when needed); None keeps nothing (every run detects).
    digest : str
        :func:`file_digest` of the video.
    settings : dict
        JSON-serialisable; every entry that changes the detections.
    n_points : int
    chunk : int
        Detections per chunk file.
    """

    def __init__(self, root, digest: str, settings: dict, n_points: int, chunk: int = 50):
        key = hashlib.sha256(json.dumps(settings, sort_keys=True).encode()).hexdigest()[:16]
        self.folder = None if root is None else Path(root) / f"{digest[:32]}-{key}"
        self.settings, self.n_points, self.chunk = settings, n_points, int(chunk)
        self._pending: list[tuple[int, np.ndarray]] = []

    def load(self) -> dict[int, np.ndarray]:
        """Cached detections: frame index -> array (n_points, 3) of x, y, confidence."""
        out = {}
        if self.folder is None or not self.folder.is_dir():
            return out
        for path in sorted(self.folder.glob("frames_*.npz")):
            try:
                with np.load(path) as data:
                    frames, kp = data["frames"], data["keypoints"]
            except (OSError, ValueError, KeyError, EOFError):
                path.unlink(missing_ok=True)  # unreadable: detected again
                continue
            if kp.shape[1:] != (self.n_points, 3) or len(frames) != len(kp):
                path.unlink(missing_ok=True)
                continue
            out.update(zip(frames.tolist(), kp))
        return out

    def info(self) -> dict:
        """The ``info.json`` written by :meth:`set_info`, or an empty dict."""
        if self.folder is None:
            return {}
        try:
            return json.loads((self.folder / "info.json").read_text(encoding="utf-8"))
        except (OSError, ValueError):
            return {}

    def set_info(self, **info) -> None:
        if self.folder is None:
            return
        self.folder.mkdir(parents=True, exist_ok=True)
        text = json.dumps(dict(info, settings=self.settings), indent=1, sort_keys=True)
        _atomic_save(self.folder / "info.json", lambda tmp: Path(tmp).write_text(text, "utf-8"))

    def add(self, frame: int, keypoints: np.ndarray) -> None:
        """Record one frame's detection; a full chunk is written at once."""
        self._pending.append((int(frame), np.asarray(keypoints, dtype=np.float64)))
        if len(self._pending) >= self.chunk:
            self.flush()

    def flush(self) -> None:
        """Write the detections not yet on disk as one chunk."""
        if self.folder is None or not self._pending:
            self._pending = []
            return
        self.folder.mkdir(parents=True, exist_ok=True)
        frames = np.array([f for f, _ in self._pending], dtype=np.int64)
        kp = np.stack([k for _, k in self._pending])
        path = self.folder / f"frames_{frames[0]:07d}_{frames[-1]:07d}.npz"

        def write(tmp):
            with open(tmp, "wb") as fh:
                np.savez(fh, frames=frames, keypoints=kp)
                fh.flush()
                os.fsync(fh.fileno())

        _atomic_save(path, write)
        self._pending = []
