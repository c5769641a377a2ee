"""The result of a tuning procedure and its cache (:mod:`fvsafc.studies.tuning`).

A :class:`TuningResult` is what both procedures return and what is written, as JSON (atomic
write), under ``<cache dir>/tuning/``; :func:`tuning_cache_dir` is that folder and
:func:`cache_path` the file of one result. A cached result is reused only if its fingerprint
matches the one the procedure computes (:func:`read_cached`).
"""

from __future__ import annotations

import hashlib
import json
import os
import re
import sys
from dataclasses import asdict, dataclass, field
from pathlib import Path

import sympy as sp

from fvsafc.codegen import loader
from fvsafc.examples.registry import Example

__all__ = ["TuningResult", "tuning_cache_dir", "cache_path", "read_cached", "write_cached",
           "content_digest", "CONTENT_KEY", "fingerprint_of", "setup_source"]


# ----------------------------------------------------------------------------- results
@dataclass
class TuningResult:
    """Outcome of the procedure for one controller on one example.

    Attributes
    ----------
    example, controller, eps_source : str
        What was tuned.
    procedure : str
        ``grid-per-loop`` or ``search-shared`` (:mod:`fvsafc.studies.tuning`).
    version : int
        The procedure's version.
    fingerprint : str
        Hash of the grid, the budget and the simulator (for ``search-shared`` also of the plant,
        the box, the search settings and the sources): a cached result is reused only if it
        matches.
    t_final : float
        Horizon of the tuning runs (s).
    seed : int
        Seed of the tuning runs.
    grid : dict
        The grid: axes and fixed design constants (``search-shared`` searches their hull).
    gains : list of dict
        Per-loop gains, as :func:`fvsafc.control.registry.build_controllers` takes them.
    coordinates : list of dict
        Per-loop grid coordinates chosen (e.g. ``{"slow_pole": 10, "K_fraction": 0.35}``);
        ``search-shared`` applies one point to every loop.
    objective : float
        ``J = sum_i w_i RMS_i`` (:mod:`fvsafc.studies.objective`) of the kept gains on the
        tuning run.
    rms, max_abs_u, budget : list of float
        Per loop, on the tuning run; ``max_abs_u <= budget`` where ``feasible``.
    feasible : list of bool
        Per loop, ``max_abs_u <= budget``.
    shared_fallback : bool
        The per-loop combination was replaced by the best shared grid point (step 4 of
        ``grid-per-loop``; always False for ``search-shared``).
    at_grid_edge : list of list of str
        Per loop, the coordinates whose chosen value is the smallest or largest of its grid:
        the optimum may lie outside the grid in that direction.
    n_simulations : int
        Grid points plus the verification run, or points the search simulated (the shared
        budget run not counted).
    wall_time_s : float
        Time the procedure took (not part of equality).
    search : dict, optional
        ``search-shared`` only: the box, the settings, the linearisation ``(a_i, b_i)`` per
        loop, the number of feasible points and the largest number of simulations.
    weights : list of float
        ``w_i`` of ``J``, one per loop.
    weighting : str
        Their rule (:data:`fvsafc.studies.objective.WEIGHTINGS`): ``"sum"`` on the paper's
        examples.
    """

    example: str
    controller: str
    eps_source: str
    procedure: str
    version: int
    fingerprint: str
    t_final: float
    seed: int
    grid: dict
    gains: list
    coordinates: list
    objective: float
    rms: list
    max_abs_u: list
    budget: list
    feasible: list
    shared_fallback: bool
    at_grid_edge: list
    n_simulations: int
    wall_time_s: float = field(default=0.0, compare=False)
    search: dict | None = None
    weights: list = field(default_factory=list)
    weighting: str = "sum"

    def as_dict(self) -> dict:
        """The result as plain values.

        Returns
        -------
        dict
            Every field (the layout of the cache files); ``search`` only where it is set.
        """
        out = asdict(self)
        if out["search"] is None:
            del out["search"]  # the grid's results keep their published layout
        return out

    @classmethod
    def from_dict(cls, data: dict) -> TuningResult:
        """Inverse of :meth:`as_dict`.

        Parameters
        ----------
        data : dict
            As :meth:`as_dict` gives it.

        Returns
        -------
        TuningResult
            Equal to the one written.
        """
        return cls(**data)


def tuning_cache_dir(cache_dir: str | os.PathLike | None = None) -> Path:
    """The directory of cached tuning results (created if missing).

    Parameters
    ----------
    cache_dir : path, optional
        Explicit directory.

    Returns
    -------
    Path
        ``cache_dir``, or ``tuning`` under the fvsafc cache.
    """
    root = Path(cache_dir) if cache_dir is not None else loader.cache_dir() / "tuning"
    root.mkdir(parents=True, exist_ok=True)
    return root


def cache_path(root: Path, example: str, controller: str, eps_source: str, t_final: float,
               seed: int, procedure: str = "grid-per-loop", version: int = 1,
               fingerprint: str | None = None) -> Path:
    """The cache file of one result.

    Parameters
    ----------
    root : Path
        :func:`tuning_cache_dir`.
    example : str
        The example's name (characters other than letters, digits, ``_.-`` become ``_``).
    controller, eps_source : str
        What was tuned.
    t_final : float
        Horizon (s).
    seed : int
        Seed of the runs.
    procedure : str
        The procedure's name.
    version : int
        The procedure's version.
    fingerprint : str, optional
        Appended to the name: plants of one's own may share a name, so their files carry it.

    Returns
    -------
    Path
        ``<example>-<controller>-<eps>-<procedure>-v<version>-T<t_final>-seed<seed>[-<fp>].json``.
    """
    name = re.sub(r"[^A-Za-z0-9_.-]", "_", example)
    tail = "" if fingerprint is None else f"-{fingerprint}"
    return root / (f"{name}-{controller}-{eps_source}-{procedure}-v{version}"
                   f"-T{t_final:g}-seed{seed}{tail}.json")


def fingerprint_of(payload: dict) -> str:
    """The fingerprint of a tuning: a short hash of what defines it.

    Parameters
    ----------
    payload : dict
        JSON values (keys sorted before hashing).

    Returns
    -------
    str
        16 hex digits of the SHA-256.
    """
    return hashlib.sha256(json.dumps(payload, sort_keys=True).encode()).hexdigest()[:16]


def read_cached(path: Path, fingerprint: str) -> TuningResult | None:
    """The result cached at ``path`` if it has ``fingerprint``.

    Parameters
    ----------
    path : Path
        From :func:`cache_path`.
    fingerprint : str
        The fingerprint the procedure computes now.

    Returns
    -------
    TuningResult or None
        None if the file is missing, unreadable, of an older layout, of another fingerprint, or
        if its content does not match its digest (a warning says so on stderr).
    """
    if not path.exists():
        return None
    try:
        data = json.loads(path.read_text())
        stored = data.pop(CONTENT_KEY, None) if isinstance(data, dict) else None
        if stored is None:
            return None   # an older layout, without its digest: re-tune
        if stored != content_digest(data):
            # Edited by hand, or damaged: its gains are not what a tuning found.
            sys.stderr.write(f"fvsafc: warning: tuning cache {path} does not match its content "
                             "digest (edited?): tuning again\n")
            return None
        cached = TuningResult.from_dict(data)
    except (ValueError, TypeError, KeyError):
        return None  # unreadable or an older layout: re-tune
    return cached if cached.fingerprint == fingerprint else None


#: Key of a cache file's digest of its own content.
CONTENT_KEY = "content_sha256"


def content_digest(data: dict) -> str:
    """SHA-256 of a cached result's content (its wall time aside), as written.

    Parameters
    ----------
    data : dict
        :meth:`TuningResult.as_dict`, without :data:`CONTENT_KEY`.

    Returns
    -------
    str
    """
    kept = {k: v for k, v in data.items() if k not in (CONTENT_KEY, "wall_time_s")}
    return hashlib.sha256(json.dumps(kept, sort_keys=True).encode()).hexdigest()


def write_cached(path: Path, result: TuningResult) -> Path:
    """Write ``result`` to its cache file (atomically) with the digest of its content.

    :func:`read_cached` refuses a file whose content no longer matches it: a hand-edited gain
    or budget is re-tuned, not trusted.

    Parameters
    ----------
    path : Path
        From :func:`cache_path`.
    result : TuningResult

    Returns
    -------
    Path
    """
    from fvsafc.common.files import write_json_atomic

    data = result.as_dict()
    data[CONTENT_KEY] = content_digest(data)
    return write_json_atomic(path, data, sort_keys=False)  # gains keep their order


def setup_source(setup: Example) -> dict:
    """What defines a plant of one's own for the tuning cache: its symbolic source and gains.

    Parameters
    ----------
    setup : Example
        A plant of one's own.

    Returns
    -------
    dict
        Plain values for :func:`fingerprint_of`: the plant's expressions (``srepr``), initial
        state, coefficients and scenarios, references, basis, FVSAFC gains, and where set the
        estimators' inputs, run options and seeds.
    """
    plant = setup.plant("nominal")
    exprs = lambda seq: [sp.srepr(x) for x in seq]  # noqa: E731
    out = {"name": setup.name, "f": exprs(plant.f), "g": exprs(plant.g),
           "tau": exprs(plant.tau), "d": exprs(plant.d), "x0": list(plant.x0),
           "coefficients": dict(plant.coefficients), "variation": repr(plant.variation),
           "noise": repr(plant.noise), "references": exprs(setup.references),
           "centres": [float(c) for c in setup.centres], "width": float(setup.width),
           "paper_gains": [p.as_dict() for p in setup.paper_gains]}
    if setup.inputs:   # only a restricted basis enters, so full-basis caches stay valid
        out["inputs"] = [list(x) for x in setup.inputs]
    # The tuning runs take the file's period, substeps, band and bound (_run): a plant at 4 ms
    # had reused the gains tuned at 1 ms, over budget on its own tuning run.
    run = setup.run_options()
    if run:
        out["run"] = run
    # The tuning run is the subject's own first run (_run): the file's seeds, where not 0.
    if setup.seed or setup.weights_seed:
        out["seeds"] = [setup.seed, setup.weights_seed]
    return out
