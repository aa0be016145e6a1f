"""Every person of the detector output, not only the main one: readers of :class:`Detections`.

- OpenPose JSON folders (one per camera): every entry of ``people`` in every frame, in file
  order (the order means nothing; OpenPose gives no identity unless ``person_id`` is set, which
  then becomes the detector identity). Keypoint order and model guess as in :mod:`.openpose`.
- DeepLabCut multi-animal CSV (one per camera): every individual is a detection in every frame
  where it has a keypoint; the individual's index is its detector identity (DeepLabCut's
  identities may swap: the association repairs them). Single-animal files give one detection.
"""

from __future__ import annotations

import csv
import io
from pathlib import Path

import numpy as np

from ..capture.people.detections import Detections, detections_from_lists
from ..errors import InputError
from ._common import check_input, read_text
from ._tracks_common import DEFAULT_RATE

__all__ = ["read_openpose_people", "read_deeplabcut_people", "read_detections",
           "deeplabcut_individuals"]


def _sizes(image_sizes, n):
    if image_sizes is None:
        return None
    sizes = np.asarray(image_sizes, dtype=np.float64)
    if sizes.shape == (2,):
        sizes = np.tile(sizes, (n, 1))
    if sizes.shape != (n, 2):
        raise InputError(f"image_sizes must be (w, h) or one (w, h) per camera ({n}), got shape "
                         f"{sizes.shape}")
    return sizes


def _person_ids(path: Path) -> list:
    import json

    doc = json.loads(check_input(path).read_text(encoding="utf-8"))
    out = []
    for person in doc.get("people", []):
        if np.asarray(person.get("pose_keypoints_2d", [])).size == 0:
            continue
        pid = person.get("person_id", -1)
        pid = pid[0] if isinstance(pid, list) and pid else pid
        out.append(int(pid) if isinstance(pid, (int, float)) and pid >= 0 else -1)
    return out


def read_openpose_people(folders, *, model: str | None = None, rate: float | None = None,
                         image_sizes=None) -> Detections:
    """Read OpenPose JSON folders, one per camera, keeping every person of every frame.

    Parameters
    ----------
    folders : list of path-like
        One folder per camera (camera name = folder name), in camera order.
    model, rate, image_sizes
        As in :func:`factorcap.io.openpose.read_openpose`.

    Returns
    -------
    Detections
        ``xy`` (n_cameras, n_frames, max_people, K, 2) px; ``ids`` from ``person_id`` where set.
    """
    from .openpose import KEYPOINT_ORDERS, _BY_COUNT, _frame_files, _guess_25, _load_people

    if model is not None and model not in KEYPOINT_ORDERS:
        raise InputError(f"unknown OpenPose model {model!r}; use one of {', '.join(KEYPOINT_ORDERS)}")
    folders = [Path(f) for f in folders]
    per_camera, ids, counts = [], [], set()
    for folder in folders:
        check_input(folder, directory=True)
        files = _frame_files(folder)
        frames = [_load_people(p) for p in files]
        per_camera.append(frames)
        ids.append([np.array(_person_ids(p), dtype=np.int64) for p in files])
        counts |= {len(kp) for people in frames for kp in people}
    if len(counts) > 1:
        raise InputError(f"people have different keypoint counts {sorted(counts)}; use the same "
                         "OpenPose model for every camera", folders[0])
    if not counts:
        raise InputError("no person detected in any frame of any camera", folders[0])
    k = counts.pop()
    guessed = model is None
    if model is None:
        every = [kp for frames in per_camera for people in frames for kp in people]
        model = _guess_25(every) if k == 25 else _BY_COUNT.get(k)
        if model is None:
            raise InputError(f"{k} keypoints per person match no known model; pass model=",
                             folders[0])
    labels = KEYPOINT_ORDERS[model]
    if k != len(labels):
        raise InputError(f"model {model} has {len(labels)} keypoints, the files have {k}", folders[0])
    has_ids = any((a >= 0).any() for cam in ids for a in cam if a.size)
    meta = {"format": "openpose", "model": model + (" (guessed)" if guessed else ""),
            "source": [str(f) for f in folders], "people": "every detection of every frame"}
    if rate is None:
        meta["rate_assumed"] = f"the files give no frame rate; {DEFAULT_RATE:g} Hz assumed"
    return detections_from_lists(per_camera, [f.name for f in folders], labels,
                                 rate=rate or DEFAULT_RATE, image_sizes=_sizes(image_sizes, len(folders)),
                                 ids=ids if has_ids else None, metadata=meta)


def deeplabcut_individuals(path) -> list[str] | None:
    """The individuals of a DeepLabCut CSV in file order, or None for a single-animal file."""
    path = Path(path)
    rows = list(csv.reader(io.StringIO(read_text(path))))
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
        Detection ``i`` of a frame is individual ``i`` of the file (its ``ids`` entry is ``i``).
    """
    from .deeplabcut import _read_one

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
                                 rate=rate or DEFAULT_RATE, image_sizes=_sizes(image_sizes, len(paths)),
                                 ids=ids, metadata=meta)


def read_detections(paths, **options) -> Detections:
    """Every person of OpenPose JSON folders or DeepLabCut CSV files, one input per camera."""
    from ._registry import _tracks_kind

    paths = [Path(p) for p in ([paths] if isinstance(paths, (str, Path)) else paths)]
    if not paths:
        raise InputError("no tracks input given")
    kinds = {_tracks_kind(p) for p in paths}
    if kinds == {"openpose"}:
        return read_openpose_people(paths, **options)
    if kinds == {"deeplabcut"}:
        return read_deeplabcut_people(paths, **options)
    raise InputError("several people are read from OpenPose JSON folders or DeepLabCut CSV files "
                     f"(one per camera); got {', '.join(sorted(kinds))}", paths[0])
