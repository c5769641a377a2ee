"""A run as the ecosystem's objects and files: labelled signals, python-control, pandas, files.

Every trace of a :class:`~fvsafc.simulation.result.SimResult` becomes one named column of one
table (:func:`signal_table`), loop by loop: the state ``x1, x1dot, ...`` (the symbols of
:func:`fvsafc.model.plant.state`), the references ``xd<i>``, the error and its rate ``e<i>``,
``e<i>dot``, the surface ``s<i>`` (2), the control ``u<i>`` (15), the approximation error
``eps<i>`` (9), the estimates ``fhat<i>``, ``ghat<i>`` and the weight norm ``vnorm<i>`` of the
adaptive law (14). Each column carries its unit and the table carries the run's metadata
(:func:`run_metadata`: plant, controllers, gains, seed, sampling, status, versions), so a saved
file is self-describing:

============  ==================================================================================
suffix        content
============  ==================================================================================
``.csv``      ``# fvsafc: {metadata JSON}`` and ``# units: {column: unit}`` comment lines, then
              a header row and one row per control instant (``pandas.read_csv(comment="#")``)
``.npz``      one 1-D array per column, ``metadata`` and ``units`` as JSON strings
``.mat``      the same through :func:`scipy.io.savemat` (MATLAB identifiers)
``.parquet``  one column per signal, the unit in each field's metadata and the run's metadata
              under the schema key ``fvsafc`` (needs pyarrow)
============  ==================================================================================

The metadata holds the initial weights ``v0`` the run started from. Saved with ``harness``
(what the C library's ``fvsafc_init`` and, at every step, ``fvsafc_step`` take, named as its
header names them: :data:`HARNESS`, from :func:`fvsafc.deploy.closed_loop.harness_inputs`;
``fvsafc simulate --save`` writes them), a ``.npz`` or ``.mat`` file also holds the arrays ``v0``
(n_loops, 2, N), ``x`` (n, n_x), ``x_tau`` (n, n_loops, n_x), ``ref`` (n, n_loops, 3) and
``lumped`` (n, n_loops), and a ``.csv`` or ``.parquet`` table one column per element of a
step's array, ``x[j]``, ``x_tau[m]``, ``ref[m]``, ``lumped[i]``, ``m`` the index into the flat
C array (``x_tau[i * n_x + j]``, ``ref[i * 3 + d]``). :func:`load_harness` reads them back
from any of the four.

The module reads a result by its attributes only (it never imports
:mod:`fvsafc.simulation.result`, whose methods call it).
"""

from __future__ import annotations

import io
import json
import os
import platform
from pathlib import Path

import numpy as np

from fvsafc.common.errors import ParameterError
from fvsafc.common.files import write_atomic
from fvsafc.common.formatting import loop_units, unit_of
from fvsafc.common.jsonsafe import json_safe
from fvsafc.simulation.reaching import surface_per_s

__all__ = ["SAVE_FORMATS", "HARNESS", "signal_table", "run_metadata", "controller_gains",
           "to_timeresponse", "to_pandas", "save_result", "load_saved", "load_harness",
           "harness_columns", "versions", "output_units"]

#: Suffixes :func:`save_result` writes.
SAVE_FORMATS = (".csv", ".npz", ".mat", ".parquet")
#: The C harness's arrays a saved run can hold: ``fvsafc_init``'s v0 and, per step,
#: ``fvsafc_step``'s x, x_tau, ref and lumped.
HARNESS = ("v0", "x", "x_tau", "ref", "lumped")
#: Per-step harness arrays, as table columns.
_HARNESS_STEP = HARNESS[1:]
#: Packages whose versions a saved run records.
_VERSIONED = ("fvsafc", "numpy", "scipy", "sympy", "numba", "control")
#: Per-loop traces: (column prefix, attribute of SimResult, unit: the output's unit per s to
#: this power, :func:`fvsafc.common.formatting.unit_of`; None: no unit; "surface": that of
#: the loop's surface, :func:`fvsafc.simulation.reaching.surface_per_s`).
_LOOP_TRACES = (
    ("xd", "xd", 0),
    ("e", "e", 0),
    ("edot", "edot", 1),
    ("s", "s", "surface"),  # the unit of e for (2), of e' for the other surfaces
    ("u", "u", 2),
    ("eps", "eps", 2),
    ("fhat", "fhat", 2),
    ("ghat", "ghat", 2),
    ("vnorm", "v_norm", None),
)


def _loop_column(prefix: str, i: int) -> str:
    # e1dot, not edot1: the names of fvsafc.design.interop.output_names.
    return f"e{i + 1}dot" if prefix == "edot" else f"{prefix}{i + 1}"


def output_units(result, unit, n_loops: int) -> list[str]:
    """One unit per loop: ``unit`` for all (or one per loop), else the run's own.

    Parameters
    ----------
    result : SimResult
        The run; its ``units`` (its plant's) apply when ``unit`` is None.
    unit : str, sequence of str or None
        A unit for every loop's output, one per loop, or None.
    n_loops : int
        Loops of the run.

    Returns
    -------
    list of str

    Raises
    ------
    ParameterError
        For a unit that is not a short printable text without markup (the rule of a plant's
        ``units``), or a sequence of another length than ``n_loops``.
    """
    from fvsafc.model.plant import unit_problem

    if unit is None:
        return loop_units(getattr(result, "units", ()), n_loops)
    items = [unit] if isinstance(unit, str) else unit
    try:
        items = list(items)
    except TypeError:
        raise ParameterError(f"unit must be a text or one text per loop ({n_loops}), got "
                             f"{type(unit).__name__} {unit!r}") from None
    if not isinstance(unit, str) and len(items) != n_loops:
        raise ParameterError(f"unit must be a text or one text per loop ({n_loops}), got "
                             f"{len(items)}: {items!r}")
    for u in items:
        problem = unit_problem(u)
        if problem:
            raise ParameterError(f"unit {problem}")
    return loop_units(unit, n_loops)


def signal_table(result, *, unit: str | None = None) -> tuple[dict[str, np.ndarray],
                                                              dict[str, str]]:
    """Every trace of a run as named 1-D columns, with their units.

    Parameters
    ----------
    result : SimResult
        The run (a failed run gives the samples it holds).
    unit : str, optional
        Unit of every output ``q_i``; by default each loop's of the run (its plant's
        ``units``: ``rad`` in both of the paper's examples, ``""`` where none is stated).

    Returns
    -------
    columns : dict of str to ndarray (n,)
        ``time``, the state ``x1, x1dot, ...``, then per trace of the module table and per
        loop ``xd1, xd2, e1, e2, e1dot, ...``, in that order.
    units : dict of str to str
        Column -> unit (``""`` for the weight norms).
    """
    n_loops = result.e.shape[1]
    q = output_units(result, unit, n_loops)
    cols: dict[str, np.ndarray] = {"time": np.asarray(result.t, float)}
    units = {"time": "s"}
    for i in range(n_loops):
        for j, suffix in enumerate(("", "dot")):
            name = f"x{i + 1}{suffix}"
            cols[name] = np.asarray(result.x[:, 2 * i + j], float)
            units[name] = unit_of(q[i], j)
    laws = getattr(result, "laws", ()) or ()
    for prefix, attr, per_s in _LOOP_TRACES:
        trace = np.asarray(getattr(result, attr), float)
        for i in range(n_loops):
            name = _loop_column(prefix, i)
            cols[name] = trace[:, i]
            if per_s == "surface":
                units[name] = unit_of(q[i], surface_per_s(laws[i] if laws else None))
            else:
                units[name] = "" if per_s is None else unit_of(q[i], per_s)
    return cols, units


def controller_gains(controller) -> dict:
    """The numbers that define one loop's controller, JSON-ready.

    Parameters
    ----------
    controller : LoopController
        A loop of the run.

    Returns
    -------
    dict
        ``name``, ``surface``, ``reaching``, ``adaptation``, ``eps_source`` and the parameter
        tuples of surface (2), reaching law and adaptive law (14), plus the controller's
        ``info`` (the flat gains of FVSAFC).
    """
    return json_safe({"name": controller.name, "surface": controller.surface,
                      "surface_params": list(controller.surface_params),
                      "reaching": controller.reaching,
                      "reaching_params": list(controller.reaching_params),
                      "adaptation": controller.adaptation,
                      "adaptation_params": list(controller.adaptation_params),
                      "eps_source": controller.eps_source, "info": dict(controller.info)})


def versions() -> dict[str, str]:
    """Versions of Python and of the packages a run depends on.

    Returns
    -------
    dict of str to str
        ``python`` and each of ``fvsafc, numpy, scipy, sympy, numba, control`` (``"not
        installed"`` if absent), in that order.
    """
    import importlib.metadata as md

    out = {"python": platform.python_version()}
    for name in _VERSIONED:
        try:
            out[name] = md.version(name)
        except md.PackageNotFoundError:
            out[name] = "not installed"
    return out


def run_metadata(result) -> dict:
    """What a saved run records besides its traces.

    Parameters
    ----------
    result : SimResult
        The run.

    Returns
    -------
    dict
        ``plant``, ``controllers``, ``eps_source``, ``gains`` (one
        :func:`controller_gains` per loop, empty if the run did not record them), ``seed``,
        ``weights_seed`` (None: the weights were given), ``dt``, ``substeps``, ``n_samples``,
        ``status``, ``message``, ``versions`` and ``v0`` (the initial weights, nested lists
        (n_loops, 2, N) of exact floats; None if the run did not record them).
    """
    v0 = getattr(result, "weights", None)
    return json_safe({"plant": result.plant, "controllers": list(result.controllers),
                      "eps_source": list(result.eps_source),
                      "gains": list(getattr(result, "gains", ()) or ()),
                      "seed": result.seed,
                      "weights_seed": getattr(result, "weights_seed", None),
                      "dt": result.dt, "substeps": result.substeps,
                      "n_samples": int(np.size(result.t)), "status": result.status,
                      "message": result.message, "versions": versions(),
                      "v0": None if v0 is None else np.asarray(v0, float).tolist()})


def harness_columns(harness: dict, *, unit=None) -> tuple[dict[str, np.ndarray],
                                                          dict[str, str]]:
    """The per-step harness arrays as table columns ``x[j]``, ``x_tau[m]``, ``ref[m]``,
    ``lumped[i]``, ``m`` the index into the step's flat C array.

    Parameters
    ----------
    harness : dict of str to ndarray
        ``x`` (n, n_x), ``x_tau`` (n, n_loops, n_x), ``ref`` (n, n_loops, 3), ``lumped``
        (n, n_loops), as :func:`fvsafc.deploy.closed_loop.harness_inputs` returns them.
    unit : str or sequence of str, optional
        Unit of the outputs ``q_i``: one for all loops or one per loop; none by default.

    Returns
    -------
    columns : dict of str to ndarray (n,)
    units : dict of str to str
    """
    n_loops = np.asarray(harness["lumped"]).shape[-1]
    q = loop_units(unit, n_loops)
    cols, units = {}, {}
    for name in _HARNESS_STEP:
        a = np.asarray(harness[name], float)
        flat = a.reshape(len(a), -1)
        for m in range(flat.shape[1]):
            key = f"{name}[{m}]"
            cols[key] = flat[:, m]
            if name == "lumped":
                units[key] = unit_of(q[m], 2)
            elif name == "ref":
                units[key] = unit_of(q[m // 3], m % 3)
            else:
                j = m % a.shape[-1]     # the state component: loop j // 2, rate if odd
                units[key] = unit_of(q[j // 2], j % 2)
    return cols, units


def to_timeresponse(result, *, unit: str | None = None):
    """The run as a :class:`control.TimeResponseData` in python-control's (n, n_times) layout.

    Parameters
    ----------
    result : SimResult
        The run.
    unit : str, optional
        Unit of the outputs (see :func:`signal_table`); by default the run's own.

    Returns
    -------
    control.TimeResponseData
        ``time`` (n_times,); ``states`` the plant state ``x1, x1dot, ...`` (2 n_loops,
        n_times); ``inputs`` the controls ``u1, ...`` of (15); ``outputs`` the positions
        ``x1, x2, ...`` followed by every other per-loop trace of :func:`signal_table`
        (``xd``, ``e``, ``edot``, ``s``, ``eps``, ``fhat``, ``ghat``, ``vnorm``). Each
        signal is labelled, so ``.to_pandas()`` and ``control.time_response_plot`` name
        them; units and metadata are the attributes ``units`` and ``metadata`` of the
        returned object.
    """
    import control

    cols, units = signal_table(result, unit=unit)
    n_loops = result.e.shape[1]
    state_labels = [f"x{i + 1}{s}" for i in range(n_loops) for s in ("", "dot")]
    input_labels = [f"u{i + 1}" for i in range(n_loops)]
    output_labels = [f"x{i + 1}" for i in range(n_loops)]
    output_labels += [_loop_column(prefix, i) for prefix, _, _ in _LOOP_TRACES
                      if prefix != "u" for i in range(n_loops)]
    stack = lambda labels: np.array([cols[k] for k in labels]).reshape(len(labels), -1)
    title = f"{result.plant} / {', '.join(dict.fromkeys(result.controllers))}"
    resp = control.TimeResponseData(
        cols["time"], stack(output_labels), states=stack(state_labels),
        inputs=stack(input_labels), output_labels=output_labels, state_labels=state_labels,
        input_labels=input_labels, title=title, sysname=result.plant, plot_inputs=True)
    resp.units = units
    resp.metadata = run_metadata(result)
    return resp


def to_pandas(result, *, unit: str | None = None):
    """The run as a :class:`pandas.DataFrame`, one row per control instant.

    Parameters
    ----------
    result : SimResult
        The run.
    unit : str, optional
        Unit of the outputs (see :func:`signal_table`); by default the run's own.

    Returns
    -------
    pandas.DataFrame
        Index ``time`` (s), the other columns of :func:`signal_table`;
        ``df.attrs["units"]`` and ``df.attrs["metadata"]`` (:func:`run_metadata`).

    Raises
    ------
    ParameterError
        If pandas is not installed (``pip install 'fvsafc[pandas]'``).
    """
    pd = _require("pandas", "to_pandas()", "fvsafc[pandas]")
    cols, units = signal_table(result, unit=unit)
    df = pd.DataFrame(cols).set_index("time")
    df.attrs["units"] = units
    df.attrs["metadata"] = run_metadata(result)
    return df


def _require(module: str, what: str, extra: str):
    import importlib

    try:
        return importlib.import_module(module)
    except ImportError:
        package = module.partition(".")[0]
        raise ParameterError(f"{what} needs {package}, which is not installed "
                             f"(pip install {package}, or pip install '{extra}')") from None


def save_result(result, path: str | os.PathLike, *, unit: str | None = None,
                harness: dict | None = None) -> Path:
    """Write every trace of a run with units and metadata, in the format of the suffix.

    Parameters
    ----------
    result : SimResult
        The run.
    path : str or path-like
        Destination ending in one of :data:`SAVE_FORMATS`; written atomically, its folder
        must exist.
    unit : str, optional
        Unit of the outputs (see :func:`signal_table`); by default the run's own.
    harness : dict of str to ndarray, optional
        The C library's arguments per step (:data:`HARNESS`, of
        :func:`fvsafc.deploy.closed_loop.harness_inputs`), written as the module's table says.

    Returns
    -------
    Path
        The destination.

    Raises
    ------
    ParameterError
        For another suffix, or ``.parquet`` without pyarrow.
    """
    path = Path(path)
    suffix = path.suffix.lower()
    if suffix not in SAVE_FORMATS:
        raise ParameterError(f"cannot save a run as {path.name!r}: the suffix must be one of "
                             f"{', '.join(SAVE_FORMATS)}, got {suffix or 'none'!r}")
    cols, units = signal_table(result, unit=unit)
    meta = run_metadata(result)
    meta_json, units_json = json.dumps(meta, sort_keys=True), json.dumps(units)
    arrays = {k: np.asarray(harness[k], float) for k in HARNESS} if harness else {}
    if arrays and suffix in (".csv", ".parquet"):
        loops = output_units(result, unit, result.e.shape[1])
        extra, extra_units = harness_columns(arrays, unit=loops)
        cols, units = {**cols, **extra}, {**units, **extra_units}
        units_json = json.dumps(units)
    if suffix == ".csv":
        def write(fh):
            fh.write(f"# fvsafc: {meta_json}\n# units: {units_json}\n")
            fh.write(",".join(cols) + "\n")
            np.savetxt(fh, np.column_stack(list(cols.values())), delimiter=",", fmt="%.17g")
        return write_atomic(path, write)
    if suffix == ".npz":
        return write_atomic(path, lambda fh: np.savez_compressed(
            fh, metadata=np.array(meta_json), units=np.array(units_json), **cols, **arrays),
            binary=True)
    if suffix == ".mat":
        from scipy.io import savemat

        return write_atomic(path, lambda fh: savemat(
            fh, {**cols, **arrays, "metadata": meta_json, "units": units_json},
            do_compression=True), binary=True)
    pa = _require("pyarrow", "saving a .parquet file", "fvsafc[parquet]")
    pq = _require("pyarrow.parquet", "saving a .parquet file", "fvsafc[parquet]")

    fields = [pa.field(k, pa.float64(), metadata={"unit": units[k]}) for k in cols]
    table = pa.Table.from_arrays([pa.array(v) for v in cols.values()],
                                 schema=pa.schema(fields, metadata={"fvsafc": meta_json}))
    buf = io.BytesIO()
    pq.write_table(table, buf)
    return write_atomic(path, lambda fh: fh.write(buf.getvalue()), binary=True)


def load_saved(path: str | os.PathLike) -> tuple[dict[str, np.ndarray], dict[str, str], dict]:
    """Read back a file of :func:`save_result`.

    Parameters
    ----------
    path : str or path-like
        A ``.csv``, ``.npz``, ``.mat`` or ``.parquet`` file written by :func:`save_result`.

    Returns
    -------
    columns : dict of str to ndarray (n,)
        The traces of :func:`signal_table`, in the saved order, whatever the format; the C
        harness's inputs, when saved, are read by :func:`load_harness`.
    units : dict of str to str
    metadata : dict

    Raises
    ------
    ParameterError
        For another suffix, or a file that is not a run of :func:`save_result`.
    """
    cols, units, meta = _load_saved(path)
    # .csv and .parquet hold the harness as flat columns x_tau[m], ...: not traces.
    harness = tuple(f"{name}[" for name in _HARNESS_STEP)
    keep = [k for k in cols if not k.startswith(harness)]
    return {k: cols[k] for k in keep}, {k: units[k] for k in keep}, meta


def _load_saved(path) -> tuple[dict[str, np.ndarray], dict[str, str], dict]:
    # Every column of a saved file, harness columns included.
    path = Path(path)
    suffix = path.suffix.lower()
    if suffix not in SAVE_FORMATS:
        raise ParameterError(f"cannot read {path.name!r}: the suffix must be one of "
                             f"{', '.join(SAVE_FORMATS)}")
    try:
        return _read_saved(path, suffix)
    except (KeyError, ValueError, IndexError, TypeError) as exc:
        # json's JSONDecodeError is a ValueError; a missing array or field a KeyError.
        raise ParameterError(f"{path.name!r} is not a run saved by fvsafc (save_result, "
                             f"SimResult.save): {type(exc).__name__}: {exc}") from None


def _read_saved(path: Path, suffix: str) -> tuple[dict[str, np.ndarray], dict[str, str], dict]:
    if suffix == ".csv":
        with open(path, encoding="utf-8") as fh:
            head = fh.readline()
            if not head.startswith("# fvsafc: "):
                raise ValueError("no '# fvsafc: ' metadata line")
            meta = json.loads(head.removeprefix("# fvsafc: "))
            units = json.loads(fh.readline().removeprefix("# units: "))
            names = fh.readline().strip().split(",")
            rows = fh.read()
        # A run that failed at its first sample holds the header and no row.
        data = (np.loadtxt(io.StringIO(rows), delimiter=",", ndmin=2) if rows.strip()
                else np.zeros((0, len(names))))
        return {k: data[:, j] for j, k in enumerate(names)}, units, meta
    if suffix == ".npz":
        with np.load(path) as z:
            units = json.loads(str(z["units"]))
            return ({k: z[k] for k in units}, units, json.loads(str(z["metadata"])))
    if suffix == ".mat":
        from scipy.io import loadmat

        m = loadmat(path, squeeze_me=True)
        units = json.loads(str(m["units"]))
        return ({k: np.atleast_1d(m[k]).astype(float) for k in units}, units,
                json.loads(str(m["metadata"])))
    if suffix == ".parquet":
        import pyarrow.parquet as pq

        table = pq.read_table(path)
        units = {f.name: f.metadata[b"unit"].decode() for f in table.schema}
        return ({k: table.column(k).to_numpy() for k in units}, units,
                json.loads(table.schema.metadata[b"fvsafc"]))


def load_harness(path: str | os.PathLike) -> dict[str, np.ndarray]:
    """Read the C harness's arrays back from a file of :func:`save_result` saved with them.

    Parameters
    ----------
    path : str or path-like
        A ``.csv``, ``.npz``, ``.mat`` or ``.parquet`` file.

    Returns
    -------
    dict of str to ndarray
        ``v0`` (n_loops, 2, N), ``x`` (n, n_x), ``x_tau`` (n, n_loops, n_x), ``ref``
        (n, n_loops, 3), ``lumped`` (n, n_loops), float64 and C-contiguous: ``v0`` and row k
        of each, flattened, are the arrays ``fvsafc_init`` and step k's ``fvsafc_step`` take.

    Raises
    ------
    ParameterError
        If the file holds no harness arrays (saved without them).
    """
    path = Path(path)
    suffix = path.suffix.lower()
    missing = ParameterError(f"{path.name!r} holds no C harness inputs (x_tau, ...): save the "
                             f"run with fvsafc simulate --save, or save_result(..., "
                             f"harness=harness_inputs(...))")
    if suffix == ".npz":
        with np.load(path) as z:
            if not set(HARNESS) <= set(z.files):
                raise missing
            out = {k: z[k] for k in HARNESS}
    elif suffix == ".mat":
        from scipy.io import loadmat

        m = loadmat(path)
        if not set(HARNESS) <= set(m):
            raise missing
        out = {k: m[k] for k in HARNESS}
    else:
        cols, _, meta = _load_saved(path)
        if meta.get("v0") is None or "x_tau[0]" not in cols:
            raise missing
        out = {"v0": np.array(meta["v0"], float)}
        for name in _HARNESS_STEP:
            keys = [k for k in cols if k.startswith(f"{name}[")]
            out[name] = np.column_stack([cols[k] for k in keys])
    n = len(out["x"])
    n_loops, n_x = np.shape(out["lumped"])[1], np.shape(out["x"])[1]
    # MATLAB drops trailing singleton axes and a table holds rows: the shapes are restored.
    shapes = {"v0": (n_loops, 2, -1), "x": (n, n_x), "x_tau": (n, n_loops, n_x),
              "ref": (n, n_loops, 3), "lumped": (n, n_loops)}
    return {k: np.ascontiguousarray(np.asarray(out[k], float).reshape(shapes[k]))
            for k in HARNESS}
