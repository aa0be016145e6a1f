"""Joint centres of a person from a motion's labels: the documented rules of the fitted skeleton.

Labels are read by :func:`factorcap.markersets.parse_labels` (side and role), so Plug-in Gait
``LKNE``, CMU/HDM05 ``Male:LKNE``, OpenSim ``R.Knee``, OpenCap ``r_knee``/``r_mknee``, OpenPose
``LKnee``, COCO ``left_knee``, numediart ``LL_FLE`` and BVH ``LowerLeg_L`` all find the knee. Each
joint takes the first rule that its labels allow (lengths in mm scaled to the motion's units):

=============== ===========================================================================
joint            rules, in order
=============== ===========================================================================
hip centre       a hip-joint-centre marker (``HJC``); a hip keypoint / BVH joint (``Hip``,
                 ``UpperLeg``); Harrington et al. 2007 (J Biomech 40:595) from both ASIS and
                 both PSIS (or the sacrum): from the mid-ASIS point, posterior
                 ``0.24 PD + 9.9``, inferior ``0.30 PW + 10.9``, lateral ``0.33 PW + 7.3``
                 (PW = ASIS distance, PD = mid-ASIS to mid-PSIS distance)
knee, ankle,     the mean of a lateral and a medial marker (``knee``/``mknee``, ``FLE``/``FME``,
elbow            ``EPICl``/``EPICm``, ``elbow_lat``/``elbow_med``...); else a lateral skin marker
                 (``KNE``, ``ANK``, ``ELB``, and ``knee``/``ankle``/``elbow`` in a skin-marker set)
                 moved medially, perpendicular to the proximal bone, by half a typical joint width
                 plus the marker radius: knee 57 mm, ankle 42 mm, elbow 40 mm; else a keypoint
wrist            the mean of the two wrist markers (``WRA``/``WRB``, radius/ulna styloids); else a
                 wrist keypoint / BVH ``Hand``
shoulder         a keypoint / BVH ``UpperArm``; in a skin-marker set the acromion marker (``SHO``,
                 ``Acromium``...) moved 50 mm down the trunk (towards the hip centre)
neck             a neck keypoint; else the mean of ``C7`` and ``CLAV``; else the shoulders' midpoint
clavicle         ``Shoulder_L/R`` sit at the neck and turn the bone to the shoulder centre, so the
                 shoulders can rise and fall with the shoulder girdle
head             the mean of the four head markers (``FHD``/``BHD``), of the temples, of the ears,
                 or a head keypoint; head end: the top of the head (``TopHead``)
ends             finger (``FIN``, ``HM1``, ``INDEX``); toe (``TOE``, ``BigToe``, ``FM1``...)
=============== ===========================================================================

A set counts as a *skin-marker set* when it has ASIS or PSIS markers. The result is a table of joint
centre trajectories and, per joint, the skin markers of the segment it moves (used by the inverse
kinematics to fix the segment's twist).
"""

from __future__ import annotations

import re

import numpy as np

from ..markersets import parse_labels, strip_prefix
from ..motion import unit_scale

__all__ = ["JOINTS", "joint_centres"]

# name, parent, end site?
JOINTS = [
    ("Hips", None, False),
    ("UpperLeg_L", "Hips", False), ("LowerLeg_L", "UpperLeg_L", False),
    ("Foot_L", "LowerLeg_L", False), ("Foot_L_End", "Foot_L", True),
    ("UpperLeg_R", "Hips", False), ("LowerLeg_R", "UpperLeg_R", False),
    ("Foot_R", "LowerLeg_R", False), ("Foot_R_End", "Foot_R", True),
    ("Neck", "Hips", False), ("Head", "Neck", False), ("Head_End", "Head", True),
    ("Shoulder_L", "Neck", False), ("UpperArm_L", "Shoulder_L", False),
    ("LowerArm_L", "UpperArm_L", False),
    ("Hand_L", "LowerArm_L", False), ("Hand_L_End", "Hand_L", True),
    ("Shoulder_R", "Neck", False), ("UpperArm_R", "Shoulder_R", False),
    ("LowerArm_R", "UpperArm_R", False),
    ("Hand_R", "LowerArm_R", False), ("Hand_R_End", "Hand_R", True),
]

_ASIS, _PSIS = ("asi", "asis", "fwt", "ias"), ("psi", "psis", "bwt", "ips")
_SACRUM = ("sacrum", "vsacral", "s2", "sacral")
_PAIRS = {
    "knee": [("knee", "mknee"), ("fle", "fme"), ("kneelat", "kneemed"), ("lknee", "mknee")],
    "ankle": [("ankle", "mankle"), ("fal", "tam"), ("anklelat", "anklemed"), ("lankle", "mankle")],
    "elbow": [("elbowlat", "elbowmed"), ("lelbow", "melbow"), ("epicl", "epicm"), ("hle", "hme")],
    "wrist": [("wra", "wrb"), ("wristradius", "wristulna"), ("lwrist", "mwrist"), ("rsp", "usp"),
              ("styl", "stylu"), ("stylr", "stylu"), ("wristlat", "wristmed")],
}
_LATERAL = {"knee": (("kne", "knee", "knee1"), 57.0), "ankle": (("ank", "ankle"), 42.0),
            "elbow": (("elb", "elbow"), 40.0)}
_KEYPOINT = {"knee": ("knee", "lowerleg"), "ankle": ("ankle", "foot"),
             "elbow": ("elbow", "lowerarm"), "wrist": ("wrist", "hand"),
             "shoulder": ("upperarm", "shoulder"), "hip": ("hip", "upperleg")}
_ACROMION = ("sho", "shoulder", "acromium", "acromion", "acro", "acrotip")
_FINGER = ("fin", "finger", "hm1", "index", "handend", "hl5")
_TOE = ("toe", "bigtoe", "toetip", "fm1", "ft1", "met", "toes", "footindex", "footend")
# skin markers that ride on each joint's segment (role regexes), used to fix the segment's twist
_SEGMENT_MARKERS = {key: re.compile(rx) for key, rx in {
    "Hips": r"^(asi|asis|fwt|ias|psi|psis|bwt|ips|sacrum|vsacral|s2)$",
    "Neck": r"^(c7|cv7|clav|strn|sternum|t10|tv10|t1|ster|xiph|rbac|bak)$",
    "Head": r"^(fhd|bhd|temple|tophead|nose|ear|eye)$",
    "UpperArm": r"^(upa|humerus|bicep|biceps|ua1|ua2|arml|armm|delt)$",
    "LowerArm": r"^(frm|forearm|wra|wrb|wristradius|wristulna|rsp|usp|lwrist|mwrist)$",
    "UpperLeg": r"^(thi|thigh\d?|thighupper|thighfront|thighrear|th\d|bar1|ftc)$",
    "LowerLeg": r"^(tib|shn|sh\d|shankupper|shankfront|shankrear|shankantsup|sk\d|bar2)$",
    "Foot": r"^(hee|heel|calc|fcc|mt5|5meta|fm5|fm2|midfootsup|midfootlat|toelat|toemed)$",
}.items()}


class _Labels:
    """(side, role) -> column, over a motion's labels (BVH end sites get role ``<joint>end``)."""

    def __init__(self, labels):
        self.by_role: dict[tuple[str, str], int] = {}
        self.infos = parse_labels(labels)
        for i, (lab, info) in enumerate(zip(labels, self.infos)):
            end = re.match(r"^(.+?)[_\-]?(?:End|end|END)$", strip_prefix(lab))
            if end:
                sub = parse_labels([end.group(1)])[0]
                self.by_role.setdefault((sub.side, _role(sub.role) + "end"), i)
            else:
                self.by_role.setdefault((info.side, _role(info.role)), i)

    def find(self, side: str, roles) -> int | None:
        for r in roles:
            if (side, r) in self.by_role:
                return self.by_role[(side, r)]
        return None

    def has_any(self, roles) -> bool:
        return any(r == role for (_, role) in self.by_role for r in roles)


def _role(role: str) -> str:
    return re.sub(r"study$", "", role)


def joint_centres(labels, points, units: str) -> tuple[dict, dict, dict]:
    """Joint-centre trajectories of the template :data:`JOINTS` that these labels allow.

    Parameters
    ----------
    labels : list of str, length n_points
    points : ndarray, shape (n_frames, n_points, 3)
        Gap-free where possible (missing samples NaN).
    units : str
        Units of ``points``; ``"unknown"`` scales the mm constants by the body's height / 1.7 m.

    Returns
    -------
    centres : dict of str to ndarray (n_frames, 3)
        Only the joints found.
    rules : dict of str to str
        The rule used for each joint (for the record).
    markers : dict of str to list of int
        Columns of the skin markers that ride on each joint's segment.
    """
    lab = _Labels(labels)
    mm = _mm(points, units)
    skin = lab.has_any(_ASIS + _PSIS)
    c: dict[str, np.ndarray] = {}
    rules: dict[str, str] = {}

    def col(i):
        return points[:, i]

    def put(name, value, rule):
        if value is not None and np.isfinite(value).any():  # a marker never seen: no joint
            c[name], rules[name] = value, rule

    for s in "LR":
        put(f"UpperLeg_{s}", *_hip(lab, points, s, mm))
    if "UpperLeg_L" in c and "UpperLeg_R" in c:
        c["Hips"], rules["Hips"] = 0.5 * (c["UpperLeg_L"] + c["UpperLeg_R"]), "hip centres' midpoint"
    left = _left_axis(c, lab, points)
    for s in "LR":
        sign = 1.0 if s == "L" else -1.0  # medial = towards the body's right for the left side
        for joint, kind, prox in (("LowerLeg", "knee", "UpperLeg"), ("Foot", "ankle", "LowerLeg"),
                                  ("LowerArm", "elbow", "UpperArm")):
            if kind == "elbow":
                put(f"UpperArm_{s}", *_shoulder(lab, points, s, skin, mm, c))
            put(f"{joint}_{s}", *_pair_or_lateral(lab, points, s, kind, skin, mm, sign, left,
                                                   c.get(f"{prox}_{s}")))
        put(f"Hand_{s}", *_pair_or_keypoint(lab, points, s, "wrist"))
        i = lab.find(s, _FINGER)
        put(f"Hand_{s}_End", None if i is None else col(i), "finger marker")
        i = lab.find(s, _TOE)
        put(f"Foot_{s}_End", None if i is None else col(i), "toe marker")
    put("Neck", *_neck(lab, points, c))
    for s in "LR":  # the shoulder girdle: a bone from the neck that lets each shoulder move
        if "Neck" in c and f"UpperArm_{s}" in c:
            put(f"Shoulder_{s}", c["Neck"], "at the neck (the clavicle's root)")
    put("Head", *_head(lab, points))
    i = lab.find("", ("tophead", "headend"))
    put("Head_End", None if i is None else col(i), "top of the head")
    return c, rules, _segment_markers(lab.infos)


def _segment_markers(infos) -> dict:
    """Columns of the skin markers on each joint's segment (:data:`_SEGMENT_MARKERS`)."""
    segment = {}  # (segment key, side) -> columns, each label's role matched once
    for i, info in enumerate(infos):
        role = _role(info.role)
        for key, rx in _SEGMENT_MARKERS.items():
            if rx.match(role):
                segment.setdefault((key, info.side), []).append(i)
                segment.setdefault((key, None), []).append(i)
    markers = {}
    for name, *_ in JOINTS:
        key = name.rsplit("_", 1)[0] if name[-2:] in ("_L", "_R") else name
        side = name[-1] if name[-2:] in ("_L", "_R") else None
        if key in _SEGMENT_MARKERS:
            markers[name] = segment.get((key, side), [])
    return markers


def _mm(points, units):
    if units != "unknown":
        return unit_scale("mm", units)
    with np.errstate(invalid="ignore"):
        ext = np.nanmax(points, axis=1) - np.nanmin(points, axis=1)
    h = np.nanmedian(np.nanmax(ext, axis=1)) if np.isfinite(ext).any() else np.nan
    return float(h / 1700.0) if np.isfinite(h) and h > 0 else 1e-3


def _mean(points, idx):
    return points[:, list(idx)].mean(axis=1)


def _hip(lab, points, s, mm):
    i = lab.find(s, ("hjc", "hipjc"))
    if i is not None:
        return points[:, i], "hip-joint-centre marker"
    i = lab.find(s, _KEYPOINT["hip"])
    if i is not None and not lab.has_any(_ASIS):
        return points[:, i], "hip keypoint"
    al, ar = lab.find("L", _ASIS), lab.find("R", _ASIS)
    pl, pr, sac = lab.find("L", _PSIS), lab.find("R", _PSIS), lab.find("", _SACRUM)
    if al is None or ar is None or ((pl is None or pr is None) and sac is None):
        return None, ""
    o = _mean(points, (al, ar))
    back = _mean(points, (pl, pr)) if pl is not None and pr is not None else points[:, sac]
    y = points[:, al] - points[:, ar]
    pw = np.linalg.norm(y, axis=1, keepdims=True)
    y = y / pw
    x = o - back
    pd = np.linalg.norm(x, axis=1, keepdims=True)
    x = x - np.einsum("ij,ij->i", x, y)[:, None] * y
    x /= np.linalg.norm(x, axis=1, keepdims=True)
    z = np.cross(x, y)
    side = 1.0 if s == "L" else -1.0
    hjc = (o - (0.24 * pd + 9.9 * mm) * x + side * (0.33 * pw + 7.3 * mm) * y
           - (0.30 * pw + 10.9 * mm) * z)
    return hjc, "Harrington 2007 from ASIS/PSIS"


def _left_axis(c, lab, points):
    if "UpperLeg_L" in c and "UpperLeg_R" in c:
        d = c["UpperLeg_L"] - c["UpperLeg_R"]
    else:
        pairs = [(lab.find("L", r), lab.find("R", r)) for r in (_ACROMION + _KEYPOINT["shoulder"])]
        pairs = [p for p in pairs if None not in p]
        if not pairs:
            return None
        d = points[:, pairs[0][0]] - points[:, pairs[0][1]]
    with np.errstate(invalid="ignore", divide="ignore"):
        return d / np.linalg.norm(d, axis=1, keepdims=True)


def _pair_or_keypoint(lab, points, s, kind):
    for a, b in _PAIRS[kind]:
        i, j = lab.find(s, (a,)), lab.find(s, (b,))
        if i is not None and j is not None:
            return _mean(points, (i, j)), f"mean of {a}/{b} markers"
    i = lab.find(s, _KEYPOINT[kind])
    return (None, "") if i is None else (points[:, i], f"{kind} keypoint")


def _pair_or_lateral(lab, points, s, kind, skin, mm, sign, left, proximal):
    value, rule = _pair_or_keypoint(lab, points, s, kind)
    roles, width = _LATERAL[kind]
    i = lab.find(s, roles)
    if not skin or i is None or (value is not None and not rule.endswith("keypoint")):
        return value, rule
    value, rule = points[:, i], f"lateral {kind} marker"
    if left is not None and proximal is not None:
        bone = points[:, i] - proximal
        with np.errstate(invalid="ignore", divide="ignore"):
            bone /= np.linalg.norm(bone, axis=1, keepdims=True)
            med = -sign * (left - np.einsum("ij,ij->i", left, bone)[:, None] * bone)
            med /= np.linalg.norm(med, axis=1, keepdims=True)
        value = points[:, i] + width * mm * med
        rule += f" moved {width:g} mm medially"
    return value, rule


def _shoulder(lab, points, s, skin, mm, c):
    if not skin:
        i = lab.find(s, _KEYPOINT["shoulder"])
        return (None, "") if i is None else (points[:, i], "shoulder keypoint")
    i = lab.find(s, ("upperarm",) + _ACROMION)
    if i is None:
        return None, ""
    if "Hips" not in c:
        return points[:, i], "acromion marker"
    down = c["Hips"] - points[:, i]
    with np.errstate(invalid="ignore", divide="ignore"):
        down /= np.linalg.norm(down, axis=1, keepdims=True)
    return points[:, i] + 50.0 * mm * down, "acromion marker moved 50 mm down the trunk"


def _neck(lab, points, c):
    i = lab.find("", ("neck",))
    if i is not None:
        return points[:, i], "neck keypoint"
    a, b = lab.find("", ("c7", "cv7")), lab.find("", ("clav",))
    if a is not None and b is not None:
        return _mean(points, (a, b)), "mean of C7 and CLAV"
    if "UpperArm_L" in c and "UpperArm_R" in c:
        return 0.5 * (c["UpperArm_L"] + c["UpperArm_R"]), "shoulders' midpoint"
    return None, ""


def _head(lab, points):
    for roles, rule in ((("fhd", "bhd"), "mean of the four head markers"),
                        (("temple",), "mean of the temples"), (("ear",), "mean of the ears")):
        idx = [lab.find(s, (r,)) for r in roles for s in "LR"]
        if all(i is not None for i in idx):
            return _mean(points, idx), rule
    i = lab.find("", ("head",))
    return (None, "") if i is None else (points[:, i], "head keypoint")
