"""One motion per person: the main person recovered as a single person is, the others placed with
its cameras.

The main person's tracks go through the single-person pipeline (:func:`factorcap.capture.capture`;
with the pinhole model the other people's tracks join the bundle adjustment as ``extra_tracks``). Every other person seen by two or
more cameras is triangulated with those cameras, so that all motions share one frame, scale and up
axis and can be shown together.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ...cameras import PinholeCamera
from ...errors import FactorcapError
from ..affine import triangulate_affine
from ..recovery import Recovery
from .associate import Association, associate_people

__all__ = ["PeopleRecovery", "recover_people", "person_motion", "people_report", "format_people"]


@dataclass
class PeopleRecovery:
    """Result of :func:`recover_people`.

    Attributes
    ----------
    recoveries : list of Recovery
        One per person seen by 2+ cameras, main first; every motion in the main person's frame,
        with the same cameras.
    association : Association
    report : dict
        :func:`people_report`.
    """

    recoveries: list
    association: Association
    report: dict = field(default_factory=dict)


def person_motion(tracks, recovery: Recovery, robust: bool = True) -> Recovery:
    """Another person's motion, triangulated with the cameras of ``recovery`` (2 views suffice).

    Parameters
    ----------
    tracks : Tracks
        The person's (F, T, P, 2) tracks, by the cameras of ``recovery`` in the same order.
    recovery : Recovery
        The main person's recovery: its cameras (pinhole or affine), frame, units and up axis.

    Returns
    -------
    Recovery
        ``motion`` (T, P, 3) in the recovery's frame; ``report`` with ``reprojection_rms_px``.
    """
    from ..calibrated import triangulate

    cams = recovery.cameras
    if all(isinstance(c, PinholeCamera) for c in cams):
        motion, report = triangulate(tracks, cams, robust=robust, units=recovery.motion.units,
                                     up_axis=recovery.motion.up_axis)
        motion.metadata["camera_model"] = recovery.motion.metadata.get("camera_model", "pinhole")
        return Recovery(motion, cams, report)
    motion = triangulate_affine(tracks, cams, template=recovery.motion)
    P = motion.points
    err = [np.linalg.norm(c.project(P) - tracks.xy[f], axis=-1) for f, c in enumerate(cams)]
    err = np.concatenate([e[np.isfinite(e)] for e in err])
    rms = round(float(np.sqrt(np.mean(err ** 2))), 4) if err.size else None
    return Recovery(motion, cams, {"reprojection_rms_px": rms, "model": "affine (triangulated)"})


def people_report(assoc: Association, recoveries=None) -> dict:
    """Per person: frames present, first and last frame, cameras, reprojection RMS; and the
    people seen by one camera only. JSON-serialisable."""
    people = []
    for n, entry in enumerate(assoc.info.get("people", [])):
        item = {"person": n + 1, **entry}
        if recoveries is not None and n < len(recoveries) and recoveries[n] is not None:
            item["reprojection_rms_px"] = recoveries[n].report.get("reprojection_rms_px")
        people.append(item)
    return {"people": people, "single_view": list(assoc.single_view),
            "bootstrap": assoc.info.get("bootstrap"), "seconds": assoc.info.get("seconds")}


def format_people(report: dict) -> str:
    """A short summary of :func:`people_report`, one person per line."""
    lines = []
    for p in report["people"]:
        rms = p.get("reprojection_rms_px")
        lines.append(f"person {p['person']}{' (main)' if p['person'] == 1 else ''}: "
                     f"{p['frames']} frames ({p['first_frame']}-{p['last_frame']}), cameras "
                     f"{', '.join(p['cameras'])}, reprojection RMS "
                     f"{'?' if rms is None else f'{rms:.2f}'} px")
    for s in report["single_view"]:
        lines.append(f"seen by {s['camera']} only: {s['n_frames']} frames "
                     f"({s['first_frame']}-{s['last_frame']}), not recovered (one view)")
    return "\n".join(lines)


def recover_people(detections, model: str = "auto", *, association: Association | None = None,
                   people="main", robust: bool = True, confidence_threshold: float = 0.0,
                   known_length=None, height=None, units: str = "m", up_axis: str = "+Y",
                   progress=None) -> PeopleRecovery:
    """Associate the people of ``detections`` and recover each one's motion.

    Parameters
    ----------
    detections : Detections
    model : {"auto", "pinhole", "weak-perspective", "orthographic"}
        Camera model of the main person's recovery, as in :func:`factorcap.capture.capture` (the
        association always uses the pinhole self-calibration).
    association : Association, optional
        From :func:`associate_people` (computed when omitted).
    people : "main", "all" or int
        Which people to recover: the main one, everyone seen by 2+ cameras, or person N (1 = main;
        the main person is then still recovered first, for the cameras).
    robust, confidence_threshold, known_length, height, units, up_axis
        As in :func:`factorcap.capture.recover`.

    Returns
    -------
    PeopleRecovery
        ``recoveries[k]`` is None for a person not asked for.
    """
    from ..pipeline import capture

    assoc = association if association is not None else associate_people(detections, progress=progress)
    n = len(assoc.people)
    if n == 0:
        raise FactorcapError("no person is seen by 2 or more cameras")
    if people not in ("main", "all") and not (isinstance(people, int) and 1 <= people <= n):
        raise FactorcapError(f"person {people!r} does not exist: {n} people were seen by 2 or more "
                             "cameras (use 1-{n}, 'main' or 'all')".replace("{n}", str(n)))
    main = assoc.people[0]
    # the others join the bundle adjustment (where every camera sees them: the measurement matrix
    # of an extra recording needs observations in each camera)
    others = [t for t in assoc.people[1:] if t.observed.any(axis=(1, 2)).all()]
    boot = assoc.bootstrap
    if (boot is not None and model == "pinhole" and not others and robust
            and confidence_threshold == 0 and known_length is None and height is None
            and np.array_equal(boot[0].xy, main.xy, equal_nan=True)):
        rec = boot[1].to_up_axis(up_axis)  # the bootstrap already self-calibrated these tracks
    else:
        rec = capture(main, model=model, robust=robust, confidence_threshold=confidence_threshold,
                      known_length=known_length, height=height, units=units, up_axis=up_axis,
                      extra_tracks=(others or None) if model in ("pinhole", "auto") else None,
                      progress=progress)
    wanted = (range(n) if people == "all" else [0] if people == "main" else [0, people - 1])
    recs = [None] * n
    recs[0] = rec
    for k in wanted:
        if k > 0:
            recs[k] = person_motion(assoc.people[k], rec, robust=robust)
    return PeopleRecovery(recs, assoc, people_report(assoc, recs))
