"""Which states the fuzzy estimators of each loop read: the full state or the loop's own.

The estimates ``f_hat = v1^T phi(x)`` and ``g_hat = v2^T phi(x_tau)`` of (7) evaluate the
full-grid basis (6) on some of the plant's states. With every state as input a plant of ``n``
loops and ``m`` sets per input has ``N = m^(2n)`` rules per estimator (3 sets, 4 loops: 6,561),
and the cost of a control step grows with ``N``; with each loop reading only its own
``x_i, x_i'`` it has ``m^2`` (9). The choice, per loop a tuple of state indices into
``x = (x1, x1dot, x2, x2dot, ...)``:

- ``"full"`` -- every loop reads all ``2n`` states (the default; the paper's Examples);
- ``"loop"`` -- loop ``i`` reads ``(2i, 2i + 1)``: the f-estimator ``x(t)``, the g-estimator
  the delayed ``x(t - tau_i)`` of the same two states;
- an explicit list per loop, e.g. ``[[0, 1, 2], [2, 3, 0]]``.

Both estimators of a loop read the same indices (f the current state, g the delayed one).
The simulator stacks every loop's weights in one array, so every loop needs the same number of
inputs (the same rule count); :func:`estimator_inputs` refuses lists of unequal lengths.
"""

from __future__ import annotations

import numbers
from collections.abc import Sequence

from fvsafc.common.errors import ParameterError
from fvsafc.control.fuzzy_basis import FuzzyBasis

__all__ = ["BASIS_CHOICES", "estimator_inputs", "loop_basis", "rules_per_estimator"]

#: The named choices of the estimators' inputs (explicit lists besides).
BASIS_CHOICES: tuple[str, ...] = ("full", "loop")


def estimator_inputs(basis: str | Sequence[Sequence[int]], n_loops: int, *,
                     key: str = "basis") -> tuple[tuple[int, ...], ...]:
    """The state indices each loop's estimators read.

    Parameters
    ----------
    basis : {"full", "loop"} or sequence of sequences of int
        A name of :data:`BASIS_CHOICES`, or one list of state indices per loop (0-based into
        ``x = (x1, x1dot, x2, x2dot, ...)``).
    n_loops : int
        Loops of the plant (1).
    key : str
        Names the choice in error messages (``controller.basis`` in experiment files).

    Returns
    -------
    tuple of tuple of int
        One tuple per loop, in the order the basis (6) reads them.

    Raises
    ------
    ParameterError
        One line naming ``key`` and the value: an unknown name, not one list per loop, an
        empty list, an index that is not an integer or outside ``[0, 2 n_loops)``, a repeated
        index, or lists of different lengths.
    """
    if isinstance(n_loops, bool) or not isinstance(n_loops, numbers.Integral) or n_loops < 1:
        raise ParameterError(f"n_loops must be a positive integer, got "
                             f"{type(n_loops).__name__} {n_loops!r}")
    n_x = 2 * n_loops
    if isinstance(basis, str):
        if basis == "full":
            return (tuple(range(n_x)),) * n_loops
        if basis == "loop":
            return tuple((2 * i, 2 * i + 1) for i in range(n_loops))
        raise ParameterError(f"{key}: must be one of {list(BASIS_CHOICES)} or one list of state "
                             f"indices per loop, got {basis!r}")
    if (not isinstance(basis, Sequence) or len(basis) != n_loops
            or not all(isinstance(x, Sequence) and not isinstance(x, str) for x in basis)):
        raise ParameterError(f"{key}: must be {list(BASIS_CHOICES)} or one list of state "
                             f"indices per loop ({n_loops} lists), got {basis!r}")
    out = []
    for i, idx in enumerate(basis):
        where = f"{key}: loop {i + 1} reads {list(idx)!r}"
        if not idx:
            raise ParameterError(f"{where}: needs at least one state index")
        for j in idx:
            if isinstance(j, bool) or not isinstance(j, numbers.Integral):
                raise ParameterError(f"{where}: state indices are integers, got {j!r}")
            if not 0 <= j < n_x:
                raise ParameterError(f"{where}: state index {j} out of range 0..{n_x - 1} "
                                     f"(x = {', '.join(_state_names(n_loops))})")
        if len(set(idx)) != len(idx):
            twice = sorted({j for j in idx if list(idx).count(j) > 1})
            raise ParameterError(f"{where}: state index {twice[0]} given twice")
        out.append(tuple(int(j) for j in idx))
    if len({len(x) for x in out}) > 1:
        raise ParameterError(f"{key}: every loop must read the same number of states (the "
                             f"simulator stacks the loops' weights in one array), got "
                             f"{[list(x) for x in out]}")
    return tuple(out)


def _state_names(n_loops: int) -> list[str]:
    # As the plant's state symbols and experiment files name them.
    return [name for i in range(1, n_loops + 1) for name in (f"x{i}", f"x{i}dot")]


def loop_basis(basis: FuzzyBasis, inputs: Sequence[int]) -> FuzzyBasis:
    """The basis (6) of one loop's estimators: the rows of a full-state basis it reads.

    Parameters
    ----------
    basis : FuzzyBasis
        A basis with one row of sets per plant state (``n_inputs == 2 n``).
    inputs : sequence of int
        The loop's state indices (:func:`estimator_inputs`).

    Returns
    -------
    FuzzyBasis
        ``basis`` itself when ``inputs`` is every state in order (so the full basis runs as
        before, bit for bit), else the sets of the listed states in that order.

    Raises
    ------
    ParameterError
        For an index that is not a row of ``basis`` (a basis of fewer rows than states).
    """
    inputs = tuple(inputs)
    if inputs == tuple(range(basis.n_inputs)):
        return basis
    bad = [i for i in inputs if not (isinstance(i, numbers.Integral) and not isinstance(i, bool)
                                     and 0 <= i < basis.n_inputs)]
    if bad:
        raise ParameterError(f"loop_basis: state index {bad[0]!r} of {list(inputs)} is not a row "
                             f"of the basis, which has {basis.n_inputs} (give the full-state "
                             f"basis, one row per plant state: FuzzyBasis.uniform(2 n))")
    rows = list(inputs)
    return FuzzyBasis(basis.centres[rows], basis.widths[rows])


def rules_per_estimator(n_sets: int, inputs: Sequence[Sequence[int]]) -> int:
    """Rules of the full-grid basis (6) of each estimator: ``m`` to the number of inputs.

    Parameters
    ----------
    n_sets : int
        Gaussian sets per input ``m``.
    inputs : sequence of sequences of int
        From :func:`estimator_inputs` (every loop reads as many states).

    Returns
    -------
    int
        ``m ** len(inputs[0])``: ``m^(2n)`` for ``"full"``, ``m^2`` for ``"loop"``.
    """
    return int(n_sets) ** len(inputs[0])
