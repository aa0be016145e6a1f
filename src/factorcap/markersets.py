"""Knowledge of common marker and keypoint sets: sides, body directions, canonical names.

Works on the label conventions found in practice (Plug-in Gait ``LASI``, the CMU/HDM05 41-marker set
``Male:LFHD``, OpenPose ``LShoulder``, COCO ``left_shoulder``, OpenSim ``R.ASIS``, OpenCap
``r_knee``/``L_knee``, BVH ``Hand_R``, suffixes ``ASISr``) without a table per set: a label is split
into an optional subject prefix, a side and a *role*; roles are matched to body regions by patterns.
"""

from __future__ import annotations

import re
from dataclasses import dataclass
from functools import lru_cache

import numpy as np

__all__ = ["LabelInfo", "parse_label", "parse_labels", "travel_direction", "strip_prefix", "side_pairs",
           "body_axes", "handedness_score", "KEYPOINT_SETS"]

# --- keypoint sets of 2-D body detectors, in each detector's output order ---------------------
# Named in OpenPose's style (``LShoulder``) so that one keypoint has one label whatever the
# detector, and the side / role rules below read every set: the front/back cues are ear -> eye /
# nose and heel -> toe (``BigToe``, BlazePose's ``FootIndex``), up is the shoulders over the hips.
_COCO17 = ["Nose", "LEye", "REye", "LEar", "REar", "LShoulder", "RShoulder", "LElbow", "RElbow",
           "LWrist", "RWrist", "LHip", "RHip", "LKnee", "RKnee", "LAnkle", "RAnkle"]
_COCO18 = ["Nose", "Neck", "RShoulder", "RElbow", "RWrist", "LShoulder", "LElbow", "LWrist", "RHip",
           "RKnee", "RAnkle", "LHip", "LKnee", "LAnkle", "REye", "LEye", "REar", "LEar"]
_FEET = ["LBigToe", "LSmallToe", "LHeel", "RBigToe", "RSmallToe", "RHeel"]
KEYPOINT_SETS = {
    # OpenPose
    "BODY_25B": _COCO17 + ["Neck", "Head"] + _FEET,
    "BODY_25": _COCO18[:8] + ["MidHip"] + _COCO18[8:] + _FEET,
    "COCO_18": _COCO18,
    "COCO_17": _COCO17,
    # HALPE-26 (AlphaPose, RTMPose body 26; Pose2Sim's default): COCO-17, head top, neck, mid-hip, feet
    "HALPE_26": _COCO17 + ["Head", "Neck", "Hip", "LBigToe", "RBigToe", "LSmallToe", "RSmallToe",
                           "LHeel", "RHeel"],
    # COCO-WholeBody (RTMPose wholebody): 17 body + 6 feet, then 68 face, 21 + 21 hand keypoints
    "COCO_WHOLEBODY_133": _COCO17 + _FEET + [f"Face{i}" for i in range(68)]
                          + [f"LHand{i}" for i in range(21)] + [f"RHand{i}" for i in range(21)],
    # BlazePose (MediaPipe Pose), 33 landmarks; FootIndex is the tip of the foot
    "BLAZEPOSE_33": ["Nose", "LEyeInner", "LEye", "LEyeOuter", "REyeInner", "REye", "REyeOuter",
                     "LEar", "REar", "LMouth", "RMouth", "LShoulder", "RShoulder", "LElbow",
                     "RElbow", "LWrist", "RWrist", "LPinky", "RPinky", "LIndex", "RIndex", "LThumb",
                     "RThumb", "LHip", "RHip", "LKnee", "RKnee", "LAnkle", "RAnkle", "LHeel", "RHeel",
                     "LFootIndex", "RFootIndex"],
}

_SIDE_PATTERNS = [
    # (regex, side) applied to the label without subject prefix; group 'role' is the rest
    (re.compile(r"^(?:left|Left|LEFT)[_\s.\-]?(?P<role>.+)$"), "L"),
    (re.compile(r"^(?:right|Right|RIGHT)[_\s.\-]?(?P<role>.+)$"), "R"),
    (re.compile(r"^(?P<role>.+?)[_\s.\-]?(?:left|Left|LEFT)$"), "L"),
    (re.compile(r"^(?P<role>.+?)[_\s.\-]?(?:right|Right|RIGHT)$"), "R"),
    (re.compile(r"^[Ll][_\s.\-](?P<role>.+)$"), "L"),
    (re.compile(r"^[Rr][_\s.\-](?P<role>.+)$"), "R"),
    (re.compile(r"^(?P<role>.+?)[_\-][Ll]$"), "L"),
    (re.compile(r"^(?P<role>.+?)[_\-][Rr]$"), "R"),
    (re.compile(r"^L(?P<role>[A-Z][A-Za-z0-9_]*)$"), "L"),
    (re.compile(r"^R(?P<role>[A-Z][A-Za-z0-9_]*)$"), "R"),
    (re.compile(r"^(?P<role>[A-Z]{2,}[A-Za-z0-9]*?)l$"), "L"),
    (re.compile(r"^(?P<role>[A-Z]{2,}[A-Za-z0-9]*?)r$"), "R"),
]

# roles that a bare "L"/"R" prefix would wrongly split (e.g. "RBAC" is right back, but "LARM..." in
# some sets means lower arm); kept short on purpose.
_NOT_SIDED = {"LARMm", "LARMl", "LARM_elb", "LARM_ant"}


def strip_prefix(label: str) -> str:
    """Remove a subject prefix such as ``Male:`` or ``Derrick:`` (everything up to the last colon)."""
    return label.rsplit(":", 1)[-1].strip()


@dataclass(frozen=True)
class LabelInfo:
    """A label split into its parts.

    Attributes
    ----------
    label : str
        The label as given.
    side : str
        ``"L"``, ``"R"`` or ``""`` (midline or unknown).
    role : str
        Lower-case name of the body landmark without side and prefix (``"asi"``, ``"shoulder"``).
    """

    label: str
    side: str
    role: str


def parse_label(label: str) -> LabelInfo:
    """Split ``label`` into side and role (see the module docstring)."""
    core = strip_prefix(label)
    if core not in _NOT_SIDED:
        for pattern, side in _SIDE_PATTERNS:
            m = pattern.match(core)
            if m:
                return LabelInfo(label, side, _norm_role(m.group("role")))
    return LabelInfo(label, "", _norm_role(core))


def _norm_role(role: str) -> str:
    return re.sub(r"[^a-z0-9]", "", role.lower())


def _pairs(infos):
    left = {i.role: k for k, i in enumerate(infos) if i.side == "L"}
    right = {i.role: k for k, i in enumerate(infos) if i.side == "R"}
    return [(left[r], right[r]) for r in sorted(left) if r in right]


def parse_labels(labels) -> list[LabelInfo]:
    """:func:`parse_label` for a whole marker set.

    Some sets put a one-letter subject code before every label (``LRFHD``, ``LL_IAS`` ...); when
    every label starts with the same letter and dropping it pairs more left/right labels, it is
    dropped.
    """
    return list(_parse_labels(tuple(labels)))


@lru_cache(maxsize=256)
def _parse_labels(labels: tuple) -> tuple:
    """:func:`parse_labels` of one label set, cached (the placement asks for it many times per seam)."""
    infos = [parse_label(x) for x in labels]
    cores = [strip_prefix(x) for x in labels]
    if len(cores) > 3 and len({c[:1] for c in cores}) == 1 and all(len(c) > 2 for c in cores):
        alt = [LabelInfo(x, *(lambda i: (i.side, i.role))(parse_label(c[1:])))
               for x, c in zip(labels, cores)]
        if len(_pairs(alt)) > 2 * max(len(_pairs(infos)), 1):
            return tuple(alt)
    return tuple(infos)


def side_pairs(labels) -> list[tuple[int, int]]:
    """Pairs ``(left_index, right_index)`` of labels with the same role on both sides."""
    return _pairs(parse_labels(labels))


# --- body directions -------------------------------------------------------------------------
# back -> front cues (role regexes); each pair is matched within one side (or on the midline)
_FORWARD_CUES = [
    (r"^(hee|heel|calc|fcc)$", r"^(toe|toes|toetip|bigtoe|footindex|mt5|met|meta|5meta|fm1|fm2|fm5|ft1)$"),
    (r"^(psi|psis|bwt|ips|ips1)$", r"^(asi|asis|fwt|ias)$"),
    (r"^(bhd|lbhd|rbhd)$", r"^(fhd)$"),
    (r"^(ear)$", r"^(eye|nose)$"),
    (r"^(foot)$", r"^(toes|toe)$"),
]
_UPPER = r"^(sho|shoulder|acromium|acromion|acro|fhd|bhd|head|ear|eye|neck|clav|c7|cv7|temple|tophead|nose|upperarm|uparm)$"
_LOWER = r"^(asi|asis|psi|psis|hip|midhip|fwt|bwt|ias|ips|kne|knee|ank|ankle|hee|heel|toe|bigtoe|footindex|upperleg|lowerleg|thi|hjc)$"


def _role_mask(infos, pattern, side=None):
    rx = re.compile(pattern)
    return np.array([bool(rx.match(i.role)) and (side is None or i.side == side) for i in infos])


@lru_cache(maxsize=256)
def _axis_cues(labels: tuple):
    """The left/right pairs, the (back, front) masks of every forward cue and side, and the upper
    and lower body masks of one label set (cached: the placement asks many times per seam)."""
    infos = _parse_labels(labels)
    fwd = [(_role_mask(infos, back, side), _role_mask(infos, front, side))
           for back, front in _FORWARD_CUES for side in ("L", "R", "")]
    return _pairs(infos), fwd, _role_mask(infos, _UPPER), _role_mask(infos, _LOWER)


def _mean_of(points, mask):
    if not mask.any():
        return None
    with np.errstate(invalid="ignore"):
        sub = points[:, mask]
        n = np.sum(~np.isnan(sub[..., 0]), axis=1)
        m = np.nansum(sub, axis=1) / np.where(n > 0, n, 1)[:, None]
    m[n == 0] = np.nan
    return m


def body_axes(labels, points) -> dict[str, np.ndarray | None]:
    """Body directions per frame from labelled points.

    Parameters
    ----------
    labels : list of str, length n_points
    points : ndarray, shape (n_frames, n_points, 3)

    Returns
    -------
    dict with keys ``right`` (left -> right), ``forward`` (back -> front) and ``up`` (lower body ->
    upper body), each an array of shape (n_frames, 3) (NaN where not computable) or None when the
    labels give no cue for that direction. Not normalised.
    """
    pairs, fwd_masks, upper, lower = _axis_cues(tuple(labels))
    right = None
    if pairs:
        li = [a for a, _ in pairs]
        ri = [b for _, b in pairs]
        d = points[:, ri] - points[:, li]
        right = _mean_of(d[:, :, None, :].reshape(d.shape[0], -1, 3), np.ones(d.shape[1], bool)) \
            if np.isfinite(d).any() else None
    fwd_terms = []
    for back_mask, front_mask in fwd_masks:
        b = _mean_of(points, back_mask)
        f = _mean_of(points, front_mask)
        if b is not None and f is not None:
            fwd_terms.append(f - b)
    forward = _nanmean_stack(fwd_terms)
    up_hi = _mean_of(points, upper)
    up_lo = _mean_of(points, lower)
    up = None if up_hi is None or up_lo is None else up_hi - up_lo
    return {"right": right, "forward": forward, "up": up}


def _nanmean_stack(terms):
    if not terms:
        return None
    unit = []
    for t in terms:
        n = np.linalg.norm(t, axis=1, keepdims=True)
        with np.errstate(invalid="ignore", divide="ignore"):
            unit.append(t / n)
    stack = np.stack(unit)
    with np.errstate(invalid="ignore"):
        cnt = np.sum(~np.isnan(stack[..., 0]), axis=0)
        out = np.nansum(stack, axis=0) / np.where(cnt > 0, cnt, 1)[:, None]
    out[cnt == 0] = np.nan
    return out


def travel_direction(points, up) -> np.ndarray | None:
    """Net horizontal displacement of the centroid over the take, shape (3,), or None if small.

    A gait trial moves forward: when the subject travels more than twice the body's own size, the
    direction of travel is a (weaker) forward cue for sets without front/back labels.
    """
    c = np.nanmean(points, axis=1)
    ok = np.isfinite(c).all(axis=1)
    if ok.sum() < 10:
        return None
    c = c[ok]
    k = max(1, len(c) // 10)
    d = c[-k:].mean(axis=0) - c[:k].mean(axis=0)
    u = np.asarray(up, float) / np.linalg.norm(up)
    d = d - (d @ u) * u
    size = np.sqrt(np.nanmean(np.sum((points[ok] - c[:, None]) ** 2, axis=2)))
    return d if np.linalg.norm(d) > 2 * size else None


def handedness_score(labels, points, up=None, fallback_up=None) -> float | None:
    """Evidence that ``points`` show a real (unmirrored) body in a right-handed frame.

    For a real person ``right = forward x up``; the score is the median over frames of
    ``(forward x up) . right`` with unit vectors, in [-1, 1]: positive for a true body, negative for a
    mirror image. ``up`` (shape (3,)) replaces the body's own up cue when given; ``fallback_up`` is
    used when the labels give no up cue, and then also allows the direction of travel
    (:func:`travel_direction`) as the forward cue when the labels give none.

    Returns
    -------
    float or None
        None when the labels give no left/right or no forward cue.
    """
    ax = body_axes(labels, points)
    r, f = ax["right"], ax["forward"]
    if up is None and ax["up"] is None and fallback_up is not None:
        up = fallback_up
    u = ax["up"] if up is None else np.broadcast_to(np.asarray(up, float), points.shape[:1] + (3,))
    if f is None and r is not None and fallback_up is not None:
        d = travel_direction(points, fallback_up)
        f = None if d is None else np.broadcast_to(d, points.shape[:1] + (3,))
    if r is None or f is None or u is None:
        return None
    with np.errstate(invalid="ignore", divide="ignore"):
        rn = r / np.linalg.norm(r, axis=1, keepdims=True)
        fn = f / np.linalg.norm(f, axis=1, keepdims=True)
        un = u / np.linalg.norm(u, axis=1, keepdims=True)
        s = np.einsum("ij,ij->i", np.cross(fn, un), rn)
    s = s[np.isfinite(s)]
    if s.size == 0:
        return None
    return float(np.median(s))
