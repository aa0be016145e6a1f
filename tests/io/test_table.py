"""factorcap.io._table: the byte-level helpers of the vectorised readers, against plain Python."""

from hypothesis import given, settings, strategies as st

from factorcap.io._table import count_byte, field_counts_ok, is_blank, split_header

_bytes = st.binary(max_size=3000)


@settings(max_examples=300, deadline=None)
@given(_bytes, st.integers(0, 3100), st.sampled_from([",", "\t", " ", "\n"]))
def test_count_byte_equals_bytes_count(body, start, char):
    assert count_byte(body, char, start, chunk=64) == body.count(char.encode(), start)


@settings(max_examples=200, deadline=None)
@given(_bytes, st.integers(0, 3100))
def test_is_blank_equals_strip(body, start):
    assert is_blank(body, start) == (not body[start:].strip())


def test_split_header_points_at_the_rows_without_copying_them():
    raw = b"# rate=100\n\nframe,time,a_x\n0,0.0,1\n1,0.01,2\n"
    comments, header, body, line, start = split_header(raw)
    assert comments == ["# rate=100"] and header == "frame,time,a_x" and line == 3
    assert body is raw and body[start:] == b"0,0.0,1\n1,0.01,2\n"
    assert field_counts_ok(body, 2, 3, ",", start)
    assert not field_counts_ok(body, 2, 4, ",", start)


def test_split_header_blanks_comment_lines_among_the_rows():
    raw = b"frame,time\n0,0.0\n# a note\n1,0.01\n"
    comments, header, body, line, start = split_header(raw)
    assert comments == ["# a note"] and header == "frame,time"
    assert body[start:] == b"0,0.0\n\n1,0.01\n"
