"""``factorcap connect``, ``compose``, ``fill`` and ``library add|list|show|remove``: thin layers over
:mod:`factorcap.compose` and :mod:`factorcap.library`."""

from __future__ import annotations

import os
from pathlib import Path

import click

from ..errors import InputError
from .motion_options import all_points_option

__all__ = ["register"]

_LIB_HELP = "Library folder (default: $FACTORCAP_LIBRARY or ./factorcap-library)."


def _library(path, create=True):
    from ..library import Library

    root = path or os.environ.get("FACTORCAP_LIBRARY") or "factorcap-library"
    return Library(root, create=create)


def _borrow_sources(library):
    from ..compose.borrow import LibrarySources

    return LibrarySources.from_library(library)


def _summary(composed, out, side):
    m = composed.motion
    n_tr = sum(1 for s in composed.segments if s["kind"] == "transition")
    mirrored = [s["name"] for s in composed.segments if s.get("mirrored")]
    heading = [s["name"] for s in composed.segments
               if not s.get("placement", {}).get("heading_check", {}).get("agree", True)]
    dropped = sorted({x for s in composed.segments for x in s.get("dropped_labels", [])})
    click.echo(f"{out}: {m.n_frames} frames x {m.n_points} points, {m.rate:g} Hz, units={m.units}; "
               f"{len(composed.segments) - n_tr} primitives, {n_tr} transitions; record in {side}"
               + (f"; mirrored input fixed: {', '.join(mirrored)}" if mirrored else ""))
    if heading:
        click.echo(f"warning: placement disagrees with the previous motion's heading or direction of travel "
                   f"for {', '.join(heading)} (see placement.heading_check in {side})", err=True)
    if dropped:
        click.echo(f"note: {len(dropped)} points not in every motion (other skeleton or not markers) left "
                   f"out: {', '.join(dropped[:8])}{' ...' if len(dropped) > 8 else ''}", err=True)


def _label_map(path):
    from ..compose import read_label_mapping

    return None if path is None else read_label_mapping(path)


@click.command("connect")
@click.argument("motions", nargs=-1, required=True, type=click.Path(dir_okay=False, path_type=Path))
@click.option("-o", "--output", required=True, type=click.Path(dir_okay=False, path_type=Path),
              help="Output motion (.c3d .trc .csv .bvh .glb); a .provenance.json side file is written beside it.")
@click.option("--transition", type=click.Choice(["auto", "quintic", "hermite", "linear", "crossfade", "none"]),
              default="auto", show_default=True,
              help="How consecutive motions are joined (auto: the blend of bridges that best rebuilds held-out frames).")
@click.option("--length", default=None, help="Transition frames, or 'auto' (default 0.1 s).")
@click.option("--map", "mapping", type=click.Path(dir_okay=False, path_type=Path), default=None,
              help="Label mapping file (.toml .json .csv: old -> new).")
@click.option("--resample", is_flag=True, help="Resample motions whose rate differs from the first's.")
@click.option("--up-only", is_flag=True, help="Align by turning about the up axis only.")
@click.option("--library", "lib", default=None, type=click.Path(path_type=Path),
              help="Primitive library folder whose motions the auto transition may borrow a bridge from "
                   "(used only where that rebuilds frames held out of the clips best).")
@all_points_option
def connect_cmd(motions, output, transition, length, mapping, resample, up_only, lib, all_points):
    """Connect MOTIONS (two or more files) one after another into OUTPUT."""
    from ..compose import connect
    from ..compose.output import write_composed
    from ..io import read_motion

    if len(motions) < 2:
        raise InputError("connect needs at least two motion files")
    auto = length == "auto"
    try:
        n = None if length is None or auto else int(length)
    except ValueError:
        raise InputError(f"--length must be a number of frames or 'auto', got {length!r}") from None
    library = _borrow_sources(_library(lib, create=False)) if lib is not None else None
    ms = [read_motion(p, all_points=all_points) for p in motions]
    composed = connect(ms, transition, n, names=[p.stem for p in motions], label_map=_label_map(mapping),
                       resample_rates=resample, up_only=up_only,
                       auto_window=int(round(0.25 * ms[0].rate)) if auto else None, library=library)
    _summary(composed, *write_composed(composed, output))


@click.command("compose")
@click.argument("plan", type=click.Path(dir_okay=False, path_type=Path))
@click.option("-o", "--output", required=True, type=click.Path(dir_okay=False, path_type=Path),
              help="Output motion (.c3d .trc .csv .bvh .glb); a .provenance.json side file is written beside it.")
@click.option("--library", "lib", default=None, help=_LIB_HELP)
@click.option("--map", "mapping", type=click.Path(dir_okay=False, path_type=Path), default=None,
              help="Label mapping file (.toml .json .csv: old -> new).")
@click.option("--resample", is_flag=True, help="Resample primitives whose rate differs from the first's.")
@click.option("--up-only", is_flag=True, help="Align by turning about the up axis only.")
@click.option("--borrow", is_flag=True,
              help="Let auto transitions borrow bridges from the library's motions (used only where that "
                   "rebuilds frames held out of the clips best).")
def compose_cmd(plan, output, lib, mapping, resample, up_only, borrow):
    """Compose the primitives listed in PLAN (TOML) into OUTPUT."""
    from ..compose.output import write_composed
    from ..compose.plan import read_plan, run_plan
    from ..io import read_motion

    items = read_plan(plan)
    library = [None]

    def load(item):
        if item.is_file:
            if not Path(item.source).exists():
                raise InputError(f"plan {plan} names a file that does not exist", item.source)
            return read_motion(item.source)
        if library[0] is None:
            library[0] = _library(lib)
        return library[0].load(item.source)

    sources = _borrow_sources(_library(lib, create=False)) if borrow else None
    composed = run_plan(items, load, label_map=_label_map(mapping), resample_rates=resample,
                        up_only=up_only, library=sources)
    _summary(composed, *write_composed(composed, output))


@click.command("fill")
@click.argument("motion", type=click.Path(dir_okay=False, path_type=Path))
@click.option("-o", "--output", required=True, type=click.Path(dir_okay=False, path_type=Path),
              help="Filled motion (.c3d .trc .csv); a .fill.json report of every filled sample beside it.")
@click.option("--max-gap", type=click.IntRange(min=1), default=None,
              help="Leave gaps longer than this many frames unfilled.")
@all_points_option
def fill_cmd(motion, output, max_gap, all_points):
    """Fill the gaps of MOTION; report every filled sample.

    A neighbour-based fill is used for a gap only when it rebuilds held-out stretches of the same
    point better than plain interpolation; points not on the body (a BVH root, joint centres, model
    outputs) are never neighbours."""
    from ..compose.fill import fill_motion, write_filled
    from ..io import read_motion

    filled, report = fill_motion(read_motion(motion, all_points=all_points), max_gap=max_gap)
    path, side = write_filled(filled, report, output)
    methods = ", ".join(f"{k} {v}" for k, v in sorted(report["methods"].items())) or "none"
    click.echo(f"{path}: {report['n_filled']} of {report['n_missing']} missing samples filled in "
               f"{len(report['gaps'])} gaps ({methods}); report in {side}")


@click.group("library")
def library_group():
    """The primitive library: a folder of C3D files with an SQLite index."""


@library_group.command("add")
@click.argument("motion", type=click.Path(dir_okay=False, path_type=Path))
@click.option("--name", default=None, help="Primitive name (default: the file's stem).")
@click.option("--tags", default="", help="Comma-separated tags.")
@click.option("--frames", default=None, help="Cut frames A:B (stop exclusive) out of a longer take.")
@click.option("--replace", is_flag=True, help="Replace a primitive of the same name.")
@click.option("--library", "lib", default=None, help=_LIB_HELP)
@all_points_option
def library_add(motion, name, tags, frames, replace, lib, all_points):
    """Add MOTION (any motion format) to the library."""
    from ..ranges import parse_range
    from ..io import read_motion

    m = read_motion(motion, all_points=all_points)
    if frames:
        a, b = parse_range(frames, "--frames")
        if b > m.n_frames:
            raise InputError(f"--frames {a}:{b} is outside the {m.n_frames} frames", motion)
        m = m.frames(a, b)
    e = _library(lib).add(m, name or motion.stem, [t.strip() for t in tags.split(",") if t.strip()],
                          source=f"{motion}" + (f"[{frames}]" if frames else ""), replace=replace)
    click.echo(f"added {e.name}: {e.n_frames} frames x {len(e.labels)} points, {e.rate:g} Hz, "
               f"units={e.units}")


@library_group.command("list")
@click.option("--tag", default=None, help="Only primitives with this tag.")
@click.option("--library", "lib", default=None, help=_LIB_HELP)
def library_list(tag, lib):
    """List the primitives (a file deleted behind the index is shown as MISSING)."""
    L = _library(lib, create=False)
    if L.recovered:
        click.echo("note: the index was corrupt and has been rebuilt from the files", err=True)
    for e in L.list(tag):
        flag = "" if e.status == "ok" else f"  {e.status.upper()}"
        click.echo(f"{e.name}\t{e.n_frames} frames\t{e.rate:g} Hz\t{e.units}\t{','.join(e.tags)}{flag}")


@library_group.command("show")
@click.argument("name")
@click.option("--library", "lib", default=None, help=_LIB_HELP)
def library_show(name, lib):
    """Show one primitive's record."""
    e = _library(lib, create=False).get(name)
    for k in ("name", "tags", "n_frames", "rate", "units", "up_axis", "source", "file", "checksum",
              "status"):
        v = getattr(e, k)
        click.echo(f"{k}: {', '.join(v) if isinstance(v, list) else v}")
    click.echo(f"labels: {', '.join(e.labels)}")


@library_group.command("remove")
@click.argument("name")
@click.option("--library", "lib", default=None, help=_LIB_HELP)
def library_remove(name, lib):
    """Remove a primitive and its files."""
    _library(lib, create=False).remove(name)
    click.echo(f"removed {name}")


def register(group: click.Group) -> None:
    """Add ``connect``, ``compose`` and ``library`` to the ``factorcap`` command group."""
    group.add_command(connect_cmd)
    group.add_command(compose_cmd)
    group.add_command(fill_cmd)
    group.add_command(library_group)
