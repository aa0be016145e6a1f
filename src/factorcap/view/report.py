"""A visual quality report of a recovery, as one self-contained HTML page (inline SVG, no script).

Input is the recovery report dict (the JSON written by ``factorcap recover --report``): singular
values of the measurement matrix (paper Eqs. 4-7: a clean affine scene has rank 3, so the 4th value
and beyond are noise), the rank-3 residual per camera (how well each camera fits the affine model),
reprojection residuals per point and per frame, the recovered camera viewing directions (rows
``i_f``, ``j_f`` of M in Eq. 8 give ``k_f = i_f x j_f``), and how many observations were used, dropped
or missing. Any key may be absent; the page shows what is there. :func:`verdict` turns the numbers
into a few sentences.
"""

from __future__ import annotations

import html
import math
from pathlib import Path

import numpy as np

from ..io import atomic_text
from .verdict import bad_runs, flagged_cameras, flagged_points, num, px_limits, verdict

__all__ = ["verdict", "report_html", "write_report_html"]

_CSS = """body{font:14px system-ui,sans-serif;color:#223;margin:24px auto;max-width:1000px;padding:0 16px}
h1{font-size:22px}h2{font-size:17px;margin-top:28px;border-bottom:1px solid #ccd}
.verdict{background:#f3f6fb;border-left:5px solid #48c;padding:8px 14px}
.verdict.warn{border-color:#d93}.verdict.bad{border-color:#c33}
table{border-collapse:collapse}td,th{padding:3px 10px;border-bottom:1px solid #e3e6ee;text-align:right}
th{text-align:left}td:first-child{text-align:left}.flag{color:#c33;font-weight:600}
svg{background:#fafbfd;border:1px solid #e3e6ee}small{color:#667}"""


# --- SVG charts --------------------------------------------------------------------------------
def _bars(values, labels, title, unit="px", flagged=(), log=False, width=940, height=220):
    vals = [num(v) for v in values]
    if not vals:
        return f"<p><small>{html.escape(title)}: no data</small></p>"
    fin = [v for v in vals if math.isfinite(v) and (v > 0 or not log)]
    if not fin:
        return f"<p><small>{html.escape(title)}: no finite values</small></p>"
    top = max(fin)
    lo = min(fin) if log else 0.0

    def y(v):
        if log:
            if not (v > 0):
                return 0.0
            return (math.log10(v) - math.log10(lo) + 0.3) / (math.log10(top) - math.log10(lo) + 0.3)
        return v / top if top > 0 else 0.0

    pl, pb, ph = 50, 40, height - 70
    bw = (width - pl - 10) / len(vals)
    parts = [f'<svg width="{width}" height="{height}" role="img" aria-label="{html.escape(title)}">',
             f'<text x="{pl}" y="16" font-size="13">{html.escape(title)}</text>',
             f'<text x="4" y="{24 + ph / 2}" font-size="11" fill="#667">{html.escape(unit)}</text>',
             f'<text x="{pl - 4}" y="30" font-size="10" text-anchor="end">{top:.3g}</text>']
    for i, v in enumerate(vals):
        if not math.isfinite(v):
            continue
        hgt = max(1.0, y(v) * ph)
        colour = "#c33" if i in flagged else "#48c"
        x = pl + i * bw
        parts.append(f'<rect x="{x + 0.1 * bw:.1f}" y="{24 + ph - hgt:.1f}" width="{0.8 * bw:.1f}" '
                     f'height="{hgt:.1f}" fill="{colour}"><title>{html.escape(str(labels[i]))}: '
                     f'{v:.4g} {html.escape(unit)}</title></rect>')
        if len(vals) <= 60:
            parts.append(f'<text x="{x + bw / 2:.1f}" y="{height - pb + 30}" font-size="9" '
                         f'text-anchor="end" transform="rotate(-45 {x + bw / 2:.1f} '
                         f'{height - pb + 30})">{html.escape(str(labels[i]))[:14]}</text>')
    parts.append(f'<line x1="{pl}" y1="{24 + ph}" x2="{width - 10}" y2="{24 + ph}" stroke="#889"/>')
    return "".join(parts) + "</svg>"


def _line(values, title, unit="px", width=940, height=200, runs=()):
    vals = np.array([num(v) for v in values])
    fin = vals[np.isfinite(vals)]
    if fin.size == 0:
        return f"<p><small>{html.escape(title)}: no data</small></p>"
    top = float(fin.max()) or 1.0
    pl, ph, n = 50, height - 50, len(vals)
    sx = (width - pl - 10) / max(n - 1, 1)
    parts = [f'<svg width="{width}" height="{height}" role="img" aria-label="{html.escape(title)}">',
             f'<text x="{pl}" y="16" font-size="13">{html.escape(title)}</text>',
             f'<text x="{pl - 4}" y="30" font-size="10" text-anchor="end">{top:.3g}</text>',
             f'<text x="4" y="{24 + ph / 2}" font-size="11" fill="#667">{html.escape(unit)}</text>']
    for a, b in runs:
        parts.append(f'<rect x="{pl + a * sx:.1f}" y="24" width="{max(2.0, (b - a + 1) * sx):.1f}" '
                     f'height="{ph}" fill="#f4c7c0"/>')
    pen, path = False, []
    for i, v in enumerate(vals):
        if not math.isfinite(v):
            pen = False
            continue
        path.append(f"{'L' if pen else 'M'}{pl + i * sx:.1f},{24 + ph - v / top * ph:.1f}")
        pen = True
    parts.append(f'<path d="{" ".join(path)}" fill="none" stroke="#48c" stroke-width="1.2"/>')
    parts.append(f'<text x="{width - 10}" y="{height - 8}" font-size="10" text-anchor="end">'
                 f'frame {n - 1}</text><text x="{pl}" y="{height - 8}" font-size="10">0</text>')
    return "".join(parts) + "</svg>"


def _up_basis(up_axis: str):
    axis = up_axis if isinstance(up_axis, str) and len(up_axis) == 2 and up_axis[1] in "XYZ" else "+Y"
    up = np.zeros(3)
    up["XYZ".index(axis[1])] = -1.0 if axis[0] == "-" else 1.0
    a = np.roll(up, 1)  # a horizontal axis
    b = np.cross(up, a)
    return up, a, b


def _cameras_svg(cams, up_axis, flagged, size=300):
    """Top and side views of the recovered viewing directions around the subject (at the centre)."""
    dirs = []
    for i, c in enumerate(cams):
        ax = np.array([num(x) for x in (c.get("axis") or [])][:3])
        if ax.size == 3 and np.isfinite(ax).all() and np.linalg.norm(ax) > 0:
            dirs.append((str(c.get("name", f"cam{i + 1}")), ax / np.linalg.norm(ax), i))
    if not dirs:
        return "<p><small>no camera directions in the report</small></p>"
    up, ha, hb = _up_basis(up_axis)
    c, r = size / 2, size * 0.38
    views = []
    for title in ("seen from above", "seen from the side (height vs distance)"):
        parts = [f'<svg width="{size}" height="{size}" role="img" aria-label="{title}">',
                 f'<text x="8" y="16" font-size="12">{title}</text>',
                 f'<circle cx="{c}" cy="{c}" r="{r}" fill="none" stroke="#dde" stroke-dasharray="4 3"/>',
                 f'<circle cx="{c}" cy="{c}" r="7" fill="#889"><title>subject</title></circle>']
        side = title.startswith("seen from the side")
        if side:
            parts.append(f'<line x1="8" y1="{c}" x2="{size - 8}" y2="{c}" stroke="#bbc"/>')
        for name, d, i in dirs:
            pos = -d  # the camera sits opposite its viewing direction, looking at the subject
            if side:
                px, py = c - r * math.hypot(pos @ ha, pos @ hb), c - r * (pos @ up)
            else:
                px, py = c + r * (pos @ ha), c - r * (pos @ hb)
            colour = "#c33" if i in flagged else "#268"
            parts.append(f'<line x1="{px:.1f}" y1="{py:.1f}" x2="{c + 0.25 * (px - c):.1f}" '
                         f'y2="{c + 0.25 * (py - c):.1f}" stroke="{colour}" stroke-width="2" '
                         'marker-end="url(#arr)"/>')
            parts.append(f'<circle cx="{px:.1f}" cy="{py:.1f}" r="5" fill="{colour}"/>'
                         f'<text x="{px + 7:.1f}" y="{py - 6:.1f}" font-size="11">{html.escape(name)}'
                         '</text>')
        parts.insert(1, '<defs><marker id="arr" viewBox="0 0 10 10" refX="8" refY="5" '
                        'markerWidth="6" markerHeight="6" orient="auto"><path d="M0,0 L10,5 L0,10 z" '
                        'fill="#268"/></marker></defs>')
        views.append("".join(parts) + "</svg>")
    return " ".join(views)


def _table(rows, header):
    head = "".join(f"<th>{html.escape(h)}</th>" for h in header)
    body = "".join("<tr>" + "".join(f"<td{' class=flag' if flag else ''}>{html.escape(str(v))}</td>"
                                    for v in row) + "</tr>" for row, flag in rows)
    return f"<table><tr>{head}</tr>{body}</table>"


def _fmt(x, digits=2):
    v = num(x)
    return "-" if not math.isfinite(v) else f"{v:.{digits}f}"


def report_html(report: dict) -> str:
    """HTML text of the quality report (see the module docstring)."""
    level, sentences = verdict(report)
    cams = [c for c in report.get("cameras") or [] if isinstance(c, dict)]
    pts = [p for p in report.get("points") or [] if isinstance(p, dict)]
    head = {"good": "Good recovery", "caveats": "Usable, with caveats", "poor": "Poor recovery"}[level]
    cls = {"good": "", "caveats": " warn", "poor": " bad"}[level]
    facts = ", ".join(f"{k.replace('n_', '')} {report[k]}" for k in ("n_cameras", "n_frames", "n_points")
                      if k in report)
    meta = " &middot; ".join(html.escape(str(x)) for x in (
        f"model {report.get('model', '?')}", facts, f"units {report.get('units', '?')}",
        f"up {report.get('up_axis', '?')}", f"factorcap {report.get('factorcap_version', '?')}"))
    sv = report.get("singular_values") or []
    limits = px_limits(cams)
    fc, fp = set(flagged_cameras(report, cams, limits)), set(flagged_points(pts, limits))
    parts = [f"<h1>Recovery quality report</h1><p><small>{meta}</small></p>",
             f'<div class="verdict{cls}"><b>{head}.</b><ul>'
             + "".join(f"<li>{html.escape(s)}</li>" for s in sentences) + "</ul></div>",
             "<h2>Singular values of the measurement matrix</h2>",
             "<p><small>Affine cameras give rank 3 (Eqs. 4-7): values after the 3rd are noise and "
             "model error.</small></p>",
             _bars(sv, [f"s{i + 1}" for i in range(len(sv))], "singular values (log scale)", "",
                   flagged=set(range(3, len(sv))), log=True, height=200),
             "<h2>Cameras</h2>",
             _table([([c.get("name", i + 1), _fmt(c.get("rank3_rms_px")),
                       _fmt(c.get("reprojection_rms_px")), _fmt(c.get("scale"), 4),
                       c.get("n_observations", "-"), c.get("n_rejected", "-")], i in fc)
                     for i, c in enumerate(cams)],
                    ["camera", "rank-3 residual px", "reprojection px", "scale", "observations",
                     "rejected"]),
             _bars([c.get("rank3_rms_px") for c in cams],
                   [c.get("name", i + 1) for i, c in enumerate(cams)],
                   "rank-3 residual per camera", flagged=fc, height=180),
             "<h2>Recovered camera directions</h2>", _cameras_svg(cams, report.get("up_axis", "+Y"), fc),
             "<h2>Reprojection residual per point</h2>",
             _bars([p.get("reprojection_rms_px") for p in pts],
                   [p.get("label", i) for i, p in enumerate(pts)], "RMS reprojection residual",
                   flagged=fp),
             "<h2>Reprojection residual over time</h2>",
             _line(report.get("reprojection_rms_per_frame_px") or [], "RMS over points, per frame",
                   runs=bad_runs(report.get("reprojection_rms_per_frame_px") or [], limits)),
             "<h2>Observations</h2>", _observations(report.get("observations") or {}),
             _bars([p.get("n_rejected") for p in pts], [p.get("label", i) for i, p in enumerate(pts)],
                   "observations rejected as outliers, per point", "", height=200),
             _rejected_table((report.get("rejected") or {}).get("items") or []),
             _bars([p.get("n_frames_missing") for p in pts],
                   [p.get("label", i) for i, p in enumerate(pts)],
                   "frames missing in the output, per point", "frames", height=200)]
    return ("<!DOCTYPE html><html lang='en'><head><meta charset='utf-8'><title>factorcap recovery "
            f"report</title><style>{_CSS}</style></head><body>{''.join(parts)}</body></html>")


def _rejected_table(items, n: int = 20) -> str:
    """The worst rejected observations: camera, frame, point and reprojection error."""
    if not items:
        return ""
    rows = [([c, t, lab, _fmt(px, 0)], False) for c, t, lab, px in items[:n]]
    return (f"<p><small>The {min(n, len(items))} worst rejected observations (all are listed in the "
            "JSON report):</small></p>" + _table(rows, ["camera", "frame", "point", "reprojection px"]))


def _observations(obs: dict) -> str:
    keys = [("total", "total 2-D observations"), ("used", "used"),
            ("single_camera_dropped", "seen by one camera only: dropped"),
            ("rejected_outliers", "rejected as outliers"), ("unobserved", "missing (unobserved)")]
    total = num(obs.get("total"), 0.0)
    rows = []
    for k, name in keys:
        if k in obs:
            v = num(obs[k], 0.0)
            share = f"{100 * v / total:.1f} %" if total > 0 else "-"
            rows.append(([name, int(v), share], False))
    return _table(rows, ["observations", "count", "share"]) if rows else \
        "<p><small>no observation counts in the report</small></p>"


def write_report_html(report: dict, path) -> Path:
    """Write the quality report of ``report`` (a recovery report dict) to ``path`` atomically.

    Returns
    -------
    Path
        The file written.
    """
    page = report_html(report)
    path = Path(path)
    with atomic_text(path) as fh:
        fh.write(page)
    return path
