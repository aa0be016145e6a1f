"""Format registry: readers and writers chosen by file extension (modules imported lazily).

Motions
    ``.c3d`` (read, write; :mod:`.c3d`), ``.trc`` (read, write; :mod:`.trc`), ``.bvh`` (read,
    write a skeleton; :mod:`.bvh`, :mod:`.bvh_write`), ``.csv`` (read, write; :mod:`.motion_csv`),
    ``.glb`` (write: glTF 2.0 binary, body and animation; :mod:`.gltf`).
Tracks
    a folder of OpenPose JSON files per camera (:mod:`.openpose`), a DeepLabCut CSV per camera
    (:mod:`.deeplabcut`), a SLEAP ``.slp`` / ``.analysis.h5`` per camera (:mod:`.sleap`, extra
    ``sleap``), or the native long CSV ``frame,camera,point,x,y[,confidence]``
    (:mod:`.tracks_csv`). CSV kinds are told apart by their first line.
Cameras
    TOML (:mod:`.calibration`), called directly.
"""

from __future__ import annotations

import importlib
from pathlib import Path

from ..errors import InputError
from ..motion import Motion
from ..tracks import Tracks

__all__ = ["read_motion", "write_motion", "read_tracks", "write_tracks", "MOTION_READERS",
           "MOTION_WRITERS", "read_detections", "tracks_kind"]

MOTION_READERS = {".c3d": ("c3d", "read_c3d"), ".trc": ("trc", "read_trc"),
                  ".bvh": ("bvh", "read_bvh"), ".csv": ("motion_csv", "read_motion_csv")}
MOTION_WRITERS = {".c3d": ("c3d", "write_c3d"), ".trc": ("trc", "write_trc"),
                  ".csv": ("motion_csv", "write_motion_csv"), ".bvh": ("bvh_write", "write_bvh"),
                  ".glb": ("gltf", "write_glb")}
_FIXED_AXES = {".bvh", ".glb"}  # these writers choose their own units and up axis (+Y)
TRACK_WRITERS = {".csv": ("tracks_csv", "write_tracks_csv")}


def _function(table: dict, path: Path, what: str):
    ext = path.suffix.lower()
    if ext not in table:
        supported = ", ".join(sorted(table))
        raise InputError(f"unknown {what} extension {ext or '(none)'!r}; supported: {supported}",
                         path)
    module, name = table[ext]
    return getattr(importlib.import_module(f"{__package__}.{module}"), name)


def read_motion(path, *, all_points: bool = False, **options) -> Motion:
    """Read a motion file, choosing the reader by extension.

    Parameters
    ----------
    path : path-like
        ``.c3d``, ``.trc``, ``.bvh`` or ``.csv``.
    all_points : bool
        C3D: keep the model outputs (angles, forces, moments... of Vicon and Motion Analysis
        files) among the points (:func:`~factorcap.io.c3d.read_c3d`); the other formats hold
        none, and ignore it.
    **options
        Passed to the format's reader (e.g. ``units="m"`` for BVH).

    Returns
    -------
    Motion
    """
    path = Path(path)
    if all_points and path.suffix.lower() == ".c3d":
        options["all_points"] = True
    return _function(MOTION_READERS, path, "motion")(path, **options)


def write_motion(motion: Motion, path, *, units: str | None = None,
                 up_axis: str | None = None, **options) -> Path:
    """Write ``motion`` atomically, choosing the writer by extension.

    Parameters
    ----------
    motion : Motion
    path : path-like
        ``.c3d``, ``.trc``, ``.csv``, ``.bvh`` or ``.glb``.
    units : {"m", "cm", "mm"}, optional
        Convert to these units first (:meth:`Motion.to_units`); default: as they are. BVH is
        written in these units (default cm); glTF always in metres.
    up_axis : str, optional
        Rotate to this up axis first (:meth:`Motion.to_up_axis`, a proper rotation). BVH and
        glTF are always +Y up.
    **options
        Passed to the writer (``.glb``: ``cameras``, ``cameras_units``, ``cameras_up`` of
        :func:`factorcap.io.gltf.write_glb`); refused for a writer that takes none.

    Returns
    -------
    Path
        The file written. Units and up axis are recorded in the file.
    """
    path = Path(path)
    writer = _function(MOTION_WRITERS, path, "motion output")
    if options and path.suffix.lower() != ".glb":
        raise InputError(f"{', '.join(options)}: only for .glb output", path)
    if path.suffix.lower() in _FIXED_AXES:
        if up_axis not in (None, "+Y"):
            raise InputError(f"{path.suffix} files are +Y up; drop the up-axis option", path)
        if path.suffix.lower() == ".glb" and units not in (None, "m"):
            raise InputError("glTF files are in metres; drop the units option", path)
        return writer(motion, path, **({"units": units} if units and path.suffix.lower() == ".bvh"
                                        else {}), **options)
    if units is not None and units != motion.units:
        motion = motion.to_units(units)
    if up_axis is not None and up_axis != motion.up_axis:
        motion = motion.to_up_axis(up_axis)
    return writer(motion, path)


def _tracks_kind(path: Path) -> str:
    if path.is_dir():
        return "openpose"
    if not path.exists():
        raise InputError("no such file or folder", path)
    from .sleap import is_sleap

    if is_sleap(path):
        return "sleap"
    if path.suffix.lower() not in (".csv",):
        raise InputError(f"unknown tracks input {path.suffix or '(none)'!r}; supported: a folder "
                         "of OpenPose .json files, a DeepLabCut .csv, a native tracks .csv, SLEAP "
                         ".slp or .analysis.h5", path)
    from .tracks_csv import sniff_tracks_csv

    return sniff_tracks_csv(path)


def read_tracks(paths, **options) -> Tracks:
    """Read 2-D tracks from one or several inputs.

    Parameters
    ----------
    paths : path-like or list of path-like
        One native tracks CSV (all cameras in one file), or one input per camera: OpenPose JSON
        folders or DeepLabCut CSV files (cameras in the order given, named by the stem).
    **options
        Passed to the reader (``rate``, ``model``, ``individual``, ``image_sizes``...).

    Returns
    -------
    Tracks
    """
    if isinstance(paths, (str, Path)):
        paths = [paths]
    paths = [Path(p) for p in paths]
    if not paths:
        raise InputError("no tracks input given")
    kinds = {p: _tracks_kind(p) for p in paths}
    if len(set(kinds.values())) > 1:
        listing = ", ".join(f"{p.name} ({k})" for p, k in kinds.items())
        raise InputError(f"tracks inputs mix formats: {listing}; give one kind")
    kind = kinds[paths[0]]
    if kind == "openpose":
        from .openpose import read_openpose

        return read_openpose(paths, **options)
    if kind == "sleap":
        from .sleap import read_sleap

        return read_sleap(paths, **options)
    if kind == "deeplabcut":
        from .deeplabcut import read_deeplabcut

        return read_deeplabcut(paths, **options)
    from .tracks_csv import read_tracks_csv

    return read_tracks_csv(paths, **options)


def write_tracks(tracks: Tracks, path) -> Path:
    """Write ``tracks`` as a native long CSV (atomic); see :mod:`.tracks_csv`."""
    path = Path(path)
    return _function(TRACK_WRITERS, path, "tracks output")(tracks, path)


def read_detections(paths, **options):
    """Every person of OpenPose JSON folders or DeepLabCut CSV files, one input per camera.

    Returns
    -------
    Detections
        See :func:`factorcap.io.openpose.read_openpose_people` and
        :func:`factorcap.io.deeplabcut.read_deeplabcut_people`.
    """
    paths = [Path(p) for p in ([paths] if isinstance(paths, (str, Path)) else paths)]
    if not paths:
        raise InputError("no tracks input given")
    kinds = {_tracks_kind(p) for p in paths}
    if kinds == {"openpose"}:
        from .openpose import read_openpose_people

        return read_openpose_people(paths, **options)
    if kinds == {"deeplabcut"}:
        from .deeplabcut import read_deeplabcut_people

        return read_deeplabcut_people(paths, **options)
    raise InputError("several people are read from OpenPose JSON folders or DeepLabCut CSV files "
                     f"(one per camera); got {', '.join(sorted(kinds))}", paths[0])


def tracks_kind(path) -> str:
    """The kind of a tracks input: ``"openpose"`` (a folder), ``"deeplabcut"`` or ``"native"`` (CSV)."""
    return _tracks_kind(Path(path))
