"""Camera files in TOML: calibrated pinhole cameras and the affine cameras a factorization recovers.

Pinhole cameras (the anipose / FreeMoCap / Pose2Sim layout), one table per camera::

    [cam_01]
    name = "cam_01"
    size = [1088.0, 1920.0]                  # width, height in px
    matrix = [[fx, 0, cx], [0, fy, cy], [0, 0, 1]]
    distortions = [k1, k2, p1, p2]          # or [k1, k2, p1, p2, k3]; [k1, k2, k3, k4] if fisheye
    rotation = [rx, ry, rz]                  # Rodrigues vector (rad), world -> camera
    translation = [tx, ty, tz]               # world -> camera, world units
    fisheye = false

    [metadata]                               # optional, free-form

Pose2Sim's ``[int_cam01_img]``-style table names are read too. Lenses follow OpenCV
(:mod:`factorcap.distortion`): the radial-tangential model with k1, k2, p1, p2 and an optional
k3, or, with ``fisheye = true`` (anipose / aniposelib), the fisheye model with k1..k4; the
higher terms of OpenCV's rational model are refused when non-zero. The translations
are in the calibration's units: ``[metadata] units = "mm"`` says so, else :func:`calibration_units`
infers them from the camera positions. :func:`match_cameras` pairs a calibration with tracks by
camera name.

``x_cam = R(rotation) @ X_world + translation``, as :class:`~factorcap.cameras.PinholeCamera`
expects (``R``, ``t``). Tables other than ``cam_*`` and ``metadata`` are ignored.

Affine cameras (what the factorization recovers, Eq. 6 of the paper: ``x = A X + b``)::

    [metadata]                               # e.g. the recovery report's summary
    model = "weak-perspective"

    [cam_0]
    name = "cam0"
    model = "affine"
    size = [1920.0, 1080.0]                  # only when known
    A = [[a11, a12, a13], [a21, a22, a23]]   # px per world unit; rows = image x (right), y (down)
    b = [b1, b2]                             # px, image position of the world origin
    # derived, for people (ignored when read back):
    scale_px_per_unit = 812.4                # mean norm of the rows of A
    viewing_axis = [kx, ky, kz]              # unit i x j, from the camera into the scene
    image_down = [dx, dy, dz]                # unit world direction of the image y axis

Unsynchronised cameras (``recover --sync``) also carry, per camera table::

    offset_frames = 12.37     # reference-clock instant of this camera's frame 0, reference frames
    offset_s = 0.2062         # the same in seconds
    offset_uncertainty_frames = 0.03
    rate_ratio = 1.001        # this camera's frame rate over the reference camera's (1 if absent)

read back by :func:`read_camera_offsets` (``recover --calibration`` applies them).

Every writer is atomic (:mod:`._atomic`).
"""

from __future__ import annotations

import math
import re
import tomllib
from pathlib import Path

import numpy as np
import tomli_w
from scipy.spatial.transform import Rotation

from ..cameras import AffineCamera, PinholeCamera
from ..errors import InputError
from ._atomic import atomic_path
from ._common import check_input

__all__ = ["read_calibration", "write_calibration", "match_cameras", "calibration_units",
           "read_affine_cameras", "write_affine_cameras", "read_toml_metadata", "read_camera_offsets",
           "OFFSET_KEYS"]

OFFSET_KEYS = ("offset_frames", "offset_s", "offset_uncertainty_frames", "rate_ratio")


def _load(path) -> dict:
    path = check_input(path)
    try:
        return tomllib.loads(path.read_text(encoding="utf-8"))
    except (tomllib.TOMLDecodeError, UnicodeDecodeError) as e:
        raise InputError(f"not valid TOML ({e}); truncated file?", path) from None


def _tables(doc: dict, path) -> list[tuple[str, dict]]:
    """Camera tables in file order: ``[cam_N]``, or any table with a ``matrix`` or ``A`` (Pose2Sim
    names them ``[int_cam01_img]``)."""
    cams = [(k, v) for k, v in doc.items() if isinstance(v, dict) and k != "metadata"
            and (k.startswith("cam") or "matrix" in v or "A" in v)]
    if not cams:
        raise InputError("no [cam_N] tables in the camera file (nor any table with a camera "
                         "matrix)", path)
    return cams


def _array(table: dict, key: str, shape: tuple, where: str, path) -> np.ndarray:
    if key not in table:
        raise InputError(f"[{where}] lacks {key!r}", path)
    try:
        a = np.asarray(table[key], dtype=np.float64)
    except (TypeError, ValueError):
        raise InputError(f"[{where}] {key} is not numeric", path) from None
    if a.shape != shape:
        raise InputError(f"[{where}] {key} must have shape {shape}, got {a.shape}", path)
    if not np.all(np.isfinite(a)):
        raise InputError(f"[{where}] {key} holds non-finite values", path)
    return a


def _vector(table: dict, key: str, where: str, path) -> np.ndarray:
    """A 3-vector; Pose2Sim also writes it as a column, ``[[x], [y], [z]]``."""
    value = table.get(key)
    if isinstance(value, list) and len(value) in (1, 3) and all(isinstance(v, list) for v in value):
        flat = [x for v in value for x in v]
        if len(flat) == 3:  # [[x], [y], [z]] or [[x, y, z]]
            table = dict(table, **{key: flat})
    return _array(table, key, (3,), where, path)


def _size(table: dict, where: str, path):
    if "size" not in table:
        return None
    return tuple(float(v) for v in _array(table, "size", (2,), where, path))


def _plain(value):
    """A TOML-serialisable copy: numpy scalars and arrays to Python, None entries dropped."""
    if isinstance(value, dict):
        return {str(k): _plain(v) for k, v in value.items() if v is not None}
    if isinstance(value, (list, tuple, np.ndarray)):
        return [_plain(v) for v in value]
    if isinstance(value, np.generic):
        return value.item()
    return value


def _write(doc: dict, path) -> Path:
    path = Path(path)
    with atomic_path(path) as tmp:
        with open(tmp, "wb") as fh:
            tomli_w.dump(_plain(doc), fh)
    return path


def read_toml_metadata(path) -> dict:
    """The ``[metadata]`` table of a camera file (empty when absent)."""
    return dict(_load(path).get("metadata", {}))


def read_calibration(path) -> list[PinholeCamera]:
    """Read calibrated pinhole cameras (``[cam_N]`` tables, in file order).

    Returns
    -------
    list of PinholeCamera
        ``K`` (3, 3) px, ``R`` (3, 3) world -> camera, ``t`` (3,), ``dist`` (5,) k1, k2, p1, p2,
        k3 or, with ``fisheye = true``, (4,) k1..k4 (:mod:`factorcap.distortion`), ``name``,
        ``size``, ``fisheye``.
    """
    doc = _load(path)
    cams = []
    for key, table in _tables(doc, path):
        if table.get("model") == "affine":
            raise InputError(f"[{key}] is an affine camera; read it with read_affine_cameras", path)
        K = _array(table, "matrix", (3, 3), key, path)
        r = _vector(table, "rotation", key, path)
        t = _vector(table, "translation", key, path)
        fisheye = table.get("fisheye", False)
        if fisheye not in (True, False, 0, 1):
            raise InputError(f"[{key}] fisheye = {fisheye!r}; expected true or false", path)
        dist = _distortions(table, key, bool(fisheye), path)
        cams.append(PinholeCamera(K, Rotation.from_rotvec(r).as_matrix(), t, dist,
                                  str(table.get("name", key)), _size(table, key, path),
                                  bool(fisheye)))
    return cams


def _with_extra(table: dict, extra) -> dict:
    """``table`` with the per-camera time keys of ``extra`` (a dict or None) added."""
    if extra:
        table.update({k: float(v) for k, v in extra.items() if k in OFFSET_KEYS and v is not None})
    return table


def read_camera_offsets(path):
    """Per-camera time offsets of a camera file, or None when it has none.

    Returns
    -------
    dict or None
        ``offset_frames`` and ``offset_s`` (NaN where a table lacks one), ``rate_ratio`` (1 where
        absent), arrays of shape (n_cameras,) in file order.
    """
    doc = _load(path)
    tables = _tables(doc, path)
    if not any(k in t for _, t in tables for k in ("offset_frames", "offset_s")):
        return None
    out = {k: np.full(len(tables), np.nan) for k in ("offset_frames", "offset_s")}
    out["rate_ratio"] = np.ones(len(tables))
    for i, (key, t) in enumerate(tables):
        for k in ("offset_frames", "offset_s", "rate_ratio"):
            if k in t:
                try:
                    v = float(t[k])
                except (TypeError, ValueError):
                    raise InputError(f"[{key}] {k} is not a number", path) from None
                if not math.isfinite(v) or (k == "rate_ratio" and v <= 0):
                    raise InputError(f"[{key}] {k} = {t[k]!r} is not a finite"
                                     + (" positive" if k == "rate_ratio" else "") + " number", path)
                out[k][i] = v
        if math.isnan(out["offset_frames"][i]) and math.isnan(out["offset_s"][i]):
            raise InputError(f"[{key}] has no offset_frames or offset_s while other cameras do", path)
    return out


def _distortions(table: dict, key: str, fisheye: bool, path) -> np.ndarray:
    """k1, k2, p1, p2, k3 (OpenCV order), or k1..k4 for a fisheye camera; higher terms of
    OpenCV's rational model (k4, k5, k6, ...) are refused when non-zero, not dropped."""
    if "distortions" not in table:
        return np.zeros(4 if fisheye else 5)
    try:
        d = np.asarray(table["distortions"], dtype=np.float64).ravel()
    except (TypeError, ValueError):
        raise InputError(f"[{key}] distortions is not a list of numbers", path) from None
    if not np.all(np.isfinite(d)):
        raise InputError(f"[{key}] distortions holds non-finite values", path)
    if fisheye:
        if d.size > 4:
            raise InputError(f"[{key}] is a fisheye camera with {d.size} distortion coefficients; "
                             "the fisheye model has 4 (k1, k2, k3, k4)", path)
        return np.concatenate([d, np.zeros(4 - d.size)])
    if d.size > 5 and np.any(d[5:] != 0):
        raise InputError(f"[{key}] has {d.size} distortion coefficients with non-zero terms after "
                         "k3 (OpenCV's rational or thin-prism model); only k1, k2, p1, p2, k3 are "
                         "modelled (recalibrate without CALIB_RATIONAL_MODEL)", path)
    out = np.zeros(5)
    out[: min(5, d.size)] = d[:5]
    return out


# Cameras of a capture rig stand between about 5 cm (a small-animal rig, anipose) and 30 m (a
# sports hall) from the rig's centre: read in metres that is 0.05 to 30 units, in millimetres 50
# to 30,000. The two ranges do not overlap; a spread above 40 units is taken as millimetres.
_MM_ABOVE = 40.0


def calibration_units(path) -> str:
    """Units of a calibration's translations: ``[metadata] units``, else inferred (and warned).

    A calibration made with a board measured in mm has translations in mm; the triangulated
    motion is in the same units. Without a ``units`` key the spread of the camera centres decides:
    above 40 units from their centroid (median) is taken as mm, else m (cameras stand 5 cm to
    30 m from a rig's centre).

    Returns
    -------
    str
        ``"m"``, ``"cm"`` or ``"mm"``.
    """
    from ._common import warn_input

    doc = _load(path)
    given = str(doc.get("metadata", {}).get("units", "")).strip().lower()
    if given:
        units = {"m": "m", "meters": "m", "metres": "m", "cm": "cm", "mm": "mm",
                 "millimeters": "mm", "millimetres": "mm"}.get(given)
        if units is None:
            raise InputError(f"[metadata] units = {given!r}; expected m, cm or mm", path)
        return units
    cams = read_calibration(path)
    centres = np.array([-c.R.T @ c.t for c in cams])
    spread = float(np.median(np.linalg.norm(centres - centres.mean(axis=0), axis=1)))
    units = "mm" if spread > _MM_ABOVE else "m"
    warn_input({}, f"no [metadata] units key; {units} inferred from the camera positions (median "
                   f"{spread:.3g} units from their centre); add units = \"{units}\" to say so", path)
    return units


def _normal(name: str) -> str:
    """A camera name reduced for matching: ``int_cam01_img``, ``cam_01`` and ``cam01_json`` agree."""
    s = re.sub(r"^(int|ext)_|_(img|images|json|video)$", "", name.strip().lower())
    s = re.sub(r"[^a-z0-9]", "", s)
    return re.sub(r"\d+", lambda m: str(int(m.group())), s)


def match_cameras(cameras: list[PinholeCamera], names: list[str], path) -> list[PinholeCamera]:
    """The calibration's cameras reordered to ``names`` (the tracks' camera order), by name.

    Exact names first, then names reduced by :func:`_normal` (case, separators, ``int_`` / ``_img``
    / ``_json`` and leading zeros ignored). When no name matches at all and one side has only
    generic names (``cam_1``, ``2``...), cameras are paired by position, with a warning.

    Raises
    ------
    InputError
        Some names match and others do not, two cameras share a name, a tracks camera is not in
        the calibration, or nothing matches and both sides have real names.
    """
    from ._common import warn_input

    for key in (str, _normal):
        table = {}
        for cam in cameras:
            table.setdefault(key(cam.name), []).append(cam)
        found = [table.get(key(n), []) for n in names]
        if all(len(f) == 1 for f in found):
            return [f[0] for f in found]
        if any(len(f) > 1 for f in found):
            raise InputError("two calibration cameras have the same name "
                             f"({', '.join(c.name for c in cameras)}); name them apart", path)
    listing = f"tracks: {', '.join(names)}; calibration: {', '.join(c.name for c in cameras)}"
    matched = [n for n, f in zip(names, found) if f]
    if matched:
        missing = [n for n, f in zip(names, found) if not f]
        raise InputError(f"camera(s) {', '.join(missing)} of the tracks are not in the calibration "
                         f"({listing}); rename them to the calibration's names", path)
    generic = [all(re.fullmatch(r"(cam|camera|c)?\d+", _normal(n)) for n in side)
               for side in (names, [c.name for c in cameras])]
    if len(names) != len(cameras) or not any(generic):
        raise InputError(f"no camera name of the tracks matches the calibration ({listing}); "
                         "rename the tracks' cameras (files or folders) to the calibration's names",
                         path)
    warn_input({}, f"camera names do not match ({listing}); paired by position, tracks order = "
                   "calibration file order; use the same names to pair them by name", path)
    return list(cameras)


def write_calibration(cameras: list[PinholeCamera], path, metadata: dict | None = None,
                      per_camera=None) -> Path:
    """Write pinhole cameras in the anipose/Pose2Sim TOML layout (atomic).

    Parameters
    ----------
    cameras : list of PinholeCamera
    path : path-like
    metadata : dict, optional
        Written as the ``[metadata]`` table.
    per_camera : list of dict, optional
        Time offsets per camera (keys of ``OFFSET_KEYS``).
    """
    doc = {}
    for i, cam in enumerate(cameras):
        table = {"name": cam.name}
        if cam.size is not None:
            table["size"] = [float(v) for v in cam.size]
        dist = cam.dist if cam.fisheye or cam.dist[4:].any() else cam.dist[:4]
        table.update(matrix=cam.K.tolist(), distortions=dist.tolist(),
                     rotation=Rotation.from_matrix(cam.R).as_rotvec().tolist(),
                     translation=cam.t.tolist(), fisheye=bool(cam.fisheye))
        doc[f"cam_{i + 1:02d}"] = _with_extra(table, per_camera[i] if per_camera else None)
    if metadata:
        doc["metadata"] = metadata
    return _write(doc, path)


def write_affine_cameras(cameras: list[AffineCamera], path, metadata: dict | None = None,
                         per_camera=None) -> Path:
    """Write affine cameras (``x = A X + b``, Eq. 6) with derived human-readable fields (atomic).

    Parameters
    ----------
    cameras : list of AffineCamera
        ``A`` (2, 3) px per world unit, ``b`` (2,) px.
    path : path-like
    metadata : dict, optional
        JSON-like values (None entries are dropped), written as ``[metadata]``.
    per_camera : list of dict, optional
        Time offsets per camera (keys of ``OFFSET_KEYS``).
    """
    doc = {"metadata": dict(metadata or {})}
    for i, cam in enumerate(cameras):
        table = {"name": cam.name, "model": "affine"}
        if cam.size is not None:
            table["size"] = [float(v) for v in cam.size]
        table.update(A=cam.A.tolist(), b=cam.b.tolist(), scale_px_per_unit=cam.scale)
        if np.linalg.norm(np.cross(cam.A[0], cam.A[1])) > 0:
            table.update(viewing_axis=cam.axis.tolist(), image_down=cam.image_down.tolist())
        doc[f"cam_{i}"] = _with_extra(table, per_camera[i] if per_camera else None)
    return _write(doc, path)


def read_affine_cameras(path) -> list[AffineCamera]:
    """Read affine cameras written by :func:`write_affine_cameras` (derived fields are ignored)."""
    doc = _load(path)
    cams = []
    for key, table in _tables(doc, path):
        if table.get("model") != "affine":
            raise InputError(f"[{key}] has model = {table.get('model')!r}, expected 'affine' "
                             "(a calibrated camera? read it with read_calibration)", path)
        A = _array(table, "A", (2, 3), key, path)
        b = _array(table, "b", (2,), key, path)
        cams.append(AffineCamera(A, b, str(table.get("name", key)), _size(table, key, path)))
    if any(math.isnan(v) for c in cams if c.size for v in c.size):
        raise InputError("camera size holds NaN", path)
    return cams
