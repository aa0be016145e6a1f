"""Options shared by the commands that read motion files."""

from __future__ import annotations

import click

__all__ = ["all_points_option"]

all_points_option = click.option(
    "--all-points", is_flag=True,
    help="C3D inputs: keep the model outputs (angles, forces, moments, powers, centre of mass of "
         "Vicon / Motion Analysis files) among the points; by default they are left out.")
