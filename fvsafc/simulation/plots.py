"""Figures of closed-loop runs: the paper's panels (tracking, error, surface, control).

Every file is written atomically (:func:`fvsafc.common.files.write_atomic`), so an
interrupted run never leaves a half-written PNG.
"""

from __future__ import annotations

import os
from collections.abc import Sequence
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from fvsafc.common.files import write_atomic  # noqa: E402

__all__ = ["save_figure", "plot_run", "symlog_axis", "PANELS"]

PANELS = ("tracking", "error", "surface", "control")


def save_figure(fig, path: str | os.PathLike) -> Path:
    """Save ``fig`` as PNG to ``path`` atomically and close it.

    Parameters
    ----------
    fig : matplotlib.figure.Figure
        The figure (closed afterwards, also on error).
    path : str or path-like
        Destination (``.png``).

    Returns
    -------
    Path
        The destination.
    """
    try:
        # PNG whatever the suffix, as the report's figures have always been written.
        return write_atomic(path, lambda fh: fig.savefig(fh, format="png", dpi=110,
                                                         bbox_inches="tight"),
                            binary=True, parents=True)
    finally:
        plt.close(fig)


def symlog_axis(ax, linthresh: float, *, linscale: float = 1.0) -> None:
    """Symmetric log y-axis with ticks at 0 and at whole decades beyond ``linthresh`` only,
    so no labels crowd inside the linear band.

    Parameters
    ----------
    ax : matplotlib.axes.Axes
        The axes (changed in place).
    linthresh : float
        Half-width of the linear band around 0.
    linscale : float
        Width of the linear band in decades.

    Returns
    -------
    None
    """
    from matplotlib.ticker import FixedLocator

    ax.set_yscale("symlog", linthresh=linthresh, linscale=linscale)
    lo, hi = ax.get_ylim()
    top = max(abs(lo), abs(hi), linthresh)
    first = int(np.ceil(np.log10(linthresh * 1.0000001)))
    decades = [10.0 ** k for k in range(first, int(np.floor(np.log10(top))) + 1)]
    ticks = sorted({0.0, *decades, *(-d for d in decades)})
    ax.yaxis.set_major_locator(FixedLocator(ticks))
    ax.yaxis.set_minor_locator(FixedLocator([]))


def plot_run(result, out_dir: str | os.PathLike, *, prefix: str = "", band: float = 5e-3,
             loop_names: Sequence[str] | None = None, unit: str = "rad") -> list[Path]:
    """Write the four panels of a :class:`~fvsafc.simulation.result.SimResult` as PNG files.

    Parameters
    ----------
    result : SimResult
        The run (a failed run plots the samples it holds).
    out_dir : str or path-like
        Folder of the figures (created).
    prefix : str
        Prefix of the file names.
    band : float
        Band drawn on the error and surface panels.
    loop_names : sequence of str, optional
        Panel labels (default ``loop 1``, ...).
    unit : str
        Unit of the outputs (``rad`` in Example 1).

    Returns
    -------
    list of Path
        ``<prefix>tracking.png``, ``error``, ``surface``, ``control``.
    """
    out_dir = Path(out_dir)
    n = result.e.shape[1]
    names = list(loop_names or [f"loop {i + 1}" for i in range(n)])
    t = result.t
    paths = []
    title = f"{result.plant} / {', '.join(dict.fromkeys(result.controllers))}"

    fig, axes = plt.subplots(n, 1, figsize=(8, 2.6 * n), sharex=True, squeeze=False)
    for i, ax in enumerate(axes[:, 0]):
        ax.plot(t, result.xd[:, i], "k--", lw=1.2, label="desired $x_d$")
        ax.plot(t, result.x[:, 2 * i], lw=1.2, label="actual $x$")
        ax.set_ylabel(f"{names[i]} [{unit}]")
        ax.legend(loc="upper right", fontsize=8)
        ax.grid(alpha=0.3)
    axes[-1, 0].set_xlabel("time [s]")
    axes[0, 0].set_title(f"Tracking - {title}")
    paths.append(save_figure(fig, out_dir / f"{prefix}tracking.png"))

    fig, axes = plt.subplots(n, 2, figsize=(10, 2.6 * n), sharex=True, squeeze=False)
    for i in range(n):
        panels = ((result.e, "e", unit), (result.edot, "e'", unit + "/s"))
        for j, (sig, lab, u) in enumerate(panels):
            ax = axes[i, j]
            ax.plot(t, sig[:, i], lw=1.0, label=f"${lab}_{i + 1}$")
            ax.axhspan(-band, band, color="tab:green", alpha=0.25, label=f"|.| <= {band:g}")
            ax.set_ylabel(f"{lab} {names[i]} [{u}]")
            ax.grid(alpha=0.3)
            ax.legend(loc="upper right", fontsize=8)
            inset = ax.inset_axes([0.45, 0.45, 0.35, 0.35])
            inset.plot(t, sig[:, i], lw=0.8)
            inset.axhspan(-band, band, color="tab:green", alpha=0.25)
            inset.set_xlim(0, min(t[-1], 1.0))
            inset.set_ylim(-20 * band, 20 * band)
            inset.tick_params(labelsize=6)
    for ax in axes[-1]:
        ax.set_xlabel("time [s]")
    axes[0, 0].set_title(f"Tracking errors - {title}")
    paths.append(save_figure(fig, out_dir / f"{prefix}error.png"))

    fig, axes = plt.subplots(n, 1, figsize=(8, 2.4 * n), sharex=True, squeeze=False)
    for i, ax in enumerate(axes[:, 0]):
        ax.plot(t, result.s[:, i], lw=1.0, label=f"$s_{i + 1}$")
        ax.axhspan(-band, band, color="tab:green", alpha=0.25, label=f"|s| <= {band:g}")
        if np.isfinite(result.delta[i]) and result.delta[i] != band:
            ax.axhline(result.delta[i], color="tab:red", ls=":", lw=1, label=r"$\delta$")
            ax.axhline(-result.delta[i], color="tab:red", ls=":", lw=1)
        ax.set_ylabel(f"s {names[i]} [{unit}]")
        symlog_axis(ax, band)
        ax.grid(alpha=0.3)
        ax.legend(loc="upper right", fontsize=8)
    axes[-1, 0].set_xlabel("time [s]")
    axes[0, 0].set_title(f"Sliding surface (2) - {title}")
    paths.append(save_figure(fig, out_dir / f"{prefix}surface.png"))

    fig, axes = plt.subplots(n, 1, figsize=(8, 2.4 * n), sharex=True, squeeze=False)
    for i, ax in enumerate(axes[:, 0]):
        ax.plot(t, result.u[:, i], lw=0.8, label=f"$u_{i + 1}$")
        ax.set_ylabel(f"u {names[i]} [{unit}/s$^2$]")
        symlog_axis(ax, 1.0)
        ax.grid(alpha=0.3)
        ax.legend(loc="upper right", fontsize=8)
    axes[-1, 0].set_xlabel("time [s]")
    axes[0, 0].set_title(f"Control input - {title}")
    paths.append(save_figure(fig, out_dir / f"{prefix}control.png"))
    return paths
