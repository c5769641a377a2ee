"""A validated experiment: its configuration, its cases and their identities.

:class:`Experiment` holds the normalised configuration of an experiment file
(:mod:`fvsafc.experiments.experiment` documents the format) and enumerates its cases
(:class:`Case`: one grid point and one seed). :meth:`Experiment.resolve` gives the resolved
configuration of a case, the input of :mod:`fvsafc.experiments.build`. A case's store key
(:func:`case_key`) hashes the experiment's :func:`fingerprint`, the grid point and the seed, so
it is the same on every machine and in every batch.

Paths name one value of a configuration (see the format): :func:`lookup` reads it,
:func:`assign` writes it.
"""

from __future__ import annotations

import copy
import hashlib
import itertools
import json
import math
from collections.abc import Iterator, Mapping
from dataclasses import dataclass, field

import numpy as np

from fvsafc.common.errors import ParameterError
from fvsafc.control.registry import CONTROLLERS

__all__ = ["FORMAT_VERSION", "ExperimentError", "Case", "Experiment", "case_key", "canonical",
           "fingerprint", "state_names", "lookup", "assign", "integer_gains"]

#: Bumped when the meaning of a stored case changes (store keys include it).
FORMAT_VERSION = 1


class ExperimentError(ParameterError):
    """An experiment file that does not follow the schema; the message names file, key, reason."""


@dataclass(frozen=True)
class Case:
    """One run of a sweep: a grid point and a seed.

    Attributes
    ----------
    index : int
        Position in the sweep's enumeration (grid points outer, seeds inner).
    seed : int
        Draws the initial weights and the random draws of the case.
    params : dict
        The grid assignment ``{path: value}``.
    key : str
        Store key: hash of the experiment fingerprint, ``params`` and ``seed``.
    """

    index: int
    seed: int
    params: dict
    key: str


@dataclass(frozen=True)
class Experiment:
    """A validated experiment file.

    Attributes
    ----------
    file : str
        Where it came from (for messages and relative output paths).
    config : dict
        The normalised configuration (defaults filled in) without the sweep and falsify parts.
    grid : dict of str to list
        ``[sweep.grid]``: path -> values.
    random : dict of str to dict
        ``[sweep.random]``: path -> distribution.
    seeds : range
        ``[sweep.seeds]`` (default: the single seed ``simulation.weights_seed``).
    batch_size : int
        Cases per compiled batch.
    falsify : dict or None
        ``[falsify]`` with its defaults.
    reaching : bool
        ``[sweep] reaching``: store the reaching columns of each case (one traced run per
        case, :mod:`fvsafc.experiments.sweep_reaching`).
    tuning : dict or None
        ``[tuning]``: the ``weights`` of the comparison's tuning objective. Outside the
        fingerprint: they change no run, only how a study ranks its tuning runs.
    fingerprint : str
        Hash of everything that decides a case's result except its grid values and seed.
    source : str
        The TOML text (shipped to distributed workers, which parse it again).
    """

    file: str
    config: dict
    grid: dict
    random: dict
    seeds: range
    batch_size: int
    falsify: dict | None
    reaching: bool = False
    tuning: dict | None = None
    fingerprint: str = field(default="", compare=False)
    source: str = field(default="", compare=False, repr=False)

    @property
    def name(self) -> str:
        """The experiment's name.

        Returns
        -------
        str
            ``experiment.name`` (default: the file's stem).
        """
        return self.config["experiment"]["name"]

    @property
    def n_cases(self) -> int:
        """Number of cases.

        Returns
        -------
        int
            Grid points times seeds.
        """
        return math.prod(len(v) for v in self.grid.values()) * len(self.seeds)

    @property
    def case_set(self) -> dict:
        """The set of cases, as a sweep's store records it: seed range and grid.

        Returns
        -------
        dict
            ``{"seeds": [start, stop], "grid": {path: [values]}}`` in plain JSON types.
        """
        return json.loads(json.dumps(canonical({
            "seeds": [self.seeds.start, self.seeds.stop],
            "grid": {k: list(v) for k, v in self.grid.items()}})))

    def grid_points(self) -> Iterator[dict]:
        """The points of ``[sweep.grid]``, the first path outermost.

        Yields
        ------
        dict
            ``{path: value}``; one empty point without a grid.
        """
        paths = list(self.grid)
        for values in itertools.product(*(self.grid[p] for p in paths)):
            yield dict(zip(paths, values))

    def cases(self, limit: int | None = None) -> Iterator[Case]:
        """The cases in order, lazily (memory does not grow with the count).

        Parameters
        ----------
        limit : int, optional
            Stop after this many cases.

        Yields
        ------
        Case
            Grid points outer, seeds inner.
        """
        n = 0
        for point in self.grid_points():
            for seed in self.seeds:
                if limit is not None and n >= limit:
                    return
                yield Case(n, seed, point, case_key(self.fingerprint, point, seed))
                n += 1

    def resolve(self, params: Mapping, seed: int | None = None) -> dict:
        """The configuration of one case.

        Parameters
        ----------
        params : mapping
            The grid assignment ``{path: value}``.
        seed : int, optional
            The case seed: sets ``simulation.weights_seed`` and applies the random draws of
            :meth:`draw`.

        Returns
        -------
        dict
            A new configuration; :attr:`config` is left unchanged.
        """
        cfg = copy.deepcopy(self.config)
        for path, value in params.items():
            assign(cfg, path, value)
        if seed is not None:
            cfg["simulation"]["weights_seed"] = int(seed)
            for path, value in self.draw(seed).items():
                assign(cfg, path, value)
        return cfg

    def draw(self, seed: int) -> dict:
        """The random draws of ``seed``.

        Stream 3 of the seed's SeedSequence; streams 0-2 are the simulator's weights,
        variation and noise streams, so the draws never correlate with them.

        Parameters
        ----------
        seed : int
            The case seed.

        Returns
        -------
        dict
            ``{path: value}`` in sorted path order; ``plant.x0`` as a list.
        """
        if not self.random:
            return {}
        # Child 3 of SeedSequence(seed).spawn(4), built directly (the same stream, cheaper).
        rng = np.random.default_rng(np.random.SeedSequence(int(seed), spawn_key=(3,)))
        n_x = 2 * self.config["plant"]["loops"]
        out = {}
        for path in sorted(self.random):
            spec = self.random[path]
            size = n_x if path == "plant.x0" else None
            if "uniform" in spec:
                lo, hi = spec["uniform"]
                value = rng.uniform(lo, hi, size=size)
            elif "normal" in spec:
                mean, sd = spec["normal"]
                value = rng.normal(mean, sd, size=size)
            else:
                centre = np.asarray(lookup(self.config, path), float)
                r = np.asarray(spec["spread"], float)
                value = rng.uniform(centre - r, centre + r, size=size)
            out[path] = value.tolist() if size else float(value)
        return out


# ----------------------------------------------------------------------------- identities
def canonical(obj):
    """``obj`` with plain JSON types, numbers as ``int`` or ``float``.

    Parameters
    ----------
    obj : object
        Nested dicts, lists, tuples, numbers (numpy included), strings, booleans, None.

    Returns
    -------
    object
        The same structure; hashing its sorted JSON gives a stable identity.
    """
    if isinstance(obj, dict):
        return {str(k): canonical(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [canonical(v) for v in obj]
    if isinstance(obj, bool) or isinstance(obj, str) or obj is None:
        return obj
    if isinstance(obj, (int, np.integer)):
        return int(obj)
    return float(obj)


def case_key(fingerprint: str, params: Mapping, seed: int) -> str:
    """Store key of a case: stable across runs, batches and machines.

    Parameters
    ----------
    fingerprint : str
        The experiment's :func:`fingerprint`.
    params : mapping
        The case's grid assignment.
    seed : int
        The case seed.

    Returns
    -------
    str
        32 hex digits.
    """
    text = json.dumps({"f": fingerprint, "p": canonical(params), "s": int(seed)},
                      sort_keys=True, separators=(",", ":"))
    return hashlib.sha256(text.encode()).hexdigest()[:32]


def fingerprint(config: dict, random: dict) -> str:
    """Hash of everything that decides a case's result except its grid values and seed.

    Parameters
    ----------
    config : dict
        The normalised configuration; its ``experiment`` table (name, description) and the
        plant's ``units`` (labels) are left out, so renaming a file or labelling its outputs
        keeps its stored cases.
    random : dict
        ``[sweep.random]``.

    Returns
    -------
    str
        32 hex digits; includes :data:`FORMAT_VERSION`.
    """
    body = {k: v for k, v in config.items() if k != "experiment"}
    if "units" in body.get("plant", {}):
        body["plant"] = {k: v for k, v in body["plant"].items() if k != "units"}
    text = json.dumps({"v": FORMAT_VERSION, "config": canonical(body),
                       "random": canonical(random)}, sort_keys=True, separators=(",", ":"))
    return hashlib.sha256(text.encode()).hexdigest()[:32]


# ----------------------------------------------------------------------------- paths
def state_names(n_loops: int) -> list[str]:
    """Names of the plant state in files: ``x1, x1dot, x2, x2dot, ...``.

    Parameters
    ----------
    n_loops : int
        Number of loops.

    Returns
    -------
    list of str
        Two names per loop.
    """
    out = []
    for i in range(1, n_loops + 1):
        out += [f"x{i}", f"x{i}dot"]
    return out


def integer_gains(cfg: Mapping) -> frozenset[str]:
    """The integer gains of the configuration's controller kind (alpha1, alpha2 of (14)).

    Parameters
    ----------
    cfg : mapping
        A configuration with ``controller.kind``.

    Returns
    -------
    frozenset of str
        From the kind's :class:`~fvsafc.control.registry.GainSchema`.
    """
    return CONTROLLERS[cfg["controller"]["kind"]].gains.integer


def lookup(cfg: dict, path: str):
    """The value a path names in a configuration.

    Parameters
    ----------
    cfg : dict
        A normalised configuration.
    path : str
        ``plant.x0``, ``plant.STATE``, ``plant.PARAMETER``, ``controller.GAIN`` (loop 1's
        value), ``controller.loopI.GAIN`` or ``simulation.KEY``.

    Returns
    -------
    object
        The value (a list for ``plant.x0``).
    """
    section, _, rest = path.partition(".")
    if path == "plant.x0":
        return cfg["plant"]["x0"]
    if section == "plant":
        names = state_names(cfg["plant"]["loops"])
        if rest in names:
            return cfg["plant"]["x0"][names.index(rest)]
        return cfg["plant"]["parameters"][rest]
    if section == "controller":
        head, _, gain = rest.partition(".")
        if gain:
            return cfg["controller"]["loop"][int(head[4:]) - 1][gain]
        return cfg["controller"]["loop"][0][rest]
    return cfg["simulation"][rest]


def assign(cfg: dict, path: str, value) -> None:
    """Set the value a path names, in place.

    Parameters
    ----------
    cfg : dict
        A normalised configuration, changed in place.
    path : str
        As :func:`lookup`; ``controller.GAIN`` sets the gain of every loop.
    value : float, int or sequence of float
        Integer gains and ``simulation`` values are stored as ``int``, the rest as ``float``.
    """
    section, _, rest = path.partition(".")
    if path == "plant.x0":
        cfg["plant"]["x0"] = [float(v) for v in value]
    elif section == "plant":
        names = state_names(cfg["plant"]["loops"])
        if rest in names:
            cfg["plant"]["x0"][names.index(rest)] = float(value)
        else:
            cfg["plant"]["parameters"][rest] = float(value)
    elif section == "controller":
        head, _, gain = rest.partition(".")
        loops = cfg["controller"]["loop"]
        targets = [loops[int(head[4:]) - 1]] if gain else loops
        gain = gain or rest
        integers = integer_gains(cfg)
        for loop in targets:
            loop[gain] = int(value) if gain in integers else float(value)
    else:
        cfg["simulation"][rest] = int(value)
