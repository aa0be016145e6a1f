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
