"""One loop's controller of the reference simulator, in plain Python.

The surface (2), control law (15) and the rate of the adaptive law (14) come from
:mod:`fvsafc.derive.symbolic` through :func:`sympy.lambdify` (the surface and the law in one
pass, reduced as the compiled step is: :func:`fvsafc.codegen.printer.reduce_expressions`), and
the basis (10) from
:meth:`fvsafc.control.fuzzy_basis.FuzzyBasis.evaluate`: nothing is retyped from the compiled
loop. :mod:`fvsafc.simulation.reference_sim` closes the loop with these controllers.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np
import sympy as sp

from fvsafc.codegen.printer import POWER_FROM_SHARED, exact_lambdify, reduce_expressions
from fvsafc.control.controller import OPEN_LOOP_PAIR, LoopController
from fvsafc.control.laws import law_module
from fvsafc.derive import symbolic
from fvsafc.model.plant import t as t_sym

__all__ = ["ReferenceController", "ControlOutput", "LawValues"]


@dataclass(frozen=True)
class ControlOutput:
    """One loop's controller at one control instant.

    Attributes
    ----------
    s, u, e, edot, fhat, ghat, eps : float
        Surface, control, tracking error and rate, estimates and approximation error (9).
    v : ndarray (2, N) or None
        Weights after the Euler step of the adaptive law (None without adaptation).
    z : float
        Dirty-derivative filter state after the step (``measured`` eps; else unchanged).
    v_norm : float
        ``||v||`` after the step (0 without adaptation).
    """

    s: float
    u: float
    e: float
    edot: float
    fhat: float
    ghat: float
    eps: float
    v: np.ndarray | None
    z: float
    v_norm: float


class LawValues(NamedTuple):
    """Surface, control and estimates of one loop at one instant; the bases are None without
    adaptation."""

    s: float
    u: float
    e: float
    edot: float
    fhat: float
    ghat: float
    phi_f: np.ndarray | None
    phi_g: np.ndarray | None


class ReferenceController:
    """One loop's controller in plain Python, lambdified from :mod:`fvsafc.derive.symbolic`.

    Parameters
    ----------
    controller : LoopController
    loop : int
        Index i of the loop: the controller tracks ``x[2 i]`` with rate ``x[2 i + 1]``.
    """

    def __init__(self, controller: LoopController, loop: int):
        self.controller = controller
        self.loop = int(loop)
        self.open_loop = (controller.surface, controller.reaching) == OPEN_LOOP_PAIR
        rate_args = (symbolic.eps, symbolic.lambda1, symbolic.lambda2, symbolic.alpha1,
                     symbolic.alpha2)
        self._terminal_rate = sp.lambdify(rate_args, symbolic.adaptive_law_rate(), "math")
        self._reference = [exact_lambdify(t_sym, r, "math")
                           for r in controller.reference_derivatives()]
        if self.open_loop:
            return
        deriv = symbolic.derive_control_law(controller.surface, controller.reaching)
        # The step as the compiled loop evaluates it: s and u in one pass, with the same
        # shared powers and temporaries (the printer's reduction) and the generated module's
        # own power helpers, run as plain Python.
        helpers = {name: getattr(law_module(), name).py_func for name in POWER_FROM_SHARED}
        self._step = sp.lambdify(deriv.step_inputs, deriv.step_outputs(),
                                 [helpers, "math"], cse=reduce_expressions)
        self._law_params = controller.surface_params + controller.reaching_params

    def reference(self, t: float) -> tuple[float, float, float]:
        """Reference and its first two derivatives (Assumption 1).

        Parameters
        ----------
        t : float
            Time.

        Returns
        -------
        tuple of float
            ``(xd, xd', xd'')`` at ``t``.
        """
        return tuple(float(r(t)) for r in self._reference)

    def bases(self, x: np.ndarray, x_tau: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Fuzzy basis functions (10) on the controller's inputs.

        Parameters
        ----------
        x, x_tau : ndarray (n_x,)
            Current and delayed state.

        Returns
        -------
        tuple of ndarray (N,)
            ``phi(x)`` and ``phi(x_tau)``.
        """
        c = self.controller
        return (c.basis_f.evaluate(np.asarray(x)[list(c.f_inputs)]),
                c.basis_g.evaluate(np.asarray(x_tau)[list(c.g_inputs)]))

    def law(self, e: float, edot: float, fhat: float, ghat: float,
            xdd: float) -> tuple[float, float]:
        """Surface and control law, e.g. (2) and (15).

        Parameters
        ----------
        e, edot : float
            Tracking error and its rate.
        fhat, ghat : float
            Estimates of f and g.
        xdd : float
            Second derivative of the reference.

        Returns
        -------
        tuple of float
            ``(s, u)``; ``(0, 0)`` for an open loop.
        """
        if self.open_loop:
            return 0.0, 0.0
        s, u = self._step(e, edot, fhat, ghat, xdd, *self._law_params)
        return float(s), float(u)

    def weight_rate(self, eps: float, s: float) -> float:
        """Scalar ``r`` with ``v' = r Phi``: ``-r(eps)`` of (14), ``gamma s``, or 0.

        Parameters
        ----------
        eps : float
            Approximation error (9).
        s : float
            Surface (gradient adaptation).

        Returns
        -------
        float
        """
        c = self.controller
        if c.adaptation == "terminal":
            return -float(self._terminal_rate(eps, *c.adaptation_params))
        if c.adaptation == "gradient":
            return c.adaptation_params[0] * s
        return 0.0

    def weight_step(self, eps: float, s: float, dt: float) -> float:
        """Euler increment factor ``dt r`` of (14), rounded as the compiled loop rounds it.

        Parameters
        ----------
        eps : float
            Approximation error (9).
        s : float
            Surface (gradient adaptation).
        dt : float
            Control period.

        Returns
        -------
        float
        """
        c = self.controller
        if c.adaptation == "terminal":
            return -dt * float(self._terminal_rate(eps, *c.adaptation_params))
        if c.adaptation == "gradient":
            return dt * c.adaptation_params[0] * s
        return 0.0

    def evaluate(self, t: float, x: np.ndarray, x_tau: np.ndarray,
                 v: np.ndarray | None, ref: tuple | None = None) -> LawValues:
        """Surface, estimates and control at ``t`` from the state and the weights.

        Parameters
        ----------
        t : float
        x, x_tau : ndarray (n_x,)
            Current state and the state at ``t - tau_i(t)`` (the g-estimator's input).
        v : ndarray (2, N) or None
            Weights ``[v1; v2]`` (ignored without adaptation).
        ref : tuple of float, optional
            ``(xd, xd', xd'')`` as a target supplies them; by default :meth:`reference` at
            ``t``.

        Returns
        -------
        LawValues
        """
        c, i = self.controller, self.loop
        xd, xd1, xdd = self.reference(t) if ref is None else (float(r) for r in ref)
        e = float(x[2 * i]) - xd
        edot = float(x[2 * i + 1]) - xd1
        fhat = ghat = 0.0
        phi_f = phi_g = None
        if c.uses_fuzzy:
            phi_f, phi_g = self.bases(x, x_tau)
            fhat, ghat = float(v[0] @ phi_f), float(v[1] @ phi_g)
        s, u = self.law(e, edot, fhat, ghat, xdd)
        return LawValues(s, u, e, edot, fhat, ghat, phi_f, phi_g)

    def step(self, t: float, x: np.ndarray, x_tau: np.ndarray, v: np.ndarray | None, z: float,
             u_prev: float, lumped: float, dt: float,
             ref: tuple | None = None) -> ControlOutput:
        """The controller at the control instant ``t``, with the Euler step of its weights.

        Parameters
        ----------
        t : float
            Control instant.
        x, x_tau : ndarray (n_x,)
            Current state and the state at ``t - tau_i(t)``.
        v : ndarray (2, N) or None
            Weights ``[v1; v2]`` (not modified).
        z : float
            Dirty-derivative filter state (``measured`` eps).
        u_prev : float
            Control held over the previous period (``measured`` eps: ``f + g + d = x2' - u``).
        lumped : float
            True ``f + g + d`` at ``t`` (``oracle`` eps).
        dt : float
            Control period.
        ref : tuple of float, optional
            As in :meth:`evaluate`.

        Returns
        -------
        ControlOutput
        """
        c = self.controller
        lv = self.evaluate(t, x, x_tau, v, ref)
        if c.eps_source == "measured":
            a_meas = (float(x[2 * self.loop + 1]) - z) / c.filter_time
            lumped = a_meas - u_prev
            z = z + dt * a_meas
        eps = lv.fhat + lv.ghat - lumped
        v_new, v_norm = None, 0.0
        if c.uses_fuzzy:
            factor = self.weight_step(eps, lv.s, dt)
            v_new = np.stack([v[0] + factor * lv.phi_f, v[1] + factor * lv.phi_g])
            v_norm = math.sqrt(float(v_new[0] @ v_new[0]) + float(v_new[1] @ v_new[1]))
        return ControlOutput(lv.s, lv.u, lv.e, lv.edot, lv.fhat, lv.ghat, eps, v_new, z, v_norm)
