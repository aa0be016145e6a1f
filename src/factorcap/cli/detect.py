"""The ``detect`` command: the body's keypoints in each camera's video, written as 2-D tracks."""

from __future__ import annotations

from pathlib import Path

import click

from ..errors import InputError


def parse_span(ctx, param, value):
    """``A:B`` -> (A, B), frames A <= f < B (either side may be empty: ``:B``, ``A:``)."""
    if value is None:
        return None
    first, sep, stop = value.partition(":")
    try:
        span = (int(first) if first.strip() else 0, int(stop) if stop.strip() else None)
    except ValueError:
        span = None
    if not sep or span is None or span[0] < 0 or (span[1] is not None and span[1] <= span[0]):
        raise click.BadParameter(f"{value!r} is not a frame span A:B with 0 <= A < B")
    return span


@click.command()
@click.argument("videos", nargs=-1, required=True, type=click.Path(path_type=Path))
@click.option("-o", "--output", required=True, type=click.Path(path_type=Path),
              help="Tracks to write: a .csv (native tracks CSV) or a folder (OpenPose-style JSON, "
                   "one <camera>_json folder per camera).")
@click.option("--model", default="blazepose", show_default=True, type=click.Choice(["blazepose"]),
              help="Detector: BlazePose full (33 keypoints, one person; weights in the mediapipe "
                   "wheel).")
@click.option("--every", default=1, show_default=True, type=click.IntRange(1),
              help="Detect every N-th frame (the tracks' rate is the videos' / N).")
@click.option("--frames", callback=parse_span, metavar="A:B",
              help="Only frames A <= f < B of every video (from 0).")
@click.option("--cache", "cache_dir", type=click.Path(file_okay=False, path_type=Path),
              help="Folder of the detection cache [default: $FACTORCAP_CACHE/detect or "
                   "~/.cache/factorcap/detect].")
@click.option("--no-cache", is_flag=True, help="Keep no detections (every run detects again).")
def detect_cmd(videos, output, model, every, frames, cache_dir, no_cache):
    """Detect the body's keypoints in each camera's video (VIDEO... one per camera, in camera
    order, or one folder of them), and write them as 2-D tracks with the videos' frame rate and
    image sizes. An interrupted run resumes from the cache; a second run detects nothing."""
    from ..detect import detect_videos
    from ..detect.cache import default_cache_dir
    from ..io import write_tracks
    from ..io.openpose import write_openpose

    as_csv = output.suffix.lower() == ".csv"
    if not output.parent.is_dir():
        raise InputError("output folder does not exist; create it first", output.parent)
    if as_csv and output.is_dir():
        raise InputError("is a folder; give a .csv file name, or a folder without .csv", output)
    if not as_csv and output.exists() and not output.is_dir():
        raise InputError("exists and is not a folder; give a .csv file or a folder for OpenPose "
                         "JSON", output)
    cache = None if no_cache else (cache_dir or default_cache_dir())
    tracks = detect_videos(list(videos), model=model, every=every, frames=frames,
                           cache_dir=cache)
    written = write_tracks(tracks, output) if as_csv else write_openpose(tracks, output)
    for name, seen in tracks.metadata["person_in_frames"].items():
        click.echo(f"{name}: a person in {seen} frames")
    click.echo(f"detections: {tracks.metadata['from_videos']}; cache: {cache or 'none'}")
    what = output if as_csv else f"{output} ({len(written)} camera folders)"
    click.echo(f"wrote {what}: {tracks.n_cameras} cameras, {tracks.n_frames} frames, "
               f"{tracks.n_points} keypoints ({tracks.metadata['model']}) at {tracks.rate:g} Hz")


def register(group: click.Group) -> None:
    group.add_command(detect_cmd, "detect")
