"""Native long tracks CSV, read and write.

Layout::

    # rate=60 n_frames=100
    frame,camera,point,x,y,confidence
    0,cam01,Nose,512.25,300.5,0.93
    0,cam02,Nose,,,

- ``frame`` is an integer from 0; ``camera`` a camera name; ``point`` a point label; ``x``, ``y``
  pixels with x to the right and y down; ``confidence`` (optional column) in [0, 1];
- an absent row or an empty / NaN coordinate means unobserved;
- the leading ``#`` line holds ``key=value`` pairs: ``rate`` in Hz (default 30 when absent, and
  ``rate_assumed`` is then set in the metadata) and ``n_frames`` (default: last frame + 1);
- cameras and points are numbered in order of first appearance; a camera with no observation at
  all is an error (it would make an empty block of the measurement matrix).

The writer writes ``# rate=... n_frames=...``, then one row per point for the first camera and
frame (empty when unobserved, so that the point order and never-observed labels survive), then one
row per other observation, camera by camera.
"""

from __future__ import annotations

import csv
import io
from pathlib import Path

import numpy as np

from ..errors import InputError
from ..tracks import Tracks
from ._atomic import atomic_text
from ._common import parse_float, read_text
from .motion_csv import parse_comment

__all__ = ["read_tracks_csv", "write_tracks_csv", "sniff_tracks_csv", "DEFAULT_RATE"]

from ._tracks_common import DEFAULT_RATE
_COLUMNS = ["frame", "camera", "point", "x", "y"]


def sniff_tracks_csv(path) -> str:
    """``"native"`` or ``"deeplabcut"`` from the first non-comment line of a CSV file."""
    path = Path(path)
    with open(path, encoding="utf-8-sig", errors="replace") as fh:
        for line in fh:
            if line.strip() and not line.startswith("#"):
                first = line.split(",")[0].strip().lower()
                return "deeplabcut" if first == "scorer" else "native"
    raise InputError("file is empty", path)


def _parse(path: Path):
    lines = read_text(path).splitlines()
    comments = [ln for ln in lines if ln.startswith("#")]
    body = [ln for ln in lines if ln.strip() and not ln.startswith("#")]
    header = [c.strip() for c in next(csv.reader([body[0]]))] if body else []
    if header[:5] != _COLUMNS or len(header) not in (5, 6) or header[5:] not in ([], ["confidence"]):
        raise InputError(f"tracks CSV columns must be 'frame,camera,point,x,y[,confidence]', got "
                         f"{','.join(header)!r}", path)
    rows = list(csv.reader(io.StringIO("\n".join(body[1:]))))
    if not rows:
        raise InputError("tracks CSV has a header but no rows", path)
    return parse_comment(comments), header, rows, lines.index(body[0]) + 2


def read_tracks_csv(paths, *, rate: float | None = None) -> Tracks:
    """Read one or several native tracks CSV files (cameras must not repeat across files).

    Parameters
    ----------
    paths : list of path-like
    rate : float, optional
        Frame rate in Hz; overrides the ``# rate=`` comment.

    Returns
    -------
    Tracks
        ``xy`` (n_cameras, n_frames, n_points, 2) px, NaN = unobserved; ``confidence`` when the
        column is present.
    """
    cams, points, obs, rates, n_frames, with_conf = {}, {}, [], set(), 0, False
    for path in map(Path, paths):
        info, header, rows, first_line = _parse(path)
        has_conf = len(header) == 6
        with_conf |= has_conf
        if "rate" in info:
            rates.add(parse_float(info["rate"], path, "the comment line (rate)"))
        if "n_frames" in info:
            n_frames = max(n_frames, int(parse_float(info["n_frames"], path, "n_frames")))
        mine = set()
        for number, row in enumerate(rows, start=first_line):
            if len(row) != len(header):
                raise InputError(f"row at line {number} has {len(row)} fields, expected "
                                 f"{len(header)} (truncated file?)", path)
            where = f"line {number}"
            try:
                frame = int(row[0])
            except ValueError:
                raise InputError(f"frame {row[0]!r} at {where} is not an integer", path) from None
            if frame < 0:
                raise InputError(f"negative frame {frame} at {where}; frames count from 0", path)
            cam, point = row[1].strip(), row[2].strip()
            if cam in cams and cams[cam][1] != path:
                raise InputError(f"camera {cam!r} also appears in {cams[cam][1]}", path)
            cams.setdefault(cam, (len(cams), path))
            mine.add(cam)
            points.setdefault(point, len(points))
            vals = [parse_float(v, path, f"{where}, column {j + 4}") for j, v in enumerate(row[3:])]
            obs.append((cams[cam][0], frame, points[point], *vals[:2],
                        vals[2] if has_conf else np.nan))
            n_frames = max(n_frames, frame + 1)
    data = np.asarray(obs, dtype=np.float64)
    idx = data[:, :3].astype(int)
    xy = np.full((len(cams), n_frames, len(points), 2), np.nan)
    xy[idx[:, 0], idx[:, 1], idx[:, 2]] = data[:, 3:5]
    conf = None
    if with_conf:
        conf = np.full(xy.shape[:3], np.nan)
        conf[idx[:, 0], idx[:, 1], idx[:, 2]] = data[:, 5]
    seen = ~np.isnan(xy[..., 0])
    for name, (c, path) in cams.items():
        if not seen[c].any():
            raise InputError(f"camera {name!r} has no observations; remove its rows or check "
                             "the file", path)
    if len(rates) > 1:
        raise InputError(f"tracks files disagree on the rate: {sorted(rates)}", paths[0])
    meta = {"source": [str(p) for p in paths], "format": "tracks-csv"}
    if rate is None:
        if rates:
            rate = rates.pop()
        else:
            rate = DEFAULT_RATE
            meta["rate_assumed"] = f"no '# rate=' line; {DEFAULT_RATE:g} Hz assumed"
    try:
        return Tracks(xy, list(cams), list(points), rate=rate, confidence=conf, metadata=meta)
    except ValueError as e:
        raise InputError(str(e), paths[0]) from None


def _fmt(v: float) -> str:
    return "" if v != v else repr(float(v))


def write_tracks_csv(tracks: Tracks, path) -> Path:
    """Write ``tracks`` as a native long CSV (atomic), observations only.

    Returns
    -------
    Path
    """
    path = Path(path)
    seen = tracks.observed
    for c, name in enumerate(tracks.camera_names):
        if not seen[c].any():
            raise InputError(f"camera {name!r} has no observations; drop it before writing", path)
    conf = tracks.confidence
    first = np.zeros_like(seen)
    first[0, 0, :] = True  # one row per point for camera 0, frame 0 fixes the point order
    with atomic_text(path, newline="") as fh:
        fh.write(f"# rate={tracks.rate!r} n_frames={tracks.n_frames}\n")
        w = csv.writer(fh, lineterminator="\n")
        w.writerow(_COLUMNS + (["confidence"] if conf is not None else []))
        for c, f, p in [*zip(*np.nonzero(first)), *zip(*np.nonzero(seen & ~first))]:
            row = [str(f), tracks.camera_names[c], tracks.point_labels[p],
                   _fmt(tracks.xy[c, f, p, 0]), _fmt(tracks.xy[c, f, p, 1])]
            if conf is not None:
                row.append(_fmt(conf[c, f, p]))
            w.writerow(row)
    return path
