"""Trials in a folder tree: which folders are trials, their inputs, and their merged settings.

A folder is a trial when (first rule that applies):

1. its ``factorcap.toml`` lists its inputs: ``tracks = ["cam1.csv", "cam2.csv", ...]``;
2. it holds ``pose/*_json/`` folders, one OpenPose JSON folder per camera (Pose2Sim's layout);
3. it holds ``tracks.csv``, a native tracks CSV of every camera (what ``factorcap project`` writes);
4. it holds ``*_json/`` folders, one OpenPose JSON folder per camera;
5. it holds ``videos/`` with one video per camera and none of the above (needs ``factorcap detect``).

Trials do not nest: the folders below a trial are its own. Hidden folders (``.name``) are skipped.
"""

from __future__ import annotations

import os
from dataclasses import dataclass, field
from pathlib import Path

from ..errors import InputError
from .settings import SETTINGS_NAME, Setting, merge_settings, path_settings, read_settings

__all__ = ["Trial", "find_trials", "VIDEO_SUFFIXES"]

VIDEO_SUFFIXES = (".mp4", ".avi", ".mov", ".mkv", ".m4v", ".webm")
LAYOUT_HELP = ("a trial is a folder with a factorcap.toml listing its tracks, pose/camXX_json/ "
               "folders (Pose2Sim), a tracks.csv, camXX_json/ folders, or videos/ (see docs/batch.md)")


@dataclass(frozen=True)
class Trial:
    """One trial found in the tree.

    Attributes
    ----------
    folder : pathlib.Path
        The trial's folder.
    rel : str
        Its path relative to the batch root (POSIX separators; ``"."`` for the root itself).
    layout : str
        Which rule made it a trial: ``settings``, ``pose2sim``, ``tracks-csv``, ``openpose`` or
        ``videos``.
    tracks : tuple of pathlib.Path
        The inputs of ``recover`` (one tracks CSV, or one file or folder per camera); empty for a
        video trial.
    videos : tuple of pathlib.Path
        The videos of a video trial, one per camera, in camera order.
    settings : dict of str to Setting
        The merged settings (root first, the trial's own file last).
    settings_files : tuple of pathlib.Path
        Every settings file that applies, root first.
    """

    folder: Path
    rel: str
    layout: str
    tracks: tuple = ()
    videos: tuple = ()
    settings: dict = field(default_factory=dict)
    settings_files: tuple = ()

    @property
    def name(self) -> str:
        """The trial folder's name, used for its output files."""
        return self.folder.resolve().name if self.rel == "." else Path(self.rel).name

    def inputs(self) -> list[Path]:
        """Every file the trial's result depends on: tracks (files inside track folders),
        videos, files named by settings, and the settings files."""
        files = []
        for p in (*self.tracks, *self.videos, *path_settings(self.settings)):
            if p.is_dir():
                files += [p, *sorted(q for q in p.iterdir() if q.is_file())]
            else:
                files.append(p)
        return files + list(self.settings_files)


def _subdirs(folder: Path) -> list[Path]:
    return sorted(p for p in folder.iterdir() if p.is_dir() and not p.name.startswith("."))


def _layout(folder: Path, own: dict[str, Setting] | None):
    """(layout, tracks, videos) of a trial folder, or None when the folder is not a trial."""
    if own and "tracks" in own:
        tracks = tuple(folder / t for t in own["tracks"].value)
        for t in tracks:
            if not t.exists():
                raise InputError(f"setting 'tracks' names {t.name!r}, which does not exist in "
                                 f"{folder}", own["tracks"].source)
        return "settings", tracks, ()
    pose = folder / "pose"
    if pose.is_dir():
        cams = tuple(p for p in _subdirs(pose) if p.name.endswith("_json"))
        if cams:
            return "pose2sim", cams, ()
    if (folder / "tracks.csv").is_file():
        return "tracks-csv", (folder / "tracks.csv",), ()
    cams = tuple(p for p in _subdirs(folder) if p.name.endswith("_json"))
    if cams:
        return "openpose", cams, ()
    videos = folder / "videos"
    if videos.is_dir():
        files = tuple(sorted(p for p in videos.iterdir()
                             if p.is_file() and p.suffix.lower() in VIDEO_SUFFIXES))
        if files:
            return "videos", (), files
    return None


def find_trials(root, exclude=None) -> list[Trial]:
    """Find the trials under ``root`` and merge their settings down the tree.

    Parameters
    ----------
    root : str or os.PathLike
        The top folder (its own ``factorcap.toml``, if any, applies to every trial).
    exclude : str or os.PathLike, optional
        A folder not to search (the output root, when it lies inside ``root``).

    Returns
    -------
    list of Trial
        In path order.

    Raises
    ------
    InputError
        ``root`` is not a folder, a settings file is bad, or no trial was found.
    """
    root = Path(root)
    if not root.is_dir():
        raise InputError("not a folder; give the top folder of the trials", root)
    skip = None if exclude is None else os.path.realpath(exclude)
    trials: list[Trial] = []
    seen: set[str] = set()

    def visit(folder: Path, chain: list, files: list):
        real = os.path.realpath(folder)
        if real in seen or real == skip:
            return
        seen.add(real)
        own = None
        if (folder / SETTINGS_NAME).is_file():
            own = read_settings(folder / SETTINGS_NAME)
            chain, files = [*chain, own], [*files, folder / SETTINGS_NAME]
        found = _layout(folder, own)
        if found is not None:
            layout, tracks, videos = found
            rel = folder.relative_to(root).as_posix()
            trials.append(Trial(folder, rel, layout, tracks, videos, merge_settings(chain),
                                tuple(files)))
            return
        for sub in _subdirs(folder):
            visit(sub, chain, files)

    visit(root, [], [])
    if not trials:
        raise InputError(f"no trials found; {LAYOUT_HELP}", root)
    return trials
