"""SLEAP tracks (``.slp`` project / predictions files and ``.analysis.h5`` exports), one file per camera.

Read with `sleap-io <https://io.sleap.ai>`_ (the optional extra ``sleap``:
``pip install 'factorcap[sleap]'``), the library SLEAP itself uses. Each file is one camera (camera
name = file name without ``.slp`` / ``.analysis.h5``), in the order given, aligned by frame index.

- ``Labels.numpy(return_confidence=True)`` gives ``(n_frames, n_tracks, n_nodes, 3)`` = x, y,
  score in px (x right, y down, origin at the top-left, as :class:`factorcap.Tracks`);
- one animal per camera: the track named ``track=`` or, by default, the track with the most visible
  nodes (``metadata["track"]`` records which); files without tracks hold one untracked instance
  per frame;
- NaN coordinates are unobserved; the node score becomes the confidence (1 where SLEAP has none);
- the image size comes from the file's video when SLEAP can open it, else ``image_sizes=``.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ..errors import FactorcapError, InputError
from ._common import check_input
from ._tracks_common import assemble_tracks

__all__ = ["read_sleap", "is_sleap"]

_SUFFIXES = (".analysis.h5", ".slp")


def is_sleap(path) -> bool:
    """Whether ``path`` is named like a SLEAP file (``.slp`` or ``.analysis.h5``)."""
    return str(path).lower().endswith(_SUFFIXES)


def _camera_name(path: Path) -> str:
    name = path.name
    for suffix in _SUFFIXES:
        if name.lower().endswith(suffix):
            return name[: -len(suffix)]
    return path.stem


def _load(path: Path):
    try:
        import sleap_io
    except ModuleNotFoundError:
        raise FactorcapError("reading SLEAP files needs the optional package sleap-io: "
                             "pip install 'factorcap[sleap]'") from None
    check_input(path)
    try:
        return sleap_io.load_file(str(path))
    except Exception as e:  # noqa: BLE001 - h5py / sleap-io raise many kinds on a bad file
        raise InputError(f"not a readable SLEAP file ({type(e).__name__}: {str(e)[:120]})", path) from None


def _image_size(labels):
    try:
        shape = labels.videos[0].shape  # (frames, height, width, channels) when the video opens
    except Exception:  # noqa: BLE001 - the video is usually not beside the file
        return None
    return None if shape is None else (float(shape[2]), float(shape[1]))


def _one_camera(path: Path, track: str | None):
    labels = _load(path)
    if not labels.skeletons:
        raise InputError("SLEAP file has no skeleton", path)
    nodes = list(labels.skeletons[0].node_names)
    arr = labels.numpy(return_confidence=True) if len(labels) else np.zeros((0, 0, len(nodes), 3))
    arr = np.asarray(arr, dtype=np.float64)
    if arr.ndim != 4 or arr.shape[0] == 0 or arr.shape[1] == 0:
        raise InputError("SLEAP file holds no predicted or labelled instances", path)
    names = [t.name for t in labels.tracks] or ["(untracked)"]
    if track is not None:
        if track not in names:
            raise InputError(f"no track {track!r}; the file has {', '.join(names)}", path)
        k = names.index(track)
    else:
        k = int(np.argmax(np.isfinite(arr[..., 0]).sum(axis=(0, 2))))
    xy, score = arr[:, k, :, :2], arr[:, k, :, 2]
    seen = np.isfinite(xy).all(axis=2)
    conf = np.where(seen, np.where(np.isfinite(score), score, 1.0), np.nan)
    xy = np.where(seen[..., None], xy, np.nan)
    return nodes, xy, conf, names[k] if k < len(names) else names[0], _image_size(labels)


def read_sleap(paths, *, track: str | None = None, rate: float | None = None, image_sizes=None):
    """Read SLEAP files, one per camera (in the order given).

    Parameters
    ----------
    paths : list of path-like
        ``.slp`` or ``.analysis.h5`` files.
    track : str, optional
        The track (animal) to keep in every file; default: the one with the most visible nodes.
    rate : float, optional
        Frame rate in Hz (SLEAP files have none; default 30, noted in the metadata).
    image_sizes : (w, h) or list of (w, h), optional
        Overrides the sizes read from the videos.

    Returns
    -------
    Tracks
        ``xy`` (n_cameras, n_frames, n_nodes, 2) px, ``confidence`` = node scores.
    """
    per_camera, nodes, first, chosen, sizes = [], None, None, {}, []
    for path in map(Path, paths):
        cam_nodes, xy, conf, who, size = _one_camera(path, track)
        if nodes is None:
            nodes, first = cam_nodes, path
        elif cam_nodes != nodes:
            raise InputError(f"skeletons differ between {first} ({', '.join(nodes)}) and {path} "
                             f"({', '.join(cam_nodes)}); use one SLEAP model for all cameras")
        chosen[_camera_name(path)] = who
        sizes.append(size)
        per_camera.append((path.with_name(_camera_name(path)), xy, conf))
    if image_sizes is None and any(s is not None for s in sizes):
        image_sizes = [s if s is not None else (np.nan, np.nan) for s in sizes]
    meta = {"format": "sleap", "track": chosen}
    tracks = assemble_tracks(per_camera, nodes, rate=rate, image_sizes=image_sizes, metadata=meta)
    tracks.metadata["source"] = [str(p) for p in paths]
    return tracks
