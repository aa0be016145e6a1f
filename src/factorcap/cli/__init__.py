"""The ``factorcap`` command line: argument parsing and printing only; every command calls the library.

Command groups live in their own modules (``capture``, ``formats``, ``compose``, ``view``,
``batch``, ``detect``); each defines ``register(group)``. A user error
(:class:`factorcap.errors.FactorcapError` or an OS error on a named file) prints one line ``factorcap: error: ...`` and exits with status 2, without traceback.
"""

from __future__ import annotations

import importlib
import sys
import warnings

import click

from ..errors import FactorcapError, InputWarning

__all__ = ["main", "cli"]

_COMMAND_MODULES = ("capture", "formats", "compose", "view", "batch", "detect")
# optional dependencies -> the extra that installs them
_OPTIONAL = {"matplotlib": "view", "imageio": "view", "aniposelib": "bench",
             "distributed": "batch", "dask": "batch", "mediapipe": "video"}


class _Group(click.Group):
    def invoke(self, ctx):
        try:
            return super().invoke(ctx)
        except FactorcapError as e:
            raise _UserError(str(e)) from None
        except (FileNotFoundError, IsADirectoryError, PermissionError, NotADirectoryError) as e:
            name = e.filename or ""
            raise _UserError(f"{name}: {e.strerror}" if name else str(e)) from None
        except ModuleNotFoundError as e:
            root = (e.name or "").split(".")[0]
            if root not in _OPTIONAL:
                raise
            raise _UserError(f"this command needs the optional package {root!r}: "
                             f"pip install 'factorcap[{_OPTIONAL[root]}]'") from None
        except KeyboardInterrupt:
            raise _UserError("interrupted; no output was written") from None


class _UserError(click.ClickException):
    exit_code = 2

    def show(self, file=None):
        click.echo(f"factorcap: error: {self.format_message()}", err=True)


@click.group(cls=_Group, context_settings={"help_option_names": ["-h", "--help"]})
@click.version_option(package_name="factorcap")
def cli():
    """Calibration-free 3-D motion capture by factorization, and compound motions."""


for _name in _COMMAND_MODULES:
    try:
        _mod = importlib.import_module(f"{__name__}.{_name}")
    except ModuleNotFoundError as _e:  # a command group not written yet
        if _e.name != f"{__name__}.{_name}":
            raise
        continue
    _mod.register(cli)


def _show_warning(message, category, filename, lineno, file=None, line=None):
    if issubclass(category, InputWarning):
        click.echo(f"factorcap: warning: {message}", err=True)
    else:
        _SHOW_WARNING(message, category, filename, lineno, file, line)


_SHOW_WARNING = warnings.showwarning


def main(argv=None) -> int:
    """Entry point of the console script; returns the exit status."""
    warnings.showwarning = _show_warning  # input warnings as one line each
    try:
        status = cli.main(args=argv, prog_name="factorcap", standalone_mode=False)
    except click.exceptions.Exit as e:
        return e.exit_code
    except click.ClickException as e:
        e.show()
        return e.exit_code
    except click.exceptions.Abort:
        click.echo("factorcap: aborted", err=True)
        return 1
    return status if isinstance(status, int) else 0  # click returns a raised Exit's code


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
