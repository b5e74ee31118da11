"""The rate in a progress line: short enough for an 80-column line, never 0 for a slow but moving run."""
from hypothesis import given, strategies as st

from pipelines.support.progress import _fmt_rate


@given(st.floats(min_value=0.0, max_value=999_000.0, allow_nan=False))
def test_rate__at_most_four_characters_and_zero_only_when_nothing_moved(per_s):
    text = _fmt_rate(per_s)
    assert len(text) <= 4, text
    assert (text == "0") == (per_s == 0.0)


def test_rate__examples():
    assert [_fmt_rate(r) for r in (0.05, 2.5, 9.99, 123.4, 999.6, 1234.0, 99_999.0)] == [
        "0.05", "2.5", "10", "123", "1.0k", "1.2k", "100k"]
