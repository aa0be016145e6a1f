"""Looking at motions: the body drawn as solids of planes (after paper section 3, Fig. 3).

- the body's closed solids come from :mod:`factorcap.body` (shared with the glTF export);
  ``body_model`` and ``body_solids`` are re-exported here
- :mod:`~factorcap.view.cameras` the recovered cameras, their tracks and videos in the viewer
- :mod:`~factorcap.view.scene`  motions made upright, decimated if huge, laid out side by side
- :mod:`~factorcap.view.html`   one self-contained offline HTML viewer
- :mod:`~factorcap.view.render` headless PNG / GIF / MP4 (matplotlib Agg, imageio-ffmpeg)
- :mod:`~factorcap.view.report` visual quality report of a recovery; its verdict in words is
  :mod:`~factorcap.view.verdict`

Submodules are imported on first use so that ``import factorcap`` stays fast.
"""

from __future__ import annotations

import importlib

__all__ = ["body_model", "body_solids", "write_viewer_html", "viewer_html", "render", "write_report_html",
           "report_html", "verdict"]

_WHERE = {"body_model": "..body.model", "body_solids": "..body.solids", "write_viewer_html": "html", "viewer_html": "html",
          "render": "render", "write_report_html": "report", "report_html": "report",
          "verdict": "verdict"}


def __getattr__(name):
    if name in _WHERE:
        where = _WHERE[name]
        module = (importlib.import_module(where, __name__) if where.startswith("..")
                  else importlib.import_module(f"{__name__}.{where}"))
        return getattr(module, name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
