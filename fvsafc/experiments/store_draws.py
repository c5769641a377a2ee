"""Refuse stored random draws that are not what the case seeds draw.

A case's draws are a function of its seed (:meth:`fvsafc.experiments.config.Experiment.draw`:
stream 3 of ``SeedSequence(seed)``), and every row a sweep writes holds them
(:func:`fvsafc.experiments.sweep_chunk._case_rows`, :func:`~fvsafc.experiments.sweep_groups.
invalid_row`). A row whose ``drawn`` differs was not produced by its seed: a summary would list
the case with values it did not run.

The draws need the experiment's ``[sweep.random]``, which the store does not hold: the file its
``meta`` names (as the sweep was given it: relative to the folder the sweep ran in, or beside
the store) stands for it only if its fingerprint is the store's, and then its labels may have
changed, never its draws. Without such a file (moved, edited in its settings) the draws are not
checked; a sweep of an edited file refuses the store as another experiment anyway.

``Experiment.draw`` per row costs about 0.1 ms, as much for 10,000 cases as reading them.
:func:`uniform_draws` gives the same numbers for every seed at once: numpy's ``SeedSequence``
hash and ``PCG64`` generator (the 128-bit state as Python integers in object arrays) and
``Generator.uniform``'s ``low + (high - low) * (next_uint64 >> 11) * 2**-53``. It serves the
``uniform`` and ``spread`` draws; a ``normal`` one (numpy's ziggurat) is drawn per row. A few
rows are drawn both ways first, and any difference (another numpy) falls back to per row.
"""

from __future__ import annotations

import json
import sqlite3
from functools import lru_cache
from pathlib import Path

import numpy as np

from fvsafc.common.errors import ParameterError
from fvsafc.experiments.config import Experiment, lookup
from fvsafc.experiments.store_checks import RESTORE, StoreDamaged

__all__ = ["check_draws", "store_experiment", "uniform_draws"]

_M32, _M64, _M128 = (1 << 32) - 1, (1 << 64) - 1, (1 << 128) - 1
# numpy/random/bit_generator.pyx (SeedSequence) and pcg64.h (PCG64, XSL-RR output).
_INIT_A, _MULT_A, _INIT_B, _MULT_B = 0x43B0D7E5, 0x931E8875, 0x8B51F9DD, 0x58F38DED
_MIX_L, _MIX_R = 0xCA01F9DD, 0x4973F715
_PCG_MULT = 0x2360ED051FC65DA44385DF649FCCF645
#: The stream of Experiment.draw: child 3 of the seed's SeedSequence.
_SPAWN_KEY = 3
#: Rows drawn both ways before the vectorised draws are trusted.
_PROBES = 3


def _u32(x: int) -> np.uint32:
    return np.uint32(x & _M32)


def _pool(seeds: np.ndarray) -> list[np.ndarray]:
    """The 4-word entropy pool of ``SeedSequence(seed, spawn_key=(3,))`` per seed < 2**64."""
    hc = _INIT_A

    def hashmix(value: np.ndarray) -> np.ndarray:
        nonlocal hc
        value = value ^ _u32(hc)
        hc = (hc * _MULT_A) & _M32
        value = value * _u32(hc)
        return value ^ (value >> np.uint32(16))

    def mix(x: np.ndarray, y: np.ndarray) -> np.ndarray:
        r = _u32(_MIX_L) * x - _u32(_MIX_R) * y
        return r ^ (r >> np.uint32(16))

    # The seed as little-endian 32-bit words, padded to the pool size, then the spawn key.
    zero = np.zeros(seeds.shape, np.uint32)
    words = [(seeds & np.uint64(_M32)).astype(np.uint32),
             (seeds >> np.uint64(32)).astype(np.uint32), zero, zero]
    pool = [hashmix(w) for w in words]
    for src in range(4):
        for dst in range(4):
            if src != dst:
                pool[dst] = mix(pool[dst], hashmix(pool[src]))
    for dst in range(4):
        pool[dst] = mix(pool[dst], hashmix(np.full(seeds.shape, _SPAWN_KEY, np.uint32)))
    return pool


def _pcg_states(seeds: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """PCG64 (state, increment) after seeding, as object arrays of Python ints."""
    pool = _pool(seeds)
    hb = _INIT_B
    words = []
    for i in range(8):       # generate_state(4, uint64): 8 words of 32 bits
        v = pool[i % 4] ^ _u32(hb)
        hb = (hb * _MULT_B) & _M32
        v = v * _u32(hb)
        words.append((v ^ (v >> np.uint32(16))).astype(object))
    w64 = [words[2 * j] | (words[2 * j + 1] << 32) for j in range(4)]
    seed128, seq128 = (w64[0] << 64) | w64[1], (w64[2] << 64) | w64[3]
    inc = ((seq128 << 1) | 1) & _M128
    state = inc                                     # 0 * mult + inc
    state = ((state + seed128) * _PCG_MULT + inc) & _M128
    return state, inc


def _doubles(seeds: np.ndarray, n: int) -> np.ndarray:
    """The first ``n`` doubles of each seed's stream, shape (len(seeds), n)."""
    state, inc = _pcg_states(seeds)
    out = np.empty((seeds.size, n))
    for j in range(n):
        state = (state * _PCG_MULT + inc) & _M128
        hi = (state >> 64).astype(np.uint64)
        x = hi ^ (state & _M64).astype(np.uint64)
        rot = hi >> np.uint64(58)
        word = (x >> rot) | (x << ((np.uint64(64) - rot) & np.uint64(63)))
        out[:, j] = (word >> np.uint64(11)).astype(float) * (1.0 / 9007199254740992.0)
    return out


def _bounds(exp: Experiment, path: str, spec: dict) -> tuple[np.ndarray, np.ndarray] | None:
    """(low, high - low) of a uniform or spread draw at ``path``, None for another kind."""
    if "uniform" in spec:
        low, high = (np.float64(v) for v in spec["uniform"])
    elif "spread" in spec:
        centre = np.asarray(lookup(exp.config, path), float)
        r = np.asarray(spec["spread"], float)
        low, high = centre - r, centre + r
    else:
        return None
    return np.asarray(low), np.asarray(high - low)


def uniform_draws(exp: Experiment, seeds: np.ndarray) -> dict[str, np.ndarray] | None:
    """``exp.draw(seed)`` for every seed at once, where the draws are uniform or spread.

    Parameters
    ----------
    exp : Experiment
    seeds : ndarray of int, shape (n,)
        Case seeds, each in [0, 2**63).

    Returns
    -------
    dict of str to ndarray or None
        Per path of ``exp.random`` (sorted) the values, shape (n,) or (n, n_x) for
        ``plant.x0``; None if a draw is of another kind (``normal``) or shape.
    """
    n_x = 2 * exp.config["plant"]["loops"]
    plan = []
    for path in sorted(exp.random):
        bounds = _bounds(exp, path, exp.random[path])
        size = n_x if path == "plant.x0" else 1
        if bounds is None or bounds[0].size not in (1, size):
            return None
        plan.append((path, size, bounds))
    d = _doubles(np.asarray(seeds, np.uint64), sum(size for _, size, _ in plan))
    out, j = {}, 0
    for path, size, (low, span) in plan:
        values = low.reshape(-1) + span.reshape(-1) * d[:, j:j + size]
        out[path] = values if path == "plant.x0" else values[:, 0]
        j += size
    return out


@lru_cache(maxsize=8)
def _load(file: str, mtime_ns: int, size: int) -> Experiment | None:
    """The experiment of a file (once per version of it); None if it is not one."""
    from fvsafc.experiments.schema import load_experiment

    try:
        return load_experiment(file)
    except (ParameterError, OSError, ValueError):
        return None


def store_experiment(path: Path, meta: dict) -> Experiment | None:
    """The experiment file the store's ``meta`` names, if its fingerprint is the store's.

    Parameters
    ----------
    path : Path
        The store.
    meta : dict
        Its ``meta`` table.

    Returns
    -------
    Experiment or None
        None without such a file.
    """
    try:
        file = Path(json.loads(meta["file"]))
    except (KeyError, TypeError, ValueError):
        return None
    for candidate in dict.fromkeys([file, path.parent / file.name]):
        try:
            st = candidate.stat()
        except OSError:
            continue
        if not candidate.is_file():
            continue
        exp = _load(str(candidate.resolve()), st.st_mtime_ns, st.st_size)
        if exp is not None and exp.fingerprint == meta.get("fingerprint"):
            return exp
    return None


def _texts(values: dict[str, np.ndarray], n: int) -> list[str]:
    """The ``drawn`` column a sweep writes (``json.dumps(draws, sort_keys=True)``) per case.

    One %-template of the row, filled with each case's floats (``%r`` is their repr, as
    ``json.dumps`` writes them): a fifth of the time of building each row's text piece by piece.
    """
    parts, columns = [], []
    for path in sorted(values):
        v = values[path]
        slots = "%r" if v.ndim == 1 else "[" + ", ".join(["%r"] * v.shape[1]) + "]"
        parts.append(json.dumps(path).replace("%", "%%") + ": " + slots)
        columns.append(v.reshape(n, -1))
    template = "{" + ", ".join(parts) + "}"
    return [template % tuple(row) for row in np.concatenate(columns, axis=1).tolist()]


def _expected(exp: Experiment, seeds: list[int]) -> list[str]:
    """The ``drawn`` text of each seed, drawn for all at once where the probes agree."""
    per_row = lambda seed: json.dumps(exp.draw(seed), sort_keys=True)  # noqa: E731
    if not exp.random:
        return ["{}"] * len(seeds)
    fast = uniform_draws(exp, np.array(seeds, dtype=np.uint64)) if seeds else None
    if fast is not None:
        texts = _texts(fast, len(seeds))
        if all(texts[i] == per_row(seeds[i]) for i in range(min(_PROBES, len(seeds)))):
            return texts
    return [per_row(seed) for seed in seeds]


def check_draws(db: sqlite3.Connection, path: Path, meta: dict) -> None:
    """Refuse the first row whose ``drawn`` is not what its seed draws.

    Compared as values: every float exactly, as JSON gives it back.

    Parameters
    ----------
    db : sqlite3.Connection
        A connection to the store, whose rows passed
        :func:`~fvsafc.experiments.store_checks.check_rows` (``drawn`` a JSON object).
    path : Path
        The store, for messages.
    meta : dict
        Its ``meta`` table (the experiment file, the fingerprint).

    Raises
    ------
    StoreDamaged
        Naming the case, the stored draws and those of its seed.
    """
    exp = store_experiment(path, meta)
    if exp is None:
        return
    rows = db.execute("SELECT case_index, seed, drawn FROM cases ORDER BY case_index").fetchall()
    expected = _expected(exp, [seed for _, seed, _ in rows])
    for (index, seed, text), want in zip(rows, expected):
        # The text as a sweep writes it, else the values: a store rewritten by another JSON
        # writer holds the same floats in other spacing.
        if text != want and json.loads(text) != json.loads(want):
            raise StoreDamaged(f"store {path} is damaged: case {index} has {text} in column "
                               f"drawn, not the draws its seed {seed} gives ({want}); {RESTORE}")
