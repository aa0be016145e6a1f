"""OpenPose JSON tracks: one folder of per-frame JSON files per camera.

Each file holds ``{"people": [{"pose_keypoints_2d": [x, y, c] * K, ...}, ...]}``. Files are sorted
by the last number in their name (``cam01.0012.json`` is frame 12) and aligned across cameras by
index. A keypoint with confidence 0 is unobserved (NaN).

Keypoint order (``model``, the sets of :data:`factorcap.markersets.KEYPOINT_SETS`): ``"BODY_25B"``,
``"BODY_25"``, ``"COCO_18"`` (OpenPose COCO), ``"COCO_17"`` (MS COCO), ``"HALPE_26"`` (AlphaPose,
RTMPose; Pose2Sim's default), ``"COCO_WHOLEBODY_133"`` (only its 23 body and foot keypoints are
kept) or ``"BLAZEPOSE_33"`` (MediaPipe, ``factorcap detect``); by default chosen by the keypoint
count. 25 keypoints are ambiguous:
BODY_25 has the neck at index 1, midway between the shoulders (indices 2 and 5); BODY_25B has the
left eye there. The reader measures ``|k1 - (k2 + k5) / 2| / |k2 - k5|`` over all detections (near
0 for BODY_25, about 0.5 or more for BODY_25B) and records the guess in ``metadata["model"]``.

Main subject (``metadata["subject"]``), per camera:

1. detections are linked from frame to frame into tracklets: the cost of a (tracklet, person) pair
   is the median distance of their common keypoints divided by the tracklet's size (the diagonal of
   its bounding box); pairs are assigned by the Hungarian method and accepted below
   ``link_cost`` (default 0.5 body sizes); a tracklet not seen for 10 frames ends;
2. the main subject is the tracklet with the largest sum over frames of bounding-box area, i.e.
   large on average and present most of the time (a bystander further away is smaller, a spurious
   detection is short);
3. frames where that tracklet has no detection are unobserved.
"""

from __future__ import annotations

import json
import re
from pathlib import Path

import numpy as np
from scipy.optimize import linear_sum_assignment

from ..detections import Detections, detections_from_lists
from ..errors import InputError
from ..markersets import KEYPOINT_SETS
from ._atomic import atomic_text, output_group
from ._common import check_input
from ._tracks_common import DEFAULT_RATE, assemble_tracks, image_sizes_array

__all__ = ["read_openpose", "read_openpose_people", "write_openpose", "KEYPOINT_ORDERS", "main_subject"]

KEYPOINT_ORDERS = KEYPOINT_SETS
_BY_COUNT = {17: "COCO_17", 18: "COCO_18", 26: "HALPE_26", 33: "BLAZEPOSE_33",
             133: "COCO_WHOLEBODY_133"}
_BODY_PART = {"COCO_WHOLEBODY_133": 23}  # sets whose leading keypoints are the body: kept alone
_FRAME_NUMBER = re.compile(r"(\d+)(?!.*\d)")


def _frame_files(folder: Path) -> list[Path]:
    files = [p for p in folder.iterdir() if p.suffix.lower() == ".json"]
    if not files:
        raise InputError("folder holds no .json files (expected one OpenPose file per frame)", folder)
    numbered = []
    for p in files:
        m = _FRAME_NUMBER.search(p.stem)
        if m is None:
            raise InputError(f"no frame number in file name {p.name!r}", folder)
        numbered.append((int(m.group(1)), p.name, p))
    numbered.sort()
    return [p for _, _, p in numbered]


def _load_people(path: Path) -> list[np.ndarray]:
    """Keypoints of each person in one file, each (K, 3) = x, y, confidence."""
    try:
        doc = json.loads(check_input(path).read_text(encoding="utf-8"))
        people = doc["people"]
    except (json.JSONDecodeError, UnicodeDecodeError) as e:
        raise InputError(f"not valid JSON ({e.__class__.__name__}: {e}); truncated file?", path) from None
    except (KeyError, TypeError):
        raise InputError("OpenPose JSON must hold a 'people' list", path) from None
    out = []
    for person in people:
        try:
            kp = np.asarray(person.get("pose_keypoints_2d", []), dtype=np.float64)
        except (TypeError, ValueError, AttributeError):
            raise InputError("pose_keypoints_2d must be a flat list of numbers [x, y, c, ...]; "
                             "found a value that is not a number", path) from None
        if kp.size == 0:
            continue
        if kp.ndim != 1 or kp.size % 3 or not np.all(np.isfinite(kp)):
            raise InputError("pose_keypoints_2d must be finite [x, y, c] triplets", path)
        out.append(kp.reshape(-1, 3))
    return out


def _box(kp: np.ndarray):
    ok = kp[:, 2] > 0
    if ok.sum() < 2:
        return None
    lo, hi = kp[ok, :2].min(axis=0), kp[ok, :2].max(axis=0)
    return float(np.prod(hi - lo)), float(np.linalg.norm(hi - lo))


def main_subject(frames: list[list[np.ndarray]], link_cost: float = 0.5):
    """Index of the main subject's detection in each frame (-1 where absent); see module docstring.

    Parameters
    ----------
    frames : list (n_frames) of lists of arrays (K, 3)
        People detected in each frame.

    Returns
    -------
    choice : list of int, length n_frames
    n_tracklets : int
    """
    tracklets = []  # dicts: last keypoints, last size, last frame, members {frame: index}, area
    for f, people in enumerate(frames):
        boxes = [_box(kp) for kp in people]
        live = [t for t in tracklets if f - t["last"] <= 10]
        det = [i for i, b in enumerate(boxes) if b is not None]
        cost = np.full((len(live), len(det)), np.inf)
        for a, t in enumerate(live):
            for b, i in enumerate(det):
                common = (t["kp"][:, 2] > 0) & (people[i][:, 2] > 0)
                if common.any():
                    d = np.linalg.norm(t["kp"][common, :2] - people[i][common, :2], axis=1)
                    cost[a, b] = np.median(d) / max(t["size"], 1.0)
        used = set()
        if live and det:
            rows, cols = linear_sum_assignment(np.where(np.isfinite(cost), cost, 1e9))
            for a, b in zip(rows, cols):
                if cost[a, b] < link_cost:
                    i = det[b]
                    t = live[a]
                    t.update(kp=people[i], size=boxes[i][1], last=f)
                    t["members"][f] = i
                    t["area"] += boxes[i][0]
                    used.add(i)
        for i in det:
            if i not in used:
                tracklets.append({"kp": people[i], "size": boxes[i][1], "last": f,
                                  "members": {f: i}, "area": boxes[i][0]})
    if not tracklets:
        return [-1] * len(frames), 0
    best = max(tracklets, key=lambda t: t["area"])
    return [best["members"].get(f, -1) for f in range(len(frames))], len(tracklets)


def _guess_25(all_kp: list[np.ndarray]) -> str:
    ratios = []
    for kp in all_kp:
        if np.all(kp[[1, 2, 5], 2] > 0):
            span = np.linalg.norm(kp[2, :2] - kp[5, :2])
            if span > 0:
                ratios.append(np.linalg.norm(kp[1, :2] - (kp[2, :2] + kp[5, :2]) / 2) / span)
    return "BODY_25B" if not ratios or np.median(ratios) > 0.25 else "BODY_25"


def read_openpose(folders, *, model: str | None = None, rate: float | None = None,
                  image_sizes=None, link_cost: float = 0.5):
    """Read OpenPose JSON folders, one per camera, keeping the main subject in each.

    Parameters
    ----------
    folders : list of path-like
        One folder per camera (camera name = folder name), in camera order.
    model : str, optional
        A name of :data:`factorcap.markersets.KEYPOINT_SETS` (``"BODY_25B"``, ``"HALPE_26"``...).
        Keypoint order; default from the keypoint count (see the module docstring).
    rate : float, optional
        Frame rate in Hz (OpenPose files have none; default 30, noted in the metadata).
    image_sizes : (w, h) or list of (w, h), optional
        Image size in px (OpenPose files have none).
    link_cost : float
        Largest frame-to-frame move, in body sizes, that continues a tracklet.

    Returns
    -------
    Tracks
        ``xy`` (n_cameras, n_frames, K, 2) px, ``confidence`` (n_cameras, n_frames, K).
    """
    if model is not None and model not in KEYPOINT_ORDERS:
        raise InputError(f"unknown OpenPose model {model!r}; use one of {', '.join(KEYPOINT_ORDERS)}")
    cams, counts, chosen = [], {}, []
    for folder in map(Path, folders):
        check_input(folder, directory=True)
        files = _frame_files(folder)
        frames = [_load_people(p) for p in files]
        sizes = {len(kp) for people in frames for kp in people}
        if len(sizes) > 1:
            raise InputError(f"people have different keypoint counts {sorted(sizes)}", folder)
        counts[folder] = sizes.pop() if sizes else 0
        choice, n_tracklets = main_subject(frames, link_cost)
        cams.append((folder, frames, choice))
        chosen.append(f"{folder.name}: {n_tracklets} tracklet(s), subject in "
                      f"{sum(c >= 0 for c in choice)}/{len(frames)} frames")
    k = {n for n in counts.values() if n}
    if len(k) > 1:
        a, b = [f for f, n in counts.items() if n][:2]
        raise InputError(f"keypoint count differs from {a} ({counts[a]} vs {counts[b]}); use the "
                         "same OpenPose model for every camera", b)
    k = k.pop() if k else 0
    all_kp = [people[i] for _, people_list, choice in cams
              for people, i in zip(people_list, choice) if i >= 0]
    guessed = model is None
    if model is None:
        model = _guess_25(all_kp) if k == 25 else _BY_COUNT.get(k)
        if model is None:
            raise InputError(f"{k} keypoints per person match no known model; pass model= (one of "
                             f"{', '.join(KEYPOINT_ORDERS)})", cams[0][0])
    labels = KEYPOINT_ORDERS[model]
    if k and k != len(labels):
        raise InputError(f"model {model} has {len(labels)} keypoints, the files have {k}", cams[0][0])
    per_camera = []
    for folder, frames, choice in cams:
        xy = np.full((len(frames), len(labels), 2), np.nan)
        conf = np.full((len(frames), len(labels)), np.nan)
        for f, (people, i) in enumerate(zip(frames, choice)):
            if i >= 0:
                kp = people[i]
                ok = kp[:, 2] > 0
                xy[f, ok] = kp[ok, :2]
                conf[f, ok] = kp[ok, 2]
        per_camera.append((folder, xy, conf))
    keep = _BODY_PART.get(model, len(labels))
    if keep < len(labels):
        per_camera = [(f, xy[:, :keep], c[:, :keep]) for f, xy, c in per_camera]
        labels = labels[:keep]
    meta = {"format": "openpose", "model": model + (" (guessed)" if guessed else ""),
            "subject": "per camera: the frame-to-frame tracklet with the largest summed "
                       "bounding-box area; " + "; ".join(chosen)}
    return assemble_tracks(per_camera, labels, rate=rate, image_sizes=image_sizes, metadata=meta)


def write_openpose(tracks, folder) -> list[Path]:
    """Write ``tracks`` as OpenPose-style JSON: one folder ``<camera>_json`` per camera in ``folder``.

    Frame ``f`` of camera ``cam`` goes to ``folder/cam_json/cam.<f:06d>.json`` holding one person
    (``pose_keypoints_2d`` = x, y, confidence per keypoint in the tracks' point order; 0, 0, 0 where
    unobserved), or no person when nothing was observed in that frame. :func:`read_openpose` reads
    the folders back (the keypoint set from the count, or ``model=``). Every file is written
    atomically and all of them appear together.

    Parameters
    ----------
    tracks : Tracks
        Confidence 1 is written where ``tracks.confidence`` is None.
    folder : path-like
        Created if absent (its parent must exist).

    Returns
    -------
    list of Path
        The camera folders, in camera order.
    """
    folder = Path(folder)
    if folder.exists() and not folder.is_dir():
        raise InputError("exists and is not a folder; give a folder for the OpenPose JSON output",
                         folder)
    if not folder.parent.is_dir():
        raise InputError("output folder does not exist; create it first", folder.parent)
    conf = tracks.confidence if tracks.confidence is not None else np.where(tracks.observed, 1.0, 0.0)
    folder.mkdir(exist_ok=True)
    out = []
    with output_group():
        for c, cam in enumerate(tracks.camera_names):
            sub = folder / f"{cam}_json"
            sub.mkdir(exist_ok=True)
            out.append(sub)
            for f in range(tracks.n_frames):
                seen = tracks.observed[c, f]
                people = []
                if seen.any():
                    kp = np.zeros((tracks.n_points, 3))
                    kp[seen, :2] = tracks.xy[c, f, seen]
                    # confidence 0 would read back as unobserved
                    kp[seen, 2] = np.clip(np.nan_to_num(conf[c, f, seen], nan=1.0), 1e-3, 1.0)
                    people.append({"person_id": [-1],
                                   "pose_keypoints_2d": [round(float(v), 4) for v in kp.ravel()]})
                with atomic_text(sub / f"{cam}.{f:06d}.json") as fh:
                    json.dump({"version": 1.3, "people": people}, fh)
    return out


def _person_ids(path: Path) -> list:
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
        ``xy`` (n_cameras, n_frames, max_people, K, 2) px; ``ids`` from ``person_id`` where set. The
        order of the people in a frame means nothing (OpenPose gives no identity unless
        ``person_id`` is set); :mod:`factorcap.capture.people` associates them.
    """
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
                                 rate=rate or DEFAULT_RATE, image_sizes=image_sizes_array(image_sizes, len(folders)),
                                 ids=ids if has_ids else None, metadata=meta)
