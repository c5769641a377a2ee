"""Experiment files: one TOML file names the plant, the controller, the run and the sweep.

An experiment file has these tables (every key is checked; unknown keys, wrong types,
out-of-range values and unparsable expressions are rejected with the file, the key and the
reason, as :class:`ExperimentError`)::

    [experiment]            name, description
    [plant]                 example = "example1" | "example2" (with variant, spring_k), or a
                            user plant: loops, f, g, tau, d (lists of expressions, one per
                            loop), x0; f/g/tau/d also override an example's expressions
    [plant.parameters]      named constants usable in f, g, tau and d
    [plant.variation]       amplitude, cutoff_hz, order (time-varying coefficients, Fig. 3)
    [plant.noise]           low, high, start (uniform disturbance noise, Example 2)
    [controller]            kind, eps_source, filter_time, centres, width, basis (the states
                            the estimators read: "full", "loop" or lists), reference, and
                            gains shared by every loop (k1 = 170)
    [[controller.loop]]     per-loop gains, one table per loop (override the shared ones)
    [simulation]            t_final, dt, substeps, band, seed, weights_seed, divergence_bound
    [sweep]                 seeds, batch_size, reaching (store the N-time reaching columns)
    [sweep.grid]            "path" = [values]: the cartesian product of the lists
    [sweep.random]          "path" = {uniform = [lo, hi]} | {normal = [mean, sd]} | {spread = r}
    [falsify]               objective, maxiter, popsize, seed, t_final, out
    [falsify.bounds]        "path" = [lo, hi]: the optimiser's search box

The controller kinds and their gains are the entries of
:data:`fvsafc.control.registry.CONTROLLERS` (``fvsafc``, ``fvsafc-tuned``, ``linear-smc``,
``linear-smc-sgn``, ``gd-fuzzy``, ``fvsafc-gd``, ``fvsafc-linear-reach``); on a built-in example
(:data:`fvsafc.examples.registry.EXAMPLES`) the fvsafc family's gains default to the paper's,
the basis to the example's, and the references to the example's.

Expressions are parsed by the whitelist grammar of :mod:`fvsafc.experiments.expressions`
(never ``eval``). ``f`` may use the state ``x1, x1dot, x2, x2dot, ...``, ``g`` the delayed state
``x1_tau, x1dot_tau, ...``, both ``t`` and the parameters; ``tau``, ``d`` and the references use
``t`` and the parameters. Parameters that appear in ``f`` or ``g`` become plant coefficients,
runtime values of the compiled loop (sweeping them never recompiles, and
``[plant.variation]`` perturbs them); the others are substituted into ``tau`` and ``d``,
which the simulator tabulates.

What the loader refuses besides the schema: numeric literals of more than 300 digits or with an
exponent beyond +-308, constant subexpressions outside the float range or not real-valued
(``sqrt(-1)``, ``log(-1)``, ``(-8)^(1/3)``), a ``controller.reference`` that is not smooth
(``abs``, ``sign``, ``step``, ``max``, ``min``, ``floor``: control law (15) uses xd' and xd''),
seeds outside [0, 2^63), and a run or one sweep batch over the memory ceiling
(``FVSAFC_MAX_MEMORY_GB``, 4 GB by default) or time ceiling (``FVSAFC_MAX_RUN_SECONDS``, one
hour). Gains of the shared ``[controller]`` table must be admissible as a loop without
overrides runs them. Before a run starts, the simulator refuses a
delay that becomes negative or whose rate d tau/dt reaches 1 (the delayed time running
backwards), naming the time.

Paths of ``[sweep.grid]``, ``[sweep.random]`` and ``[falsify.bounds]``:

- ``plant.NAME`` a parameter (an example's coefficients ``a1``... included);
- ``plant.x1``, ``plant.x1dot``, ... one component of the initial state; ``plant.x0`` all of
  them (random draws only, with per-component lists or one scalar);
- ``controller.GAIN`` a gain of every loop, ``controller.loop2.GAIN`` of loop 2 only;
- ``simulation.seed`` the scenario seed (coefficient variation, disturbance noise).

A case is one point of the grid and one seed of ``sweep.seeds``. Its seed draws its initial
fuzzy weights (U[0, 1], exactly as :func:`fvsafc.simulation.simulator.simulate` with ``seed``
does) and its random draws (from an independent stream), so a case is the same whatever batch
it runs in.

This module is the entry point and re-exports the public names of the modules that implement
the format: :mod:`~fvsafc.experiments.schema` (checking a file), :mod:`~fvsafc.experiments.config`
(the validated experiment, its cases, paths and fingerprints), :mod:`~fvsafc.experiments.build`
(plant and controllers of a resolved configuration, one run) and
:mod:`~fvsafc.experiments.toml_writer` (writing a case back as a file).
"""

from __future__ import annotations

from fvsafc.control.registry import CONTROLLERS, FVSAFC_GAINS
from fvsafc.examples.registry import EXAMPLE_NAMES as EXAMPLES
from fvsafc.experiments.build import (
    Built,
    build,
    build_controllers,
    build_plant,
    initial_weights,
    n_rules,
    simulate_config,
)
from fvsafc.experiments.config import (
    FORMAT_VERSION,
    Case,
    Experiment,
    ExperimentError,
    assign,
    canonical,
    case_key,
    fingerprint,
    lookup,
    state_names,
)
from fvsafc.experiments.schema import OBJECTIVES, load_experiment, parse_experiment
from fvsafc.experiments.toml_writer import config_document, dumps_toml

__all__ = ["ExperimentError", "Experiment", "Case", "Built", "load_experiment",
           "parse_experiment", "build", "build_plant", "build_controllers", "dumps_toml",
           "config_document", "CONTROLLER_KINDS", "case_key", "canonical", "fingerprint",
           "simulate_config", "initial_weights", "n_rules", "assign", "lookup", "state_names",
           "FORMAT_VERSION", "FVSAFC_GAINS", "EXAMPLES", "OBJECTIVES"]

#: Controller kinds of ``controller.kind`` and their gains, from the controller registry.
CONTROLLER_KINDS: dict[str, tuple[str, ...]] = {
    name: spec.gains.names for name, spec in CONTROLLERS.items()}

# Former private names, still imported by callers outside this package.
_assign = assign
