"""Native long tracks CSV, read and write.

Layout::

    # rate=60 n_frames=100 image_size=1920x1080 image_size.cam02=1280x720
    frame,camera,point,x,y,confidence
    0,cam01,Nose,512.25,300.5,0.93
    0,cam02,Nose,,,

- ``frame`` is an integer from 0; ``camera`` a camera name; ``point`` a point label; ``x``, ``y``
  pixels with x to the right and y down; ``confidence`` (optional column) in [0, 1];
- an absent row or an empty / NaN coordinate means unobserved;
- the leading ``#`` line holds ``key=value`` pairs: ``rate`` in Hz (default 30 when absent, and
  ``rate_assumed`` is then set in the metadata), ``n_frames`` (default: last frame + 1),
  ``image_size=WxH`` (px, every camera of the file) and ``image_size.<camera>=WxH`` (one camera;
  wins over ``image_size``), kept in :attr:`Tracks.image_sizes` (NaN where unknown);
- cameras and points are numbered in order of first appearance; a camera with no observation at
  all is an error (it would make an empty block of the measurement matrix);
- the work is bounded by the file's size: a frame number that would make the array far larger than
  the rows could fill (more than 4 million cells plus 100 per row) is refused as a wrong frame.

Rows are parsed by pandas' C parser (:mod:`._table`); a file it cannot vouch for is re-read row by
row so that the error names the line and column.

The writer writes ``# rate=... n_frames=...`` (and the image sizes when known), then one row per
point for the first camera and frame (empty when unobserved, so that the point order and
never-observed labels survive), then one row per other observation, camera by camera.
"""

from __future__ import annotations

import csv
import re
from pathlib import Path

import numpy as np

from ..errors import InputError
from ..tracks import Tracks
from ._atomic import atomic_text
from ._common import csv_rows, decode_text, parse_float, read_bytes
from ._table import codes_in_order, fast_table, is_blank, split_header
from ._tracks_common import DEFAULT_RATE
from .motion_csv import parse_comment

__all__ = ["read_tracks_csv", "write_tracks_csv", "sniff_tracks_csv", "DEFAULT_RATE"]

_COLUMNS = ["frame", "camera", "point", "x", "y"]
_SIZE_KEY = re.compile(r"image_size(?:\.(\S+))?=(\S*)")
_SIZE_VALUE = re.compile(r"^(\d+(?:\.\d*)?)[xX](\d+(?:\.\d*)?)$")
_CELLS_FLOOR, _CELLS_PER_ROW = 4_000_000, 100


def sniff_tracks_csv(path) -> str:
    """``"native"`` or ``"deeplabcut"`` from the first non-comment line of a CSV file."""
    path = Path(path)
    with open(path, encoding="utf-8-sig", errors="replace") as fh:
        for line in fh:
            if line.strip() and not line.startswith("#"):
                first = line.split(",")[0].strip().lower()
                return "deeplabcut" if first == "scorer" else "native"
    raise InputError("file is empty", path)


def _split(path: Path):
    """(comment lines, header, data lines as one string, line number of the first data line)."""
    comments, line, body, number, start = split_header(read_bytes(path))
    header = [c.strip() for c in next(csv_rows(line, path), [])] if line is not None else []
    if header[:5] != _COLUMNS or len(header) not in (5, 6) or header[5:] not in ([], ["confidence"]):
        raise InputError(f"tracks CSV columns must be 'frame,camera,point,x,y[,confidence]', got "
                         f"{','.join(header)!r}", path)
    if is_blank(body, start):
        raise InputError("tracks CSV has a header but no rows", path)
    return comments, header, (body, start), number + 1


def _rows_fast(data: tuple, header: list[str]):
    body, start = data
    df = fast_table(body, header, text_columns=("camera", "point"), integer_columns=("frame",),
                    start=start)
    if df is None or len(df) == 0:
        return None
    frames = df["frame"].to_numpy(np.int64)
    if frames.min() < 0 or df["frame"].max() >= 2**62:
        return None
    out = [frames]
    for col in ("camera", "point"):
        codes, names = codes_in_order(df[col])
        names = [n.strip() for n in names]
        if len(set(names)) != len(names):
            return None  # names equal once stripped: the row-by-row path merges them
        out += [codes, names]
    out.append(df[header[3:]].to_numpy(np.float64))
    return out


def _rows_slow(path: Path, data: tuple, header: list[str], first_line: int):
    """Row-by-row parse, whose errors name the line (files the fast path refused)."""
    frames, cams, points, vals = [], {}, {}, []
    cam_codes, point_codes = [], []
    body, start = data
    for number, row in enumerate(csv_rows(decode_text(body[start:]), path, first_line),
                                 start=first_line):
        if not row:
            continue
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
        frames.append(min(frame, 2**62))
        cam_codes.append(cams.setdefault(row[1].strip(), len(cams)))
        point_codes.append(points.setdefault(row[2].strip(), len(points)))
        vals.append([parse_float(v, path, f"{where}, column {j + 4}") for j, v in enumerate(row[3:])])
    if not frames:
        raise InputError("tracks CSV has a header but no rows", path)
    return (np.asarray(frames, np.int64), np.asarray(cam_codes), list(cams),
            np.asarray(point_codes), list(points), np.asarray(vals, np.float64))


def _image_sizes(comments: list[str], cameras: list[str], path: Path) -> dict:
    """Camera name -> (w, h) from the ``image_size`` keys of the comment lines."""
    every, per = None, {}
    for line in comments:
        for cam, value in _SIZE_KEY.findall(line):
            m = _SIZE_VALUE.match(value)
            if m is None or not float(m.group(1)) > 0 or not float(m.group(2)) > 0:
                key = "image_size" + (f".{cam}" if cam else "")
                raise InputError(f"{key}={value!r} must be WIDTHxHEIGHT in px, both > 0 "
                                 "(e.g. image_size=1920x1080)", path)
            size = (float(m.group(1)), float(m.group(2)))
            if cam:
                per[cam] = size
            else:
                every = size
    unknown = sorted(set(per) - set(cameras))
    if unknown:
        raise InputError(f"image_size.{unknown[0]} names no camera of the file (cameras: "
                         f"{', '.join(cameras)})", path)
    return {c: per.get(c, every) for c in cameras if per.get(c, every) is not None}


def _check_size(n_cams: int, n_frames: int, n_points: int, n_rows: int, path) -> None:
    cells = n_cams * n_frames * n_points
    if cells > _CELLS_FLOOR + _CELLS_PER_ROW * n_rows:
        raise InputError(f"frames up to {n_frames - 1} for {n_rows} rows ({n_cams} cameras x "
                         f"{n_points} points) would need {cells * 24 / 2**30:.1f} GiB; a frame number "
                         "or the n_frames comment is wrong (frames count from 0)", path)


def _check_unique(cam, frame, point, n_frames, n_points, path, cam_names, point_names) -> None:
    """Refuse a (frame, camera, point) given twice: one of the two rows would be lost silently."""
    key = (cam.astype(np.int64) * n_frames + frame) * n_points + point
    order = np.argsort(key, kind="stable")
    same = np.flatnonzero(key[order][1:] == key[order][:-1])
    if same.size:
        i, j = order[same[0]], order[same[0] + 1]
        raise InputError(f"frame {int(frame[i])}, camera {cam_names[int(cam[i])]!r}, point "
                         f"{point_names[int(point[i])]!r} is given twice (data rows {min(i, j) + 1} "
                         f"and {max(i, j) + 1}; {same.size} repeated row(s) in all); keep one row "
                         "per observation", path)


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
        column is present; ``image_sizes`` (n_cameras, 2) px when the comment gives any (NaN rows
        for the cameras it does not).
    """
    paths = [Path(p) for p in paths]
    cams, points, parts, rates, n_frames, with_conf, sizes = {}, {}, [], set(), 0, False, {}
    for path in paths:
        comments, header, body, first_line = _split(path)
        info = parse_comment(comments)
        parsed = _rows_fast(body, header) or _rows_slow(path, body, header, first_line)
        frames, cam_codes, cam_names, point_codes, point_names, vals = parsed
        for name in cam_names:
            if name in cams:
                raise InputError(f"camera {name!r} also appears in {cams[name][1]}", path)
            cams[name] = (len(cams), path)
        sizes.update(_image_sizes(comments, cam_names, path))
        cam_idx = np.array([cams[n][0] for n in cam_names])[cam_codes]
        point_idx = np.array([points.setdefault(n, len(points)) for n in point_names])[point_codes]
        if vals.shape[1] == 2:
            vals = np.column_stack([vals, np.full(len(vals), np.nan)])
        else:
            with_conf = True
        parts.append((cam_idx, frames, point_idx, vals, path))
        if "rate" in info:
            rates.add(parse_float(info["rate"], path, "the comment line (rate)"))
        if "n_frames" in info:
            announced = parse_float(info["n_frames"], path, "n_frames")
            if not 0 <= announced < 2**62:
                raise InputError(f"n_frames={info['n_frames']} is not a frame count", path)
            n_frames = max(n_frames, int(announced))
        n_frames = max(n_frames, int(frames.max()) + 1)
    n_rows = sum(len(p[1]) for p in parts)
    _check_size(len(cams), n_frames, len(points), n_rows, paths[0])
    xy = np.full((len(cams), n_frames, len(points), 2), np.nan)
    conf = np.full(xy.shape[:3], np.nan) if with_conf else None
    for c, f, p, vals, path in parts:
        _check_unique(c, f, p, n_frames, len(points), path, list(cams), list(points))
        xy[c, f, p] = vals[:, :2]
        if conf is not None:
            conf[c, f, p] = vals[:, 2]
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
    image_sizes = None
    if sizes:
        image_sizes = np.array([sizes.get(n, (np.nan, np.nan)) for n in cams], np.float64)
    try:
        return Tracks(xy, list(cams), list(points), rate=rate, confidence=conf,
                      image_sizes=image_sizes, metadata=meta)
    except ValueError as e:
        raise InputError(str(e), paths[0]) from None


def _fmt(v: float) -> str:
    return "" if v != v else repr(float(v))


def _size_keys(tracks: Tracks, path: Path) -> str:
    """The ``image_size`` comment keys of ``tracks`` (empty when no size is known)."""
    if tracks.image_sizes is None:
        return ""
    known = [(n, s) for n, s in zip(tracks.camera_names, tracks.image_sizes) if np.all(np.isfinite(s))]
    text = lambda s: "x".join(f"{v:g}" for v in s)  # noqa: E731
    values = {text(s) for _, s in known}
    if len(known) == tracks.n_cameras and len(values) == 1:
        return f" image_size={values.pop()}"
    for name, _ in known:
        if not re.fullmatch(r"[^\s,=]+", name):
            raise InputError(f"camera name {name!r} holds a space, comma or '='; the image_size "
                             "key cannot name it (rename the camera)", path)
    return "".join(f" image_size.{n}={text(s)}" for n, s in known)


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
    sizes = _size_keys(tracks, path)
    with atomic_text(path, newline="") as fh:
        fh.write(f"# rate={tracks.rate!r} n_frames={tracks.n_frames}{sizes}\n")
        w = csv.writer(fh, lineterminator="\n")
        w.writerow(_COLUMNS + (["confidence"] if conf is not None else []))
        for c, f, p in [*zip(*np.nonzero(first)), *zip(*np.nonzero(seen & ~first))]:
            row = [str(f), tracks.camera_names[c], tracks.point_labels[p],
                   _fmt(tracks.xy[c, f, p, 0]), _fmt(tracks.xy[c, f, p, 1])]
            if conf is not None:
                row.append(_fmt(conf[c, f, p]))
            w.writerow(row)
    return path
