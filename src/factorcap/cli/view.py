"""``factorcap view``, ``render`` and ``report``: looking at motions and recoveries (thin CLI)."""

from __future__ import annotations

import json
import sys
from pathlib import Path

import click

from ..errors import InputError

__all__ = ["register"]


def _frame_range(text):
    from ..compose.plan import parse_range

    return None if text is None else parse_range(text, "--frames")


def _size(text):
    try:
        w, h = text.lower().split("x")
        return int(w), int(h)
    except ValueError:
        raise InputError(f"--size must look like WIDTHxHEIGHT (e.g. 640x480), got {text!r}") from None


def _read(paths, frames=None):
    from ..io import read_motion

    motions = []
    for p in paths:
        m = read_motion(p)
        m.metadata.setdefault("name", Path(p).stem)
        if frames is not None:
            m = m.frames(*frames)
        motions.append(m)
    return motions


def _provenance(paths, motions, files):
    """Per-frame records: given files, else ``<motion>.provenance.json`` beside each motion."""
    if files and len(files) != len(paths):
        raise InputError(f"give one --provenance file per motion ({len(paths)}), got {len(files)}")
    out = []
    for i, p in enumerate(paths):
        f = Path(files[i]) if files else Path(str(p) + ".provenance.json")
        if not files and not f.exists():
            f = Path(p).with_suffix(".provenance.json")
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


def register(group: click.Group) -> None:
    """Add the ``view``, ``render`` and ``report`` commands to ``group``."""

    @group.command("view")
    @click.argument("motions", nargs=-1, required=True, type=click.Path(dir_okay=False))
    @click.option("-o", "--output", type=click.Path(dir_okay=False),
                  help="HTML file to write (default: a temporary file).")
    @click.option("--no-open", is_flag=True, help="Do not open the page in a browser.")
    @click.option("--overlay", is_flag=True, help="Overlay the motions instead of side by side.")
    @click.option("--frames", help="Show frames START:STOP only.")
    @click.option("--provenance", multiple=True, type=click.Path(dir_okay=False),
                  help="Per-frame provenance JSON of a composed motion (one per motion); default "
                       "MOTION.provenance.json when present.")
    @click.option("--segments", type=click.Path(dir_okay=False),
                  help="TOML/JSON file defining body segments for an unknown marker set.")
    @click.option("--max-frames", type=int, default=20_000, show_default=True,
                  help="Longer motions are decimated (and the page says so).")
    def view_cmd(motions, output, no_open, overlay, frames, provenance, segments, max_frames):
        """Write a self-contained HTML viewer of MOTION(s) (body as planes) and open it."""
        from ..view.segments import load_segments_file
        from ..view.html import write_viewer_html

        ms = _read(motions, _frame_range(frames))
        prov = _provenance(motions, ms, provenance) if frames is None else [None] * len(ms)
        segs = load_segments_file(segments) if segments else None
        if output is None:
            import tempfile

            output = Path(tempfile.gettempdir()) / f"factorcap-view-{Path(motions[0]).stem}.html"
        scene = write_viewer_html(ms, output, provenance=prov,
                                  layout="overlay" if overlay else "side", max_frames=max_frames,
                                  segments=segs)
        for note in scene.notes:
            click.echo(f"factorcap: note: {note}", err=True)
        click.echo(f"wrote {output} ({Path(output).stat().st_size / 1e6:.1f} MB)")
        if not no_open:
            import webbrowser

            webbrowser.open(Path(output).resolve().as_uri())

    @group.command("render")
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
    @click.option("--no-markers", is_flag=True, help="Draw the planes only.")
    @click.option("--segments", type=click.Path(dir_okay=False),
                  help="TOML/JSON file defining body segments for an unknown marker set.")
    @click.option("--poses", type=int, help="PNG only: N evenly spaced poses side by side.")
    def render_cmd(motions, output, frames, azimuth, elevation, size, fps, step, overlay,
                   no_markers, segments, poses):
        """Render MOTION(s) as planes to a video (mp4, gif) or a still (png), headless."""
        from tqdm import tqdm

        from ..view.segments import load_segments_file
        from ..view.render import render, render_filmstrip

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

    @group.command("report")
    @click.argument("recovery", type=click.Path(dir_okay=False))
    @click.option("-o", "--output", required=True, type=click.Path(dir_okay=False),
                  help="REPORT.html to write.")
    def report_cmd(recovery, output):
        """Write a visual quality report (HTML) of a recovery from its report JSON."""
        from ..view.report import verdict, write_report_html

        from ..io.results import read_report

        data = read_report(recovery)
        write_report_html(data, output)
        level, sentences = verdict(data)
        click.echo(f"{level}: " + ("; ".join(sentences[:3]) or "no findings"))
        click.echo(f"wrote {output}")
