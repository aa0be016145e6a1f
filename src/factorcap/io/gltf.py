"""glTF 2.0 binary (``.glb``) output: the body's solids on an animated joint hierarchy.

- a person (any label set a skeleton fits, or a BVH read in) becomes one glTF node per joint,
  parents as in the skeleton, each with its rest offset as translation and its local rotation
  animated per frame (the root's translation too); the body is drawn with the viewer's and the
  renders' solids (:func:`factorcap.body.solids.body_solids`), each a mesh on the joint whose
  bone it lies along (:func:`factorcap.skeleton.attach.attach_solids`), so it moves rigidly with
  its joint (no skinning needed; any glTF viewer and Blender show it), coloured by side as the
  viewer colours them; a solid no joint holds (never fully seen, or turned by the viewer with a
  skin marker more than a quarter of its size away from any joint's frame) is left out, and the
  bones that no mapped solid covers keep one box each (:func:`factorcap.skeleton.segment_boxes`),
  as do all bones when the labels give no solids; each primitive's ``extras`` names its segment;
- a motion whose labels match no skeleton is written as points: a node per point with an
  animated translation and a small cube;
- axes and units as glTF requires: right-handed, +Y up, metres; times in seconds;
- missing samples: bridged over time (:func:`factorcap.skeleton.fill_gaps`); a point missing in
  every frame is left out;
- cameras, when given: glTF perspective (pinhole) or orthographic (affine) camera nodes in the
  same frame (:mod:`factorcap.io.gltf_cameras`).

Written with ``pygltflib`` (the optional extra ``factorcap[gltf]``).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ..errors import FactorcapError, InputError
from ..motion import Motion, unit_scale
from ._atomic import atomic_path

__all__ = ["write_glb", "glb_skeleton", "body_pieces"]

_INSTALL = "pip install 'factorcap[gltf]'"


def _pygltflib():
    try:
        import pygltflib
    except ImportError:
        raise FactorcapError(f"writing .glb needs pygltflib: {_INSTALL}") from None
    return pygltflib


def glb_skeleton(motion: Motion, path=None):
    """The skeleton :func:`write_glb` animates (metres, +Y up), or None for plain points."""
    from .bvh_write import skeleton_for_bvh

    try:
        return skeleton_for_bvh(motion, "m", path)
    except InputError:
        return None


class _Buffer:
    """Binary chunk, buffer views and accessors, appended to a pygltflib document."""

    def __init__(self, gltf, lib):
        self.gltf, self.lib, self.blob = gltf, lib, bytearray()

    def add(self, array, kind: str, target=None, minmax: bool = False) -> int:
        lib = self.lib
        a = np.ascontiguousarray(array)
        comp = lib.UNSIGNED_SHORT if a.dtype == np.uint16 else lib.FLOAT
        a = a.astype(np.uint16 if comp == lib.UNSIGNED_SHORT else np.float32)
        while len(self.blob) % 4:
            self.blob.append(0)
        view = lib.BufferView(buffer=0, byteOffset=len(self.blob), byteLength=a.nbytes,
                              target=target)
        self.blob.extend(a.tobytes())
        self.gltf.bufferViews.append(view)
        flat = a.reshape(len(a), -1)
        acc = lib.Accessor(bufferView=len(self.gltf.bufferViews) - 1, componentType=comp,
                           count=len(a), type=kind)
        if minmax:
            acc.min = [float(v) for v in flat.min(axis=0)]
            acc.max = [float(v) for v in flat.max(axis=0)]
        self.gltf.accessors.append(acc)
        return len(self.gltf.accessors) - 1


def _primitive(buf, lib, verts, tris, material: int):
    p = buf.add(verts, lib.VEC3, lib.ARRAY_BUFFER, minmax=True)
    i = buf.add(tris.reshape(-1), lib.SCALAR, lib.ELEMENT_ARRAY_BUFFER)
    return lib.Primitive(attributes=lib.Attributes(POSITION=p), indices=i, material=material)


def _mesh(buf, gltf, lib, verts, tris, material: int) -> int:
    gltf.meshes.append(lib.Mesh(primitives=[_primitive(buf, lib, verts, tris, material)]))
    return len(gltf.meshes) - 1


# materials: 0 the point cubes; 1, 2, 3 the body's centre, left and right side (solids and
# boxes), coloured as the viewer colours its first motion (hue 212 deg, the right side +150 deg,
# the centre desaturated; factorcap.view.render)
_SIDE_MATERIAL = {"": 1, "L": 2, "R": 3}


def _materials(lib) -> list:
    import colorsys

    def material(name, rgb):
        return lib.Material(name=name, doubleSided=True, pbrMetallicRoughness=lib.PbrMetallicRoughness(
            baseColorFactor=[*map(float, rgb), 1.0], metallicFactor=0.0, roughnessFactor=0.8))

    out = [material("body", (0.8, 0.55, 0.35))]
    for name, hue, sat in (("centre", 212, 0.14), ("left", 212, 0.62), ("right", 2, 0.62)):
        out.append(material(name, colorsys.hls_to_rgb(hue / 360.0, 0.52, sat)))
    return out


def body_pieces(motion: Motion, sk) -> list[tuple[int, np.ndarray, np.ndarray, int, dict]]:
    """The meshes :func:`write_glb` hangs on the joints of ``sk``, one glTF primitive each.

    The viewer's solids (:func:`factorcap.body.solids.body_solids`) of ``motion`` (+Y up), each
    on the joint whose bone it lies along (:func:`factorcap.skeleton.attach.attach_solids`),
    materials 1-3 by side; the bone boxes of :func:`factorcap.skeleton.segment_boxes` (coloured by
    the side of their joint's name) for the bones no mapped solid covers, and for every bone when
    the labels give no solids (an unknown set) or no solid maps.

    Returns
    -------
    list of (joint, vertices, triangles, material, extras)
        Vertices (k, 3) in the joint's frame, metres; triangles (n, 3); ``extras`` of a solid:
        ``{"segment": name, "side": "L", "R" or "centre", "vertices": [indices into
        body_solids' vertices]}``, so that a reader can match each glTF vertex to the viewer's;
        of a box ``{"segment": "box"}``.
    """
    from ..markersets import parse_label
    from ..skeleton import segment_boxes
    from ..skeleton.attach import attach_solids, uncovered_boxes
    from ..body.solids import body_solids  # the one body model of views, renders and glTF

    solids = body_solids(motion)
    k = unit_scale(motion.units, "m") if motion.units != "unknown" else 1.0
    segs = [(seg.name, seg.side, [solids.faces[i] for i in np.flatnonzero(solids.face_segment == n)])
            for n, seg in enumerate(solids.segments)]
    attached = attach_solids(solids.vertices * k, segs, sk) if solids.faces else []
    return ([(s.joint, s.vertices, s.triangles, _SIDE_MATERIAL.get(s.side, 1),
              {"segment": s.name, "side": s.side or "centre",
               "vertices": list(s.indices)}) for s in attached]
            + [(j, v, t, _SIDE_MATERIAL.get(parse_label(sk.names[j]).side, 1), {"segment": "box"})
               for j, v, t in uncovered_boxes(segment_boxes(sk), attached, sk)])


def _quat(R) -> np.ndarray:
    from scipy.spatial.transform import Rotation

    q = Rotation.from_matrix(R).as_quat()  # x, y, z, w as glTF
    flip = np.einsum("ij,ij->i", q[1:], q[:-1]) < 0  # sign-continuous for linear interpolation
    q[1:] *= np.where(np.cumsum(flip) % 2 == 1, -1.0, 1.0)[:, None]
    return q


def _skeleton_nodes(gltf, lib, buf, sk, times, pieces) -> list[int]:
    J = sk.n_joints
    base = len(gltf.nodes)
    for j in range(J):
        gltf.nodes.append(lib.Node(name=sk.names[j], translation=[float(v) for v in sk.offsets[j]],
                                   rotation=[float(v) for v in _quat(sk.rotations[:1, j])[0]]))
    for j, p in enumerate(sk.parents):
        if p >= 0:
            gltf.nodes[base + p].children.append(base + j)
    on_joint: dict[int, list] = {}
    for j, verts, tris, material, extras in pieces:
        prim = _primitive(buf, lib, verts, np.asarray(tris).astype(np.uint16), material)
        prim.extras = extras
        on_joint.setdefault(j, []).append(prim)
    for j, prims in on_joint.items():
        gltf.meshes.append(lib.Mesh(name=sk.names[j], primitives=prims))
        gltf.nodes[base + j].mesh = len(gltf.meshes) - 1
    anim = lib.Animation(name="motion")
    t = buf.add(times, lib.SCALAR, minmax=True)
    for j in range(J):
        if sk.end_sites[j]:
            continue
        _channel(anim, lib, buf, t, base + j, "rotation", _quat(sk.rotations[:, j]), lib.VEC4)
        if sk.translated[j] or sk.parents[j] < 0:
            _channel(anim, lib, buf, t, base + j, "translation", sk.translations[:, j], lib.VEC3)
    gltf.animations.append(anim)
    return [base + j for j, p in enumerate(sk.parents) if p < 0]


def _channel(anim, lib, buf, t, node, path, values, kind):
    out = buf.add(values, kind)
    anim.samplers.append(lib.AnimationSampler(input=t, output=out, interpolation="LINEAR"))
    anim.channels.append(lib.AnimationChannel(sampler=len(anim.samplers) - 1,
                                              target=lib.AnimationChannelTarget(node=node, path=path)))


def _point_nodes(gltf, lib, buf, motion, times) -> list[int]:
    from ..skeleton import fill_gaps

    pts, _ = fill_gaps(motion.points)
    k = unit_scale(motion.units, "m") if motion.units != "unknown" else 1.0
    pts = pts * k
    seen = [i for i in range(motion.n_points) if np.isfinite(pts[:, i]).all()]
    if not seen:
        raise InputError("every point is missing in every frame; nothing to draw")
    size = np.nanmax(np.ptp(pts[:, seen].reshape(-1, 3), axis=0)) * 0.01 or 0.01
    h = 0.5 * size
    verts = np.array([[x, y, z] for x in (-h, h) for y in (-h, h) for z in (-h, h)], np.float32)
    tris = np.array([[0, 1, 3], [0, 3, 2], [4, 6, 7], [4, 7, 5], [0, 4, 5], [0, 5, 1],
                     [2, 3, 7], [2, 7, 6], [0, 2, 6], [0, 6, 4], [1, 5, 7], [1, 7, 3]], np.uint16)
    cube = _mesh(buf, gltf, lib, verts, tris, 0)
    anim = lib.Animation(name="motion")
    t = buf.add(times, lib.SCALAR, minmax=True)
    roots = []
    for i in seen:
        gltf.nodes.append(lib.Node(name=motion.labels[i], mesh=cube,
                                   translation=[float(v) for v in pts[0, i]]))
        roots.append(len(gltf.nodes) - 1)
        _channel(anim, lib, buf, t, roots[-1], "translation", pts[:, i], lib.VEC3)
    gltf.animations.append(anim)
    return roots


def write_glb(motion: Motion, path, *, cameras=None, cameras_units: str | None = None,
              cameras_up: str | None = None) -> Path:
    """Write ``motion`` as a glTF 2.0 binary file (atomic), animated at the motion's rate.

    Parameters
    ----------
    motion : Motion
        A person (fitted skeleton, or a BVH's own), or any points.
    path : path-like
    cameras : list of AffineCamera or PinholeCamera, optional
        Recovered or calibrated cameras, written as glTF camera nodes in the animation's frame
        (:mod:`factorcap.io.gltf_cameras`).
    cameras_units, cameras_up : str, optional
        Units and up axis of the cameras' world frame; default: the motion's.

    Returns
    -------
    Path
    """
    from .gltf_cameras import add_camera_nodes, gltf_camera_poses

    lib = _pygltflib()
    path = Path(path)
    if motion.n_frames < 1:
        raise InputError("the motion has no frames; nothing to write", path)
    m = motion.to_up_axis("+Y") if motion.up_axis != "+Y" else motion
    gltf = lib.GLTF2(asset=lib.Asset(version="2.0", generator="factorcap"))
    gltf.materials.extend(_materials(lib))
    buf = _Buffer(gltf, lib)
    times = np.arange(m.n_frames, dtype=np.float64) / m.rate
    sk = glb_skeleton(m, path)
    roots = (_skeleton_nodes(gltf, lib, buf, sk, times, body_pieces(m, sk)) if sk is not None
             else _point_nodes(gltf, lib, buf, m, times))
    if cameras:
        k = unit_scale(m.units, "m") if m.units != "unknown" else 1.0
        poses = gltf_camera_poses(cameras, cameras_units or motion.units,
                                  cameras_up or motion.up_axis, m.points * k)
        roots = roots + add_camera_nodes(gltf, lib, poses)
    gltf.scenes.append(lib.Scene(name="factorcap", nodes=roots))
    gltf.scene = 0
    gltf.buffers.append(lib.Buffer(byteLength=len(buf.blob)))
    gltf.set_binary_blob(bytes(buf.blob))
    with atomic_path(path) as tmp:
        gltf.save_binary(str(tmp))
    return path
