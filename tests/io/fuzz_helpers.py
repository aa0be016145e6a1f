"""Mutations of real files for the fuzz tests: every reader must return a result or raise the
one-line FactorcapError, never another exception, a hang or a memory blow-up."""

from __future__ import annotations

import time
import warnings

from hypothesis import strategies as st

from factorcap.errors import FactorcapError, InputWarning

# values written in place of a field: huge numbers, NaN / inf spellings, junk
SPELLINGS = [b"nan", b"NaN", b"-nan", b"inf", b"-inf", b"Infinity", b"1e309", b"-1e309", b"NA",
             b"null", b"", b"x", b"99999999999999999999", b"999999999", b"-1", b"0", b"1e-320",
             b"0x10", b"1_000", b"\xff\xfe", b'"', b"#", b",", b"\t", b"\n", b"[", b"{", b"=",
             b"\x00"]


@st.composite
def mutated(draw, seed: bytes) -> bytes:
    """One mutation of ``seed``: truncated, bytes flipped, a field replaced, fields or lines
    swapped, a chunk repeated, empty, or random binary."""
    kind = draw(st.sampled_from(["truncate", "flip", "field", "swap_fields", "swap_lines",
                                 "repeat", "empty", "binary", "spelling_everywhere"]))
    n = len(seed)
    if kind == "truncate":
        return seed[: draw(st.integers(0, max(n - 1, 0)))]
    if kind == "flip":
        data = bytearray(seed)
        for _ in range(draw(st.integers(1, 8))):
            i = draw(st.integers(0, n - 1))
            data[i] = draw(st.integers(0, 255))
        return bytes(data)
    if kind == "empty":
        return draw(st.sampled_from([b"", b"\n", b"   \n\n", b"\xef\xbb\xbf"]))
    if kind == "binary":
        return draw(st.binary(min_size=1, max_size=600))
    lines = seed.split(b"\n")
    if kind == "swap_lines" and len(lines) > 1:
        i, j = draw(st.integers(0, len(lines) - 1)), draw(st.integers(0, len(lines) - 1))
        lines[i], lines[j] = lines[j], lines[i]
        return b"\n".join(lines)
    if kind == "repeat":
        i = draw(st.integers(0, n))
        j = draw(st.integers(i, min(n, i + 200)))
        return seed[:j] + seed[i:j] * draw(st.integers(1, 5)) + seed[j:]
    i = draw(st.integers(0, len(lines) - 1))
    sep = b"\t" if b"\t" in lines[i] else b","
    fields = lines[i].split(sep)
    if kind == "spelling_everywhere":
        word = draw(st.sampled_from(SPELLINGS))
        k = draw(st.integers(0, len(fields) - 1))
        for line_no in range(len(lines)):
            f = lines[line_no].split(sep)
            if len(f) > k:
                f[k] = word
                lines[line_no] = sep.join(f)
        return b"\n".join(lines)
    j, k = draw(st.integers(0, len(fields) - 1)), draw(st.integers(0, len(fields) - 1))
    if kind == "swap_fields":
        fields[j], fields[k] = fields[k], fields[j]
    else:
        fields[j] = draw(st.sampled_from(SPELLINGS))
    lines[i] = sep.join(fields)
    return b"\n".join(lines)


class Outcomes:
    """Counts of what the readers did with the mutated files (printed at the end of a run)."""

    counts: dict = {}

    @classmethod
    def run(cls, name: str, fn, limit_s: float = 10.0):
        t0 = time.perf_counter()
        try:
            with warnings.catch_warnings():
                warnings.simplefilter("ignore", InputWarning)
                fn()
            outcome = "result"
        except FactorcapError as e:
            msg = str(e)
            assert "\n" not in msg and msg, f"{name}: the error is not one line: {msg!r}"
            outcome = "one-line error"
        elapsed = time.perf_counter() - t0
        assert elapsed < limit_s, f"{name}: took {elapsed:.1f} s (a hang?)"
        per = cls.counts.setdefault(name, {})
        per[outcome] = per.get(outcome, 0) + 1
        return outcome
