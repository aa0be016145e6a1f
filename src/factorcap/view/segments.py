"""What the body of :mod:`factorcap.view.body` is made of: landmark and segment tables, user files.

- :data:`SIDED` and :data:`MIDLINE`: each landmark of a person and the marker roles that can stand
  for it, tried in order (roles as :func:`factorcap.markersets.parse_label` reads them);
- :data:`SEGMENTS`: each drawn segment (paper section 3, Fig. 3: the body as planes) and its
  alternatives, a polygon through landmarks or a ribbon along a bone;
- :func:`load_segments_file`: segment definitions of any other marker set from a TOML/JSON file.
"""

from __future__ import annotations

from pathlib import Path

from ..errors import InputError

__all__ = ["SIDED", "MIDLINE", "SEGMENTS", "load_segments_file"]

# landmark -> alternatives; each alternative is a tuple of roles averaged together. "X" landmarks are
# looked up on each side; the others on the midline (side '') first, then on any side averaged.
SIDED = {
    "shoulder": [("upperarm",), ("sho",), ("shoulder",), ("acromium",), ("acromion",), ("acro",),
                 ("should",), ("acrotip",)],
    "elbow": [("lowerarm",), ("elb",), ("elbow",), ("elbowlat", "elbowmed"), ("lelbow", "melbow"),
              ("epicl", "epicm"), ("hle", "hme")],
    "wrist": [("hand",), ("wra", "wrb"), ("wrist",), ("wristradius", "wristulna"),
              ("wristlat", "wristmed"), ("lwrist", "mwrist"), ("rsp", "usp"), ("styl", "stylu"),
              ("wra",), ("wrb",), ("wristradius",), ("wristulna",)],
    "wrist_a": [("wra",), ("wristradius",), ("wristlat",), ("lwrist",), ("rsp",)],
    "wrist_b": [("wrb",), ("wristulna",), ("wristmed",), ("mwrist",), ("usp",)],
    "finger": [("fin",), ("finger",), ("hm1",), ("index",), ("handend",)],
    "upper_arm_marker": [("upa",), ("humerus",), ("bicep",), ("biceps",), ("ua1",)],
    "asis": [("asi",), ("asis",), ("fwt",), ("ias",)],
    "psis": [("psi",), ("psis",), ("bwt",), ("ips",)],
    "hip": [("hjc",), ("hip",), ("upperleg",), ("asi",), ("asis",), ("fwt",), ("ias",), ("ftc",)],
    "torso_hip": [("asi",), ("asis",), ("fwt",), ("ias",), ("hip",), ("upperleg",), ("hjc",)],
    "thigh_marker": [("thi",), ("thighupper",), ("thigh1",), ("th1",), ("bar1",)],
    "knee": [("lowerleg",), ("kne",), ("knee",), ("knee", "mknee"), ("fle", "fme"), ("knee1",),
             ("shankupper",)],
    "shank_marker": [("tib",), ("shn",), ("shankfront",), ("shankupper",), ("sh1",), ("sh2",),
                     ("shankantsup",), ("sk1",), ("bar2",)],
    "ankle": [("foot",), ("ank",), ("ankle",), ("ankle", "mankle"), ("fal", "tam"), ("midfootlat",),
              ("hee",), ("heel",)],
    "heel": [("hee",), ("heel",), ("calc",), ("fcc",)],
    "toe": [("toes",), ("toe",), ("bigtoe",), ("toetip",), ("fm1",), ("ft1",), ("met",),
            ("toesend",), ("footindex",)],
    "toe_b": [("mt5",), ("5meta",), ("smalltoe",), ("toelat",), ("fm5",)],
    "head_front": [("fhd",), ("temple",), ("eye",)],
    "head_back": [("bhd",), ("ear",)],
}
MIDLINE = {
    "head_top": [("tophead",), ("headend",), ("head",)],
    "nose": [("nose",)],
    "neck": [("neck",), ("c7",), ("cv7",), ("clav",)],
    "sacrum": [("sacrum",), ("vsacral",), ("s2",), ("midhip",), ("hips",)],
}

# segment -> alternatives: ("poly", landmarks...) | ("ribbon", a, b, width[, ref]) |
# ("hand", elbow, wrist, width). A ribbon is a quadrilateral along a -> b; with a reference marker
# on the segment (Plug-in Gait's LUPA, LTHI, ...) its plane contains that marker, else it faces the
# body's front. Landmark names ending in "_X" are sided; width is a fraction of the body height.
SEGMENTS = [
    ("head", [("poly", "head_front_L", "head_front_R", "head_back_R", "head_back_L"),
              ("poly", "nose", "head_back_L", "head_back_R"),
              ("poly", "head_front_L", "head_front_R", "head_top"),
              ("ribbon", "neck", "head_top", 0.09)]),
    ("torso", [("poly", "shoulder_L", "shoulder_R", "torso_hip_R", "torso_hip_L")]),
    ("pelvis", [("poly", "asis_L", "asis_R", "psis_R", "psis_L"),
                ("poly", "asis_L", "asis_R", "sacrum")]),
    ("upper_arm_X", [("ribbon", "shoulder_X", "elbow_X", 0.065, "upper_arm_marker_X"),
                     ("ribbon", "shoulder_X", "elbow_X", 0.065)]),
    ("lower_arm_X", [("ribbon", "elbow_X", "wrist_X", 0.05, "wrist_a_X"),
                     ("ribbon", "elbow_X", "wrist_X", 0.05)]),
    ("hand_X", [("poly", "wrist_a_X", "finger_X", "wrist_b_X"),
                ("ribbon", "wrist_X", "finger_X", 0.05),
                ("hand", "elbow_X", "wrist_X", 0.05)]),
    ("thigh_X", [("ribbon", "hip_X", "knee_X", 0.09, "thigh_marker_X"),
                 ("ribbon", "hip_X", "knee_X", 0.09)]),
    ("shank_X", [("ribbon", "knee_X", "ankle_X", 0.065, "shank_marker_X"),
                 ("ribbon", "knee_X", "ankle_X", 0.065)]),
    ("foot_X", [("poly", "heel_X", "toe_b_X", "toe_X"),
                ("poly", "ankle_X", "heel_X", "toe_X"),
                ("ribbon", "ankle_X", "toe_X", 0.04)]),
]


def load_segments_file(path) -> dict:
    """Read user segment definitions from a TOML or JSON file.

    The file holds a table ``segments`` mapping a segment name to a list of labels (prefixes such
    as ``Male:`` are ignored; an inner list is averaged), and optionally ``width`` (ribbon width as a
    fraction of body height)::

        width = 0.05
        [segments]
        torso = ["LSHO", "RSHO", "RASI", "LASI"]
        hand_L = [["LWRA", "LWRB"], "LFIN"]

    Returns
    -------
    dict
        Suitable for ``body_model(..., segments=...)``.
    """
    from ..io import read_settings

    path = Path(path)
    data = read_settings(path, "segments file")
    segs = data.get("segments") if isinstance(data, dict) else None
    if not isinstance(segs, dict) or not segs:
        raise InputError('needs a table "segments" mapping names to lists of labels', path)
    out = dict(segs)
    if "width" in data:
        out["width"] = data["width"]
    return out
