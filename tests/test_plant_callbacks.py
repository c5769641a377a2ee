"""One compiled loop serves every plant: a plant enters it as two C callbacks.

The plant module holds f and g and their callbacks; the loop module is shared. A new plant
must not compile the loop again (one specialisation of ``run`` for plants of any size), its
module must hold no loop, and the loop must read its numbers of loops and states off the
arrays: a 1-loop and a 3-loop plant through the same machine code give their own results.
That those results are the bits of the loop with the plant inlined is
tests/test_loop_bit_identity.py's (its frozen loop calls f and g directly).
"""

from __future__ import annotations

import numpy as np
import pytest
import sympy as sp
from numba import njit
from numba.core.errors import TypingError

from fvsafc.control import controller
from fvsafc.control.fuzzy_basis import FuzzyBasis
from fvsafc.model.plant import Plant, delayed, state
from fvsafc.model.plant import t as t_sym
from fvsafc.simulation import compiled
from fvsafc.simulation.plant_calls import ACCEL_SIGNATURE, call_plant
from fvsafc.simulation.simulator import simulate


def _plant(n: int, gain: float) -> Plant:
    xs, xts = state(n), delayed(n)
    f = tuple(-gain * sp.sin(xs[2 * i]) - xs[2 * i + 1] for i in range(n))
    g = tuple(sp.Rational(1, 10) * sp.tanh(xts[2 * i]) for i in range(n))
    return Plant(name=f"callbacks-{n}", f=f, g=g, tau=(sp.Rational(1, 50),) * n,
                 x0=tuple(0.3 * (i + 1) for i in range(2 * n)))


def _controllers(n: int):
    ref = sp.sin(t_sym) / 5
    basis = FuzzyBasis.uniform(2, centres=(-1.0, 0.0, 1.0), width=1.0)
    return [controller.gd_fuzzy(8.0, 20.0, 0.5, ref, basis=basis, n_states=2 * n,
                                f_inputs=(2 * i, 2 * i + 1), g_inputs=(2 * i, 2 * i + 1))
            for i in range(n)]


def test_plants_of_one_and_three_loops_share_one_compiled_loop():
    one, three = _plant(1, 4.0), _plant(3, 9.0)
    r1 = simulate(one, _controllers(1), 0.3)
    run = compiled.loop_module().run
    n_sig = len(run.signatures)
    r3 = simulate(three, _controllers(3), 0.3)
    assert r1.success and r3.success
    assert r1.x.shape[1] == 2 and r3.x.shape[1] == 6
    loops = {id(compiled.plant_module(p).loop_module) for p in (one, three)}
    assert loops == {id(compiled.loop_module())}
    # The same machine code for both: the callbacks are typed by their signature alone, so
    # another plant (of another size) adds no specialisation.
    assert len(run.signatures) == n_sig
    for p in (one, three):
        plant_mod = compiled.plant_module(p).plant_module
        assert not hasattr(plant_mod, "run") and not hasattr(plant_mod, "run_core")
        assert plant_mod.N_LOOPS == p.n_loops


def test_each_plant_gets_its_own_f_and_g_through_the_shared_loop():
    # Same structure, another gain in f: a loop that kept the first plant's callbacks (or
    # read a stale N_X) would give the first plant's trajectory.
    slow, fast = _plant(2, 2.0), _plant(2, 12.0)
    a = simulate(slow, _controllers(2), 0.3)
    b = simulate(fast, _controllers(2), 0.3)
    assert not np.array_equal(a.x, b.x)
    again = simulate(slow, _controllers(2), 0.3)
    assert again.x.tobytes() == a.x.tobytes()


def test_a_plant_loop_is_cached_only_when_both_of_its_modules_are(tmp_path):
    from types import SimpleNamespace

    def module(stem):
        callback = SimpleNamespace(address=0)
        return SimpleNamespace(__file__=str(tmp_path / f"{stem}.py"), accel_current_c=callback,
                               accel_delayed_c=callback, run=lambda *args: 0)

    loop = compiled.PlantLoop(module("fvsafc_gen_plant_p"), module("fvsafc_gen_loop_l"))
    cache = tmp_path / "__pycache__"
    cache.mkdir()
    assert not compiled.loop_cached(loop)
    (cache / "fvsafc_gen_loop_l.run-400.py311.1.nbc").write_bytes(b"")
    assert not compiled.loop_cached(loop)      # the plant's callbacks would still compile
    (cache / "fvsafc_gen_plant_p.accel_delayed_c-90.py311.1.nbc").write_bytes(b"")
    assert not compiled.loop_cached(loop)      # one of its two callbacks only
    (cache / "fvsafc_gen_plant_p.accel_current_c-80.py311.1.nbc").write_bytes(b"")
    assert compiled.loop_cached(loop)


def test_call_plant_calls_the_callback_on_contiguous_float64_arrays_only():
    from numba import cfunc

    @cfunc(ACCEL_SIGNATURE)
    def probe(t, x, p, out):
        out[0] = t + x[1] * p[0]
        out[1] = x[0] - p[1]

    @njit
    def call(address, t, x, p, out):
        call_plant(address, t, x, p, out)

    out = np.zeros(2)
    call(probe.address, 0.5, np.array([3.0, 2.0]), np.array([4.0, 1.5]), out)
    assert out.tolist() == [0.5 + 2.0 * 4.0, 3.0 - 1.5]
    with pytest.raises(TypingError, match="C-contiguous float64"):
        call(probe.address, 0.5, np.arange(4.0)[::2], np.ones(2), out)
    with pytest.raises(TypingError, match="C-contiguous float64"):
        call(probe.address, 0.5, np.ones(2), np.arange(2), out)
    with pytest.raises(TypingError, match="address as an integer"):
        call(0.5, 0.5, np.ones(2), np.ones(2), out)
