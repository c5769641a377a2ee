"""The report's reaching-in-N-time block (part of the bounds section): entry times, theta(t_r)
against the corrected Lemma 1 time, the self-consistent layers and one figure per loop.

The figures come from :func:`fvsafc.simulation.reaching.loop_reaching` on the paper's runs
(:func:`fvsafc.audit.traces.example_run`, shared with the claims ledger); the spreads are over
the report's seeds.
"""

from __future__ import annotations

import numpy as np

from fvsafc.common.formatting import fmt
from fvsafc.simulation.reaching import fixed_point_note

__all__ = ["reaching_block", "theta_figure", "theta_xlim", "theta_ylim"]

_EXAMPLES = ("example1", "example2")
#: Worst cases of ``fvsafc falsify`` (theta_ratio) kept in the repository, replayed here.
WORST_CASES = ("analysis/experiments/example1_falsify_theta_worst.toml",
               "analysis/experiments/pendulum_falsify_worst.toml")


def _f(x, digits: int = 4) -> str:
    return fmt(x, digits, none="n/a")


def _choice(layer: dict) -> str:
    note = fixed_point_note(layer)
    return f"; {note}" if note else ""


def _loops(name: str, seed: int, *, curve: bool = False) -> list[dict]:
    from fvsafc.audit.traces import example_run

    run, _ = example_run(name, "nominal", seed)
    return run.reaching(floor=run.metrics.band, curve=curve)


def _worst_cases(ctx) -> list[str]:
    """Replay the kept worst cases: their N-time figures, a table and one figure per loop."""
    from pathlib import Path

    from fvsafc.experiments.build import simulate_config
    from fvsafc.experiments.schema import load_experiment

    root = Path(__file__).resolve().parents[2]
    rows, figures, data = [], [], {}
    for rel in WORST_CASES:
        path = root / rel
        if not path.exists():   # an installed package without the analysis folder
            continue
        exp = load_experiment(path)
        case = next(exp.cases(limit=1))
        res = simulate_config(exp.resolve(case.params, case.seed))
        loops = res.reaching(floor=res.metrics.band, curve=True)
        data[rel] = [{k: v for k, v in r.items() if k != "curve"} for r in loops]
        for r in loops:
            if not r["applicable"]:
                continue
            lay = r["layer"]
            rows.append(f"| `{rel}` | {r['loop']} | {_f(r['t_r'])} | {_f(r['theta_r'])} | "
                        f"{_f(r['T_to_delta'])} | **{_f(r['ratio'])}** | {_f(r['N_min'])} | "
                        f"{_f(lay['delta'])} | {_f(lay.get('max_s_over_delta'))} |")
            figures.append(theta_figure(ctx, Path(rel).stem, r))
    ctx.data["reaching_worst_cases"] = data
    if not rows:
        return []
    return ["Worst cases found by `fvsafc falsify --objective theta_ratio` (kept as experiment "
            "files; `fvsafc simulate FILE` replays them):", "",
            "| file | loop | t_r [s] | theta(t_r) | T to delta | theta(t_r)/T | N_min | delta | "
            "max abs(s)/delta after |", "| --- | --- | --- | --- | --- | --- | --- | --- | --- |",
            *rows, "", *[f"![worst case in N-time]({ctx.rel(p)})" for p in figures], ""]


def theta_ylim(delta: float, tail_delta: float, s0: float, peak: float = 0.0
               ) -> tuple[float, float]:
    """|s| range of the N-time figure: from below the lower of the two layers to 2 |s0|, or
    higher where a layer or the closed loop's |s| lies above that.

    Both layers are drawn and named in the legend, so both must lie inside the axis; so must
    the closed loop of a loop that starts inside its layer (s(0) = 0 gave a top of 0).

    Parameters
    ----------
    delta, tail_delta : float
        The self-consistent and the tail-based layers (non-finite or 0: not drawn).
    s0 : float
        s(0).
    peak : float
        The largest closed-loop |s| drawn.

    Returns
    -------
    (float, float)
    """
    layers = [d for d in (delta, tail_delta) if np.isfinite(d) and d > 0]
    peak = float(peak) if np.isfinite(peak) else 0.0
    top = max(2 * abs(s0), 2 * max(layers, default=0.0), 1.5 * peak)
    return max(1e-12, 0.3 * min(layers, default=1e-4)), top


def theta_xlim(r: dict) -> tuple[float, float] | None:
    """N-time range of the figure: three times the later of theta(t_r) and T(|s0| -> delta).

    Parameters
    ----------
    r : dict
        A loop of :func:`fvsafc.simulation.reaching.loop_reaching`.

    Returns
    -------
    (float, float) or None
        From 0. Where s(0) already lies in the layer both times are 0: then three times the
        pure law's time to 0 (``T_to_zero``), else matplotlib's own range (None); never a
        range of zero width, which matplotlib widens to negative N-time.
    """
    for hi in (max(r.get("theta_r") or 0.0, r.get("T_to_delta") or 0.0),
               r.get("T_to_zero") or 0.0):
        if np.isfinite(hi) and hi > 0:
            return 0.0, 3.0 * float(hi)
    return None


def theta_figure(ctx, name: str, r: dict, unit: str = ""):
    """|s| against the N-time theta beside the pure law from the same |s0|, one loop.

    Parameters
    ----------
    ctx : object
        A report context with ``fig_dir``.
    name : str
        The plant's name (title and file name).
    r : dict
        A loop of :func:`fvsafc.simulation.reaching.loop_reaching` with ``curve=True``.
    unit : str
        The unit of the loop's surface s (:func:`fvsafc.common.formatting.unit_of`), for the
        axis; empty: none stated.

    Returns
    -------
    Path
        The figure ``reaching_theta_<name>_loop<i>.png``; its N-time axis carries at most seven
        ticks whose labels stay short whatever the range
        (:func:`fvsafc.simulation.figure_layout.readable_linear_ticks`).
    """
    import matplotlib.pyplot as plt

    from fvsafc.common.files import save_figure_atomic
    from fvsafc.simulation.figure_layout import readable_linear_ticks

    c = r["curve"]
    fig, ax = plt.subplots(figsize=(5.2, 3.4))
    ax.semilogy(c["theta"], np.maximum(c["abs_s"], 1e-12), lw=1.2, label="closed loop |s|")
    th, s = c["pure"]
    if np.any(np.asarray(s) > 0):
        # From s(0) = 0 the pure law stays at 0: nothing to draw on the log axis, no entry.
        ax.semilogy(th, np.maximum(s, 1e-12), "--", lw=1.2,
                    label=r"pure law $ds/d\theta = -R(s)$, same $|s_0|$")
    delta = r["layer"]["delta"]
    ax.axhline(delta, color="tab:red", ls=":", lw=1, label=r"self-consistent $\delta$")
    ax.axhline(r["tail_layer"]["delta"], color="tab:gray", ls=":", lw=1,
               label=r"tail $\delta$ (D from $t \geq T/2$)")
    if r["reached"]:
        ax.plot([r["theta_r"]], [delta], "o", color="tab:red", ms=4)
        ax.axvline(r["T_to_delta"], color="tab:green", ls="-.", lw=1,
                   label=r"corrected Lemma 1 $T(|s_0| \to \delta)$")
        xlim = theta_xlim(r)
        if xlim is not None:
            ax.set_xlim(*xlim)
    peak = float(np.max(c["abs_s"])) if len(c["abs_s"]) else 0.0
    ax.set_ylim(*theta_ylim(delta, r["tail_layer"]["delta"], r["s0"], peak))
    # theta(t) integrates N(r) over the time r up to t: the integrand names its variable.
    ax.set_xlabel(r"N-time $\theta = \int_0^t N(r)\,dr$")
    readable_linear_ticks(ax.xaxis)
    ax.set_ylabel(f"|s| [{unit}]" if unit else "|s|")
    ax.set_title(f"{name}, loop {r['loop']}")
    ax.legend(fontsize=7)
    path = save_figure_atomic(fig, ctx.fig_dir / f"reaching_theta_{name}_loop{r['loop']}.png",
                              parents=True, dpi=110, bbox_inches="tight")
    plt.close(fig)
    return path


def _spread(values) -> str:
    arr = np.asarray([v for v in values if v is not None], float)
    if not arr.size:
        return "n/a"
    return f"{_f(arr.mean())} [{_f(arr.min())}, {_f(arr.max())}]"


def reaching_block(ctx) -> str:
    """Markdown of the N-time reaching analysis; its numbers go to ``ctx.data["reaching"]``.

    Parameters
    ----------
    ctx : report context
        Gives ``config.seeds``, ``fig_dir``, ``rel`` and ``data``.

    Returns
    -------
    str
    """
    seeds = range(ctx.config.seeds)
    rows, tail_rows, figures, data = [], [], [], {}
    for name in _EXAMPLES:
        loops = _loops(name, 0, curve=True)
        spread = [_loops(name, k) for k in seeds]
        data[name] = {"seed0": [{k: v for k, v in r.items() if k != "curve"} for r in loops],
                      "ratio_per_seed": [[r.get("ratio") for r in rs] for rs in spread],
                      "t_r_per_seed": [[r.get("t_r") for r in rs] for rs in spread]}
        for i, r in enumerate(loops):
            if not r["applicable"]:
                rows.append(f"| {name} | {r['loop']} | {r['reason']} | | | | | | | | |")
                continue
            lay, tl = r["layer"], r["tail_layer"]
            bound = (f"{_f(r['t_bound'])} s ({'holds' if r['bound_holds'] else 'FAILS'})"
                     if r["t_bound"] is not None else r["no_bound"])
            inv = ("yes" if lay.get("invariant") else
                   f"no: leaves at {_f(lay.get('first_exit'))} s") if r["reached"] else "n/a"
            rows.append(
                f"| {name} | {r['loop']} | {_f(r['s0'])} | {_f(r['t_r'])} | {_f(r['theta_r'])} "
                f"| {_f(r['T_to_delta'])} / {_f(r['T_to_zero'])} | **{_f(r['ratio'])}** | "
                f"{_spread(rs[i].get('ratio') for rs in spread)} | "
                f"{_f(r['N_min'])} ({_f(r.get('N_min_sampled'))}) | {bound} | "
                f"{_f(lay['D'])}, {_f(lay['delta'])} ({_f(lay['delta_D'])}), "
                f"{lay['iterations']} it.{_choice(lay)} | {inv} "
                f"({_f(lay.get('max_s_over_delta'))}) | "
                f"{_f(lay.get('max_e_over_e36'))}, {_f(lay.get('max_edot_over_e37'))} |")
            tail_rows.append(
                f"| {name} | {r['loop']} | {_f(tl['D'])} | {_f(tl['delta'])} | "
                f"{_f(tl['t_entry'])} | {_f(tl.get('max_s_over_delta'))} | "
                f"{'yes' if tl.get('invariant') else 'no: leaves at ' + _f(tl.get('first_exit'))}"
                " |")
            figures.append(theta_figure(ctx, name, r))
    ctx.data["reaching"] = data
    lines = [
        "### Reaching in N-time", "",
        "Closed loop (22) is s' = -N (R(s) - Delta), N = mu2 sigma2 |e'|^(mu2-1). In the N-time "
        "theta(t) = integral_0^t N(r) dr it reads ds/dtheta = -R(s) + Delta, so the corrected "
        "Lemma 1 time T of the pure law from |s0| to the layer is the bound theta(t_r) is held "
        "against; in physical time t_r <= T / N_min only where N_min > 0 along [0, t_r]. The "
        "layer is self-consistent: delta of (33)-(34) with D = sup |Delta| over [t_r, T_end], "
        "t_r its own entry time (a fixed point, found by iteration), never narrower than the "
        "5e-3 band (the sampled loop cannot hold |s| closer to 0 than its one-step motion); "
        "after t_r it must be invariant, and once |e| is inside (36), |e| and |e'| must stay "
        f"within (36)-(37). Seed 0, nominal runs of 10 s; the spread is the mean [min, max] over "
        f"seeds 0..{ctx.config.seeds - 1}.", "",
        "| example | loop | s0 | t_r [s] | theta(t_r) | T to delta / to 0 | theta(t_r)/T | "
        "ratio over seeds | N_min (sampled) | t_r <= T/N_min | D, delta (from D), iterations "
        "| invariant (max abs(s)/delta) | max abs(e)/(36), abs(e')/(37) |",
        "| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |",
        *rows, "",
        "The paper's reading, D = sup |Delta| over the run's second half applied from t = 0 "
        "(the layer of the run's reach_time metric before its band floor):", "",
        "| example | loop | D | delta | entry [s] | max abs(s)/delta after | invariant |",
        "| --- | --- | --- | --- | --- | --- | --- |", *tail_rows, "",
        *[f"![reaching in N-time]({ctx.rel(p)})" for p in figures], "",
        *_worst_cases(ctx)]
    return "\n".join(lines)
