"""``factorcap convert``: motion files between formats (thin layer over :mod:`factorcap.io`)."""

from __future__ import annotations

from pathlib import Path

import click

from ..errors import InputError
from ..io import read_motion, write_motion
from ..io.c3d import carried_from_source
from .motion_options import all_points_option

__all__ = ["register"]


@click.command("convert")
@click.argument("src", type=click.Path(dir_okay=False, path_type=Path))
@click.argument("dst", type=click.Path(dir_okay=False, path_type=Path))
@click.option("--units", type=click.Choice(["mm", "m", "cm"]), default=None,
              help="Convert to these units (default: keep the input's).")
@click.option("--up", "up_axis", type=click.Choice(["+Y", "+Z"]), default=None,
              help="Rotate so that this axis points up (default: keep the input's).")
@click.option("--input-units", type=click.Choice(["mm", "cm", "m", "in"]), default=None,
              help="Units of SRC when the file does not say (BVH; default: guessed from the "
                   "skeleton's size).")
@click.option("--input-up", type=click.Choice(["+X", "+Y", "+Z", "-X", "-Y", "-Z"]), default=None,
              help="Up axis of SRC when the file does not say (BVH; default: guessed from where "
                   "the head and feet are).")
@all_points_option
@click.option("--cameras", type=click.Path(dir_okay=False, path_type=Path), default=None,
              help="Cameras TOML (affine or pinhole) written into a .glb as glTF cameras; "
                   "default: SRC.cameras.toml when present (recover writes it).")
def convert(src: Path, dst: Path, units: str | None, up_axis: str | None,
            input_units: str | None, input_up: str | None, all_points: bool,
            cameras: Path | None):
    """Convert motion SRC (.c3d .trc .bvh .csv) to DST (.c3d .trc .csv .bvh .glb).

    C3D -> C3D carries the analog channels, force plates and events over; what is not carried
    over is listed. BVH out: a skeleton (the input BVH's own, or one fitted to the markers), Y-up, cm unless
    --units says, rotations Z X Y in degrees. GLB out: glTF 2.0, the body as boxes on the joints,
    Y-up, metres, with the cameras of --cameras (or SRC.cameras.toml) as glTF cameras.
    """
    if src.resolve() == dst.resolve():
        raise InputError("output would overwrite the input; choose another name", dst)
    options = {k: v for k, v in (("units", input_units), ("up_axis", input_up)) if v is not None}
    if options and src.suffix.lower() != ".bvh":
        raise InputError("--input-units/--input-up apply to BVH inputs only (the other formats "
                         "state their units and axes)", src)
    motion = read_motion(src, all_points=all_points, **options)
    for warning in motion.metadata.get("warnings", []):
        click.echo(f"factorcap: warning: {src}: {warning}", err=True)
    cams = _glb_cameras(src, dst, cameras)
    extra = ({} if cams is None else
             {"cameras": cams.cameras, "cameras_units": cams.units, "cameras_up": cams.up_axis})
    out = write_motion(motion, dst, units=units, up_axis=up_axis, **extra)
    if cams is not None:
        click.echo(f"{len(cams.cameras)} cameras from {cams.source} written as glTF cameras")
    kind = dst.suffix.lower()
    n_missing = int(motion.missing.sum())
    if kind in (".bvh", ".glb"):
        out_units, out_up = ("m" if kind == ".glb" else units or "cm"), "+Y"
        note = (f", {n_missing} missing samples bridged over time" if n_missing else "")
    else:
        out_units, out_up = units or motion.units, up_axis or motion.up_axis
        note = f", {n_missing} missing samples kept as missing" if n_missing else ""
    click.echo(f"{out}: {motion.n_frames} frames x {motion.n_points} points, "
               f"{motion.rate:g} Hz, units={out_units}, up={out_up}" + note)
    carried, reason = carried_from_source(motion)
    carried = carried if kind == ".c3d" and reason is None else {}
    if carried:
        click.echo(f"carried over from {src.name}: " + _counts(carried))
    dropped = [_counts({k: n}) for k, n in motion.metadata.get("c3d_not_read", {}).items()
               if k not in carried]
    outputs = motion.metadata.get("model_outputs_left_out", [])
    if outputs:
        dropped.append(f"{len(outputs)} model outputs ({', '.join(outputs[:5])}"
                       + (", ..." if len(outputs) > 5 else "") + ")")
    if dropped:
        click.echo(f"not carried over from {src.name}: " + ", ".join(dropped))


def _counts(counts: dict) -> str:
    return ", ".join(f"{n} {what.replace('_', ' ')}" for what, n in counts.items())


def _glb_cameras(src: Path, dst: Path, cameras: Path | None):
    """The cameras to put into a .glb: --cameras, else SRC.cameras.toml when it exists."""
    from ..io.results import cameras_path

    if cameras is not None and dst.suffix.lower() != ".glb":
        raise InputError("--cameras applies to .glb output only", dst)
    if cameras is None:
        side = cameras_path(src)
        cameras = side if dst.suffix.lower() == ".glb" and side.is_file() else None
    if cameras is None:
        return None
    from ..view.cameras import read_cameras

    return read_cameras(cameras)


def register(group: click.Group) -> None:
    """Add the format commands to the ``factorcap`` command group."""
    group.add_command(convert)
