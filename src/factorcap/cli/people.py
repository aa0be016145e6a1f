"""``recover --people all`` / ``--person N``: several people, one motion file per person (thin).

Files: ``OUT.ext`` holds the main person (or person N), ``OUT_person2.ext``, ... the others, each on
the input's full timeline (frames where the person is absent are missing), all in the main person's
frame and with its cameras (``OUT.cameras.toml``): synchronised files of one marker set each, as
OpenSim, C3D tools and ``factorcap view A.c3d B.c3d --overlay`` read them.
"""

from __future__ import annotations

from pathlib import Path

import click

from ..errors import FactorcapError
from ..io import output_group
from ..io.results import cameras_path, write_cameras, write_json

__all__ = ["person_path", "recover_people_files", "check_people_options", "individual_option"]


def person_path(output: Path, index: int) -> Path:
    """``OUT.ext`` for person 1, ``OUT_personN.ext`` for person N."""
    return output if index == 1 else output.with_name(f"{output.stem}_person{index}{output.suffix}")


def _filtered(motion, lowpass, one_euro):
    from ..filters import butterworth
    from ..filters import one_euro as one_euro_filter

    if lowpass is not None:
        motion = butterworth(motion, lowpass)
    if one_euro is not None:
        motion = one_euro_filter(motion, *one_euro)
    return motion


def recover_people_files(inputs, output: Path, tracks, *, people, model, robust, confidence_threshold,
                         known_length, height, units, up_axis, lowpass=None, one_euro=None,
                         report_path=None, report_html=None, quiet=False):
    """Read every person of ``inputs``, recover them and write one motion file per person.

    ``tracks`` is the single-person reading of the same inputs: its rate and image sizes (from
    ``--rate``, ``--videos`` or ``--image-size``) are used. ``people`` is ``"main"``, ``"all"`` or a
    person number.
    """
    from ..capture import format_report
    from ..capture.people.recover import format_people, recover_people
    from ..io import read_detections, write_motion

    det = read_detections(inputs, rate=tracks.rate, image_sizes=tracks.image_sizes)
    res = recover_people(det, model, people=people, robust=True if robust is None else robust,
                         confidence_threshold=confidence_threshold, known_length=known_length,
                         height=height, units=units, up_axis=up_axis)
    chosen = [k for k, r in enumerate(res.recoveries) if r is not None]
    if isinstance(people, int):
        chosen = [people - 1]
    main = res.recoveries[0]
    report = dict(main.report, people=res.report)
    written = []
    with output_group():
        for n, k in enumerate(chosen):
            motion = _filtered(res.recoveries[k].motion, lowpass, one_euro)
            path = person_path(output, 1 if isinstance(people, int) else k + 1)
            write_motion(motion, path)
            written.append((path, k + 1, motion))
        cam_file = write_cameras(main.cameras, cameras_path(output),
                                 {"units": main.motion.units, "up_axis": up_axis,
                                  "model": main.report.get("model", model)})
        if report_path:
            write_json(report, report_path)
        if report_html:
            from ..view.report import write_report_html

            write_report_html(report, report_html)
    if not quiet:
        click.echo(format_report(main.report))
    click.echo(format_people(res.report))
    for path, k, motion in written:
        click.echo(f"wrote {path} (person {k}, {motion.n_frames} frames, {motion.n_points} points, "
                   f"units {motion.units}, up {motion.up_axis})")
    click.echo(f"wrote {cam_file}")


def check_people_options(people, person, calibration, extra_tracks):
    """The value of ``people`` for :func:`recover_people_files` from the CLI options, or None."""
    if people is None and person is None:
        return None
    if people is not None and person is not None:
        raise FactorcapError("give --people or --person, not both")
    if calibration is not None or extra_tracks:
        raise FactorcapError("--people / --person self-calibrate from the main person; they do not "
                             "take --calibration or --extra-tracks")
    if person is not None and person < 1:
        raise FactorcapError(f"--person counts from 1 (the main person), got {person}")
    return person if person is not None else people


def individual_option(individual, inputs) -> dict:
    """``{"individual": name}`` for DeepLabCut inputs, {} when not given; refused for other inputs."""
    if individual is None:
        return {}
    from ..io import tracks_kind

    kinds = {tracks_kind(p) for p in inputs}
    if kinds != {"deeplabcut"}:
        raise FactorcapError(f"--individual applies to DeepLabCut CSV files; the input is "
                             f"{', '.join(sorted(kinds))}")
    return {"individual": individual}
