"""Capture commands: ``recover``, ``project`` and ``demo``."""

from __future__ import annotations

import math
from dataclasses import replace
from pathlib import Path

import click

from ..errors import FactorcapError, InputError
from ..io import output_group
from ..io.results import cameras_path, write_cameras, write_json

MOTION_SUFFIXES = (".c3d", ".trc", ".csv")
# the up axis each output format's users expect, unless --up says otherwise
FORMAT_UP = {".c3d": "+Z", ".trc": "+Y", ".csv": "+Y"}


def progress_bar(desc: str):
    """A tqdm bar on stderr (hidden when stderr is not a terminal); returns (callback, close)."""
    from tqdm import tqdm

    bar = tqdm(total=1, desc=desc, disable=None, leave=False, unit="step")

    def update(i, n):
        bar.total = n
        bar.n = i + 1
        bar.refresh()

    return update, bar.close


def _check_output(path: Path, suffixes=MOTION_SUFFIXES) -> Path:
    if suffixes and path.suffix.lower() not in suffixes:
        raise InputError(f"output must end in {', '.join(suffixes)}", path)
    if not path.parent.exists():
        raise InputError("output folder does not exist; create it first", path.parent)
    return path


POSE2SIM = {"confidence_threshold": 0.3, "threshold_px": 15.0, "steps": 0,
            "rejection": "subsets", "temporal": False}


@click.command()
@click.argument("tracks", nargs=-1, required=True, type=click.Path(path_type=Path))
@click.option("-o", "--output", required=True, type=click.Path(path_type=Path),
              help="Motion file to write (.c3d, .trc or .csv).")
@click.option("--camera-model", "model", default="auto", show_default=True,
              type=click.Choice(["auto", "weak-perspective", "orthographic", "pinhole"]),
              help="Camera model of the reconstruction; auto fits the affine and the pinhole model "
                   "and keeps the pinhole one where perspective is seen (the report says why).")
@click.option("--calibration", type=click.Path(exists=True, dir_okay=False, path_type=Path),
              help="Use a known calibration (anipose/Pose2Sim TOML) instead of self-calibration.")
@click.option("--rejection", type=click.Choice(["leave-one-out", "subsets", "subsets-max"]),
              default=None, help="With --calibration or --camera-model pinhole: how inconsistent "
                                 "cameras are dropped [default: leave-one-out].")
@click.option("--extra-tracks", multiple=True, type=click.Path(path_type=Path),
              help="With --camera-model pinhole: another recording by the same, unmoved cameras "
                   "(e.g. a static trial), given like TRACKS (repeat the option once per camera "
                   "file or folder, in the same camera order); its detections join the bundle "
                   "adjustment, not the output.")
@click.option("--threshold-px", type=click.FloatRange(min=0, min_open=True), default=None,
              help="With --calibration: reprojection threshold for rejecting a camera (px).")
@click.option("--pose2sim", is_flag=True,
              help="With --calibration: Pose2Sim's triangulation (confidence >= 0.3, subsets under "
                   "15 px, DLT only, no temporal repair) for results comparable with it.")
@click.option("--known-length", nargs=3, type=(str, str, float), default=None,
              metavar="LABEL_A LABEL_B LENGTH", help="Distance between two labels, for a metric scale.")
@click.option("--height", type=float, default=None, help="Height of the marker set, for a metric scale.")
@click.option("--units", default="m", show_default=True, type=click.Choice(["m", "cm", "mm"]),
              help="Units of --known-length / --height and of the output.")
@click.option("--up", "up_axis", default=None, type=click.Choice(["+Y", "+Z"]),
              help="Up axis of the output [default: +Z for C3D, +Y for TRC and CSV].")
@click.option("--flip", is_flag=True, help="Mirror the result (when handedness is unresolved).")
@click.option("--confidence-threshold", default=0.0, show_default=True, type=float,
              help="Ignore detections with a lower confidence; weight the others by it.")
@click.option("--robust/--no-robust", default=None,
              help="Reject observations inconsistent with the other cameras [default: on for "
                   "detector output with confidences, off for marker tracks].")
@click.option("--lowpass", type=click.FloatRange(min=0, min_open=True), default=None, metavar="HZ",
              help="Butterworth low-pass the 3-D result at this cut-off (recorded in the metadata).")
@click.option("--one-euro", nargs=2, type=float, default=None, metavar="MIN_CUTOFF_HZ BETA",
              help="One-euro filter the 3-D result (recorded in the metadata).")
@click.option("--rate", type=click.FloatRange(min=0, min_open=True), default=None,
              help="Frame rate in Hz (for inputs that have none).")
@click.option("--image-size", nargs=2, type=click.IntRange(min=1), default=None, metavar="WIDTH HEIGHT",
              help="Image size of every camera in px (OpenPose and DeepLabCut files have none; the "
                   "pinhole model puts the principal point at the image centre).")
@click.option("--videos", multiple=True, type=click.Path(path_type=Path),
              help="The cameras' videos (repeat once per camera, in camera order, or give one folder "
                   "holding one video per camera): frame rate and image sizes are read from them "
                   "(needs the view extra). --rate and --image-size override them.")
@click.option("--sync", type=click.Choice(["off", "auto", "drift"]), default="off", show_default=True,
              help="Unsynchronised cameras: estimate each camera's time offset against the first "
                   "from the tracks (auto), and its frame-rate ratio (drift); frames outside the "
                   "common interval are dropped. With --calibration, offsets in the file "
                   "(offset_frames / offset_s) are applied when this is off.")
@click.option("--max-offset", type=click.FloatRange(min=0, min_open=True), default=3.0,
              show_default=True, metavar="SECONDS", help="Largest time offset --sync searches.")
@click.option("--report", "report_path", type=click.Path(path_type=Path), help="Write the report as JSON.")
@click.option("--report-html", type=click.Path(path_type=Path), help="Write a visual HTML report.")
@click.option("--quiet", is_flag=True, help="Do not print the report.")
@click.option("--people", type=click.Choice(["main", "all"]), default=None,
              help="Associate every detected person across the cameras; write the main one to "
                   "OUTPUT and, with 'all', the others to OUTPUT_person2, ... (OpenPose, DeepLabCut).")
@click.option("--person", type=int, default=None, help="Like --people, writing person N (1 = main).")
@click.option("--individual", default=None, help="DeepLabCut multi-animal files: the individual to "
                                                  "recover [default: the first].")
def recover_cmd(tracks, output, model, calibration, rejection, extra_tracks, threshold_px, pose2sim,
                known_length, height, units, up_axis, flip, confidence_threshold, robust, lowpass,
                one_euro, rate, image_size, videos, sync, max_offset, report_path, report_html,
                quiet, people, person, individual):
    """Recover a 3-D motion from 2-D tracks of 3 or more uncalibrated cameras.

    TRACKS is one native tracks CSV (frame,camera,point,x,y[,confidence]), or one OpenPose JSON
    folder or DeepLabCut CSV per camera, or one video per camera (or a folder of them): the body
    is then detected first, as by ``factorcap detect`` (the video extra).
    """
    from ..capture import capture

    _check_output(output)
    for side in (report_path, report_html):  # checked before any work: nothing half-written
        if side is not None:
            _check_output(side, ())
    if not 0.0 <= confidence_threshold <= 1.0:
        raise FactorcapError(f"--confidence-threshold must be in [0, 1], got {confidence_threshold}")
    triangulation = dict(POSE2SIM) if pose2sim else {}
    if threshold_px is not None:
        triangulation["threshold_px"] = threshold_px
    if triangulation and calibration is None:
        raise FactorcapError("--pose2sim and --threshold-px apply to --calibration only")
    if rejection and calibration is None and model not in ("pinhole", "auto"):
        raise FactorcapError("--rejection applies to --calibration or the pinhole (or auto) model only")
    if extra_tracks and (model not in ("pinhole", "auto") or calibration is not None):
        raise FactorcapError("--extra-tracks applies to the pinhole (or auto) model without --calibration")
    if rejection and calibration is not None:
        triangulation["rejection"] = rejection
    from .people import check_people_options, recover_people_files

    who = check_people_options(people, person, calibration, extra_tracks)
    tr, extra = _read_recordings(tracks, extra_tracks, rate, image_size, videos, individual)
    if who is not None:
        return recover_people_files(list(tracks), output, tr, people=who, model=model, robust=robust,
                                    confidence_threshold=confidence_threshold, known_length=known_length,
                                    height=height, units=units,
                                    up_axis=up_axis or FORMAT_UP[output.suffix.lower()],
                                    lowpass=lowpass, one_euro=one_euro, report_path=report_path,
                                    report_html=report_html, quiet=quiet)
    cams = offsets = None
    if calibration is not None:
        from ..io.calibration import (calibration_units, match_cameras, read_calibration,
                                      read_camera_offsets)

        in_file = read_calibration(calibration)
        cams = match_cameras(in_file, tr.camera_names, calibration)
        units = calibration_units(calibration)  # the motion is in the calibration's units
        offsets = read_camera_offsets(calibration) if sync == "off" else None
        if offsets is not None:  # file order -> the tracks' camera order
            order = [next(i for i, c in enumerate(in_file) if c is cam) for cam in cams]
            offsets = {k: v[order] for k, v in offsets.items()}
    update, close = progress_bar("recover")
    try:
        rec = capture(tr, model=model, calibration=cams, robust=robust,
                      confidence_threshold=confidence_threshold, flip=flip, known_length=known_length,
                      height=height, units=units, up_axis=up_axis or FORMAT_UP[output.suffix.lower()],
                      extra_tracks=extra, rejection=rejection or "leave-one-out",
                      triangulation=triangulation or None, progress=update, sync=sync,
                      max_offset=max_offset, offsets=offsets)
    finally:
        close()
    rec = _filtered(rec, lowpass, one_euro)
    _write_recovery(rec, output, report_path, report_html, rec.report.get("model", model))
    if not quiet:
        _print_report(rec.report)
    click.echo(f"wrote {output} ({rec.motion.n_frames} frames, {rec.motion.n_points} points, units "
               f"{rec.motion.units}, up {rec.motion.up_axis}) and {cameras_path(output)}")


def _read_recordings(tracks, extra_tracks, rate, image_size, videos, individual=None):
    """The tracks (and the extra recordings), with the rate and image sizes the options or videos give."""
    from ..detect import detect_videos, is_video_input
    from ..io import read_tracks
    from .people import individual_option

    options = {"rate": rate} if rate else {}
    if is_video_input(tracks):  # videos in: detect first (the video extra; cached)
        tr = detect_videos(list(tracks))
        tr = replace(tr, rate=rate) if rate else tr
    else:
        options.update(individual_option(individual, tracks))
        tr = read_tracks(list(tracks), **options)
    extra = read_tracks(list(extra_tracks), **options) if extra_tracks else None
    sizes = None
    if not videos and not image_size and tr.image_sizes is None and not is_video_input(tracks):
        videos = _videos_beside(tracks, tr.n_cameras)
    if videos:
        from ..io.video import videos_info

        video_rate, sizes, files = videos_info(videos, tr.n_cameras)
        note = (f"{video_rate:g} Hz and image sizes " + ", ".join(f"{int(w)}x{int(h)}" for w, h in sizes)
                + " from " + ", ".join(f.name for f in files))
        if not rate:  # the videos' rate replaces an assumed one
            tr, extra = (None if t is None else replace(
                t, rate=video_rate, metadata={k: v for k, v in t.metadata.items() if k != "rate_assumed"})
                for t in (tr, extra))
        tr.metadata["from_videos"] = note
    if image_size:
        sizes = [tuple(image_size)] * tr.n_cameras
    if sizes is not None:
        tr, extra = (None if t is None else replace(t, image_sizes=[tuple(v) for v in sizes])
                     for t in (tr, extra))
    return tr, extra


def _videos_beside(tracks, n_cameras):
    """The cameras' videos beside their track files (Pose2Sim's TRIAL/videos), said on stderr; or ()."""
    from ..io.video import videos_beside, videos_info

    found = videos_beside(tracks) if len(tracks) == n_cameras else None
    if not found:
        return ()
    try:
        videos_info(found, n_cameras)
    except InputError as e:
        click.echo(f"factorcap: warning: videos beside the tracks not used for the image sizes: {e}",
                   err=True)
        return ()
    folders = sorted({str(f.parent) for f in found})
    click.echo(f"factorcap: note: image sizes and rate from the videos beside the tracks ({', '.join(folders)}: "
               + ", ".join(f.name for f in found) + "; --image-size or --videos override them)", err=True)
    return found


def _filtered(rec, lowpass, one_euro):
    """The recovery with its motion low-pass or one-euro filtered (recorded in metadata and report)."""
    if lowpass is None and one_euro is None:
        return rec
    from dataclasses import replace as _replace

    from ..filters import butterworth
    from ..filters import one_euro as one_euro_filter

    motion = rec.motion
    if lowpass is not None:
        motion = butterworth(motion, lowpass)
    if one_euro is not None:
        motion = one_euro_filter(motion, *one_euro)
    return _replace(rec, motion=motion, report=dict(rec.report, filters=motion.metadata["filters"]))


def _write_recovery(rec, output, report_path, report_html, model):
    """The motion, its cameras and reports: together, or none (atomic writes)."""
    from ..io import write_motion

    with output_group():
        write_motion(rec.motion, output)
        write_cameras(rec.cameras, cameras_path(output),
                      {"units": rec.motion.units, "up_axis": rec.motion.up_axis, "model": model},
                      rec.report.get("sync"))
        if report_path:
            write_json(rec.report, report_path)
        if report_html:
            from ..view.report import write_report_html

            write_report_html(rec.report, report_html)


def _print_report(report):
    from ..capture import format_report

    for key, value in report.get("input", {}).items():
        click.echo(f"input {key.replace('_', ' ')}: {value}")
    click.echo(format_report(report))


@click.command()
@click.argument("motion_file", type=click.Path(exists=True, dir_okay=False, path_type=Path))
@click.option("-o", "--output", required=True, type=click.Path(path_type=Path),
              help="Tracks CSV to write (frame,camera,point,x,y).")
@click.option("--cameras", "n_cameras", default=3, show_default=True, type=click.IntRange(1, 64))
@click.option("--model", default="perspective", show_default=True,
              type=click.Choice(["orthographic", "weak-perspective", "perspective"]))
@click.option("--noise", default=1.0, show_default=True, type=click.FloatRange(0), help="Pixel noise SD.")
@click.option("--missing", default=0.0, show_default=True, type=click.FloatRange(0, 0.99),
              help="Fraction of observations dropped at random.")
@click.option("--gaps", default=0.0, show_default=True, type=click.FloatRange(0, 0.99),
              help="Fraction of observations removed as occlusion gaps.")
@click.option("--distance", nargs=2, type=float, default=(3.0, 6.0), show_default=True,
              help="Camera distance range (m).")
@click.option("--focal", nargs=2, type=float, default=(1000.0, 1500.0), show_default=True,
              help="Focal length range (px).")
@click.option("--seed", default=0, show_default=True, type=int)
@click.option("--offsets", default=None, metavar="S1,S2,...",
              help="Unsynchronised cameras: the motion's instant (s) at each camera's frame 0, "
                   "comma-separated, one per camera (e.g. 0,0.37,-0.52).")
@click.option("--rates", default=None, metavar="R1,R2,...",
              help="Each camera's frame rate over the motion's, comma-separated (e.g. 1,1.001,0.999).")
def project_cmd(motion_file, output, n_cameras, model, noise, missing, gaps, distance, focal, seed,
                offsets, rates):
    """Film a 3-D motion with virtual cameras: plan a camera set-up, or make test data.

    Writes the tracks CSV and the true cameras next to it (TRACKS.cameras.toml).
    """
    from ..io import read_motion, write_tracks
    from ..synth import make_scene

    _check_output(output, (".csv",))
    motion = read_motion(motion_file)
    if motion.units == "unknown":
        raise InputError("the motion has no metric units; virtual cameras need them "
                         "(convert it with a known scale first)", motion_file)
    scene = make_scene(motion, n_cameras, model, noise_px=noise, missing=missing, gaps=gaps,
                       seed=seed, distance=tuple(distance), focal=tuple(focal),
                       offsets=_per_camera(offsets, "--offsets", n_cameras),
                       rates=_per_camera(rates, "--rates", n_cameras, positive=True))
    with output_group():
        write_tracks(scene.tracks, output)
        cam_file = write_cameras(scene.rig, cameras_path(output),
                                 {"units": "m", "up_axis": "+Y", "model": model, "truth": True})
    seen = scene.tracks.observed.mean()
    click.echo(f"wrote {output}: {n_cameras} {model} cameras, {scene.tracks.n_frames} frames, "
               f"{scene.tracks.n_points} points, {100 * seen:.1f} % of observations present; "
               f"true cameras in {cam_file}")


def _per_camera(text, option, n_cameras, positive=False):
    """``"a,b,c"`` -> list of n_cameras floats (None stays None); nonsense refused."""
    if text is None:
        return None
    try:
        values = [float(v) for v in text.split(",")]
    except ValueError:
        raise FactorcapError(f"{option} must be comma-separated numbers, got {text!r}") from None
    if len(values) != n_cameras:
        raise FactorcapError(f"{option} needs one value per camera ({n_cameras}), got {len(values)}")
    if not all(math.isfinite(v) and (v > 0 or not positive) for v in values):
        raise FactorcapError(f"{option} values must be finite" + (" and positive" if positive else "")
                             + f", got {text!r}")
    return values


def register(group: click.Group) -> None:
    group.add_command(recover_cmd, "recover")
    group.add_command(project_cmd, "project")
    from .demo import demo_cmd

    group.add_command(demo_cmd, "demo")
