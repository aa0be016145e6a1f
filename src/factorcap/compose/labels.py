"""Label mapping between motions whose points carry different names (paper section 4: "If the number
of recovered feature points is mutually different between two recovered motions ...").

A label is mapped to a canonical name in three steps: a user mapping (file or dict) wins; else the
subject prefix is stripped (``Male:LFHD`` -> ``LFHD``, :func:`factorcap.markersets.strip_prefix`);
else an alias table of common sets renames it (Plug-in Gait ``LASI`` and the CMU/HDM05 ``LFWT`` are the
same landmark; OpenPose ``LShoulder`` is ``LSHO`` ...). Matching is case-insensitive.
:func:`union_labels` gives the label set of a composition and :func:`expand_to_labels` puts a
motion's points in its columns.
"""

from __future__ import annotations

import csv
import re
from pathlib import Path

import numpy as np

from ..errors import FactorcapError, InputError
from ..io import check_input, read_settings, read_text
from ..markersets import strip_prefix
from ..motion import Motion

__all__ = ["ALIASES", "BVH_TO_OPENCAP", "canonical_label", "read_label_mapping", "map_labels", "common_labels",
           "union_labels", "expand_to_labels"]

# alias -> canonical (canonical names follow the CMU/HDM05 41-marker set where it has the landmark)
ALIASES = {
    # Plug-in Gait pelvis names
    "LASI": "LFWT", "RASI": "RFWT", "LPSI": "LBWT", "RPSI": "RBWT",
    "L.ASIS": "LFWT", "R.ASIS": "RFWT", "L.PSIS": "LBWT", "R.PSIS": "RBWT",
    "LTIB": "LSHN", "RTIB": "RSHN", "LWRA": "LWRA", "RWRA": "RWRA",
    # OpenPose / COCO keypoints onto the nearest marker
    "LShoulder": "LSHO", "RShoulder": "RSHO", "LElbow": "LELB", "RElbow": "RELB",
    "LWrist": "LWRA", "RWrist": "RWRA", "LKnee": "LKNE", "RKnee": "RKNE",
    "LAnkle": "LANK", "RAnkle": "RANK", "LHeel": "LHEE", "RHeel": "RHEE",
    "LBigToe": "LTOE", "RBigToe": "RTOE", "LSmallToe": "LMT5", "RSmallToe": "RMT5",
    "left_shoulder": "LSHO", "right_shoulder": "RSHO", "left_elbow": "LELB", "right_elbow": "RELB",
    "left_wrist": "LWRA", "right_wrist": "RWRA", "left_knee": "LKNE", "right_knee": "RKNE",
    "left_ankle": "LANK", "right_ankle": "RANK",
    # OpenCap / OpenSim style
    "r_shoulder": "RSHO", "L_shoulder": "LSHO", "r_knee": "RKNE", "L_knee": "LKNE",
    "r_ankle": "RANK", "L_ankle": "LANK", "r_calc": "RHEE", "L_calc": "LHEE",
    "r_toe": "RTOE", "L_toe": "LTOE", "r_5meta": "RMT5", "L_5meta": "LMT5",
    "r_ASIS": "RFWT", "L_ASIS": "LFWT", "r_PSIS": "RBWT", "L_PSIS": "LBWT",
    "C7_study": "C7", "r_shoulder_study": "RSHO", "L_shoulder_study": "LSHO",
}
# joint centres of the Bandai BVH skeleton -> the nearest marker of the OpenCap sit-to-stand set
# (used by the paper's experiment: stand up from STS1, then raise the right hand from the BVH file)
BVH_TO_OPENCAP = {
    "LowerLeg_R": "r_knee", "LowerLeg_L": "L_knee", "Foot_R": "r_ankle", "Foot_L": "L_ankle",
    "Toes_R": "r_toe", "Toes_L": "L_toe", "UpperLeg_R": "R_HJC", "UpperLeg_L": "L_HJC",
    "UpperArm_R": "R_Shoulder", "UpperArm_L": "L_Shoulder", "LowerArm_R": "R_elbow_lat",
    "LowerArm_L": "L_elbow_lat", "Hand_R": "R_wrist_radius", "Hand_L": "L_wrist_radius", "Neck": "C7",
}
_ALIASES_CI = {k.lower(): v for k, v in ALIASES.items()}


def canonical_label(label: str, mapping: dict | None = None) -> str:
    """Canonical name of ``label`` (user mapping, then prefix stripping, then :data:`ALIASES`)."""
    if mapping and label in mapping:
        return str(mapping[label])
    core = strip_prefix(label)
    if mapping and core in mapping:
        return str(mapping[core])
    return _ALIASES_CI.get(core.lower(), core)


def read_label_mapping(path) -> dict[str, str]:
    """Read a user mapping ``old -> new`` from TOML (``[labels]`` table or top level), JSON (object)
    or CSV (two columns ``from,to``, optional header ``from,to``)."""
    path = Path(path)
    suffix = path.suffix.lower()
    if suffix in (".toml", ".json"):
        data = read_settings(path, "label mapping")
        if suffix == ".toml" and isinstance(data, dict):
            data = data.get("labels", data)
    elif suffix in (".csv", ".txt"):
        rows = [r for r in csv.reader(read_text(check_input(path)).splitlines())
                if r and not r[0].startswith("#")]
        if rows and [c.strip().lower() for c in rows[0][:2]] == ["from", "to"]:
            rows = rows[1:]
        bad = [r for r in rows if len(r) != 2]
        if bad:
            raise InputError(f"each line must be 'from,to'; got {','.join(bad[0])!r}", path)
        data = {a.strip(): b.strip() for a, b in rows}
    else:
        raise InputError("label mapping must be .toml, .json or .csv", path)
    if not isinstance(data, dict) or not all(isinstance(v, str) for v in data.values()):
        raise InputError("label mapping must map each old label to a new label (strings)", path)
    return {str(k): v for k, v in data.items()}


def map_labels(motion: Motion, mapping: dict | None = None) -> Motion:
    """``motion`` with canonical labels; a clash (two labels mapping to one name) is an error."""
    new = [canonical_label(x, mapping) for x in motion.labels]
    seen = {}
    for old, n in zip(motion.labels, new):
        if n in seen:
            raise FactorcapError(f"labels {seen[n]!r} and {old!r} both map to {n!r}; give a label "
                                 "mapping file that keeps them apart")
        seen[n] = old
    out = motion.with_points(motion.points.copy(), labels=new)
    out.metadata["label_map"] = {o: n for o, n in zip(motion.labels, new) if o != n}
    return out


def common_labels(motions, mapping: dict | None = None, min_common: int = 3) -> list[Motion]:
    """Map every motion's labels and keep the labels they all share, in the first motion's order.

    Raises
    ------
    FactorcapError
        When fewer than ``min_common`` labels are shared (naming the two label sets).
    """
    mapped = [map_labels(m, mapping) for m in motions]
    shared = set(mapped[0].labels)
    for m in mapped[1:]:
        shared &= set(m.labels)
    # unlabelled points (C3D "*0", "*1" ...) are not the same landmark across takes
    order = [x for x in mapped[0].labels if x in shared and not re.match(r"^\*\d+$", x)]
    if len(order) < min_common:
        a = ", ".join(mapped[0].labels[:6])
        b = ", ".join(next((m.labels[:6] for m in mapped[1:] if len(shared & set(m.labels)) < min_common),
                           mapped[-1].labels[:6]))
        raise FactorcapError(
            f"the motions share {len(order)} labels (need {min_common}); e.g. [{a}] vs [{b}]; "
            "give a label mapping file (--map) that renames them to common names")
    return [m.select(order) for m in mapped]


def union_labels(motions, label_map, min_common):
    """Canonical labels of every motion, the union in order of first appearance, output names."""
    mapped = [map_labels(m, label_map) for m in motions]
    union, own = [], {}
    for m, orig in zip(mapped, motions):
        for c, o in zip(m.labels, orig.labels):
            # unlabelled points (C3D "*0", "*1" ...) are not the same landmark across takes
            if c not in own and not re.match(r"^\*\d+$", c):
                own[c] = o
                union.append(c)
    for k in range(1, len(mapped)):
        shared = [x for x in mapped[k - 1].labels if x in set(mapped[k].labels) and x in own]
        if len(shared) < min_common:
            a = ", ".join(mapped[k - 1].labels[:6])
            b = ", ".join(mapped[k].labels[:6])
            raise FactorcapError(
                f"the motions share {len(shared)} labels (need {min_common}); e.g. [{a}] vs [{b}]; "
                "give a label mapping file (--map) that renames them to common names")
    return mapped, union, [own[c] for c in union]


def expand_to_labels(m: Motion, union) -> tuple[np.ndarray, np.ndarray]:
    """Points of ``m`` in the ``union`` columns (NaN where it lacks a label) and the presence mask."""
    col = {x: i for i, x in enumerate(m.labels)}
    has = np.array([x in col for x in union])
    X = np.full((m.n_frames, len(union), 3), np.nan)
    idx = [col[x] for x in union if x in col]
    X[:, has] = m.points[:, idx]
    return X, has
