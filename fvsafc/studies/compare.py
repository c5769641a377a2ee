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

import math
import os
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from fvsafc.common.checks import boolean, sequence
from fvsafc.common.errors import ParameterError
from fvsafc.common.files import save_figure_atomic
from fvsafc.common.formatting import fmt
from fvsafc.common.jsonsafe import json_safe
from fvsafc.control.registry import CONTROLLER_NAMES, CONTROLLERS, per_loop_gains
from fvsafc.design.margins import linear_robustness
from fvsafc.examples.registry import EXAMPLES, Example
from fvsafc.examples.setup import example_setup
from fvsafc.simulation.plots import symlog_axis
from fvsafc.simulation.simulator import SimulationDiverged, simulate
from fvsafc.studies.controllers import controllers_for
from fvsafc.studies.study_budget import check_compare_time
from fvsafc.studies.tuning import SEARCH_SETTINGS, TuningResult, tune
from fvsafc.studies.tuning_search import SearchSettings

__all__ = ["ControllerSummary", "ComparisonResult", "compare", "format_table",
           "format_tuning_table", "format_linear_checks", "paper_reference", "plot_comparison",
           "METRIC_KEYS"]

#: Per-loop metrics aggregated over seeds (``settle_time`` is a dict of e, edot, s).
METRIC_KEYS = ("rms", "settle_time", "reach_time", "max_abs_u", "chattering", "energy")
_SETTLE = ("e", "edot", "s")


def _stats(values: Sequence[float]) -> tuple[float | None, float | None, int]:
    """(mean, sample std, number finite) of one metric over seeds; inf if any is inf."""
    if not values:
        return None, None, 0
    arr = np.asarray(values, dtype=float)
    finite = int(np.isfinite(arr).sum())
    if finite < arr.size:
        return math.inf, math.inf, finite
    if np.all(arr == arr[0]):
        # Equal values have spread 0 and mean the value: numpy's sums round (1e-16 relative).
        return float(arr[0]), 0.0, finite
    return float(arr.mean()), float(arr.std(ddof=1)), finite


@dataclass
class ControllerSummary:
    """One controller on one variant, over seeds.

    Attributes
    ----------
    mean, std, n_finite : dict
        Metric -> list per loop (``settle_time`` -> {"e", "edot", "s"} -> list per loop);
        ``None`` where every seed diverged. Also ``wall_time_s`` (a float).
    per_seed : list of dict
        ``Metrics.as_dict()`` with ``seed``, ``diverged``, ``wall_time_s`` per seed (or the
        divergence time and message).
    gains : list of dict
        Per-loop gains used.
    """

    controller: str
    variant: str
    seeds: tuple[int, ...]
    n_loops: int
    mean: dict
    std: dict
    n_finite: dict
    per_seed: list
    n_diverged: int
    gains: list

    @property
    def diverged(self) -> bool:
        """Whether any seed diverged.

        Returns
        -------
        bool
            ``n_diverged > 0``.
        """
        return self.n_diverged > 0

    def as_dict(self) -> dict:
        """One JSON object: the mean metrics under the keys of ``fvsafc simulate --json``.

        Returns
        -------
        dict
            JSON types only; ``inf`` ("never") as ``None``.
        """
        return json_safe({"controller": self.controller, "variant": self.variant,
                      "seeds": list(self.seeds), "n_seeds": len(self.seeds),
                      **{k: self.mean[k] for k in METRIC_KEYS},
                      "diverged": self.diverged, "n_diverged": self.n_diverged,
                      "wall_time_s": self.mean["wall_time_s"],
                      "std": self.std, "n_finite": self.n_finite, "gains": self.gains,
                      "per_seed": self.per_seed})


def _summarise(controller, variant, seeds, n_loops, runs, gains) -> ControllerSummary:
    ok = [r for r in runs if not r["diverged"]]
    mean, std, n_fin = {}, {}, {}

    def per_loop(getter):
        cols = [_stats([getter(r)[i] for r in ok]) for i in range(n_loops)]
        return [c[0] for c in cols], [c[1] for c in cols], [c[2] for c in cols]

    for key in METRIC_KEYS:
        if key == "settle_time":
            mean[key], std[key], n_fin[key] = {}, {}, {}
            for sig in _SETTLE:
                m, s, n = per_loop(lambda r, sig=sig: _inf(r["settle_time"][sig]))
                mean[key][sig], std[key][sig], n_fin[key][sig] = m, s, n
        else:
            mean[key], std[key], n_fin[key] = per_loop(lambda r, key=key: _inf(r[key]))
    w = _stats([r["wall_time_s"] for r in ok])
    mean["wall_time_s"], std["wall_time_s"] = w[0], w[1]
    return ControllerSummary(controller, variant, tuple(seeds), n_loops, mean, std, n_fin,
                             runs, len(runs) - len(ok), gains)


def _inf(values):
    return [math.inf if v is None else float(v) for v in values]


@dataclass
class ComparisonResult:
    """All summaries of one :func:`compare` call.

    Attributes
    ----------
    summaries : list of ControllerSummary
        In (variant, controller) order.
    tuning : dict name -> TuningResult
    traces : dict (controller, variant) -> SimResult
        The run of the first seed, for plots (not serialised); absent where it diverged.
    linear_checks : dict, optional
        :func:`fvsafc.design.margins.linear_robustness` of the linear SMC's gains (when it ran).
    """

    example: str
    variants: tuple[str, ...]
    controllers: tuple[str, ...]
    seeds: tuple[int, ...]
    t_final: float
    eps_source: str
    summaries: list
    tuning: dict
    traces: dict = field(default_factory=dict, repr=False)
    linear_checks: dict | None = None

    def summary(self, controller: str, variant: str = "nominal") -> ControllerSummary:
        """The summary of one controller on one variant.

        Parameters
        ----------
        controller : str
            A compared controller.
        variant : str
            A compared variant.

        Returns
        -------
        ControllerSummary
            Its aggregate over the seeds.
        """
        for s in self.summaries:
            if s.controller == controller and s.variant == variant:
                return s
        raise KeyError(f"no summary for controller {controller!r}, variant {variant!r}")

    def as_dict(self) -> dict:
        """The comparison as one JSON object (traces left out).

        Returns
        -------
        dict
            Example, variants, controllers, seeds, the summaries under ``results``, the tuning
            results and the linear checks.
        """
        return {"example": self.example, "variants": list(self.variants),
                "controllers": list(self.controllers), "seeds": list(self.seeds),
                "t_final": self.t_final, "eps_source": self.eps_source,
                "results": [s.as_dict() for s in self.summaries],
                "tuning": {k: v.as_dict() for k, v in self.tuning.items()},
                "linear_checks": self.linear_checks}


def _seed_list(seeds) -> tuple[int, ...]:
    if isinstance(seeds, (int, np.integer)) and not isinstance(seeds, bool):
        if seeds < 1:
            raise ParameterError(f"seeds must be >= 1, got {seeds}")
        return tuple(range(int(seeds)))
    out = tuple(int(s) for s in seeds)
    if not out or any(s < 0 for s in out):
        raise ParameterError(f"seeds must be a positive count or non-negative seeds, got {seeds}")
    return out


def compare(example: str | Example, *, seeds: int | Sequence[int] = 5,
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
        A count ``N`` (seeds ``0..N-1``) or explicit seeds.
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
    seed_list = _seed_list(seeds)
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
            for k, seed in enumerate(seed_list):
                try:
                    res = simulate(plant, loops, t_final, seed=seed, throw=True, **run_opts)
                except SimulationDiverged as exc:
                    runs.append({"seed": seed, "diverged": True, "diverged_at": exc.time,
                                 "message": str(exc)})
                    continue
                runs.append({"seed": seed, "diverged": False, "wall_time_s": res.wall_time_s,
                             **res.metrics.as_dict()})
                if keep_traces and k == 0:
                    traces[(name, variant)] = res
            summaries.append(_summarise(name, variant, seed_list, setup.n_loops, runs,
                                        per_loop[name]))
    checks = (linear_robustness(setup, per_loop["linear-smc"], t_final=t_final)
              if "linear-smc" in controllers else None)
    return ComparisonResult(setup.name, variants, controllers, seed_list, float(t_final),
                            eps_source, summaries, tuning, traces, checks)


# ----------------------------------------------------------------------------- tables
def _cell(mean, std, n_fin, n_ok, spec: str) -> str:
    if mean is None:
        return "diverged"
    if math.isinf(mean):
        return "never" if n_fin == 0 else f"never in {n_ok - n_fin}/{n_ok}"
    return f"{mean:{spec}} ± {std:{spec}}"


def _cells(s: ControllerSummary, key: str, spec: str, n_ok: int) -> list[str]:
    """Per-loop cells of one metric of a summary."""
    return [_cell(s.mean[key][i], s.std[key][i], s.n_finite[key][i], n_ok, spec)
            for i in range(s.n_loops)]


def format_table(result: ComparisonResult, variant: str | None = None) -> str:
    """Markdown table(s), one row per controller: mean ± std over seeds.

    Columns: RMS of e per loop, Table-1 settle times (|.| <= band for good) of e and e' per
    loop, reaching time of s, max |u|, chattering index (total variation of u per second),
    control energy, diverged seeds. One table per variant unless ``variant`` is given.
    The reaching time is into each controller's own layer (``Phi`` for saturation laws, the
    delta of (33)-(34) for two-power laws, the band otherwise), so it compares a controller
    with its own design, not across surfaces; the settle times share one band.

    Parameters
    ----------
    result : ComparisonResult
        From :func:`compare`.
    variant : str, optional
        Only this variant.

    Returns
    -------
    str
        Markdown, the rows in the registry's order.
    """
    variants = (variant,) if variant else result.variants
    n = result.summaries[0].n_loops if result.summaries else 0
    loops = range(1, n + 1)
    head = (["controller"] + [f"RMS e{i} (rad)" for i in loops]
            + [f"settle {sig}{i} (s)" for i in loops for sig in ("e", "e'")]
            + [f"reach s{i} (s)" for i in loops] + [f"max abs u{i}" for i in loops]
            + [f"chatter u{i} (1/s)" for i in loops] + [f"energy u{i}" for i in loops]
            + ["diverged"])
    out = []
    for v in variants:
        rows = [s for s in result.summaries if s.variant == v]
        lines = [f"**{result.example} / {v}** ({len(result.seeds)} seeds, "
                 f"{result.t_final:g} s, eps: {result.eps_source})", "",
                 "| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
        for s in rows:
            n_ok = len(s.seeds) - s.n_diverged
            settle = []
            for i in range(s.n_loops):
                for sig in ("e", "edot"):
                    settle.append(_cell(s.mean["settle_time"][sig][i],
                                        s.std["settle_time"][sig][i],
                                        s.n_finite["settle_time"][sig][i], n_ok, ".3f"))
            row = ([s.controller] + _cells(s, "rms", ".4f", n_ok) + settle
                   + _cells(s, "reach_time", ".3f", n_ok) + _cells(s, "max_abs_u", ".1f", n_ok)
                   + _cells(s, "chattering", ".1f", n_ok) + _cells(s, "energy", ".4g", n_ok)
                   + [f"{s.n_diverged}/{len(s.seeds)}"])
            lines.append("| " + " | ".join(row) + " |")
        lines += ["", "reach: time into the controller's own layer (Phi for sat laws, delta of "
                      "(33)-(34) for two-power laws); settle: last exit from |.| <= "
                      f"{rows[0].per_seed[0].get('band', 5e-3) if rows else 5e-3:g}; chatter: "
                      "total variation of u per second."]
        out.append("\n".join(lines))
    return "\n\n".join(out)


def format_tuning_table(result: ComparisonResult) -> str:
    """Markdown table of the gains used, their tuning objective and the max |u| budget.

    Parameters
    ----------
    result : ComparisonResult
        From :func:`compare`.

    Returns
    -------
    str
        One row per tuned controller.
    """
    n_loops = max((len(r.gains) for r in result.tuning.values()), default=2)
    head = ["controller", *(f"gains loop {i + 1}" for i in range(n_loops)),
            "J = sum RMS (tuning run)", "max abs u / budget", "grid edge", "simulations"]
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    # A controller run with its subject's own gains: the paper's, or a user file's.
    own = "paper" if result.example in EXAMPLES else "the file's"
    for name, r in result.tuning.items():
        gains = [", ".join(f"{k} {fmt(v)}" for k, v in g.items()) or own for g in r.gains]
        ratio = " / ".join(f"{u:.1f} ≤ {b:.1f}" if u <= b else f"{u:.1f} > {b:.1f}"
                           for u, b in zip(r.max_abs_u, r.budget))
        edge = "; ".join(", ".join(e) or "-" for e in r.at_grid_edge)
        fallback = " (shared point)" if r.shared_fallback else ""
        gains = (gains + ["-"] * n_loops)[:n_loops]
        lines.append("| " + " | ".join([name, *gains, f"{r.objective:.4f}{fallback}", ratio,
                                        edge, str(r.n_simulations)]) + " |")
    return "\n".join(lines)


def format_linear_checks(result: ComparisonResult) -> str:
    """Markdown table of the linear SMC's margins (python-control) with and without delay.

    Parameters
    ----------
    result : ComparisonResult
        From :func:`compare`, with ``linear-smc`` among its controllers.

    Returns
    -------
    str
        One row per loop and the frozen-time linearisation; empty without linear checks.
    """
    checks = result.linear_checks
    if not checks:
        return ""

    def num(v, fmt):
        return "inf" if v is None else f"{v:{fmt}}"

    head = ["loop", "c (1/s)", "K/Phi (1/s)", "PM no delay (deg)", "delay margin (ms)",
            "PM, ZOH dt/2 (deg)", "GM, ZOH dt/2", "tau_max (s)", "feedback delayed tau_max",
            "plant path (a, b)", "plant path GM, tau_max"]
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for i, lp in enumerate(checks["loops"], start=1):
        zoh, fb, pl = lp["zoh"], lp["feedback"], lp["plant"]
        a, b = lp["coupling"]
        lines.append("| " + " | ".join([
            str(i), f"{lp['c']:.4g}", f"{lp['lam']:.4g}",
            num(zoh["without_delay"]["phase_margin_deg"], ".1f"),
            num(None if zoh["delay_margin"] is None else 1e3 * zoh["delay_margin"], ".3f"),
            num(zoh["with_delay"]["phase_margin_deg"], ".1f"),
            num(zoh["with_delay"]["gain_margin"], ".2f"), f"{lp['tau_max']:.3g}",
            "stable" if fb["stable_with_delay"] else "unstable",
            f"({a:.3g}, {b:.3g})",
            ("no own delayed state" if a == b == 0 else "not checked (a, b not finite)")
            if pl is None else
            num(pl["with_delay"]["gain_margin"], ".3g")
            + ("" if pl["stable_with_delay"] else " (unstable)")]) + " |")
    lin = checks["linearisation"]
    lines += ["", f"Delay-free loop linearised around the reference (control.linearize, frozen "
                  f"t = 0..{result.t_final:g} s): largest pole real part "
                  f"{lin['max_real_part']:.4g} 1/s (design poles "
                  + ", ".join(f"({p[0]:.4g}, {p[1]:.4g})" for p in lin["design_poles"]) + ")."]
    return "\n".join(lines)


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
def plot_comparison(result: ComparisonResult, directory: str | os.PathLike, *,
                    zoom: float = 1.0, fmt: str = "png",
                    yscales: tuple[str, ...] = ("symlog", "linear")) -> list[Path]:
    """Tracking error and control of every controller, one row each, per variant (first seed).

    Small multiples: one row per controller, columns ``e_1, u_1, e_2, u_2, ...`` with a shared
    y-axis per column, so the sgn law's chattering stays in its own row instead of painting
    over the others. Writes, into ``directory``, ``<example>-<variant>.<fmt>`` (whole run,
    symmetric-log axes: linear within the Table-1 band, which is shaded),
    ``<example>-<variant>-linear.<fmt>`` (the paper's linear axes) and
    ``<example>-<variant>-zoom.<fmt>`` (``[0, zoom]`` s, the first of ``yscales``). Files are
    written atomically.

    Parameters
    ----------
    result : ComparisonResult
        From :func:`compare` with ``keep_traces``.
    directory : path
        Created if missing.
    zoom : float
        End (s) of the zoomed figure.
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
        band = next(iter(runs.values())).metrics.band
        views = [("" if sc == "symlog" else "-linear", result.t_final, sc) for sc in yscales]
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
                    ax_e.axhspan(-band, band, color="0.8", alpha=0.6, zorder=0)
                    ax_u.plot(res.t[keep], res.u[keep, i], color=colours[name], lw=0.6)
                    for ax in (ax_e, ax_u):
                        ax.grid(True, which="major", alpha=0.3)
                        ax.tick_params(labelsize=7)
                axes[r, 0].set_ylabel(name, fontsize=8, rotation=0, ha="right", va="center",
                                      color=colours[name])
            for i in range(n):
                axes[0, 2 * i].set_title(f"e{i + 1} = x{i + 1} - xd{i + 1} (rad)", fontsize=9)
                axes[0, 2 * i + 1].set_title(f"control u{i + 1} (rad/s^2)", fontsize=9)
                if yscale == "symlog":
                    # Shared per column: the scale and ticks set on one row hold for all.
                    symlog_axis(axes[0, 2 * i], band, linscale=2.0)
                    symlog_axis(axes[0, 2 * i + 1], 10.0)
                for j in (2 * i, 2 * i + 1):
                    axes[-1, j].set_xlabel("time t (s)", fontsize=8)
            axes[0, 0].set_xlim(0.0, t_max)
            axes_kind = ("symmetric-log y (linear within the shaded band |e| <= "
                         f"{band:g})" if yscale == "symlog" else "linear y (as in the paper)")
            fig.suptitle(f"{result.example} / {variant}, seed {result.seeds[0]}, "
                         f"eps: {result.eps_source}; {axes_kind}", fontsize=10)
            fig.tight_layout()
            path = directory / f"{result.example}-{variant}{suffix}.{fmt}"
            meta = {"png": None, "svg": {"Date": None}, "pdf": {"CreationDate": None}}[fmt]
            with plt.rc_context({"svg.hashsalt": "fvsafc"}):
                save_figure_atomic(fig, path, dpi=100, metadata=meta)
            plt.close(fig)
            written.append(path)
    return written
