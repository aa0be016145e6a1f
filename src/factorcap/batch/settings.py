"""Batch settings: ``factorcap.toml`` files read, checked and merged down a folder tree.

A settings file holds ``recover`` options under their long names (``camera-model = "pinhole"``,
``image-size = [1088, 1920]``, ``height = 1.75``, ``robust = false``, ``extra-tracks = [...]``).
Files deeper in the tree override shallower ones key by key (root, then session, then trial), as
Pose2Sim does with its ``Config.toml``. Relative paths are relative to the file that sets them.
"""

from __future__ import annotations

import difflib
import re
from dataclasses import dataclass
from pathlib import Path

import click

from ..errors import InputError

__all__ = ["SETTINGS_NAME", "Setting", "read_settings", "merge_settings", "recover_arguments"]

SETTINGS_NAME = "factorcap.toml"
# keys of a settings file that are not recover options: the trial's inputs (relative to the trial
# folder) and the motion's file name in the trial's output folder
TRIAL_KEYS = ("tracks", "output")
MOTION_SUFFIXES = (".c3d", ".trc", ".csv")
# recover options that batch sets itself for every trial
OWNED = {"report": "the report JSON is always written beside the motion",
         "report-html": "batch writes summary.html for the whole tree", "quiet": None,
         "help": None}


@dataclass(frozen=True)
class Setting:
    """One setting and where it came from.

    Attributes
    ----------
    key : str
        A recover long option name (``camera-model``) or ``tracks``.
    value : object
        The value as TOML gave it (relative paths not yet resolved).
    source : pathlib.Path
        The settings file that set it; relative paths are taken from its folder.
    """

    key: str
    value: object
    source: Path


def _recover_options() -> dict[str, click.Option]:
    from ..cli import cli

    options = {}
    for p in cli.commands["recover"].params:
        if isinstance(p, click.Option):
            options[next(o for o in p.opts if o.startswith("--"))[2:]] = p
    return {k: v for k, v in options.items() if k not in OWNED and k != "output"}


def _line_of(text: str, key: str) -> str:
    for i, line in enumerate(text.splitlines(), 1):
        if re.match(rf"\s*[\"']?{re.escape(key)}[\"']?\s*=", line):
            return f"line {i}: "
    return ""


def read_settings(path) -> dict[str, Setting]:
    """Read one ``factorcap.toml`` and check every key and value.

    Parameters
    ----------
    path : str or os.PathLike
        The settings file.

    Returns
    -------
    dict of str to Setting

    Raises
    ------
    InputError
        Unreadable TOML (with the line), binary data, an unknown key (with a close match), a value of the
        wrong type or out of its choices.
    """
    from ..io import read_settings as read_toml
    from ..io import read_text

    path = Path(path)
    if path.is_file() and path.stat().st_size == 0:
        return {}  # an empty file: no settings
    data = read_toml(path, "batch settings file")
    text = read_text(path)
    options = _recover_options()
    out = {}
    for key, value in data.items():
        where = _line_of(text, key)
        if key in OWNED:
            why = OWNED[key] or "batch sets it for every trial"
            raise InputError(f"{where}setting {key!r} cannot be set in a batch ({why})", path)
        if key not in options and key not in TRIAL_KEYS:
            near = difflib.get_close_matches(key.replace("_", "-"), [*options, *TRIAL_KEYS], n=1)
            hint = f"did you mean {near[0]!r}? " if near else ""
            raise InputError(f"{where}unknown setting {key!r}; {hint}settings are the long option "
                             "names of 'factorcap recover' (see docs/batch.md)", path)
        setting = Setting(key, value, path)
        try:
            _check_trial_key(key, value, path)
            recover_arguments({key: setting}, options)
        except InputError as e:
            raise InputError(f"{where}{e.args[0].split(': ', 1)[1]}", path) from None
        out[key] = setting
    return out


def _check_trial_key(key, value, path):
    if key == "tracks" and not (isinstance(value, list) and value
                                and all(isinstance(v, str) for v in value)):
        raise InputError("setting 'tracks' must be a list of file or folder names (one tracks CSV, "
                         "or one per camera), relative to the trial folder", path)
    if key == "output" and (not isinstance(value, str) or Path(value).name != value
                            or Path(value).suffix.lower() not in MOTION_SUFFIXES):
        raise InputError("setting 'output' must be a file name (no folder) ending in "
                         + ", ".join(MOTION_SUFFIXES) + f", got {value!r}", path)


def merge_settings(chain) -> dict[str, Setting]:
    """Merge settings files from the root down: a deeper file's key replaces a shallower one's."""
    merged: dict[str, Setting] = {}
    for settings in chain:
        merged.update(settings)
    return merged


def _resolve(value, source: Path, is_path: bool):
    if is_path and isinstance(value, str):
        p = Path(value).expanduser()
        return str(p if p.is_absolute() else source.parent / p)
    return value


def _one(option: click.Option, key: str, value, source: Path) -> list[str]:
    """The command-line words for one option value, checked by the option's own click type."""
    name = option.opts[0]
    if option.is_flag:
        if not isinstance(value, bool):
            raise InputError(f"setting {key!r} must be true or false, got {value!r}", source)
        if option.secondary_opts:
            return [name if value else option.secondary_opts[0]]
        return [name] if value else []
    is_path = isinstance(option.type, click.Path)
    values = value if option.multiple and isinstance(value, list) else [value]
    words = []
    for v in values:
        items = v if option.nargs > 1 and isinstance(v, list) else [v]
        if len(items) != max(option.nargs, 1) or any(isinstance(x, (bool, dict, list)) for x in items):
            shape = (f"a list of {option.nargs} values" if option.nargs > 1 else "one value")
            raise InputError(f"setting {key!r} must be {shape}, got {v!r}", source)
        items = [_resolve(x, source, is_path) for x in items]
        try:
            option.type_cast_value(None, items if option.nargs > 1 else items[0])
        except click.BadParameter as e:
            raise InputError(f"setting {key!r}: {e.message}", source) from None
        words += [name, *(str(x) for x in items)]
    return words


def recover_arguments(settings: dict[str, Setting], options=None) -> list[str]:
    """The ``recover`` options (not the inputs or outputs) that merged settings stand for.

    Parameters
    ----------
    settings : dict of str to Setting
        Merged settings; ``tracks`` is skipped (the trial's inputs).
    options : dict, optional
        Recover's click options by long name (read from the command when not given).

    Returns
    -------
    list of str
        e.g. ``["--camera-model", "pinhole", "--image-size", "1088", "1920"]``; relative paths are
        made absolute from the folder of the file that set them.
    """
    options = _recover_options() if options is None else options
    words: list[str] = []
    for key, s in sorted(settings.items()):
        if key in TRIAL_KEYS:
            continue
        words += _one(options[key], key, s.value, s.source)
    return words


def path_settings(settings: dict[str, Setting]) -> list[Path]:
    """Files named by the merged settings (calibration, extra tracks, videos): inputs of the trial."""
    options = _recover_options()
    paths = []
    for key, s in settings.items():
        opt = options.get(key)
        if opt is not None and isinstance(opt.type, click.Path):
            values = s.value if isinstance(s.value, list) else [s.value]
            paths += [Path(_resolve(v, s.source, True)) for v in values if isinstance(v, str)]
    return paths
