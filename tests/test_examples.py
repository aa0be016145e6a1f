"""The examples/ scripts run headless, as a user would run them."""

import os
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
DATA = (ROOT / ".." / "shared" / "data").resolve()


@pytest.mark.skipif(not DATA.is_dir(), reason="real data not available")
@pytest.mark.parametrize("script, expect", [
    ("capture_real_motion.py", "mirrored: False"),
    ("compose_primitives.py", "recovered scale 1.42"),
])
def test_example_runs(tmp_path, script, expect):
    env = dict(os.environ, MPLBACKEND="Agg")
    args = [sys.executable, str(ROOT / "examples" / script)]
    if script == "compose_primitives.py":
        args.append(str(tmp_path))
    done = subprocess.run(args, capture_output=True, text=True, env=env, cwd=tmp_path, timeout=300)
    assert done.returncode == 0, done.stderr
    assert expect in done.stdout


def test_missing_optional_package_gives_one_line(monkeypatch, capsys, tmp_path):
    """Without the view extra, render says which package to install instead of a traceback."""
    import builtins

    from factorcap.cli import main
    from factorcap.io import write_motion
    from factorcap.synth import demo_motion

    motion = write_motion(demo_motion(), tmp_path / "m.trc")
    real_import = builtins.__import__

    def fake_import(name, *args, **kwargs):
        if name.startswith("imageio") or name.startswith("matplotlib"):
            raise ModuleNotFoundError(f"No module named {name!r}", name=name)
        return real_import(name, *args, **kwargs)

    monkeypatch.setattr(builtins, "__import__", fake_import)
    rc = main(["render", str(motion), "-o", str(tmp_path / "x.png")])
    err = capsys.readouterr().err
    assert rc == 2 and "pip install 'factorcap[view]'" in err and "Traceback" not in err
    assert not (tmp_path / "x.png").exists()
