"""One failure rule: the Python that writes results and the SQL macro of the queries agree."""
import math

import duckdb
import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from pipelines.model.failure import FAILURE_MACRO_SQL, allowed_failures, is_failure

_maxima = st.one_of(st.just(math.nan), st.floats(0.0, 1000.0, allow_nan=False))


@settings(max_examples=200, deadline=None)
@given(rows=st.lists(st.tuples(st.booleans(), _maxima), min_size=1, max_size=20),
       limit=st.floats(1.0, 900.0, allow_nan=False))
def test_property__python_and_sql_give_the_same_verdicts(rows, limit):
    interfering = [r[0] for r in rows]
    maxima = [r[1] for r in rows]
    con = duckdb.connect()
    con.execute(FAILURE_MACRO_SQL)
    values = [None if math.isnan(v) else v for v in maxima]  # the lake stores a NaN maximum as null
    sql = [con.execute("SELECT cyclo_is_failure(?, ?::DOUBLE, ?::DOUBLE)", [i, v, limit]).fetchone()[0]
           for i, v in zip(interfering, values)]
    assert sql == is_failure(interfering, maxima, limit).tolist()
    assert con.execute("SELECT cyclo_is_failure(true, 1.0, NULL)").fetchone()[0] is None


def test_rule__interference_or_max_above_the_limit():
    got = is_failure(np.array([False, False, True, False]), np.array([150.0, 150.5, 1.0, np.nan]), 150.0)
    assert got.tolist() == [False, True, True, True]


@given(samples=st.integers(1, 10**7), rate_ppm=st.integers(0, 999_999))
def test_property__allowed_failures_is_the_largest_count_within_the_rate(samples, rate_ppm):
    rate = rate_ppm / 1e6
    k = allowed_failures(rate, samples)
    assert k == rate_ppm * samples // 10**6  # exact integer floor
