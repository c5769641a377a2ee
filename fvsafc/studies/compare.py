"""Fair comparison harness: every controller, the same plant, seeds, sampling and budget.

:func:`compare` runs each controller of :data:`fvsafc.control.registry.CONTROLLERS`, in the
registry's order, on an example of :data:`fvsafc.examples.registry.EXAMPLES` (Example 1: the
variants ``nominal``, ``varying``, ``step``; Example 2: ``nominal``) for several seeds. Seed
``k`` is passed to :func:`fvsafc.simulation.simulator.simulate`, which draws from it the initial
fuzzy weights U[0, 1], the coefficient variation and the disturbance noise, so every controller
sees the same scenario for the same seed. Gains come from :mod:`fvsafc.studies.tuning` (the
paper's for ``fvsafc``), tuned once on the nominal run of seed 0 and then kept for every variant
and seed: the variants test robustness of a fixed design.

For each (controller, variant) the result holds the mean and spread (sample standard deviation,
``ddof = 1``) over seeds of every metric of ``fvsafc simulate --json`` -- ``rms``,
``settle_time`` (``e``, ``edot``, ``s`` per loop), ``reach_time``, ``max_abs_u``,
``chattering``, ``energy``, ``wall_time_s`` -- plus ``diverged``. Conventions:

- a diverged run is recorded (``diverged``, time and message), not raised, and is left out of
  the means (``n_diverged`` counts it);
- a time that is ``inf`` ("never settled / reached") in any seed makes the mean ``inf``
  (averaging only the seeds that settled would flatter the controller); ``n_finite`` counts
  the seeds with a finite value. In JSON ``inf`` is ``null``.
"""

from __future__ import annotations

import os
from collections.abc import Mapping, Sequence
from pathlib import Path

import numpy as np

from fvsafc.common.checks import boolean, positive_number, sequence
from fvsafc.common.errors import ParameterError
from fvsafc.common.files import save_figure_atomic
from fvsafc.common.formatting import band_text, in_unit, loop_units
from fvsafc.control.registry import CONTROLLER_NAMES, CONTROLLERS, per_loop_gains
from fvsafc.design.margins import linear_robustness
from fvsafc.examples.registry import Example
from fvsafc.examples.setup import example_setup
from fvsafc.simulation.plots import symlog_axis
from fvsafc.simulation.signals import loop_bands
from fvsafc.simulation.simulator import SimulationDiverged, simulate
from fvsafc.studies.compare_result import (
    METRIC_KEYS,
    ComparisonResult,
    ControllerSummary,
    _summarise,
)
from fvsafc.studies.compare_tables import format_linear_checks, format_table, format_tuning_table
from fvsafc.studies.controllers import controllers_for
from fvsafc.studies.study_budget import check_compare_time
from fvsafc.studies.tuning import SEARCH_SETTINGS, TuningResult, tune
from fvsafc.studies.tuning import weights as tuning_weights
from fvsafc.studies.tuning_search import SearchSettings

__all__ = ["ControllerSummary", "ComparisonResult", "compare", "format_table",
           "format_tuning_table", "format_linear_checks", "paper_reference", "plot_comparison",
           "METRIC_KEYS", "QUICK_FIGURES"]

def _seed_pairs(seeds, weights_seeds, setup: Example) -> tuple[tuple[int, int], ...]:
    """(scenario seed, weights seed) of every run: a count from the subject's own seeds."""
    if isinstance(seeds, (int, np.integer)) and not isinstance(seeds, bool):
        if seeds < 1:
            raise ParameterError(f"seeds must be >= 1, got {seeds}")
        pairs = setup.study_seeds(int(seeds))
        if weights_seeds is None:
            return pairs
        seeds = [p[0] for p in pairs]
    out = tuple(int(s) for s in seeds)
    if not out or any(s < 0 for s in out):
        raise ParameterError(f"seeds must be a positive count or non-negative seeds, got {seeds}")
    if any(s >= 2 ** 63 for s in out):
        raise ParameterError(f"seeds must lie in the seed range [0, 2^63), got "
                             f"{next(s for s in out if s >= 2 ** 63)} among {len(out)} seeds "
                             f"from {out[0]}")
    if weights_seeds is None:
        return tuple((s, s) for s in out)
    w = tuple(int(s) for s in weights_seeds)
    if len(w) != len(out) or any(s < 0 or s >= 2 ** 63 for s in w):
        raise ParameterError(f"weights_seeds must be {len(out)} seeds in [0, 2^63), one per "
                             f"seed, got {weights_seeds}")
    return tuple(zip(out, w))


def compare(example: str | Example, *, seeds: int | Sequence[int] = 5,
            weights_seeds: Sequence[int] | None = None,
            variants: Sequence[str] | None = None,
            controllers: Sequence[str] | None = None, t_final: float = 10.0,
            eps_source: str = "oracle", tuning_t_final: float | None = None,
            cache_dir: str | os.PathLike | None = None, retune: bool = False,
            gains: Mapping | None = None, divergence_bound: float | None = None,
            keep_traces: bool = True,
            tuning_settings: SearchSettings = SEARCH_SETTINGS) -> ComparisonResult:
    """Run every controller on ``example`` over seeds and variants.

    Parameters
    ----------
    example : str or Example
        A key of :data:`fvsafc.examples.registry.EXAMPLES`, or a plant of one's own as an
        :class:`~fvsafc.examples.registry.Example` (tuned by the search procedure of
        :mod:`fvsafc.studies.tuning`).
    seeds : int or sequence of int
        A count ``N``: the subject's own N runs (:meth:`Example.study_seeds`: scenario seeds
        ``seed..seed+N-1`` and weights seeds ``weights_seed..weights_seed+N-1``, a file's
        ``simulation.seed`` and ``weights_seed``; ``0..N-1`` for the built-in examples), so the
        first run is ``fvsafc simulate``'s. Or explicit scenario seeds.
    weights_seeds : sequence of int, optional
        The initial-weights seed of each run (one per seed); default: the scenario seeds
        (explicit seeds) or the subject's (a count).
    variants : sequence of str, optional
        Default: every variant of the example (Example 1: ``nominal``, ``varying``, ``step``).
    controllers : sequence of str, optional
        Default: every entry of :data:`fvsafc.control.registry.CONTROLLERS`, in the
        registry's order.
    t_final : float
        Horizon of the comparison runs (s).
    eps_source : {"oracle", "measured"}
        Source of eps (9) for the fuzzy controllers.
    tuning_t_final : float, optional
        Horizon of the tuning runs (s); gains are cached per horizon. Default
        :func:`fvsafc.studies.tuning.tuning_horizon` (10 s on the paper's examples).
    cache_dir : path, optional
        Tuning cache directory (default ``<fvsafc cache>/tuning``).
    retune : bool
        Ignore cached tuning results.
    gains : mapping name -> gains, optional
        Gains to use instead of the tuned ones for some controllers (a mapping for every loop
        or one per loop, as :func:`fvsafc.studies.controllers.controllers_for` takes them); those
        controllers are not tuned and have no entry in ``tuning``.
    divergence_bound : float, optional
        A run beyond it is diverged; by default the subject's own (a file's), else 1e6.
    keep_traces : bool
        Keep the first seed's :class:`SimResult` per controller and variant (for plots).
    tuning_settings : SearchSettings
        Search settings when a plant of one's own is tuned
        (:data:`fvsafc.studies.tuning.QUICK_SEARCH_SETTINGS` for a quick study).

    Returns
    -------
    ComparisonResult
        Summaries in (variant, controller) order.
    """
    retune, keep_traces = boolean("retune", retune), boolean("keep_traces", keep_traces)
    setup = example_setup(example)
    variants = sequence("variants", setup.variants if variants is None else variants)
    controllers = sequence("controllers", controllers or CONTROLLER_NAMES)
    check_compare_time(setup, seeds, variants, controllers, t_final)
    pairs = _seed_pairs(seeds, weights_seeds, setup)
    seed_list = tuple(p[0] for p in pairs)
    for v in variants:
        if v not in setup.variants:
            raise ParameterError(f"variant {v!r} is not one of {setup.name}'s variants")
    unknown = [c for c in controllers if c not in CONTROLLERS]
    if unknown:
        raise ParameterError(f"unknown controller(s) {unknown}; known: {list(CONTROLLERS)}")
    given = dict(gains or {})
    unknown = [c for c in given if c not in controllers]
    if unknown:
        raise ParameterError(f"gains given for controller(s) {unknown} not in {controllers}")
    tuning: dict[str, TuningResult] = {
        name: tune(example, name, eps_source=eps_source, t_final=tuning_t_final,
                   cache_dir=cache_dir, use_cache=not retune, settings=tuning_settings)
        for name in controllers if name not in given}
    per_loop = {name: (per_loop_gains(given[name], setup.n_loops, name) if name in given
                       else tuning[name].gains) for name in controllers}
    # A user plant's own period, substeps, band and bound; an explicit bound wins.
    run_opts = {**setup.run_options(), **({} if divergence_bound is None
                                          else {"divergence_bound": divergence_bound})}
    summaries, traces = [], {}
    for variant in variants:
        plant = setup.plant(variant)
        for name in controllers:
            loops = controllers_for(setup, name, per_loop[name], eps_source)
            runs = []
            for k, (seed, w_seed) in enumerate(pairs):
                try:
                    res = simulate(plant, loops, t_final, seed=seed, weights_seed=w_seed,
                                   throw=True, **run_opts)
                except SimulationDiverged as exc:
                    runs.append({"seed": seed, "weights_seed": w_seed, "diverged": True,
                                 "diverged_at": exc.time, "message": str(exc)})
                    continue
                runs.append({"seed": seed, "weights_seed": w_seed, "diverged": False,
                             "wall_time_s": res.wall_time_s, **res.metrics.as_dict()})
                if keep_traces and k == 0:
                    traces[(name, variant)] = res
            # Every gain each loop ran with, defaults included: fvsafc's tuning result holds
            # none (the paper's gains are not searched), and "gains": [{}, {}] told nothing.
            ran = [CONTROLLERS[name].loop_gains(g, setup.paper_gains[i])
                   for i, g in enumerate(per_loop[name])]
            summaries.append(_summarise(name, variant, seed_list, setup.n_loops, runs, ran))
    checks = (linear_robustness(setup, per_loop["linear-smc"], t_final=t_final)
              if "linear-smc" in controllers else None)
    w, rule = tuning_weights(example, eps_source=eps_source, t_final=tuning_t_final)
    return ComparisonResult(setup.name, variants, controllers, seed_list, float(t_final),
                            eps_source, summaries, tuning, traces, checks,
                            tuple(p[1] for p in pairs), setup.plant(variants[0]).units, w, rule,
                            {v: scenario_note(setup.plant(v), float(t_final)) for v in variants})


def scenario_note(plant, t_final: float | None = None) -> str:
    """What ``plant`` adds to its nominal equations, in a few words ("" if nothing).

    A user plant's only variant is called ``nominal`` (the file as written) even when the
    file turns noise or a coefficient variation on; labels say so. Only what acts on the
    runs: not noise that starts at or after ``t_final``, nor a variation of a plant without
    coefficients (or of amplitude 0).

    Parameters
    ----------
    plant : Plant
        The plant of one variant.
    t_final : float, optional
        Horizon of the runs labelled (s); None: any.

    Returns
    -------
    str
        E.g. ``"noise U[0, 0.5] on d from t = 3 s"``, ``"coefficients x (1 + 0.5 r(t))"``.
    """
    notes = []
    n = plant.noise
    if n is not None and (t_final is None or n.start < t_final):
        notes.append(f"noise U[{n.low:g}, {n.high:g}] on d from t = {n.start:g} s")
    if plant.variation is not None and plant.coefficients and plant.variation.amplitude > 0:
        notes.append(f"coefficients x (1 + {plant.variation.amplitude:g} r(t))")
    return "; ".join(notes)


def paper_reference(example: str, variant: str = "nominal") -> str:
    """The paper's numbers for the same table.

    Parameters
    ----------
    example : {"example1", "example2"}
        A key of :data:`fvsafc.examples.registry.EXAMPLES`.
    variant : str
        The variant (Example 1's RMS errors differ per figure).

    Returns
    -------
    str
        RMS (38) of Figs. 2-4 for Example 1, Table 1 (proposed and ref. [19]) for Example 2;
        a note for a user plant, for which the paper reports nothing.
    """
    from fvsafc.examples.registry import EXAMPLES

    if isinstance(example, str) and example not in EXAMPLES:
        return "The paper reports no numbers for this plant (a user plant)."
    spec = example_setup(example)
    if not spec.paper_rms and not spec.paper_table1:
        return "The paper reports no numbers for this plant (a user plant)."
    if spec.paper_rms:
        r = spec.paper_rms[variant]
        return f"Paper, Example 1 {variant}: RMS e1 {r[0]}, e2 {r[1]} rad (Figs. 2-4)."
    p, q = spec.paper_table1, spec.paper_table1_ref19
    return ("Paper, Example 2, Table 1 (time to stay within 5e-3): proposed e1 "
            f"{p['e1']}, e1' {p['e1dot']}, e2 {p['e2']}, e2' {p['e2dot']} s; ref. [19] "
            f"e1 {q['e1']}, e1' {q['e1dot']}, e2 {q['e2']}, e2' {q['e2dot']} s.")


# ----------------------------------------------------------------------------- plots
#: Options of :func:`plot_comparison` in quick reports: the whole run on symmetric-log axes
#: only (each figure of 28 panels costs about 1.5 s of matplotlib time, data or not).
QUICK_FIGURES = {"yscales": ("symlog",), "zoom": None}


def plot_comparison(result: ComparisonResult, directory: str | os.PathLike, *,
                    zoom: float | None = 1.0, fmt: str = "png",
                    yscales: tuple[str, ...] = ("symlog", "linear")) -> list[Path]:
    """Tracking error and control of every controller, one row each, per variant (first seed).

    Small multiples: one row per controller, columns ``e_1, u_1, e_2, u_2, ...`` with a shared
    y-axis per column, so the sgn law's chattering stays in its own row instead of painting
    over the others. Writes, into ``directory``, ``<example>-<variant>.<fmt>`` (whole run,
    symmetric-log axes: linear within the Table-1 band, which is shaded),
    ``<example>-<variant>-linear.<fmt>`` (the paper's linear axes) and
    ``<example>-<variant>-zoom.<fmt>`` (``[0, zoom]`` s, the first of ``yscales``). Files are
    written atomically. Each figure costs about 1.5 s of matplotlib time for seven
    controllers (28 panels), whatever the run's length.

    Parameters
    ----------
    result : ComparisonResult
        From :func:`compare` with ``keep_traces``.
    directory : path
        Created if missing.
    zoom : float or None
        End (s) of the zoomed figure; None writes no zoomed figure.
    fmt : str
        ``png``, ``svg`` or ``pdf`` (:data:`fvsafc.simulation.plots.FIGURE_FORMATS`).
    yscales : tuple of str
        ``symlog`` and/or ``linear``: the whole-run figures to write.

    Returns
    -------
    list of Path
        The files written.
    """
    import matplotlib.pyplot as plt

    from fvsafc.simulation.plots import check_format

    fmt = check_format(fmt)
    if not yscales or set(yscales) - {"symlog", "linear"}:
        raise ParameterError(f"yscales must hold 'symlog' and/or 'linear', got {yscales!r}")
    zoom = None if zoom is None else positive_number("zoom", zoom)
    directory = Path(directory)
    directory.mkdir(parents=True, exist_ok=True)
    written = []
    colours = {name: plt.get_cmap("tab10")(k % 10) for k, name in enumerate(result.controllers)}
    for variant in result.variants:
        runs = {name: result.traces[(name, variant)] for name in result.controllers
                if (name, variant) in result.traces}
        if not runs:
            continue
        n = next(iter(runs.values())).e.shape[1]
        bands = loop_bands(next(iter(runs.values())).metrics.band, n)
        views = [("" if sc == "symlog" else "-linear", result.t_final, sc) for sc in yscales]
        if zoom is not None:
            views.append(("-zoom", min(zoom, result.t_final), yscales[0]))
        for suffix, t_max, yscale in views:
            rows = len(runs)
            fig, axes = plt.subplots(rows, 2 * n, figsize=(4.2 * n * 2, 1.45 * rows + 1.2),
                                     sharex=True, sharey="col", squeeze=False)
            for r, (name, res) in enumerate(runs.items()):
                keep = res.t <= t_max
                for i in range(n):
                    ax_e, ax_u = axes[r, 2 * i], axes[r, 2 * i + 1]
                    ax_e.plot(res.t[keep], res.e[keep, i], color=colours[name], lw=0.8)
                    ax_e.axhspan(-bands[i], bands[i], color="0.8", alpha=0.6, zorder=0)
                    ax_u.plot(res.t[keep], res.u[keep, i], color=colours[name], lw=0.6)
                    for ax in (ax_e, ax_u):
                        ax.grid(True, which="major", alpha=0.3)
                        ax.tick_params(labelsize=7)
                axes[r, 0].set_ylabel(name, fontsize=8, rotation=0, ha="right", va="center",
                                      color=colours[name])
            units = loop_units(next(iter(runs.values())).units, n)
            for i in range(n):
                axes[0, 2 * i].set_title(in_unit(f"e{i + 1} = x{i + 1} - xd{i + 1}", units[i],
                                                 brackets="()"), fontsize=9)
                axes[0, 2 * i + 1].set_title(in_unit(f"control u{i + 1}", units[i], 2,
                                                     brackets="()"), fontsize=9)
                if yscale == "symlog":
                    # Shared per column: the scale and ticks set on one row hold for all.
                    symlog_axis(axes[0, 2 * i], float(bands[i]), linscale=2.0)
                    symlog_axis(axes[0, 2 * i + 1], 10.0)
                for j in (2 * i, 2 * i + 1):
                    axes[-1, j].set_xlabel("time t (s)", fontsize=8)
            axes[0, 0].set_xlim(0.0, t_max)
            axes_kind = ("symmetric-log y (linear within the shaded band |e| <= "
                         f"{band_text(next(iter(runs.values())).metrics.band)})"
                         if yscale == "symlog" else "linear y (as in the paper)")
            fig.suptitle(f"{result.example} / {result.label(variant)}, seed {result.seeds[0]}, "
                         f"eps: {result.eps_source}; {axes_kind}", fontsize=10)
            fig.tight_layout()
            path = directory / f"{result.example}-{variant}{suffix}.{fmt}"
            meta = {"png": None, "svg": {"Date": None}, "pdf": {"CreationDate": None}}[fmt]
            with plt.rc_context({"svg.hashsalt": "fvsafc"}):
                save_figure_atomic(fig, path, dpi=100, metadata=meta)
            plt.close(fig)
            written.append(path)
    return written
