"""The B-spline check that names what OCCT would drop or misread: valid B-splines pass, and
every way of breaking one (degree, multiplicity, knots, count) is named."""

from hypothesis import given
from hypothesis import strategies as st

from propgeo_occ.stepfile.sanity import MAX_DEGREE, _problem, _weights_problem


@st.composite
def valid_bspline(draw):
    """(degree, control point count, multiplicities, knots) of a valid clamped B-spline."""
    p = draw(st.integers(1, 6))
    inner = draw(st.lists(st.integers(1, p), max_size=6))
    mults = [p + 1] + inner + [p + 1]
    steps = draw(st.lists(st.floats(1e-3, 10.0), min_size=len(mults) - 1, max_size=len(mults) - 1))
    start = draw(st.floats(-100.0, 100.0))
    knots = [start]
    for s in steps:
        knots.append(knots[-1] + s)
    return float(p), sum(mults) - p - 1, tuple(float(m) for m in mults), tuple(knots)  # as parsed: tuples


MUTATIONS = ("degree", "multiplicity up", "multiplicity zero", "knots swapped", "knots equal", "count", "knot dropped")


def _mutate(spline, how, k, bad_degree):
    p, n, mults, knots = spline[0], spline[1], list(spline[2]), list(spline[3])
    k %= len(mults)
    if how == "degree":
        p = bad_degree
    elif how == "multiplicity up":
        mults[k] += 1
    elif how == "multiplicity zero":
        mults[k] = 0.0
    elif how == "knots swapped":
        j = k % (len(knots) - 1)
        knots[j], knots[j + 1] = knots[j + 1], knots[j]
    elif how == "knots equal":
        j = k % (len(knots) - 1)
        knots[j + 1] = knots[j]
    elif how == "count":
        n += 1 if k % 2 else -1
    else:
        del knots[k]
    return p, n, tuple(mults), tuple(knots)


@given(valid_bspline())
def test_a_valid_bspline_has_no_problem(spline):
    assert _problem(*spline) == ""


@given(valid_bspline(), st.sampled_from(MUTATIONS), st.integers(0, 100),
       st.sampled_from([0.0, -2.0, 2.5, float(MAX_DEGREE + 1), 99.0]))
def test_every_broken_bspline_is_named(spline, how, k, bad_degree):
    assert _problem(*_mutate(spline, how, k, bad_degree)) != "", how


@given(st.lists(st.floats(1e-6, 1e6), min_size=1, max_size=12), st.integers(0, 11),
       st.sampled_from([0.0, -0.5, float("nan"), float("inf")]))
def test_weights_are_positive_finite_and_one_per_control_point(weights, k, bad):
    n = len(weights)
    assert _weights_problem(tuple(weights), (n,)) == ""
    assert _weights_problem(tuple(weights[:-1]), (n,)) != ""
    broken = list(weights)
    broken[k % n] = bad
    assert _weights_problem(tuple(broken), (n,)) != ""
