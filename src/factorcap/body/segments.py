"""What the body of :mod:`factorcap.body.model` is made of: landmark and segment tables, user files.

- :data:`SIDED` and :data:`MIDLINE`: each landmark of a person and the marker roles that can stand
  for it, tried in order (roles as :func:`factorcap.markersets.parse_label` reads them);
- :data:`SEGMENTS`: each drawn segment (paper section 3, Fig. 3: the body as planes) and its
  alternatives, each a closed solid: a box along a bone or a polygon through landmarks extruded;
- user segment files are read by :func:`factorcap.io.segments_file.load_segments_file`.
"""

from __future__ import annotations

from pathlib import Path

from ..errors import InputError

__all__ = ["SIDED", "MIDLINE", "SEGMENTS", "HEAD_SIZES", "FINGERS"]

# landmark -> alternatives; each alternative is a tuple of roles averaged together. "X" landmarks are
# looked up on each side; the others on the midline (side '') first, then on any side averaged.
SIDED = {
    "shoulder": [("upperarm",), ("sho",), ("shoulder",), ("acromium",), ("acromion",), ("acro",),
                 ("should",), ("acrotip",), ("ac",)],
    "elbow": [("lowerarm",), ("elb",), ("elbow",), ("elbowlat", "elbowmed"), ("lelbow", "melbow"),
              ("epicl", "epicm"), ("hle", "hme")],
    "wrist": [("hand",), ("wra", "wrb"), ("wrist",), ("wristradius", "wristulna"),
              ("wristlat", "wristmed"), ("lwrist", "mwrist"), ("rsp", "usp"), ("styl", "stylu"),
              ("wra",), ("wrb",), ("wristradius",), ("wristulna",)],
    "wrist_a": [("wra",), ("wristradius",), ("wristlat",), ("lwrist",), ("rsp",)],
    "wrist_b": [("wrb",), ("wristulna",), ("wristmed",), ("mwrist",), ("usp",)],
    "finger": [("fin",), ("finger",), ("hm1",), ("index",), ("handend",)],
    "finger_b": [("hl5",), ("mh5",)],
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
    "head_base": [("head",)],
    "nose": [("nose",)],
    "neck": [("neck",), ("c7",), ("cv7",), ("clav",), ("t1", "ster")],
    "sacrum": [("sacrum",), ("vsacral",), ("s2",), ("midhip",), ("hips",)],
}

# segment -> alternatives, each a closed solid (paper section 3, Fig. 3: the body as planes; here
# every segment is a solid of planes, so that it never degenerates to a line seen edge-on):
#   ("limb", a, b, width, depth[, ref])  a box along the bone a -> b, ``width`` across and ``depth``
#                                         through; its across axis points to the marker ``ref`` on the
#                                         segment (Plug-in Gait's LUPA, LTHI, ...), else to the body's right;
#   ("hand", elbow, wrist, width, depth)  a box beyond the wrist, 40 % of the forearm long;
#   ("palm", thickness, wrist_a, knuckle[, knuckle_b], wrist_b)  the hand through its wrist and
#                                         knuckle markers, the fingers added beyond the knuckles
#                                         (FINGERS times the palm long), extruded;
#   ("prism", thickness, landmarks...)    the polygon through the landmarks, extruded along its normal.
# Landmark names ending in "_X" are sided; sizes are fractions of the body height. Landmarks no
# label names (joints between marker clusters, "pelvis_top_X", a one-sided arm, a missing
# shoulder) come from :mod:`factorcap.body.clusters`. The head and neck
# are built by :func:`factorcap.body.model` from whatever head landmarks there are (HEAD_SIZES).
SEGMENTS = [
    ("torso", [("prism", 0.11, "shoulder_L", "shoulder_R", "torso_hip_R", "torso_hip_L")]),
    ("pelvis", [("prism", 0.05, "asis_L", "asis_R", "psis_R", "psis_L"),
                ("prism", 0.05, "asis_L", "asis_R", "sacrum"),
                # upright, through the hip joints: as deep as the torso
                ("prism", 0.11, "pelvis_top_L", "pelvis_top_R", "hip_R", "hip_L")]),
    ("upper_arm_X", [("limb", "shoulder_X", "elbow_X", 0.055, 0.05, "upper_arm_marker_X"),
                     ("limb", "shoulder_X", "elbow_X", 0.055, 0.05)]),
    ("lower_arm_X", [("limb", "elbow_X", "wrist_X", 0.045, 0.04, "wrist_a_X"),
                     ("limb", "elbow_X", "wrist_X", 0.045, 0.04)]),
    ("hand_X", [("palm", 0.03, "wrist_a_X", "finger_X", "finger_b_X", "wrist_b_X"),
                ("palm", 0.03, "wrist_a_X", "finger_X", "wrist_b_X"),
                ("limb", "wrist_X", "finger_X", 0.05, 0.03),
                ("hand", "elbow_X", "wrist_X", 0.05, 0.03)]),
    ("thigh_X", [("limb", "hip_X", "knee_X", 0.085, 0.08, "thigh_marker_X"),
                 ("limb", "hip_X", "knee_X", 0.085, 0.08)]),
    ("shank_X", [("limb", "knee_X", "ankle_X", 0.06, 0.055, "shank_marker_X"),
                 ("limb", "knee_X", "ankle_X", 0.06, 0.055)]),
    ("foot_X", [("prism", 0.04, "heel_X", "toe_b_X", "toe_X"),
                ("prism", 0.05, "ankle_X", "heel_X", "toe_X"),
                ("limb", "ankle_X", "toe_X", 0.055, 0.045)]),
]
# finger length as a fraction of the palm's (wrist to knuckles): the hand is about 0.108 of the
# body height long (Drillis & Contini 1966), its palm about 0.06
FINGERS = 0.8
# head box: width (left-right), depth (front-back), and how far the top and the chin lie above and
# below the head markers' centre, as fractions of the body height; neck width.
HEAD_SIZES = {"width": 0.085, "depth": 0.105, "above": 0.055, "below": 0.075, "neck": 0.05}
