"""``factorcap demo``: the paper's experiment on the built-in synthetic human."""

from __future__ import annotations

from pathlib import Path

import click


@click.command()
@click.option("-o", "--output-dir", default="demo_output", show_default=True,
              type=click.Path(file_okay=False, path_type=Path), help="Folder for the results.")
@click.option("--cameras", "n_cameras", default=3, show_default=True, type=click.IntRange(3, 16))
@click.option("--seed", default=7, show_default=True, type=int)
def demo_cmd(output_dir, n_cameras, seed):
    """Stand up from a chair, then raise the right hand: film, recover, compare with the truth."""
    from ..capture import format_report
    from ..demo import run_capture_demo
    from .capture import progress_bar

    click.echo(f"1. A built-in person stands up from a chair and raises the right hand "
               f"(240 frames, 24 Hz, 24 markers), filmed by {n_cameras} virtual pinhole cameras "
               "4-6 m away, 1 px noise.")
    update, close = progress_bar("recover")
    try:
        res = run_capture_demo(output_dir, n_cameras=n_cameras, seed=seed, progress=update)
    finally:
        close()
    click.echo("2. Recovered by factorization, without calibration:")
    click.echo("   " + format_report(res["report"]).replace("\n", "\n   "))
    click.echo(f"3. Error against the ground truth after a similarity alignment: RMSE "
               f"{res['rmse_mm']:.1f} mm, median {res['median_mm']:.1f} mm; "
               f"mirrored: {'YES' if res['mirrored'] else 'no'}; metric from the pelvis width, "
               f"standing height off by {res['height_error_mm']:.1f} mm.")
    click.echo("4. Outputs:")
    for kind, path in res["files"].items():
        click.echo(f"   {kind:8s} {path}")
