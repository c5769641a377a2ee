"""Figures of a sweep summary: heatmaps over two swept parameters, the reaching-time ratio.

:func:`summary_figures` draws what :func:`fvsafc.experiments.sweep.summarize` computed.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from fvsafc.common.files import save_figure_atomic
from fvsafc.common.formatting import in_unit
from fvsafc.experiments.sweep_reaching import reaching_figures

__all__ = ["summary_figures"]

#: Largest grid (cells per side) whose cells carry their values.
LABELLED_CELLS = 12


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
        where the loops' units differ), ``reaching_ratio.png`` and the reaching
        figures. A heatmap cell whose mean is infinite (a settle time where some case never
        settles) reads "never", one without cases "no case", so that no cell is left blank
        unexplained; cells also carry their values where the grid is small enough to read.
    """
    import matplotlib.pyplot as plt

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
            ax.set_title(f"{label} (mean over seeds, {which})")
            bar = fig.colorbar(im, ax=ax, label=label)
            # Values that differ in their last digits got an offset ("1e-10+1.1787736178")
            # printed over the title: plain tick labels instead.
            bar.formatter.set_useOffset(False)
            bar.update_ticks()
            _label_cells(ax, data)
            path = out_dir / f"heatmap_{name}.png"
            save_figure_atomic(fig, path, dpi=100, bbox_inches="tight")
            plt.close(fig)
            paths.append(str(path))
    finite = [r[np.isfinite(r)] for r in ratios]
    if any(f.size for f in finite):
        fig, ax = plt.subplots(figsize=(5, 3.5))
        for i, f in enumerate(finite):
            if f.size:
                ax.hist(f, bins=50, alpha=0.6, label=f"loop {i + 1}")
        ax.axvline(1.0, color="k", lw=1, ls="--", label="bound")
        ax.set_xlabel("time to stay in |s| <= band / exact reaching time from s(0)")
        ax.set_ylabel("cases")
        ax.legend()
        path = out_dir / "reaching_ratio.png"
        save_figure_atomic(fig, path, dpi=100, bbox_inches="tight")
        plt.close(fig)
        paths.append(str(path))
    return paths + reaching_figures(summary, out_dir)


def _label_cells(ax, data: np.ndarray) -> None:
    """Write "never" on infinite cells and "no case" on empty ones; values on a small grid."""
    small = max(data.shape) <= LABELLED_CELLS
    for (iy, ix), v in np.ndenumerate(data):
        text = ("never" if np.isinf(v) else "no case" if np.isnan(v)
                else f"{v:.3g}" if small else "")
        if text:
            ax.text(ix, iy, text, ha="center", va="center", fontsize=8,
                    bbox={"facecolor": "w", "alpha": 0.6, "lw": 0, "pad": 1})
