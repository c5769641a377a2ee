"""Fuzzy basis (5)-(7): the factorised numpy path and the numba kernel against the literal (6)."""

from __future__ import annotations

import itertools

import numpy as np
import pytest
from hypothesis import assume, given
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from fvsafc.benchmarks.fuzzy_basis import bench_basis
from fvsafc.common.errors import ParameterError
from fvsafc.control.adaptive_law import estimate
from fvsafc.control.fuzzy_basis import FuzzyBasis, reference_basis
from fvsafc.control.fuzzy_kernels import basis_into, basis_into_layout, basis_layout

EPS = float(np.finfo(float).eps)


def _assert_close(actual, desired, *, rtol, atol=0.0):
    # assert_allclose forms rtol * |desired|, which underflows for subnormal entries.
    with np.errstate(under="ignore"):
        np.testing.assert_allclose(actual, desired, rtol=rtol, atol=atol)


def _kernel(basis: FuzzyBasis, x) -> np.ndarray:
    out, work = basis.scratch()
    basis_into(np.asarray(x, dtype=float), basis.centres, basis.widths, out, work)
    return out


def _kernel_layout(basis: FuzzyBasis, x) -> np.ndarray:
    out, work = basis.scratch()
    basis_into_layout(np.asarray(x, dtype=float), basis.centres, basis.widths, basis.layout(),
                      out, work)
    return out


@st.composite
def bases_and_points(draw, max_inputs: int = 3, max_sets: int = 3):
    """A basis with sorted centres in [-2, 2], widths in [0.2, 3], and a point in [-5, 5]^n."""
    n = draw(st.integers(1, max_inputs))
    m = draw(st.integers(1, max_sets))
    centres = np.sort(draw(arrays(np.float64, (n, m), elements=st.floats(-2, 2))), axis=1)
    widths = draw(arrays(np.float64, (n, m), elements=st.floats(0.2, 3)))
    x = draw(arrays(np.float64, (n,), elements=st.floats(-5, 5)))
    # The same set twice on an input is refused (FuzzyBasis): a repeated rule, not a basis.
    assume(all(len(set(zip(c, w))) == m for c, w in zip(centres.tolist(), widths.tolist())))
    return FuzzyBasis(centres, widths), x


#: Agreement with the literal (6): the factored log-ratios lose nothing at this scale.
REF_ATOL = 1e-14


# ---------------------------------------------------------------------------- the oracle
@given(bases_and_points())
def test_equals_literal_definition(case):
    basis, x = case
    ref = reference_basis(x, basis.centres, basis.widths)
    _assert_close(basis.evaluate(x), ref, rtol=0, atol=REF_ATOL)


@given(arrays(np.float64, (4,), elements=st.floats(-5, 5)),
       arrays(np.float64, (4, 3), elements=st.floats(0.2, 3)))
def test_equals_literal_definition_81_rules(x, widths):
    basis = FuzzyBasis(np.tile([-1.5, 0.0, 1.5], (4, 1)), widths)
    ref = reference_basis(x, basis.centres, basis.widths)
    _assert_close(basis.evaluate(x), ref, rtol=0, atol=REF_ATOL)


def test_paper_grids_equal_reference_to_1e_14():
    rng = np.random.default_rng(7)
    for centres in ((-1.5, 0.0, 1.5), (-1.0, 0.0, 1.0)):
        basis = FuzzyBasis.uniform(4, centres=centres, width=1.0)
        for x in rng.uniform(-3, 3, (20, 4)):
            ref = reference_basis(x, basis.centres, basis.widths)
            _assert_close(basis.evaluate(x), ref, rtol=0, atol=REF_ATOL)
            _assert_close(_kernel(basis, x), ref, rtol=0, atol=REF_ATOL)


# ---------------------------------------------------------------------------- partition of unity
@given(bases_and_points(max_inputs=4, max_sets=4))
def test_rows_sum_to_one_and_nonnegative(case):
    basis, x = case
    batch = np.stack([x, -x, np.roll(x, 1)])
    phi = basis.evaluate(batch)
    assert phi.shape == (3, basis.n_rules)
    assert np.all(phi >= 0)
    _assert_close(phi.sum(axis=-1), 1.0, rtol=0, atol=8 * basis.n_inputs * EPS)


def test_batch_shapes_and_constant_consequents():
    basis = FuzzyBasis.uniform(2, centres=(-1, 0, 1, 2))
    x = np.linspace(-3, 3, 30).reshape(5, 3, 2)
    phi = basis.evaluate(x)
    assert phi.shape == (5, 3, 16)
    # Partition of unity: equal consequents reproduce the constant exactly (5).
    _assert_close(basis.output(np.full(16, 2.5), x), 2.5, rtol=1e-15)
    v = np.arange(16.0)
    _assert_close(basis.output(v, x), phi @ v, rtol=1e-15)
    two = np.stack([v, -v], axis=1)
    assert basis.output(two, x).shape == (5, 3, 2)
    assert isinstance(basis.output(v, x[0, 0]), float)


# ---------------------------------------------------------------------------- grid ordering
def test_rule_order_is_itertools_product_first_input_slowest():
    basis = FuzzyBasis.uniform(4, centres=(-1.5, 0.0, 1.5))
    sets = basis.rule_sets()
    assert [tuple(r) for r in sets] == list(itertools.product(range(3), repeat=4))
    assert basis.n_rules == 81
    assert basis.rule_index((0, 0, 0, 0)) == 0
    assert basis.rule_index((1, 1, 1, 1)) == 40  # the all-"centre" rule
    assert basis.rule_index((1, 0, 0, 0)) == 27
    assert basis.rule_index((0, 0, 0, 1)) == 1
    assert basis.rule_index((2, 2, 2, 2)) == 80
    np.testing.assert_array_equal(basis.rule_centres()[40], [0.0, 0.0, 0.0, 0.0])
    np.testing.assert_array_equal(basis.rule_centres()[27], [0.0, -1.5, -1.5, -1.5])


def test_basis_is_outer_product_of_memberships():
    rng = np.random.default_rng(3)
    basis = FuzzyBasis(np.sort(rng.uniform(-2, 2, (3, 4)), axis=1), rng.uniform(0.3, 2, (3, 4)))
    x = rng.uniform(-2, 2, 3)
    p = basis.memberships(x)
    _assert_close(p.sum(axis=1), 1.0, rtol=1e-15)
    outer = np.einsum("i,j,k->ijk", p[0], p[1], p[2])
    _assert_close(basis.evaluate(x).reshape(4, 4, 4), outer, rtol=1e-15)


def test_rule_at_its_centre_fires_most():
    basis = FuzzyBasis.uniform(4, centres=(-1.0, 0.0, 1.0))
    for sets in [(1, 1, 1, 1), (0, 2, 1, 0), (2, 2, 2, 2)]:
        k = basis.rule_index(sets)
        assert int(np.argmax(basis.evaluate(basis.rule_centres()[k]))) == k


# ---------------------------------------------------------------------------- far outside
FAR = [1e3, 1e150, -1e300, 1.7e308, -1.7e308]


@pytest.mark.parametrize("value", FAR)
def test_far_outside_equal_widths_picks_extreme_rule(value):
    basis = FuzzyBasis.uniform(4, centres=(-1.5, 0.0, 1.5))
    x = np.full(4, value)
    extreme = basis.rule_index((2,) * 4 if value > 0 else (0,) * 4)
    for phi in (basis.evaluate(x), _kernel(basis, x)):
        assert np.all(np.isfinite(phi))
        assert phi.sum() == pytest.approx(1.0, abs=1e-15)
        assert phi[extreme] == 1.0


def test_far_outside_mixed_signs_and_unequal_widths():
    widths = np.array([[1.0, 0.5, 2.0], [0.3, 0.3, 0.3], [1.0, 1.0, 1.0], [3.0, 1.0, 1.0]])
    basis = FuzzyBasis(np.tile([-1.0, 0.0, 1.0], (4, 1)), widths)
    x = np.array([1e150, -1e300, 1e3, -1e200])
    # Far away the widest set wins; among equal widths the outermost centre on x's side.
    expected = basis.rule_index((2, 0, 2, 0))
    for phi in (basis.evaluate(x), _kernel(basis, x)):
        assert np.all(np.isfinite(phi))
        assert phi.sum() == pytest.approx(1.0, abs=1e-15)
        assert phi[expected] == 1.0


@pytest.mark.parametrize("value", [-40.0, -25.0, 25.0, 40.0])
def test_beyond_underflow_of_plain_memberships_still_exact(value):
    # exp(-1/2 d^2)^4 underflows to 0 here: a literal float evaluation of (6) would be 0/0.
    basis = FuzzyBasis.uniform(4, centres=(-1.0, 0.0, 1.0), width=0.5)
    x = np.full(4, value)
    ref = reference_basis(x, basis.centres, basis.widths)
    _assert_close(basis.evaluate(x), ref, rtol=0, atol=1e-15)
    _assert_close(_kernel(basis, x), ref, rtol=0, atol=1e-15)


# ---------------------------------------------------------------------------- kernel
@given(bases_and_points(max_inputs=4, max_sets=4), st.sampled_from([1.0, 1e2, 1e200]))
def test_kernel_equals_numpy_path(case, scale):
    basis, x = case
    x = x * scale
    _assert_close(_kernel(basis, x), basis.evaluate(x), rtol=1e-13, atol=1e-16)


def test_kernel_work_holds_memberships_and_dot():
    basis = FuzzyBasis.uniform(4, centres=(-1.5, 0.0, 1.5))
    x = np.array([0.2, 0.5, 0.6, 0.4])
    out, work = basis.scratch()
    basis_into(x, np.array(basis.centres), np.array(basis.widths), out, work)
    _assert_close(work, basis.memberships(x), rtol=1e-14)
    v = np.linspace(0, 1, 81)
    assert estimate(v, out) == pytest.approx(basis.output(v, x), rel=1e-14)


def test_bench_basis_smoke():
    res = bench_basis(1000, n_python_calls=100, n_numpy_calls=5, batch=100)
    assert res["n_rules"] == 81
    for key in ("kernel_ns", "kernel_layout_ns", "kernel_python_ns", "numpy_point_ns",
                "numpy_batched_ns"):
        assert res[key] > 0


# ---------------------------------------------------------------------------- equally spaced route
PAPER_GRIDS = [((-1.5, 0.0, 1.5), 1.0), ((-1.0, 0.0, 1.0), 1.0)]
#: Far outside the grid, on both sides, up to the largest floats.
FAR_OUT = [1e3, -1e3, 1e150, -1e150, 1e300, -1e300, 1.7e308, -1.7e308]
#: The reference's cost grows with |x| (it keeps every digit of x - c), so many-rule property
#: tests draw moderately far points only; FAR_OUT is checked on one or two inputs.
coordinates = st.one_of(st.floats(-6, 6), st.sampled_from([1e3, -1e3, 40.0, -40.0, 0.75]))


def _takes_uniform_route(basis: FuzzyBasis) -> np.ndarray:
    return basis.layout()[:, 0] > 0


def _check_against_reference(basis: FuzzyBasis, x, atol: float = REF_ATOL) -> np.ndarray:
    x = np.asarray(x, dtype=float)
    # Enough digits that x - c keeps every digit of c even at |x| = 1e308.
    dps = 40 + int(np.log10(max(1.0, np.abs(x).max())))
    ref = reference_basis(x, basis.centres, basis.widths, dps=dps)
    phi = _kernel(basis, x)
    # The two kernels take the same route with the same constants: identical results.
    np.testing.assert_array_equal(_kernel_layout(basis, x), phi)
    assert np.all(np.isfinite(phi)) and np.all(phi >= 0)
    _assert_close(phi.sum(), 1.0, rtol=0, atol=4 * basis.n_inputs * EPS)
    _assert_close(phi, ref, rtol=0, atol=atol)
    return phi


@pytest.mark.parametrize("centres, width", PAPER_GRIDS)
@given(x=arrays(np.float64, (4,), elements=coordinates))
def test_paper_grids_take_uniform_route_and_equal_reference(centres, width, x):
    basis = FuzzyBasis.uniform(4, centres=centres, width=width)
    assert _takes_uniform_route(basis).all()
    _check_against_reference(basis, x)


@pytest.mark.slow  # high-precision reference far outside
@pytest.mark.parametrize("centres, width", PAPER_GRIDS)
@pytest.mark.parametrize("value", FAR_OUT)
def test_paper_grids_far_outside_equal_reference(centres, width, value):
    basis = FuzzyBasis.uniform(2, centres=centres, width=width)
    phi = _check_against_reference(basis, [value, 0.3])
    # The outer set on x's side takes everything: exactly, not just to 1e-14.
    out, work = basis.scratch()
    basis_into(np.array([value, 0.3]), basis.centres, basis.widths, out, work)
    side = 2 if value > 0 else 0
    np.testing.assert_array_equal(work[0], np.eye(3)[side])
    np.testing.assert_array_equal(phi[3 * side:3 * side + 3], work[1])


@st.composite
def equally_spaced_bases(draw):
    """Equally spaced sets with one width per input (dyadic, so the spacing is exact)."""
    n = draw(st.integers(1, 3))
    m = draw(st.integers(2, 5))
    c0 = np.array(draw(st.lists(st.integers(-32, 32), min_size=n, max_size=n))) / 16
    spacing = np.array(draw(st.lists(st.integers(3, 32), min_size=n, max_size=n))) / 16
    widths = np.array(draw(st.lists(st.floats(0.5, 3), min_size=n, max_size=n)))
    centres = c0[:, None] + spacing[:, None] * np.arange(m)
    x = draw(arrays(np.float64, (n,), elements=coordinates))
    return FuzzyBasis(centres, np.repeat(widths[:, None], m, axis=1)), x


@given(equally_spaced_bases())
def test_equally_spaced_route_equals_reference(case):
    basis, x = case
    assert _takes_uniform_route(basis).all()
    _check_against_reference(basis, x)


@pytest.mark.slow  # high-precision reference far outside
@pytest.mark.parametrize("m", [2, 4, 5])
@pytest.mark.parametrize("value", FAR_OUT)
def test_equally_spaced_route_far_outside(m, value):
    basis = FuzzyBasis.uniform(1, centres=np.arange(m) * 0.75 - 1.0, width=0.6)
    assert _takes_uniform_route(basis).all()
    phi = _check_against_reference(basis, [value])
    assert phi[-1 if value > 0 else 0] == 1.0


@pytest.mark.slow  # high-precision reference far outside
@pytest.mark.parametrize("centres, widths", [
    ([[-1.5, 0.0, 1.6]], 1.0),                          # unequal spacing
    ([[0.0, 1.0, np.nextafter(2.0, 3.0)]], 1.0),        # unequal by one ulp
    ([[-1.0, 0.0, 1.0]], [[1.0, 1.0, 1.1]]),            # unequal widths
    ([[1.0, 0.0, -1.0]], 1.0),                          # descending centres
    ([[0.0, 0.0, 0.0]], [[1.0, 2.0, 0.5]]),             # coincident centres
    ([[-1.0, 0.0, 1.0]], 0.03),                         # b = 555 > 350: too far apart
    ([[0.5]], 1.0),                                     # a single set
])
def test_other_layouts_take_general_route(centres, widths):
    basis = FuzzyBasis(centres, widths)
    assert not _takes_uniform_route(basis).any()
    np.testing.assert_array_equal(basis.layout(), 0.0)
    for value in [-3.0, -0.4, 0.0, 0.7, 2.5, *FAR_OUT]:
        _check_against_reference(basis, [value])


@given(bases_and_points(max_inputs=4, max_sets=4), st.sampled_from([1.0, 1e2, 1e200]))
def test_layout_kernel_equals_plain_kernel(case, scale):
    basis, x = case
    x = x * scale
    np.testing.assert_array_equal(_kernel_layout(basis, x), _kernel(basis, x))


def test_mixed_routes_in_one_basis():
    centres = np.array([[-1.5, 0.0, 1.5], [-1.5, 0.0, 1.6], [-1.0, 0.0, 1.0], [-1.0, 0.0, 1.0]])
    widths = np.array([[1.0] * 3, [1.0] * 3, [0.5, 0.5, 0.5], [0.5, 0.7, 0.5]])
    basis = FuzzyBasis(centres, widths)
    np.testing.assert_array_equal(_takes_uniform_route(basis), [True, False, True, False])
    rng = np.random.default_rng(11)
    for x in [*rng.uniform(-3, 3, (10, 4)), np.array([1e3, -1e3, 40.0, -40.0])]:
        _check_against_reference(basis, x)
    two = FuzzyBasis(centres[:2], widths[:2])
    for x in ([1e150, -1e300], [-1.7e308, 1.7e308], [0.2, 1e300]):
        _check_against_reference(two, x)


@pytest.mark.parametrize("width", [0.2, 0.05])
def test_narrow_equally_spaced_sets(width):
    # b = 12.5 and 200. At a midpoint the two neighbours tie exactly.
    basis = FuzzyBasis.uniform(1, centres=(-1.0, 0.0, 1.0), width=width)
    assert _takes_uniform_route(basis).all()
    for mid, pair in [(0.5, slice(1, 3)), (-0.5, slice(0, 2))]:
        tie = _kernel(basis, [mid])[pair]
        assert tie[0] == tie[1]
        _check_against_reference(basis, [mid])
    for value in [-1e300, -1e3, -1.0, 0.0, 1.0, 1e3, 1e300]:
        _check_against_reference(basis, [value])
    # Off the midpoints and centres the exponent is ~b, so its rounding is ~b ulp (on either
    # route: x - c is rounded before it is squared).
    for value in [-0.37, 0.123, 0.61, 1.4]:
        _check_against_reference(basis, [value], atol=1e-14 * max(1.0, width ** -2 / 2))


def test_layout_values_and_validation():
    basis = FuzzyBasis.uniform(3, centres=(-1.5, 0.0, 1.5))
    layout = basis.layout()
    assert layout.shape == (3, 2)
    np.testing.assert_allclose(layout, [[1.5, np.exp(-2.25)]] * 3, rtol=1e-15)
    with pytest.raises(ValueError, match="one shape"):
        basis_layout(np.zeros((2, 3)), np.ones((2, 2)))


# ---------------------------------------------------------------------------- validation
@pytest.mark.parametrize("centres, widths, message", [
    ([[0.0, 1.0]], [[1.0, 0.0]], "widths must be > 0, got 0"),
    ([[0.0, 1.0]], [[1.0, -2.0]], "widths must be > 0, got -2"),
    ([[0.0, 1.0]], [[1.0, np.inf]], "widths must be finite"),
    ([[0.0, 1.0]], [[1.0, 1e-310]], "finite reciprocal"),
    ([[0.0, np.nan]], [[1.0, 1.0]], "centres must be finite"),
    ([0.0, 1.0], [1.0, 1.0], "shape (n_inputs, n_sets)"),
    ([[0.0, 1.0]], [[1.0, 1.0, 1.0]], "does not broadcast"),
    (np.zeros((2, 0)), 1.0, "both >= 1"),
    ([["a", "b"]], 1.0, "real numbers"),
    ([[-1.0, 0.0, 1.0], [0.0, 0.0, 1.0]], 1.0,
     "the sets of input 1 must differ: centre 0 with width 1 is given twice"),
])
def test_bad_parameters(centres, widths, message):
    with pytest.raises(ParameterError, match=message.replace("(", r"\(").replace(")", r"\)")):
        FuzzyBasis(centres, widths)


def test_one_centre_with_two_widths_is_two_sets():
    basis = FuzzyBasis([[0.0, 0.0, 1.0]], [[1.0, 2.0, 1.0]])
    assert basis.n_rules == 3


def test_widths_broadcast_and_arrays_are_read_only():
    basis = FuzzyBasis([[-1.0, 0.0, 1.0], [-2.0, 0.0, 2.0]], 0.5)
    assert basis.widths.shape == (2, 3)
    assert (basis.n_inputs, basis.n_sets, basis.n_rules) == (2, 3, 9)
    with pytest.raises(ValueError):
        basis.centres[0, 0] = 3.0
    assert basis == FuzzyBasis([[-1.0, 0.0, 1.0], [-2.0, 0.0, 2.0]], [[0.5] * 3] * 2)
    assert hash(basis) == hash(FuzzyBasis(basis.centres, basis.widths))
    assert basis != FuzzyBasis.uniform(2)


def test_bad_evaluation_inputs():
    basis = FuzzyBasis.uniform(2)
    with pytest.raises(ValueError, match=r"shape \(\.\.\., 2\)"):
        basis.evaluate(np.zeros(3))
    with pytest.raises(ValueError, match="finite"):
        basis.evaluate([0.0, np.nan])
    with pytest.raises(ValueError, match="finite"):
        basis.evaluate([np.inf, 0.0])
    with pytest.raises(ValueError, match=r"v must have shape \(9,\)"):
        basis.output(np.zeros(8), [0.0, 0.0])
    with pytest.raises(ValueError, match="indices"):
        basis.rule_index((0, 3))
    with pytest.raises(ParameterError, match="n_inputs must be an integer >= 1"):
        FuzzyBasis.uniform(0)
