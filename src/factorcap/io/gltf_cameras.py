"""Recovered cameras as glTF 2.0 camera nodes, in the frame and units of the animation.

The animation of a ``.glb`` is +Y up and in metres (:mod:`factorcap.io.gltf`); a cameras file is
in the motion's own frame and units (``factorcap recover`` writes ``OUT.cameras.toml`` so; its
``[metadata]`` may say which). With ``X_gltf = k R_up X`` (``k`` the metre scale, ``R_up`` the
proper rotation of :func:`factorcap.motion.up_rotation`, the same as the motion's points get) every
camera is re-expressed by its ``in_world`` (the same pixels for the same points), then:

- a **pinhole** camera becomes a ``perspective`` camera at its centre ``-R^T t``; glTF cameras look
  down their local -Z with +Y up and +X right, so the node's rotation is ``R^T diag(1, -1, -1)``
  (OpenCV's x right, y down, z forward). ``yfov = 2 atan(h / 2 f_y)``, ``aspectRatio =
  (w / f_x) / (h / f_y)``, from the image size (or ``2 c_x, 2 c_y`` when the file has none);
  lens distortion and a principal point off the centre are not expressible in glTF and are dropped;
- an **affine** camera (``x = A X + b``, Eq. 6 of the paper) becomes an ``orthographic`` camera:
  image right ``i`` and down ``j`` are the rows of ``A`` (made orthonormal: the nearest rotation),
  ``xmag = w / 2 |A_1|`` and ``ymag = h / 2 |A_2|`` (half the view in metres). An affine camera has
  no centre (its rays are parallel), so the node is put on the ray through the image centre, 3
  extents of the motion before the motion's median point: the distance is a convention, the
  direction and the view are the camera's.
"""

from __future__ import annotations

import numpy as np

from ..motion import unit_scale, up_rotation

__all__ = ["gltf_camera_poses", "add_camera_nodes"]

_FLIP = np.diag([1.0, -1.0, -1.0])  # OpenCV camera axes -> glTF camera axes (and back)
_ZNEAR = 0.01  # m


def gltf_camera_poses(cameras, units: str, up_axis: str, points) -> list[dict]:
    """Each camera's glTF node pose and projection, in the +Y-up metre frame.

    Parameters
    ----------
    cameras : list of AffineCamera or PinholeCamera
        In a world frame of ``units`` and ``up_axis``.
    units, up_axis : str
        Of the cameras' world frame (``"unknown"`` units: taken as metres).
    points : ndarray, shape (n_frames, n_points, 3)
        The motion in the glTF frame (metres, +Y up): affine cameras are placed before it and,
        without an image size, given the extent of its projections.

    Returns
    -------
    list of dict
        ``name``, ``kind`` ("perspective" or "orthographic"), ``translation`` (3,), ``rotation``
        (3, 3) (columns: the camera's local x, y, z in the glTF frame; it looks down -z), and
        ``yfov``/``aspectRatio`` or ``xmag``/``ymag``, with ``znear`` (and ``zfar`` for
        orthographic).
    """
    from ..cameras import AffineCamera

    k = unit_scale(units, "m") if units in ("mm", "cm", "m") else 1.0
    R_up = up_rotation(up_axis, "+Y")
    pts = np.asarray(points, float).reshape(-1, 3)
    pts = pts[np.isfinite(pts).all(axis=1)]
    out = []
    for i, cam in enumerate(cameras):
        c = cam.in_world(scale=k, rotation=R_up)
        entry = _orthographic(c, pts) if isinstance(c, AffineCamera) else _perspective(c)
        entry["name"] = str(c.name or f"cam{i + 1}")
        out.append(entry)
    return out


def _perspective(c) -> dict:
    fx, fy = c.K[0, 0], c.K[1, 1]
    w, h = c.size if c.size else (2.0 * c.K[0, 2], 2.0 * c.K[1, 2])
    return {"kind": "perspective", "translation": c.center, "rotation": c.R.T @ _FLIP,
            "yfov": float(2.0 * np.arctan(h / (2.0 * fy))),
            "aspectRatio": float((w / fx) / (h / fy)), "znear": _ZNEAR}


def _orthographic(c, pts) -> dict:
    A, b = c.A, c.b
    rows = np.vstack([A[0], A[1], np.cross(A[0], A[1])])
    rows /= np.linalg.norm(rows, axis=1, keepdims=True)
    U, _, Vt = np.linalg.svd(rows)
    R_cv = U @ Vt  # world -> camera, nearest rotation to (i, j, i x j)
    if np.linalg.det(R_cv) < 0:
        U[:, 2] *= -1.0
        R_cv = U @ Vt
    centre = np.median(pts, axis=0) if len(pts) else np.zeros(3)
    extent = float(np.ptp(pts, axis=0).max()) if len(pts) else 1.0
    if c.size:
        w, h = c.size
    else:
        xy = pts @ A.T + b
        w, h = (np.ceil(1.1 * np.maximum(xy.max(axis=0), 1.0)) if len(xy) else (1000.0, 1000.0))
    # the point of the image centre's ray nearest the motion's centre, then back along the axis
    on_ray = centre + np.linalg.pinv(A) @ (np.array([w / 2.0, h / 2.0]) - b - A @ centre)
    distance = 3.0 * max(extent, 0.1)
    return {"kind": "orthographic", "translation": on_ray - distance * R_cv[2],
            "rotation": R_cv.T @ _FLIP,
            "xmag": float(w / (2.0 * np.linalg.norm(A[0]))),
            "ymag": float(h / (2.0 * np.linalg.norm(A[1]))),
            "znear": _ZNEAR, "zfar": float(2.0 * distance + 2.0 * extent)}


def add_camera_nodes(gltf, lib, poses) -> list[int]:
    """Append glTF cameras and one root node per camera (pygltflib document); their node indices."""
    from scipy.spatial.transform import Rotation

    nodes = []
    for p in poses:
        if p["kind"] == "perspective":
            proj = {"perspective": lib.Perspective(yfov=p["yfov"], aspectRatio=p["aspectRatio"],
                                                   znear=p["znear"])}
        else:
            proj = {"orthographic": lib.Orthographic(xmag=p["xmag"], ymag=p["ymag"],
                                                     znear=p["znear"], zfar=p["zfar"])}
        gltf.cameras.append(lib.Camera(type=p["kind"], name=p["name"], **proj))
        q = Rotation.from_matrix(p["rotation"]).as_quat()  # x, y, z, w as glTF
        gltf.nodes.append(lib.Node(name=p["name"], camera=len(gltf.cameras) - 1,
                                   translation=[float(v) for v in p["translation"]],
                                   rotation=[float(v) for v in q]))
        nodes.append(len(gltf.nodes) - 1)
    return nodes
