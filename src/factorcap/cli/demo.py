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
    from ..demo import run_capture_demo, run_compose_demo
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
    click.echo(f"   The same tracks with the pinhole self-calibration (--camera-model pinhole): RMSE "
               f"{res['pinhole_rmse_mm']:.1f} mm; triangulated with the TRUE cameras (the best any "
               f"method can do with these tracks): {res['calibrated_rmse_mm']:.1f} mm.")
    click.echo("4. Outputs:")
    for kind, path in res["files"].items():
        click.echo(f"   {kind:15s} {path}")
    click.echo("5. Compose (paper section 4): 'stand up' and 'raise the right hand' filmed separately by "
               "two different rigs, each recovered in its own frame and scale, registered and connected:")
    comp = run_compose_demo(output_dir, seed=seed + 4)
    c = comp["composed"]
    click.echo(f"   compound motion: {c.motion.n_frames} frames, {comp['n_transition_frames']} of them a "
               f"velocity-matched transition; primitive frames vs ground truth after one similarity: "
               f"RMSE {comp['rmse_mm']:.1f} mm; mirrored: {'YES' if comp['mirrored'] else 'no'}; peak "
               f"speed at the seam {comp['seam_speed_ratio']:.2f}x the motion's own peak.")
    for kind in ("compound", "compound_csv", "compound_bvh", "compound_glb", "provenance", "viewer"):
        if kind in comp["files"]:
            click.echo(f"   {kind:12s} {comp['files'][kind]}")
    if "compound_glb" not in comp["files"]:
        click.echo("   compound.glb not written: pip install 'factorcap[gltf]'")
    click.echo(f"   look at it: open {comp['files']['viewer']} in a browser, or "
               f"factorcap render {comp['files']['compound']} -o compound.mp4 (needs "
               "pip install 'factorcap[view]')")
