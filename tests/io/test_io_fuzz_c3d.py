"""Fuzzing the C3D reader with mutated real C3D files. ezc3d is C++: a crash would take the test
process down, so the files are read in a child process that prints one outcome per file; a child
killed by a signal names the file it was reading. Every outcome must be a result or the one-line
FactorcapError, within 10 s per file."""

from __future__ import annotations

import json
import os
import subprocess
import sys

import numpy as np

from conftest import ROOT, data_path
from factorcap import Motion
from factorcap.io import read_motion, write_motion

CASES = int(os.environ.get("FACTORCAP_FUZZ_CASES", "120"))
# AMASS/Vicon 370 in DEC integer and Intel float, a parameter section at block 11 (Motion Lab
# Systems)
CORPUS_SEEDS = ("c3dorg_sample02_dec_int.c3d",
                "c3dorg_sample02_pc_real.c3d", "c3dorg_sample08_TESTBPI.c3d")

_CHILD = r"""
import json, sys, warnings
from factorcap.errors import FactorcapError
from factorcap.io.c3d import read_c3d
warnings.simplefilter("ignore")
for path in sys.argv[1:]:
    print("START", path, flush=True)
    try:
        read_c3d(path)
        out = "result"
    except FactorcapError as e:
        out = "one-line error" if "\n" not in str(e) else "multi-line error"
    except BaseException as e:
        out = "exception " + type(e).__name__ + ": " + str(e)[:200].replace("\n", " ")
    print("END", json.dumps(out), flush=True)
"""


def _mutate(seed: bytes, rng) -> bytes:
    kind = rng.integers(7)
    data = bytearray(seed)
    n = len(data)
    if kind == 0:  # truncated
        return bytes(data[: rng.integers(0, n)])
    if kind == 1:  # bytes flipped anywhere
        for i in rng.integers(0, n, rng.integers(1, 12)):
            data[i] = rng.integers(256)
    elif kind == 2:  # bytes flipped in the header and parameter blocks (the fragile part)
        for i in rng.integers(0, min(n, 1536), rng.integers(1, 6)):
            data[i] = rng.integers(256)
    elif kind == 3:  # a 16-bit header word set to an extreme
        w = rng.integers(0, 256)
        data[2 * w:2 * w + 2] = int(rng.choice([0, 1, 0x7FFF, 0x8000, 0xFFFF])).to_bytes(2, "little")
    elif kind == 4:  # a block repeated
        i = rng.integers(0, n)
        data[i:i] = data[i:i + 512] * int(rng.integers(1, 4))
    elif kind == 5:  # a float sample set to inf / nan / huge
        i = 4 * rng.integers(0, n // 4)
        data[i:i + 4] = np.array([rng.choice([np.inf, -np.inf, np.nan, 3e38])], "<f4").tobytes()
    else:  # random binary
        return rng.bytes(int(rng.integers(1, 2000)))
    return bytes(data)


def test_fuzz_c3d(tmp_path):
    real = read_motion(data_path("walking/c3dorg_sample01_Eb015pi_gait.c3d"))
    small = Motion(real.points[:12, :6], real.labels[:6], rate=real.rate, units=real.units,
                   up_axis=real.up_axis)
    corpus = ROOT / "tests" / "data"  # C3D files of other systems (tests/data/README.md)
    seeds = [write_motion(small, tmp_path / "seed.c3d").read_bytes(),
             data_path("walking/c3dorg_sample01_Eb015pi_gait.c3d").read_bytes()[:40000],
             *((corpus / name).read_bytes() for name in CORPUS_SEEDS)]  # whole: readable seeds
    rng = np.random.default_rng(int(os.environ.get("FACTORCAP_FUZZ_SEED", "2026")))
    files = []
    for k in range(CASES):
        p = tmp_path / f"f{k:04d}.c3d"
        p.write_bytes(_mutate(seeds[k % len(seeds)], rng))
        files.append(str(p))
    outcomes = _read_in_children(files)
    counts = {o: outcomes.count(o) for o in set(outcomes)}
    print(f"fuzz c3d: {CASES} cases: {counts}")
    bad = [(f, o) for f, o in zip(files, outcomes) if o not in ("result", "one-line error")]
    assert not bad, bad[:5]


def _record_starts(data: bytes) -> dict:
    """{name: byte offset} of the parameter records of a little-endian C3D."""
    import struct

    start = (data[0] - 1) * 512
    pos, out = start + 4, {}
    while True:
        n, _ = struct.unpack("bb", data[pos:pos + 2])
        if n == 0:
            return out
        at = pos + 2 + abs(n)
        out.setdefault(data[pos + 2:at].decode(), pos)
        (offset,) = struct.unpack("<H", data[at:at + 2])
        if offset == 0:
            return out
        pos = at + offset


def test_parameter_turned_into_a_group_is_refused_not_a_crash(tmp_path):
    """The segfault the 1,000-case run found (case 964, seed 2026): one flipped byte makes the
    group id of POINT:DESCRIPTIONS negative, so ezc3d reads it as a group whose description
    length is the data type -1 and crashes (signal 11). It must be the one-line error."""
    m = Motion(np.zeros((3, 2, 3)) + 1.0, ["A", "B"], rate=100, units="mm")
    data = bytearray(write_motion(m, tmp_path / "seed.c3d").read_bytes())
    data[_record_starts(bytes(data))["DESCRIPTIONS"] + 1] = 256 - 100  # group id 1 -> -100
    bad = tmp_path / "bad.c3d"
    bad.write_bytes(bytes(data))
    proc = subprocess.run([sys.executable, "-m", "factorcap", "convert", str(bad),
                           str(tmp_path / "o.trc")], capture_output=True, text=True, timeout=120)
    assert proc.returncode == 2, (proc.returncode, proc.stderr)
    assert proc.stderr.strip() == (f"factorcap: error: {bad}: not a readable C3D file: record "
                                   "DESCRIPTIONS has a description of impossible length -1; use "
                                   "an undamaged copy")


def _read_in_children(files: list[str]) -> list[str]:
    """Outcome per file; a child killed by a signal counts as "crash" and the next one resumes."""
    outcomes: list[str] = []
    while len(outcomes) < len(files):
        rest = files[len(outcomes):]
        proc = subprocess.run([sys.executable, "-c", _CHILD, *rest], capture_output=True,
                              text=True, timeout=10 * len(rest) + 60)
        done = [json.loads(ln[4:]) for ln in proc.stdout.splitlines() if ln.startswith("END ")]
        outcomes += done
        if proc.returncode != 0 and len(outcomes) < len(files):
            outcomes.append(f"crash (signal {-proc.returncode}) in ezc3d")
    return outcomes
