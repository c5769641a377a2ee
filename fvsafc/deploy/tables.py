"""The data of the C library for one experiment's controllers (:mod:`fvsafc.codegen.c_export`)."""

from __future__ import annotations

from collections.abc import Sequence

from fvsafc.codegen.c_export import LoopTables, c_library
from fvsafc.control.controller import LoopController
from fvsafc.control.fuzzy_kernels import basis_layout
from fvsafc.model.plant import Plant
from fvsafc.simulation.setup import loop_arrays

__all__ = ["loop_tables", "controller_library"]


def loop_tables(plant: Plant, controllers: Sequence[LoopController]) -> list[LoopTables]:
    """One :class:`LoopTables` per loop, with the basis reuse of the simulator's loop arrays.

    Parameters
    ----------
    plant : Plant
        The plant (1) (loop count, delays: a g-basis is shared only between equal delays).
    controllers : sequence of LoopController
        One per loop.

    Returns
    -------
    list of LoopTables
        The laws (15) by name, their gains, the adaptive law (14) and eps (9) source, and
        the fuzzy sets (5)-(7) with the routes :func:`basis_layout` chooses for them.
    """
    arr = loop_arrays(plant, controllers)
    out = []
    for i, c in enumerate(controllers):
        bases = {}
        if c.uses_fuzzy:
            for key, b in (("f", c.basis_f), ("g", c.basis_g)):
                bases |= {f"centres_{key}": b.centres, f"widths_{key}": b.widths,
                          f"layout_{key}": basis_layout(b.centres, b.widths)}
        out.append(LoopTables(
            name=c.name, surface=c.surface, reaching=c.reaching,
            surface_params=tuple(c.surface_params), reaching_params=tuple(c.reaching_params),
            adaptation=c.adaptation, adaptation_params=tuple(c.adaptation_params),
            eps_source=c.eps_source, filter_time=float(c.filter_time),
            f_inputs=tuple(c.f_inputs), g_inputs=tuple(c.g_inputs),
            f_src=int(arr["f_src"][i]), g_src=int(arr["g_src"][i]), **bases))
    return out


def controller_library(plant: Plant, controllers: Sequence[LoopController], *, dt: float,
                       title: str = "") -> dict[str, str]:
    """The C99 library of the controllers of ``plant``: file name -> text.

    Parameters
    ----------
    plant : Plant
        The plant (1).
    controllers : sequence of LoopController
        One per loop.
    dt : float
        Control period (s).
    title : str
        One line naming the experiment, for the header.

    Returns
    -------
    dict of str to str
        From :func:`fvsafc.codegen.c_export.c_library`.
    """
    return c_library(loop_tables(plant, controllers), n_states=plant.n_states, dt=dt,
                     title=title or plant.name)
