"""`factorcap view`, `render` and `report` from the command line: outputs and one-line errors."""

from __future__ import annotations

import json
import re

import numpy as np

from factorcap.cli import main

from conftest import data_path
from view_helpers import sample_report  # noqa: F401  (fixture)

BVH = "arm_raise/bandai2_raise-up-right-hand_normal_001.bvh"


def test_view_writes_a_page_with_provenance_side_file(tmp_path, capsys):
    src = data_path(BVH)
    prov = tmp_path / "p.json"
    prov.write_text(json.dumps(["a"] * 30 + ["transition"] * 5 + ["b"] * 24))
    out = tmp_path / "v.html"
    assert main(["view", str(src), str(src), "-o", str(out), "--no-open", "--overlay",
                 "--provenance", str(prov), "--provenance", str(prov)]) == 0
    page = out.read_text()
    assert '"layout":"overlay"' in page and '[30,35,"transition",true]' in page
    assert "wrote" in capsys.readouterr().out


def test_render_and_report_commands(tmp_path, capsys, sample_report):
    png = tmp_path / "s.png"
    assert main(["render", str(data_path(BVH)), "-o", str(png), "--frames", "30:31",
                 "--size", "160x120", "--azimuth", "-60"]) == 0
    assert png.stat().st_size > 1000
    rep = tmp_path / "r.json"
    rep.write_text(json.dumps(sample_report))
    assert main(["report", str(rep), "-o", str(tmp_path / "r.html")]) == 0
    out = capsys.readouterr().out
    assert "\ncaveats: camera cam3 fits the affine model poorly" in out


def test_errors_are_one_line_exit_2(tmp_path, capsys):
    cases = [
        (["view", str(tmp_path / "none.c3d"), "--no-open"], "none.c3d"),
        (["render", str(data_path(BVH)), "-o", str(tmp_path / "x.png"), "--size", "big"],
         "--size must look like WIDTHxHEIGHT"),
        (["render", str(data_path(BVH)), "-o", str(tmp_path / "x.gif"), "--frames", "1-2"],
         "--frames: frame range must be 'A:B' with integers"),
        (["view", str(data_path(BVH)), "--no-open", "--provenance", str(tmp_path / "no.json")],
         "provenance file not found"),
    ]
    cases += [
        (["view", str(data_path(BVH)), "--no-open", "--cameras", str(data_path(BVH)),
          "--cameras", str(data_path(BVH))], "give one --cameras file per motion (1), got 2"),
        (["view", str(data_path(BVH)), "--no-open", "--videos", str(data_path(BVH))],
         "not a video the browser can play"),
        (["view", str(data_path(BVH)), "--no-open", "--frames", "0:99999"],
         "--frames 0:99999 is outside the 59 frames"),
        (["view", str(data_path(BVH)), "--no-open", "--frames", "5"],
         "--frames: frame range must be 'A:B'"),
        (["view", str(data_path(BVH)), "--no-open", "--cameras", str(data_path(BVH))],
         "cameras file is not valid TOML"),
    ]
    bad = tmp_path / "bad.json"
    bad.write_text("{not json")
    cases.append((["report", str(bad), "-o", str(tmp_path / "r.html")], "not a JSON report"))
    for argv, message in cases:
        assert main(argv) == 2, argv
        err = capsys.readouterr().err.strip()
        assert err.startswith("factorcap: error: ") and message in err and "\n" not in err
    assert sorted(p.name for p in tmp_path.iterdir()) == ["bad.json"]


def test_view_reads_the_composers_own_provenance_record(tmp_path, capsys):
    """`connect` writes {"frames": {"segment": [...], "source_frame": [...]}, "segments": [...]};
    `view` of its output finds that record beside it and marks the transition frames."""
    src = data_path(BVH)
    out = tmp_path / "joined.c3d"
    assert main(["connect", str(src), str(src), "-o", str(out), "--transition", "linear",
                 "--length", "6"]) == 0
    record = json.loads((tmp_path / "joined.provenance.json").read_text())
    trans = [i for i, s in enumerate(record["frames"]["segment"])
             if record["segments"][s]["kind"] == "transition"]
    assert len(trans) == 6
    page = tmp_path / "v.html"
    assert main(["view", str(out), "-o", str(page), "--no-open"]) == 0, capsys.readouterr().err
    text = page.read_text()
    assert f'[{trans[0]},{trans[-1] + 1},"transition (linear)",true]' in text or \
        re.search(rf'\[{trans[0]},{trans[-1] + 1},"[^"]*",true\]', text)


def test_view_takes_the_composers_record_with_provenance_given(tmp_path):
    from factorcap.compose import connect
    from factorcap.compose.output import write_composed
    from factorcap.io import read_motion

    m = read_motion(data_path(BVH))
    composed = connect([m, m], "linear", 6, names=["a", "b"])
    motion_file, record = write_composed(composed, tmp_path / "ab.trc")
    moved = tmp_path / "elsewhere.json"
    moved.write_text(record.read_text())
    record.unlink()
    page = tmp_path / "v.html"
    assert main(["view", str(motion_file), "-o", str(page), "--no-open",
                 "--provenance", str(moved)]) == 0
    trans = np.flatnonzero(composed.segment == 1)
    assert f'[{trans[0]},{trans[-1] + 1},"transition:linear",true]' in page.read_text()


def test_progress_bar_ticks_in_a_terminal_while_a_big_file_is_read(tmp_path):
    """In a terminal (a pty 100 columns wide), the bar names the bytes to read and its elapsed
    time keeps ticking while one file is read (the readers report no progress of their own)."""
    import fcntl
    import os
    import pty
    import struct
    import subprocess
    import sys
    import termios

    big = tmp_path / "big.trc"
    big.write_bytes(b"x" * 3_000_000)
    code = ("import time; from factorcap.cli.progress import file_progress\n"
            f"with file_progress([{str(big)!r}], min_bytes=1) as done:\n"
            f"    time.sleep(2.2); done({str(big)!r})\n")
    master, slave = pty.openpty()
    fcntl.ioctl(slave, termios.TIOCSWINSZ, struct.pack("HHHH", 40, 100, 0, 0))
    proc = subprocess.Popen([sys.executable, "-c", code], stderr=slave, stdout=slave)
    os.close(slave)
    out = b""
    while True:
        try:
            chunk = os.read(master, 4096)
        except OSError:
            break
        if not chunk:
            break
        out += chunk
    assert proc.wait(timeout=30) == 0
    text = out.decode("utf-8", "replace")
    assert "read:" in text and "3.00M" in text
    # refreshed while the file was being read: still at 0 %, a second or more elapsed
    assert any("  0%" in s and ("[00:01<" in s or "[00:02<" in s) for s in text.split("\r")), text


def test_view_of_a_big_file_says_it_builds_the_page(tmp_path, capsys, monkeypatch):
    from factorcap.cli import progress

    monkeypatch.setattr(progress, "BIG_FILES", 1)
    out = tmp_path / "v.html"
    assert main(["view", str(data_path(BVH)), "-o", str(out), "--no-open"]) == 0
    assert "factorcap: building the page (59 x 27 frames x points) ..." in capsys.readouterr().err
