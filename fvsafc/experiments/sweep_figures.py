"""Figures of a sweep summary: heatmaps over two swept parameters, the reaching-time ratio.

:func:`summary_figures` draws what :func:`fvsafc.experiments.sweep.summarize` computed.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from fvsafc.common.files import save_figure_atomic
from fvsafc.common.formatting import in_unit
from fvsafc.experiments.sweep_reaching import reaching_figures

__all__ = ["summary_figures", "cell_texts"]

#: Largest grid (cells per side) whose cells carry their values.
LABELLED_CELLS = 12
#: Bins of the histogram of the reaching-time ratio, shared by all loops.
RATIO_BINS = 50
#: The bound's line at ratio 1 is drawn where it widens the histogram's range by at most this
#: fraction of it on that side; farther, an arrow at the edge points to it.
BOUND_REACH = 0.5


def summary_figures(summary: dict, ratios: list[np.ndarray], out_dir: Path) -> list[str]:
    """The figures of a sweep summary (:func:`fvsafc.experiments.sweep.summarize`).

    Parameters
    ----------
    summary : dict
        The summary: its ``heatmaps`` (mean of the worst loop over two swept parameters, or
        of each loop where the loops' units differ) and,
        with reaching columns, ``reaching_n_time``.
    ratios : list of ndarray
        Per loop, the time to stay in the band over the exact reaching time, per case.
    out_dir : Path
        Folder of the figures (written atomically).

    Returns
    -------
    list of str
        The files written: ``heatmap_<metric>.png`` (``heatmap_<metric>_loop<i>.png`` per loop
        where the loops' units differ), ``reaching_ratio.png`` (one histogram per loop over
        bins shared by all, the bound at 1 a line only near the bins, its legend above the bars:
        :func:`fvsafc.simulation.figure_layout.legend_clear_of_bars`) and the reaching
        figures. A heatmap cell whose mean is infinite (a settle time where some case never
        settles) reads "never", one without cases "no case", so that no cell is left blank
        unexplained; cells also carry their values where the grid is small enough to read.
        A cell whose every case diverged is grey and hatched, "diverged (n of n)"; one where
        some did reads its mean over the others and "k of n diverged" (:func:`cell_texts`),
        and a note under the axes counts them.
    """
    import matplotlib.pyplot as plt
    from matplotlib.ticker import MaxNLocator

    from fvsafc.simulation.figure_layout import legend_clear_of_bars

    paths = []
    hm = summary.get("heatmaps")
    if hm:
        # A metric whose loops are in different units has a map per loop, in its unit.
        maps = [(metric, grid, hm.get("units", {}).get(metric, ""), "worst loop", metric)
                for metric, grid in hm["mean_of_worst_loop"].items()]
        maps += [(metric, grid, hm.get("loop_units", {}).get(metric, [""] * len(grids))[i],
                  f"loop {i + 1}", f"{metric}_loop{i + 1}")
                 for metric, grids in hm.get("mean_per_loop", {}).items()
                 for i, grid in enumerate(grids)]
        for metric, grid, unit, which, name in maps:
            fig, ax = plt.subplots(figsize=(5, 4))
            data = np.array(grid, float)
            im = ax.imshow(np.where(np.isinf(data), np.nan, data), origin="lower",
                           aspect="auto")
            ax.set_xticks(range(len(hm["x_values"])), [f"{v:g}" for v in hm["x_values"]])
            ax.set_yticks(range(len(hm["y_values"])), [f"{v:g}" for v in hm["y_values"]])
            ax.set_xlabel(hm["x"])
            ax.set_ylabel(hm["y"])
            label = in_unit(metric, unit)
            pooled = ", ".join(hm.get("pooled", []))
            over = f"seeds and {pooled}" if pooled else "seeds"
            ax.set_title(f"{label} (mean over {over}, {which})")
            if np.isfinite(data).any():
                bar = fig.colorbar(im, ax=ax, label=label)
                # Values that differ in their last digits got an offset ("1e-10+1.1787736178")
                # printed over the title: plain tick labels instead.
                bar.formatter.set_useOffset(False)
                bar.update_ticks()
            else:
                # No cell has a finite mean (every one "never", say): a colour bar would span
                # the -0.1..0.1 matplotlib gives an empty range, a scale of nothing.
                ax.text(0.5, -0.2, "no cell has a finite mean: no colour scale",
                        transform=ax.transAxes, ha="center", va="top", fontsize=8)
            _mark_diverged(ax, data, hm.get("diverged"), hm.get("cases"))
            for (iy, ix), text in np.ndenumerate(np.array(
                    cell_texts(data, hm.get("diverged"), hm.get("cases"), hm.get("invalid")),
                    object)):
                if text:
                    ax.text(ix, iy, text, ha="center", va="center", fontsize=8,
                            bbox={"facecolor": "w", "alpha": 0.6, "lw": 0, "pad": 1})
            path = out_dir / f"heatmap_{name}.png"
            save_figure_atomic(fig, path, dpi=100, bbox_inches="tight")
            plt.close(fig)
            paths.append(str(path))
    finite = [r[np.isfinite(r)] for r in ratios]
    if any(f.size for f in finite):
        fig, ax = plt.subplots(figsize=(5, 3.5))
        # One set of bins for all loops: each loop's own 50 bins over its own range gave bars
        # of different widths, whose heights could not be compared.
        edges = np.histogram_bin_edges(np.concatenate(finite), bins=RATIO_BINS)
        counts = []
        for i, f in enumerate(finite):
            # Each loop in its own colour, and named even without a bar: a loop with no
            # finite ratio was left out without a word.
            if f.size:
                counts.append(ax.hist(f, bins=edges, alpha=0.6, color=f"C{i}",
                                      label=f"loop {i + 1}")[0])
            else:
                never = int(np.isinf(ratios[i]).sum())
                why = f"{never} never stayed in the band" if never else "no reaching bound"
                ax.plot([], [], " ", label=f"loop {i + 1}: no finite ratio ({why})")
        vlines = _bound_mark(ax, edges)
        ax.set_xlabel("time to stay in |s| <= band / exact reaching time from s(0)")
        ax.set_ylabel("cases")
        ax.yaxis.set_major_locator(MaxNLocator(integer=True))   # counts of cases
        legend_clear_of_bars(ax, edges, counts, vlines=vlines)
        path = out_dir / "reaching_ratio.png"
        save_figure_atomic(fig, path, dpi=100, bbox_inches="tight")
        plt.close(fig)
        paths.append(str(path))
    return paths + reaching_figures(summary, out_dir)


def _bound_mark(ax, edges: np.ndarray) -> list[float]:
    """The bound at ratio 1 on the histogram over ``edges``: its line where it lies within or
    near the bins, else a note "bound = 1" above the axes on the side where it lies, so
    that it does not stretch the x axis and squeeze the bars (ratios of 12.5-13.2 were
    drawn over 1-13). Returns where lines cross the axes (for the legend to keep off)."""
    lo, hi = float(edges[0]), float(edges[-1])
    reach = BOUND_REACH * (hi - lo)
    if lo - reach <= 1.0 <= hi + reach:
        ax.axvline(1.0, color="k", lw=1, ls="--", label="bound")
        return [1.0]
    right = 1.0 > hi
    ax.annotate("bound = 1 \N{RIGHTWARDS ARROW}" if right else "\N{LEFTWARDS ARROW} bound = 1",
                (1.0 if right else 0.0, 1.0), xycoords="axes fraction", xytext=(0, 3),
                textcoords="offset points", ha="right" if right else "left", va="bottom",
                fontsize=8)
    return []


def cell_texts(data: np.ndarray, diverged: list | None = None,
               cases: list | None = None, invalid: list | None = None) -> list[list[str]]:
    """What each heatmap cell reads: its value, or why it has none, and its diverged cases.

    Parameters
    ----------
    data : ndarray
        The cells' means over their ``ok`` cases (rows: y values, columns: x values); NaN
        where there is none.
    diverged, cases : list of list of int, optional
        Per cell, its diverged cases and all the cases that ran (``diverged`` and ``cases`` of
        the summary's ``heatmaps``); without them no cell is counted as diverged.
    invalid : list of list of int, optional
        Per cell, its cases whose configuration was refused (they did not run).

    Returns
    -------
    list of list of str
        Per cell, with n its cases (run or refused): where none ran to the end, "diverged
        (k of n)" and "invalid (j of n)" for those there are ("no case" without any case);
        else the value (3 significant digits, more where two cells would read alike) where
        the grid has at most :data:`LABELLED_CELLS` cells per side ("never" if infinite),
        then "k of n diverged" and "j of n invalid" on lines of their own where there are
        such cases; "" for a cell with nothing to say.
    """
    data = np.asarray(data, float)
    small = max(data.shape) <= LABELLED_CELLS
    digits = _distinct_digits(data)
    div = np.zeros(data.shape, int) if diverged is None else np.asarray(diverged, int)
    ran = div if cases is None else np.asarray(cases, int)
    bad = np.zeros(data.shape, int) if invalid is None else np.asarray(invalid, int)
    texts = []
    for iy, row in enumerate(data):
        texts.append([])
        for ix, v in enumerate(row):
            k, j = int(div[iy, ix]), int(bad[iy, ix])
            n = int(ran[iy, ix]) + j
            if k == int(ran[iy, ix]) and n:   # no case ran to the end: no mean to show
                texts[-1].append("\n".join(t for t in (f"diverged ({k} of {n})" if k else "",
                                                       f"invalid ({j} of {n})" if j else "")
                                           if t))
                continue
            text = ("never" if np.isinf(v) else "no case" if np.isnan(v)
                    else f"{v:.{digits}g}" if small else "")
            texts[-1].append("\n".join(t for t in (text, f"{k} of {n} diverged" if k else "",
                                                   f"{j} of {n} invalid" if j else "") if t))
    return texts


def _distinct_digits(data: np.ndarray, low: int = 3, high: int = 6) -> int:
    """The fewest significant digits, from ``low`` up to ``high``, at which the grid's distinct
    finite values print distinctly: the colour scale spans the data, so two cells both
    reading 0.0351 could take its two ends."""
    values = np.unique(data[np.isfinite(data)])
    for digits in range(low, high + 1):
        if len({f"{v:.{digits}g}" for v in values}) == values.size:
            return digits
    return high


def _mark_diverged(ax, data: np.ndarray, diverged: list | None, cases: list | None) -> None:
    """Grey hatched cells where every case diverged, a hatched frame where some did, and a note
    under the axes counting both."""
    if not diverged or not np.any(diverged):
        return
    from matplotlib.patches import Rectangle

    div = np.asarray(diverged, int)
    ran = div if cases is None else np.asarray(cases, int)
    for (iy, ix), k in np.ndenumerate(div):
        if k:
            whole = k == ran[iy, ix]
            ax.add_patch(Rectangle((ix - 0.5, iy - 0.5), 1, 1, hatch="//", lw=1.5,
                                   edgecolor="0.3", facecolor="0.75" if whole else "none",
                                   fill=whole))
    whole = int(np.sum((div > 0) & (div == ran)))
    some = int(np.sum((div > 0) & (div < ran)))
    cells = lambda n: f"{n} cell{'s' if n != 1 else ''}"  # noqa: E731
    ax.annotate(f"hatched: a cell with diverged cases ({int(div.sum())} of {int(ran.sum())} "
                f"cases diverged)\ngrey: {cells(whole)} where all diverged, no mean; "
                f"{cells(some)} where some did, the mean of the others",
                (0.5, 0), xycoords="axes fraction", xytext=(0, -36),
                textcoords="offset points", ha="center", va="top", fontsize=7)
