"""``factorcap convert``: motion files between formats (thin layer over :mod:`factorcap.io`)."""

from __future__ import annotations

from pathlib import Path

import click

from ..errors import InputError
from ..io import read_motion, write_motion

__all__ = ["register"]


@click.command("convert")
@click.argument("src", type=click.Path(dir_okay=False, path_type=Path))
@click.argument("dst", type=click.Path(dir_okay=False, path_type=Path))
@click.option("--units", type=click.Choice(["mm", "m", "cm"]), default=None,
              help="Convert to these units (default: keep the input's).")
@click.option("--up", "up_axis", type=click.Choice(["+Y", "+Z"]), default=None,
              help="Rotate so that this axis points up (default: keep the input's).")
def convert(src: Path, dst: Path, units: str | None, up_axis: str | None):
    """Convert motion SRC (.c3d .trc .bvh .csv) to DST (.c3d .trc .csv)."""
    if src.resolve() == dst.resolve():
        raise InputError("output would overwrite the input; choose another name", dst)
    motion = read_motion(src)
    out = write_motion(motion, dst, units=units, up_axis=up_axis)
    n_missing = int(motion.missing.sum())
    click.echo(f"{out}: {motion.n_frames} frames x {motion.n_points} points, "
               f"{motion.rate:g} Hz, units={units or motion.units}, up={up_axis or motion.up_axis}"
               + (f", {n_missing} missing samples kept as missing" if n_missing else ""))
    dropped = [f"{n} {what.replace('_', ' ')}" for what, n in
               motion.metadata.get("c3d_not_read", {}).items()]
    outputs = motion.metadata.get("model_outputs_left_out", [])
    if outputs:
        dropped.append(f"{len(outputs)} model outputs ({', '.join(outputs[:5])}"
                       + (", ..." if len(outputs) > 5 else "") + ")")
    if dropped:
        click.echo(f"not carried over from {src.name}: " + ", ".join(dropped))


def register(group: click.Group) -> None:
    """Add the format commands to the ``factorcap`` command group."""
    group.add_command(convert)
