"""DeepLabCut CSV tracks: one file per camera.

Single-animal layout (three header rows, then one row per frame)::

    scorer,DLC_resnet50_x,DLC_resnet50_x,DLC_resnet50_x,...
    bodyparts,snout,snout,snout,...
    coords,x,y,likelihood,...
    0,512.3,301.2,0.98,...

The multi-animal layout adds an ``individuals`` row after ``scorer``; the first individual is read
unless ``individual=`` names one. Leading index columns (one frame number, or the three
``labeled-data`` path columns) are recognised by their empty header cells. Camera name = file stem.
Every camera must have the same body parts in the same order (else the error names both files).
A likelihood of 0 or an empty coordinate is unobserved; the likelihood becomes the confidence.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ..detections import Detections, detections_from_lists
from ..errors import InputError
from ._common import csv_rows, parse_float, read_text
from ._tracks_common import DEFAULT_RATE, assemble_tracks, image_sizes_array

__all__ = ["read_deeplabcut", "read_deeplabcut_people", "deeplabcut_individuals"]


def _read_one(path: Path, individual: str | None):
    rows = list(csv_rows(read_text(path), path))
    head = {}
    for i, row in enumerate(rows[:5]):
        if row and row[0].strip() in ("scorer", "individuals", "bodyparts", "coords"):
            head[row[0].strip()] = i
    if "coords" not in head or "bodyparts" not in head:
        raise InputError("not a DeepLabCut CSV: expected header rows scorer, bodyparts, coords",
                         path)
    coords = [c.strip() for c in rows[head["coords"]]]
    parts = [c.strip() for c in rows[head["bodyparts"]]]
    animals = [c.strip() for c in rows[head["individuals"]]] if "individuals" in head else None
    if len(parts) != len(coords) or (animals is not None and len(animals) != len(coords)):
        raise InputError(f"DeepLabCut header rows have different lengths (bodyparts {len(parts)}, "
                         f"coords {len(coords)}); truncated or edited file?", path)
    cols = [j for j, c in enumerate(coords) if c in ("x", "y", "likelihood") and j > 0]
    chosen = None
    if animals is not None:
        names = list(dict.fromkeys(animals[j] for j in cols))
        chosen = individual if individual is not None else names[0]
        if chosen not in names:
            raise InputError(f"no individual {chosen!r}; the file has {', '.join(names)}", path)
        cols = [j for j in cols if animals[j] == chosen]
    elif individual is not None:
        raise InputError(f"individual={individual!r} given but the file is single-animal", path)
    labels = list(dict.fromkeys(parts[j] for j in cols))
    index = {(parts[j], coords[j]): j for j in cols}
    missing = [f"{p}/{c}" for p in labels for c in ("x", "y") if (p, c) not in index]
    if missing:
        raise InputError(f"DeepLabCut columns missing: {', '.join(missing[:5])}", path)
    data_rows = rows[head["coords"] + 1:]
    data_rows = [r for r in data_rows if any(v.strip() for v in r)]
    if not data_rows:
        raise InputError("DeepLabCut CSV has a header but no data rows", path)
    width = len(coords)
    xy = np.full((len(data_rows), len(labels), 2), np.nan)
    conf = np.full((len(data_rows), len(labels)), np.nan)
    for f, row in enumerate(data_rows):
        line = head["coords"] + 2 + f
        if len(row) != width:
            raise InputError(f"row at line {line} has {len(row)} fields, expected {width} "
                             "(truncated file?)", path)
        for p, label in enumerate(labels):
            x, y = (parse_float(row[index[label, c]], path, f"line {line}, column {index[label, c] + 1}")
                    for c in ("x", "y"))
            j = index.get((label, "likelihood"))
            lk = parse_float(row[j], path, f"line {line}, column {j + 1}") if j is not None else 1.0
            if lk > 0 and x == x and y == y:
                xy[f, p] = x, y
                conf[f, p] = lk
    return labels, xy, conf, chosen


def read_deeplabcut(paths, *, individual: str | None = None, rate: float | None = None,
                    image_sizes=None):
    """Read DeepLabCut CSV files, one per camera (in the order given).

    Parameters
    ----------
    paths : list of path-like
    individual : str, optional
        Multi-animal files: the individual to keep (default: the first in each file).
    rate : float, optional
        Frame rate in Hz (DeepLabCut CSV has none; default 30, noted in the metadata).
    image_sizes : (w, h) or list of (w, h), optional

    Returns
    -------
    Tracks
        ``xy`` (n_cameras, n_frames, n_bodyparts, 2) px, ``confidence`` = likelihood.
    """
    per_camera, labels, first, chosen = [], None, None, {}
    for path in map(Path, paths):
        cam_labels, xy, conf, who = _read_one(path, individual)
        if labels is None:
            labels, first = cam_labels, path
        elif cam_labels != labels:
            raise InputError(f"body parts differ between {first} ({', '.join(labels)}) and {path} "
                             f"({', '.join(cam_labels)}); use one DeepLabCut model for all cameras")
        if who is not None:
            chosen[path.stem] = who
        per_camera.append((path, xy, conf))
    meta = {"format": "deeplabcut"}
    if chosen:
        meta["individual"] = chosen
    return assemble_tracks(per_camera, labels, rate=rate, image_sizes=image_sizes, metadata=meta)


def deeplabcut_individuals(path) -> list[str] | None:
    """The individuals of a DeepLabCut CSV in file order, or None for a single-animal file."""
    path = Path(path)
    rows = list(csv_rows(read_text(path), path))
    for row in rows[:5]:
        if row and row[0].strip() == "individuals":
            return list(dict.fromkeys(c.strip() for c in row[1:] if c.strip()))
    return None


def read_deeplabcut_people(paths, *, rate: float | None = None, image_sizes=None) -> Detections:
    """Read DeepLabCut CSV files, one per camera, every individual a person.

    Parameters
    ----------
    paths : list of path-like
    rate, image_sizes
        As in :func:`factorcap.io.deeplabcut.read_deeplabcut`.

    Returns
    -------
    Detections
        Detection ``i`` of a frame is individual ``i`` of the file (its ``ids`` entry is ``i``;
        DeepLabCut's identities may swap: the association repairs them). Single-animal files give
        one detection per frame.
    """
    paths = [Path(p) for p in paths]
    per_camera, ids, labels = [], [], None
    for path in paths:
        names = deeplabcut_individuals(path) or [None]
        reads = [_read_one(path, name) for name in names]
        if labels is None:
            labels = reads[0][0]
        elif reads[0][0] != labels:
            raise InputError(f"body parts differ from {paths[0]}; use one DeepLabCut model for all "
                             "cameras", path)
        n_frames = len(reads[0][1])
        frames, frame_ids = [], []
        for t in range(n_frames):
            dets, who = [], []
            for i, (_, xy, conf, _) in enumerate(reads):
                if np.isfinite(xy[t, :, 0]).any():
                    dets.append(np.concatenate([np.nan_to_num(xy[t]),
                                                np.nan_to_num(conf[t])[:, None]], axis=1))
                    who.append(i)
            frames.append(dets)
            frame_ids.append(np.array(who, dtype=np.int64))
        per_camera.append(frames)
        ids.append(frame_ids)
    meta = {"format": "deeplabcut", "source": [str(p) for p in paths],
            "people": "every individual of every file"}
    if rate is None:
        meta["rate_assumed"] = f"the files give no frame rate; {DEFAULT_RATE:g} Hz assumed"
    return detections_from_lists(per_camera, [p.stem for p in paths], labels,
                                 rate=rate or DEFAULT_RATE, image_sizes=image_sizes_array(image_sizes, len(paths)),
                                 ids=ids, metadata=meta)
