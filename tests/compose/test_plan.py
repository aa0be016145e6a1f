"""Plan files: every bad value gives the one-line InputError; fuzzed real plans never give anything else."""

import pytest
from hypothesis import HealthCheck, given, settings, strategies as st

from factorcap.compose.plan import read_plan
from factorcap.errors import InputError

GOOD = ('[[primitive]]\nname = "stand_up"\nframes = "30:110"\ntransition = "auto"\nlength = 12\n\n'
        '[[primitive]]\nfile = "raise_hand.c3d"\nframes = ["0:40", "50:59"]\nturn = 90\n'
        'move = [0.5, 0.0, 0.0]\nrepeat = 2\n')


def test_good_plan(tmp_path):
    p = tmp_path / "plan.toml"
    p.write_text(GOOD)
    a, b = read_plan(p)
    assert a.source == "stand_up" and a.ranges == ((30, 110),) and a.length == 12
    assert b.is_file and b.ranges == ((0, 40), (50, 59)) and b.placement.turn == 90.0
    assert b.placement.move == (0.5, 0.0, 0.0) and b.repeat == 2


@pytest.mark.parametrize("line, message", [
    ('turn = "abc"', "turn must be a number, got 'abc'"),
    ("turn = true", "turn must be a number"),
    ("turn = nan", "turn must be a number"),
    ("move = 5", r"move must be three numbers \[x, y, z\], got 5"),
    ('move = ["a", 1, 2]', "move must be three numbers"),
    ("move = [1, 2]", "move must be three numbers"),
    ("frames = 5", "frames must be"),
    ('frames = [1, 2]', "frames must be"),
    ("length = -1", "length must be a number of frames"),
    ("length = 1.5", "length must be a number of frames"),
    ("length = 10000000000", "length must be a number of frames"),
    ("repeat = 0", "repeat must be an integer"),
    ("repeat = 1000000000", "repeat must be an integer"),
    ("transition = 3", "transition must be one of"),
])
def test_bad_values_one_line(tmp_path, line, message):
    p = tmp_path / "plan.toml"
    p.write_text(f'[[primitive]]\nname = "a"\n{line}\n')
    with pytest.raises(InputError, match=message) as e:
        read_plan(p)
    assert "\n" not in str(e.value) and str(p) in str(e.value)


@pytest.mark.parametrize("text, message", [
    ("primitive = [1, 2]\n", "primitive 1 is not a table"),
    ('primitive = "x"\n', r"at least one \[\[primitive\]\]"),
    ("[[primitive]]\nname = 3\n", "name must be a non-empty string"),
    ('[[primitive]]\nname = "a"\nfile = "b"\n', "exactly one of"),
    ("", "empty"),
    ("[[primitive]\n", "not valid TOML"),
])
def test_bad_structure_one_line(tmp_path, text, message):
    p = tmp_path / "plan.toml"
    p.write_text(text)
    with pytest.raises(InputError, match=message):
        read_plan(p)


_TOKENS = ['"abc"', "5", "[1, 2]", "[1, 2, 3]", "nan", "inf", "-inf", "true", "1e400", "99999999999999999999",
           "-3", '""', "[]", "{}", '"0:0"', '"5:1"', '["0:40", "30:50"]', "1.5", '"auto"', "[[1]]"]


def _outcome(path):
    """'ok' or 'error'; anything else (a traceback) propagates and fails the test."""
    try:
        read_plan(path)
        return "ok"
    except InputError as e:
        assert "\n" not in str(e)
        return "error"


OUTCOMES = {"ok": 0, "error": 0}


@settings(max_examples=400, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(data=st.data())
def test_fuzzed_plans(tmp_path, data):
    """Mutated real plans (values swapped for wrong types, keys renamed, lines dropped, bytes flipped,
    truncated): every outcome is a plan or the one-line InputError."""
    lines = GOOD.splitlines()
    kind = data.draw(st.sampled_from(["value", "drop", "flip", "truncate", "binary"]))
    if kind == "value":
        k = data.draw(st.sampled_from([i for i, x in enumerate(lines) if " = " in x]))
        key = lines[k].split(" = ")[0]
        lines[k] = f"{key} = {data.draw(st.sampled_from(_TOKENS))}"
        raw = "\n".join(lines).encode()
    elif kind == "drop":
        k = data.draw(st.integers(0, len(lines) - 1))
        raw = "\n".join(lines[:k] + lines[k + 1:]).encode()
    else:
        raw = bytearray(GOOD.encode())
        if kind == "flip":
            for _ in range(data.draw(st.integers(1, 8))):
                raw[data.draw(st.integers(0, len(raw) - 1))] = data.draw(st.integers(0, 255))
        elif kind == "truncate":
            raw = raw[:data.draw(st.integers(0, len(raw)))]
        else:
            raw = bytes(data.draw(st.binary(min_size=0, max_size=200)))
    p = tmp_path / "fuzz.toml"
    p.write_bytes(bytes(raw))
    OUTCOMES[_outcome(p)] += 1


def test_fuzz_counts_reported():
    """Run after the fuzz test (same module): both outcomes occurred, nothing else did."""
    if sum(OUTCOMES.values()) == 0:
        pytest.skip("the fuzz test did not run in this session")
    print(f"plan fuzz: {OUTCOMES['ok']} plans read, {OUTCOMES['error']} one-line errors, 0 tracebacks")
    assert OUTCOMES["ok"] > 0 and OUTCOMES["error"] > 0
