"""The reaching layer of a run without the argument checks gives the bits of the checked call.

:func:`fvsafc.theory.bounds.boundary_layer_delta` skips the checks of
:func:`~fvsafc.theory.bounds.boundary_layer` for inputs they would pass, and hands every other
input to it. Here both are run on the same inputs: admissible ones (which must take the fast
path, checked by a ``boundary_layer`` that fails if called), refused and overflowing ones
(which must raise what ``boundary_layer`` raises), and the layers of
:func:`~fvsafc.simulation.metrics.reaching_layer` for every kind of reaching law.
"""

from __future__ import annotations

import numpy as np
import pytest
import sympy as sp

from fvsafc.control import controller
from fvsafc.control.params import FVSAFCParams
from fvsafc.examples import paper
from fvsafc.simulation.metrics import reaching_layer
from fvsafc.theory import bounds

GAINS = [(170.0, 60.0, 1.1, 0.3),       # Example 1's loop
         (150.0, 20.0, 0.5, 1.5),       # omega1 < omega2: (33)-(34) take any exponents > 0
         (1e-3, 1e3, 2.9, 0.1),
         (5.0, 5.0, 1.0, 1.0)]

D_VALUES = [np.array([0.0]),
            np.array([-0.0]),
            np.array([0.0, 1e-300, 5e-324, 1e-12, 1e-3, 0.7, 3.0, 1e5]),
            np.exp(np.random.default_rng(3).uniform(-60.0, 30.0, 200)),
            np.array([1.0, 2.0, 3.0, 4.0])[::2]]    # not contiguous


def _checked(D, k1, k2, w1, w2):
    """The checked layer, or the error it raises (type and message)."""
    try:
        return np.asarray(bounds.boundary_layer(D, k1, k2, w1, w2, sharp=False).delta, float)
    except Exception as exc:   # noqa: BLE001 -- compared below
        return type(exc), str(exc)


def _fast(D, k1, k2, w1, w2):
    try:
        return bounds.boundary_layer_delta(D, k1, k2, w1, w2)
    except Exception as exc:   # noqa: BLE001 -- compared below
        return type(exc), str(exc)


def _assert_same(a, b):
    if isinstance(a, tuple) or isinstance(b, tuple):
        assert a == b
    else:
        assert a.dtype == b.dtype and a.shape == b.shape
        assert a.tobytes() == b.tobytes()


@pytest.mark.parametrize("gains", GAINS)
@pytest.mark.parametrize("j", range(len(D_VALUES)))
def test_admissible_inputs_take_the_fast_path_and_give_the_same_bits(gains, j, monkeypatch):
    D = D_VALUES[j]
    want = _checked(D, *gains)
    assert not isinstance(want, tuple)

    def refuse(*args, **kw):
        raise AssertionError("boundary_layer called for an admissible input")

    with monkeypatch.context() as m:
        m.setattr(bounds, "boundary_layer", refuse)
        got = bounds.boundary_layer_delta(D, *gains)
    _assert_same(got, want)


@pytest.mark.parametrize("D, gains", [
    (np.array([1e300]), GAINS[0]),              # (34) overflows: OverflowError
    (np.array([1e10]), (1e-300, 1.0, 1e-3, 1.0)),
    (np.array([0.5, -1.0]), GAINS[0]),          # refused with its index
    (np.array([np.nan]), GAINS[0]),
    (np.array([np.inf]), GAINS[0]),
    (np.array([-np.inf, 1.0]), GAINS[0]),
    (np.array([1.0]), (0.0, 60.0, 1.1, 0.3)),
    (np.array([1.0]), (170.0, -60.0, 1.1, 0.3)),
    (np.array([1.0]), (170.0, 60.0, np.inf, 0.3)),
    (np.array([1.0]), (170.0, 60.0, 1.1, np.nan)),
    (np.array([1.0]), (170, 60, 1, 1)),         # ints: the checked call
    (np.array([1.0]), tuple(np.float64(g) for g in GAINS[0])),
    (np.array([1.0]), (True, 60.0, 1.1, 0.3)),
    (np.array([1.0]), ("1", 60.0, 1.1, 0.3)),
    (np.array([[1.0, 2.0]]), GAINS[0]),         # not 1-D
    (np.array(0.7), GAINS[0]),
    (np.array([], float), GAINS[0]),
    (np.array([1, 2]), GAINS[0]),               # not float
    ([0.7, 0.0], GAINS[0]),                     # not an array
    (0.7, GAINS[0]),
])
def test_other_inputs_give_what_boundary_layer_gives(D, gains):
    _assert_same(_fast(D, *gains), _checked(D, *gains))


def _checked_reaching_layer(controllers, d_tail, band):
    """reaching_layer as it was, with the checked boundary_layer."""
    d = np.asarray(d_tail, dtype=float)
    out = np.full(d.shape, float(band))
    for i, c in enumerate(controllers):
        if c.reaching == "two_power":
            col, pos = out[..., i], d[..., i] > 0
            if pos.any():
                layer = np.asarray(bounds.boundary_layer(d[..., i][pos], *c.reaching_params,
                                                         sharp=False).delta, float)
                col[pos] = np.where(layer > band, layer, float(band))
        elif c.reaching == "saturation":
            out[..., i] = c.reaching_params[1]
    return out


def _loops():
    ref = sp.sin(sp.Symbol("t", real=True))
    params = FVSAFCParams.from_flat(sigma1=0.5, sigma2=0.01, mu1=1.2, mu2=1.1, k1=170.0,
                                    k2=60.0, omega1=1.1, omega2=0.3, lambda1=0.05,
                                    lambda2=0.05)
    _, (two, other) = paper.get_example("example1")
    return {
        "two-power": [two, other],
        "saturation": [controller.linear_smc(5.0, 50.0, ref),
                       controller.linear_smc(5.0, 50.0, ref, Phi=3.0)],
        "mixed": [two, controller.linear_smc(5.0, 50.0, ref, Phi=0.2)],
        "linear-reach": [controller.fvsafc_linear_reach(params, ref, k=5.0), two],
        "sign": [controller.linear_smc(5.0, 50.0, ref, sign=True), two],
    }


@pytest.mark.parametrize("loops", ["two-power", "saturation", "mixed", "linear-reach", "sign"])
@pytest.mark.parametrize("band", [5e-3, 1e-9, 2.0])     # 2.0: the band wider than the layer
def test_reaching_layer_gives_the_checked_layers(loops, band):
    controllers = _loops()[loops]
    d_tails = [np.array([0.0, 0.0]),                    # D = 0: the band
               np.array([0.7, 3.0]),
               np.array([1e-12, 1e4]),
               np.array([[0.0, 1.0], [2.0, 1e-9], [1e3, 0.0], [5e-324, 0.05]]),   # cases
               [0.25, 0.0]]
    for d_tail in d_tails:
        _assert_same(reaching_layer(controllers, d_tail, band),
                     _checked_reaching_layer(controllers, d_tail, band))
    for bad in ([np.inf, 1.0], [1e300, 1.0]):           # refused as before, same message
        try:
            _checked_reaching_layer(controllers, bad, band)
        except Exception as exc:   # noqa: BLE001 -- the same must be raised
            with pytest.raises(type(exc)) as info:
                reaching_layer(controllers, bad, band)
            assert str(info.value) == str(exc)
        else:
            _assert_same(reaching_layer(controllers, bad, band),
                         _checked_reaching_layer(controllers, bad, band))
