"""The ``batch`` command: ``recover`` over every trial of a folder tree."""

from __future__ import annotations

import sys
from pathlib import Path

import click


def _progress(desc: str):
    """A tqdm bar over trials on stderr (hidden when stderr is not a terminal)."""
    from tqdm import tqdm

    bar = tqdm(total=None, desc=desc, disable=None, unit="trial")

    def on_plan(n):
        bar.total = n
        bar.refresh()

    def on_result(row):
        bar.update(1)
        if row["status"] == "failed":
            bar.write(f"failed {row['trial']}: {row['error']}", file=sys.stderr)

    return bar, on_plan, on_result


@click.command()
@click.argument("root", type=click.Path(exists=True, file_okay=False, path_type=Path))
@click.option("-o", "--output", "out_root", type=click.Path(path_type=Path), default=None,
              help="Output root; the outputs mirror ROOT's tree [default: ROOT-factorcap beside ROOT].")
@click.option("--workers", type=click.IntRange(1), default=None,
              help="Worker processes, one thread each [default: the cores available].")
@click.option("--scheduler", metavar="tcp://HOST:PORT", default=None,
              help="Run on this Dask scheduler (needs the batch extra; the workers must see the "
                   "same paths).")
@click.option("--cluster", type=click.Choice(["local"]), default=None,
              help="Run on a Dask LocalCluster of --workers processes (needs the batch extra).")
@click.option("--force", is_flag=True, help="Run trials whose outputs are up to date too.")
def batch_cmd(root, out_root, workers, scheduler, cluster, force):
    """Run recover on every trial under ROOT, in parallel; write OUT/summary.csv and summary.html.

    A trial is a folder with a factorcap.toml listing its tracks, with pose/camXX_json/ folders
    (Pose2Sim's layout), a tracks.csv, or camXX_json/ folders. Settings (recover's long option
    names, e.g. camera-model = "pinhole") in factorcap.toml files apply to their folder and below.
    """
    from ..batch import run_batch

    if out_root is None:
        out_root = root.resolve().parent / f"{root.resolve().name}-factorcap"
    bar, on_plan, on_result = _progress("trials")
    try:
        result = run_batch(root, out_root, scheduler=scheduler, cluster=cluster, workers=workers,
                           force=force, on_plan=on_plan, on_result=on_result)
    finally:
        bar.close()
    counts = ", ".join(f"{result.count(s)} {s}" for s in ("done", "up to date", "failed", "not run")
                       if result.count(s))
    click.echo(f"{len(result.rows)} trials: {counts}; summary in {result.summary_csv} and "
               f"{result.summary_html}")
    if result.interrupted:
        click.echo("factorcap: interrupted; finished trials are kept, run the same command again "
                   "to complete the rest", err=True)
        raise click.exceptions.Exit(130)
    if result.count("failed"):
        raise click.exceptions.Exit(1)


def register(group: click.Group) -> None:
    group.add_command(batch_cmd, "batch")
