"""The batch summary: one row per trial in ``summary.csv`` and ``summary.html``, written atomically.

Columns: trial, status (``done``, ``up to date``, ``failed``, ``not run``), frames, cameras, points,
model, reprojection RMS (px), rejected observations, number of warnings, the warnings, seconds,
error, and the motion file. The HTML page puts failed trials and trials with warnings in colour.
"""

from __future__ import annotations

import csv
import html
from pathlib import Path

from ..io import atomic_text, output_group

__all__ = ["COLUMNS", "report_fields", "write_summary"]

COLUMNS = ("trial", "status", "frames", "cameras", "points", "model", "reprojection_px",
           "rejected", "n_warnings", "warnings", "seconds", "error", "motion")


def report_fields(report: dict) -> dict:
    """The summary fields of one recover report (JSON dict); missing keys give None."""
    obs = report.get("observations") or {}
    rejected = obs.get("rejected_outliers")
    if rejected is None and isinstance(report.get("rejected"), dict):
        rejected = report["rejected"].get("n")
    rms = report.get("reprojection_rms_px")
    warnings = [str(w) for w in report.get("warnings") or []]
    return {"frames": report.get("n_frames"), "cameras": report.get("n_cameras"),
            "points": report.get("n_points"), "model": report.get("model"),
            "reprojection_px": None if rms is None else round(float(rms), 3),
            "rejected": rejected, "n_warnings": len(warnings), "warnings": " | ".join(warnings)}


def _cell(v) -> str:
    return "" if v is None else str(v)


_STYLE = """body{font:14px sans-serif;margin:1.5em}table{border-collapse:collapse}
td,th{border:1px solid #ccc;padding:3px 7px;text-align:left;vertical-align:top}
th{background:#eee;position:sticky;top:0}tr.failed td{background:#fdd}tr.warn td{background:#ffd}
tr.notrun td{color:#888}td.num{text-align:right}"""


def _html(rows: list[dict], title: str) -> str:
    counts = {}
    for r in rows:
        counts[r["status"]] = counts.get(r["status"], 0) + 1
    head = "".join(f"<th>{html.escape(c.replace('_', ' '))}</th>" for c in COLUMNS)
    body = []
    for r in rows:
        cls = {"failed": "failed", "not run": "notrun"}.get(r["status"], "warn" if r.get("n_warnings")
                                                            else "")
        cells = "".join(f"<td{' class=num' if isinstance(r.get(c), (int, float)) else ''}>"
                        f"{html.escape(_cell(r.get(c)))}</td>" for c in COLUMNS)
        body.append(f"<tr class='{cls}'>{cells}</tr>")
    tally = ", ".join(f"{n} {s}" for s, n in sorted(counts.items()))
    return (f"<!doctype html><html><head><meta charset='utf-8'><title>{html.escape(title)}</title>"
            f"<style>{_STYLE}</style></head><body><h1>{html.escape(title)}</h1>"
            f"<p>{len(rows)} trials: {html.escape(tally)}</p><table><tr>{head}</tr>"
            + "\n".join(body) + "</table></body></html>\n")


def write_summary(rows: list[dict], out_root, title: str = "factorcap batch") -> tuple[Path, Path]:
    """Write ``OUT_ROOT/summary.csv`` and ``summary.html`` together (atomically).

    Parameters
    ----------
    rows : list of dict
        One per trial, keyed by :data:`COLUMNS` (missing keys are empty cells).
    out_root : str or os.PathLike
        The batch output folder.

    Returns
    -------
    (pathlib.Path, pathlib.Path)
        The CSV and HTML files.
    """
    out_root = Path(out_root)
    csv_path, html_path = out_root / "summary.csv", out_root / "summary.html"
    with output_group():
        with atomic_text(csv_path, newline="") as fh:
            writer = csv.writer(fh)
            writer.writerow(COLUMNS)
            for r in rows:
                writer.writerow([_cell(r.get(c)) for c in COLUMNS])
        with atomic_text(html_path) as fh:
            fh.write(_html(rows, title))
    return csv_path, html_path
