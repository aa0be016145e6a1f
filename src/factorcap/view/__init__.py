"""Looking at motions: the body drawn as solids of planes (after paper section 3, Fig. 3).

- :mod:`~factorcap.view.body`   closed solids of a person from a motion's labels (or a user file);
- :mod:`~factorcap.view.solids` the solids' geometry; :func:`body_solids` gives a motion's body
  as one mesh (vertices per frame, outward faces) for renders and exporters
- :mod:`~factorcap.view.cameras` the recovered cameras, their tracks and videos in the viewer
- :mod:`~factorcap.view.scene`  motions made upright, decimated if huge, laid out side by side
- :mod:`~factorcap.view.html`   one self-contained offline HTML viewer
- :mod:`~factorcap.view.render` headless PNG / GIF / MP4 (matplotlib Agg, imageio-ffmpeg)
- :mod:`~factorcap.view.report` visual quality report of a recovery

Submodules are imported on first use so that ``import factorcap`` stays fast.
"""

from __future__ import annotations

import importlib

__all__ = ["body_model", "body_solids", "write_viewer_html", "viewer_html", "render", "write_report_html",
           "report_html", "verdict"]

_WHERE = {"body_model": "body", "body_solids": "solids", "write_viewer_html": "html", "viewer_html": "html",
          "render": "render", "write_report_html": "report", "report_html": "report",
          "verdict": "report"}


def __getattr__(name):
    if name in _WHERE:
        return getattr(importlib.import_module(f"{__name__}.{_WHERE[name]}"), name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
