"""``factorcap view``, ``render`` and ``report``: looking at motions and recoveries (thin CLI)."""

from __future__ import annotations

import json
import sys
from pathlib import Path

import click

from ..errors import InputError
from ..ranges import parse_range

__all__ = ["register", "view_cmd", "render_cmd", "report_cmd"]

_SEGMENTS_HELP = "TOML/JSON file defining body segments for an unknown marker set."


def _frame_range(text):
    return None if text is None else parse_range(text, "--frames")


def _size(text):
    try:
        w, h = text.lower().split("x")
        return int(w), int(h)
    except ValueError:
        raise InputError(f"--size must look like WIDTHxHEIGHT (e.g. 640x480), got {text!r}") from None


def _read(paths, frames=None):
    """Read motion files with a progress bar on stderr (bytes of the files read so far)."""
    from ..io import read_motion
    from .progress import file_progress

    motions = []
    with file_progress(paths, "read") as done:
        for p in paths:
            m = read_motion(p)
            done(p)
            m.metadata.setdefault("name", Path(p).stem)
            if frames is not None:
                if frames[1] > m.n_frames:
                    raise InputError(f"--frames {frames[0]}:{frames[1]} is outside the "
                                     f"{m.n_frames} frames", p)
                m = m.frames(*frames)
            motions.append(m)
    return motions


def _provenance(paths, files):
    """Provenance records: given files, else ``<motion>.provenance.json`` beside each motion."""
    if files and len(files) != len(paths):
        raise InputError(f"give one --provenance file per motion ({len(paths)}), got {len(files)}")
    out = []
    for i, p in enumerate(paths):
        f = Path(files[i]) if files else Path(str(p) + ".provenance.json")
        if not files and not f.exists():
            f = Path(p).with_name(Path(p).stem + ".provenance.json")
        if not f.exists():
            if files:
                raise InputError("provenance file not found", f)
            out.append(None)
            continue
        try:
            out.append(json.loads(f.read_text(encoding="utf-8")))
        except (OSError, ValueError) as e:
            raise InputError(f"cannot read provenance JSON: {e}", f) from None
    return out


def _side_files(paths, given, what, default):
    """One file per motion: the given ones, else ``default(motion)`` when it exists (else None)."""
    if given and len(given) != len(paths):
        raise InputError(f"give one --{what} file per motion ({len(paths)}), got {len(given)}")
    if given:
        return [Path(g) for g in given]
    return [f if f.exists() else None for f in (default(Path(p)) for p in paths)]


@click.command("view")
@click.argument("motions", nargs=-1, required=True, type=click.Path(dir_okay=False))
@click.option("-o", "--output", type=click.Path(dir_okay=False),
              help="HTML file to write (default: a temporary file).")
@click.option("--no-open", is_flag=True, help="Do not open the page in a browser.")
@click.option("--overlay", is_flag=True, help="Overlay the motions instead of side by side.")
@click.option("--frames", help="Show frames START:STOP only.")
@click.option("--provenance", multiple=True, type=click.Path(dir_okay=False),
              help="Provenance JSON of a composed motion (one per motion); default "
                   "MOTION.provenance.json when present.")
@click.option("--cameras", multiple=True, type=click.Path(dir_okay=False),
              help="Cameras TOML (affine or pinhole; one per motion) drawn as frusta; default "
                   "MOTION.cameras.toml when present (recover writes it).")
@click.option("--tracks", multiple=True, type=click.Path(),
              help="2-D tracks the motion was recovered from (as given to recover), shown in the "
                   "camera view against the reprojected points. Repeat for one file per camera.")
@click.option("--videos", multiple=True, type=click.Path(),
              help="One video per camera (in camera order) shown behind the camera view.")
@click.option("--segments", type=click.Path(dir_okay=False), help=_SEGMENTS_HELP)
@click.option("--max-frames", type=int, default=20_000, show_default=True,
              help="Longer motions are decimated (and the page says so).")
def view_cmd(motions, output, no_open, overlay, frames, provenance, cameras, tracks, videos,
             segments, max_frames):
    """Write a self-contained HTML viewer of MOTION(s) (body as solids) and open it."""
    from ..io.results import cameras_path
    from ..view.html import write_viewer_html
    from ..io.segments_file import load_segments_file
    from ..view.cameras import read_cameras, read_view_tracks, read_video_frames
    from . import progress

    ms = _read(motions, _frame_range(frames))
    prov = _provenance(motions, provenance) if frames is None else [None] * len(ms)
    cams = [None if f is None else read_cameras(f)
            for f in _side_files(motions, cameras, "cameras", cameras_path)]
    tr = read_view_tracks(tracks, _frame_range(frames)) if tracks else None
    vid = read_video_frames(videos, frames=_frame_range(frames)) if videos else None
    if output is None:
        import tempfile

        output = Path(tempfile.gettempdir()) / f"factorcap-view-{Path(motions[0]).stem}.html"
    if progress.total_bytes(motions) >= progress.BIG_FILES:  # the read showed a bar
        shape = ", ".join(f"{m.n_frames} x {m.n_points}" for m in ms)
        click.echo(f"factorcap: building the page ({shape} frames x points) ...", err=True)
    scene = write_viewer_html(ms, output, provenance=prov, layout="overlay" if overlay else "side",
                              max_frames=max_frames,
                              segments=load_segments_file(segments) if segments else None,
                              cameras=cams, tracks=tr, videos=vid)
    for note in scene.notes:
        click.echo(f"factorcap: note: {note}", err=True)
    click.echo(f"wrote {output} ({Path(output).stat().st_size / 1e6:.1f} MB)")
    if not no_open:
        import webbrowser

        webbrowser.open(Path(output).resolve().as_uri())


@click.command("render")
@click.argument("motions", nargs=-1, required=True, type=click.Path(dir_okay=False))
@click.option("-o", "--output", required=True, type=click.Path(dir_okay=False),
              help="OUT.mp4, OUT.gif or OUT.png.")
@click.option("--frames", help="Frame range START:STOP of the first motion (PNG: START only).")
@click.option("--azimuth", type=float, help="Eye angle about the up axis, degrees "
                                            "(default: 35 degrees off the body's front).")
@click.option("--elevation", type=float, default=12.0, show_default=True,
              help="Eye angle above the floor, degrees.")
@click.option("--size", default="640x480", show_default=True, help="WIDTHxHEIGHT in pixels.")
@click.option("--fps", type=float, help="Video frame rate (default: real time, <= 60 fps).")
@click.option("--step", type=int, help="Draw every N-th frame.")
@click.option("--overlay", is_flag=True, help="Overlay several motions instead of side by side.")
@click.option("--no-markers", is_flag=True, help="Draw the body solids only.")
@click.option("--segments", type=click.Path(dir_okay=False), help=_SEGMENTS_HELP)
@click.option("--poses", type=int, help="PNG only: N evenly spaced poses side by side.")
def render_cmd(motions, output, frames, azimuth, elevation, size, fps, step, overlay,
               no_markers, segments, poses):
    """Render MOTION(s) as solids to a video (mp4, gif) or a still (png), headless."""
    from tqdm import tqdm

    from ..view.render import render, render_filmstrip
    from ..io.segments_file import load_segments_file

    ms = _read(motions)
    segs = load_segments_file(segments) if segments else None
    if poses:
        if not str(output).lower().endswith(".png") or len(ms) != 1:
            raise InputError("--poses makes a PNG still of one motion; give one MOTION and "
                             "-o OUT.png")
        n = render_filmstrip(ms[0], output, n_poses=poses, frames=_frame_range(frames),
                             size=_size(size), azimuth=azimuth, elevation=elevation,
                             markers=not no_markers, segments=segs)
        click.echo(f"wrote {output} ({n} poses)")
        return
    with tqdm(desc="render", unit="frame", disable=not sys.stderr.isatty(),
              file=sys.stderr) as bar:
        n = render(ms, output, frames=_frame_range(frames), azimuth=azimuth,
                   elevation=elevation, size=_size(size), fps=fps, step=step,
                   layout="overlay" if overlay else "side", markers=not no_markers,
                   segments=segs, progress=lambda k: bar.update(1))
    click.echo(f"wrote {output} ({n} image{'s' if n != 1 else ''})")


@click.command("report")
@click.argument("recovery", type=click.Path(dir_okay=False))
@click.option("-o", "--output", required=True, type=click.Path(dir_okay=False),
              help="REPORT.html to write.")
def report_cmd(recovery, output):
    """Write a visual quality report (HTML) of a recovery from its report JSON."""
    from ..io.results import read_report
    from ..view.report import verdict, write_report_html

    data = read_report(recovery)
    write_report_html(data, output)
    level, sentences = verdict(data)
    click.echo(f"{level}: " + ("; ".join(sentences[:3]) or "no findings"))
    click.echo(f"wrote {output}")


def register(group: click.Group) -> None:
    """Add the ``view``, ``render`` and ``report`` commands to ``group``."""
    group.add_command(view_cmd, "view")
    group.add_command(render_cmd, "render")
    group.add_command(report_cmd, "report")
