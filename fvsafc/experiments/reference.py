"""The reference of the experiment-file format: every table and key, its type, range, default.

:data:`KEY_DOCS` documents each key that :mod:`fvsafc.experiments.schema` accepts
(:data:`~fvsafc.experiments.schema.KEYS`); :func:`render_reference` prints them as the
Markdown reference ``docs/experiment-files.md``, with the controller gains read from
:data:`fvsafc.control.registry.CONTROLLERS` and two worked examples of user plants read from
``analysis/plants``. The tests check both directions, so the page cannot drift from the
schema: every accepted key is documented and every documented key is accepted; every
documented default is the value the loader fills in; every documented lower bound is refused
just below it, naming the key. Regenerate the page with
``python -m fvsafc.experiments.reference docs/experiment-files.md``.
"""

from __future__ import annotations

import sys
from dataclasses import dataclass
from pathlib import Path

from fvsafc.control.registry import CONTROLLERS
from fvsafc.derive.symbolic import REACHING_LAWS, SURFACES
from fvsafc.experiments.expressions import FUNCTIONS
from fvsafc.experiments.schema import OBJECTIVES, PLANT_OPTIONS, SIMULATION_DEFAULTS

__all__ = ["KeyDoc", "KEY_DOCS", "render_reference", "WORKED_EXAMPLES", "Said", "REQUIRED",
           "NO_DEFAULT"]


@dataclass(frozen=True)
class KeyDoc:
    """One key of an experiment file.

    Attributes
    ----------
    table : str
        The table (``plant``, ``controller.loop``...).
    key : str
        The key.
    type : str
        ``string``, ``number``, ``integer``, ``array of strings``, ``table``...
    range : str
        The admissible values, as the loader checks them.
    default : object
        The value filled in when the key is absent; :data:`REQUIRED` when it must be given
        (for a user plant), :data:`NO_DEFAULT` when absent means "not used".
    description : str
        What it means, with the paper's equation where there is one.
    low : float or None
        A numeric lower bound the loader enforces (checked by the tests).
    strict : bool
        ``low`` excluded (``> low``) or included (``>= low``).
    """

    table: str
    key: str
    type: str
    range: str
    default: object
    description: str
    low: float | None = None
    strict: bool = False


class Said(str):
    """A default described in words (another key's value, the file's stem), not a literal."""


#: Default of a key that must be given.
REQUIRED = Said("required")
#: Default of a key whose absence means "not used".
NO_DEFAULT = Said("-")

_S = SIMULATION_DEFAULTS

#: Every key of every table, in the order of the page.
KEY_DOCS: tuple[KeyDoc, ...] = (
    KeyDoc("experiment", "name", "string", "any", Said("the file's stem"),
           "Name of the experiment (stores, reports, figures)."),
    KeyDoc("experiment", "description", "string", "any", "", "One line for reports."),
    KeyDoc("plant", "example", "string", "example1, example2", NO_DEFAULT,
           "Start from a built-in example (39)-(42) or (43)-(45); f, g, tau, d, x0 given "
           "here override its own."),
    KeyDoc("plant", "variant", "string", "nominal, varying, step (example1 only)", "nominal",
           "Scenario of Example 1 (Figs. 2-4)."),
    *(KeyDoc("plant", opt, "number", ">= 0 (example2 only)", 1.0,
             "Spring constant k of Example 2 in N/m (the paper gives none).", low=0.0)
      for opt in PLANT_OPTIONS),
    KeyDoc("plant", "loops", "integer", ">= 1", REQUIRED,
           "Number of second-order loops q_i'' = f_i + g_i + d_i + u_i of (1).", low=1),
    KeyDoc("plant", "f", "array of strings", "one expression per loop", REQUIRED,
           "f_i(x, t) of (1): may use the state x1, x1dot, x2, x2dot, ..., t and the "
           "parameters."),
    KeyDoc("plant", "g", "array of strings", "one expression per loop", REQUIRED,
           "g_i(x(t - tau_i(t)), t) of (1): the delayed state x1_tau, x1dot_tau, ..., t and "
           "the parameters."),
    KeyDoc("plant", "tau", "array of strings", "one expression of t per loop, >= 0, "
           "d tau/dt < 1", REQUIRED,
           "Delay tau_i(t) in s; \"0\" (or g = 0) gives a delay-free loop."),
    KeyDoc("plant", "d", "array of strings", "one expression of t per loop", "0",
           "Disturbance d_i(t) of (1)."),
    KeyDoc("plant", "x0", "array of numbers", "2 x loops finite numbers", REQUIRED,
           "Initial state (x1, x1dot, x2, x2dot, ...); also the history for t <= 0."),
    KeyDoc("plant", "parameters", "table", "name = number", {},
           "Named constants. Those in f or g are runtime coefficients (sweeps never "
           "recompile); the others are substituted into tau, d and the reference. A name "
           "no expression uses is refused (a misspelt name)."),
    KeyDoc("plant", "variation", "table", "see plant.variation", NO_DEFAULT,
           "Time-varying coefficients (Fig. 3): each coefficient times 1 + a r(t)."),
    KeyDoc("plant", "noise", "table", "see plant.noise", NO_DEFAULT,
           "Uniform disturbance noise added to d (Example 2)."),
    KeyDoc("plant", "units", "string or array of strings",
           "one text for every loop, or one per loop; 1 to 16 printable characters, none of "
           "$ | \\ ` < > { } [ ]",
           Said("none (rad for the examples)"),
           "Unit of each output q_i (\"m\", \"rad\"), for figures, tables and saved traces: "
           "q_i' is in unit/s, u_i in unit/s^2. Not given: nothing is labelled with a unit. "
           "A label only: not part of a store's fingerprint."),
    KeyDoc("plant.variation", "amplitude", "number", "[0, 1)", 0.5,
           "Relative amplitude a of the variation.", low=0.0),
    KeyDoc("plant.variation", "cutoff_hz", "number", "> 0, below the Nyquist rate 0.5/dt", 1.0,
           "Cut-off frequency of the filtered noise r(t), Hz.", low=0.0, strict=True),
    KeyDoc("plant.variation", "order", "integer", "[1, 64]", 2,
           "Order of its filter (one that double precision cannot design, or whose output "
           "underflows over the run, is refused).", low=1),
    KeyDoc("plant.noise", "low", "number", "any", 0.0, "Lower end of the uniform noise."),
    KeyDoc("plant.noise", "high", "number", "any", 0.5, "Upper end of the uniform noise."),
    KeyDoc("plant.noise", "start", "number", "any", 3.0, "Time (s) the noise starts."),
    KeyDoc("controller", "kind", "string", ", ".join(CONTROLLERS), "fvsafc",
           "Controller of fvsafc.control.registry (gains below). A study (compare, verify, "
           "report) needs one of the fvsafc family: its gains are FVSAFC's."),
    KeyDoc("controller", "eps_source", "string", "oracle, measured", "oracle",
           "Source of the approximation error eps (9) in the adaptive law (14)."),
    KeyDoc("controller", "filter_time", "number", "> 0; > dt/2 with eps_source = measured", 0.01,
           "Time constant (s) of the dirty derivative of eps_source = measured (forward Euler "
           "at the control period: unstable at dt/2 or less).",
           low=0.0, strict=True),
    KeyDoc("controller", "centres", "array of numbers", "at least one, distinct", [-1.0, 0.0, 1.0],
           "Centres of the Gaussian sets of the fuzzy basis (5)-(7), the same on every "
           "state (an example's own by default)."),
    KeyDoc("controller", "width", "number", "> 0", 1.0, "Width of every Gaussian set.",
           low=0.0, strict=True),
    KeyDoc("controller", "basis", "string or array of arrays of integers",
           "full, loop, or one array of state indices per loop (0-based into x1, x1dot, x2, "
           "..., in range, no repeats, equal lengths)", "full",
           "States each loop's estimators (7) read, f_hat the current, g_hat the delayed "
           "ones: full = every state, m^(2n) rules per estimator (the paper's; 3 sets on 4 "
           "loops: 6,561); loop = the loop's own x_i, x_i' (m^2 rules: 9). Over 2,000 rules "
           "loading the file warns."),
    KeyDoc("controller", "reference", "array of strings", "one smooth expression of t per "
           "loop", REQUIRED, "Desired trajectory xd_i(t); (15) uses xd' and xd''."),
    KeyDoc("controller", "surface", "string", ", ".join(SURFACES), "fast_terminal",
           "Kind sliding only: the sliding surface, derived by the symbolic core ((2) is "
           "fast_terminal; terminal is the classic one, singular at e = 0)."),
    KeyDoc("controller", "reaching", "string", ", ".join(REACHING_LAWS), "two_power",
           "Kind sliding only: the reaching law R(s) of s' = -N R(s) (two_power is (15); "
           "sign chatters)."),
    KeyDoc("controller", "loop", "array of tables", "one [[controller.loop]] per loop",
           NO_DEFAULT, "Per-loop gains, overriding the gains given in [controller] itself "
           "(which apply to every loop)."),
    KeyDoc("simulation", "t_final", "number", "> 0, a whole number of dt", _S["t_final"],
           "Horizon (s).", low=0.0, strict=True),
    KeyDoc("simulation", "dt", "number", "> 0", _S["dt"], "Control period (s): the control "
           "is held between samples.", low=0.0, strict=True),
    KeyDoc("simulation", "substeps", "integer", ">= 1", _S["substeps"],
           "RK4 steps per control period.", low=1),
    KeyDoc("simulation", "band", "number or array of numbers", "> 0; one for every loop, or "
           "one per loop", _S["band"], "Band of the settle and entry times (Table 1: 5e-3), "
           "in each loop's unit: `[0.005, 0.01]` for a cart in m and an arm in rad.", low=0.0,
           strict=True),
    KeyDoc("simulation", "seed", "integer", "[0, 2^63)", _S["seed"],
           "Scenario seed (coefficient variation, disturbance noise).", low=0),
    KeyDoc("simulation", "weights_seed", "integer", "[0, 2^63)", Said("simulation.seed"),
           "Seed of the U[0, 1] initial fuzzy weights.", low=0),
    KeyDoc("simulation", "divergence_bound", "number", "> 0", _S["divergence_bound"],
           "A state beyond it stops the run as diverged (naming time, loop and state; for a "
           "state that is not finite, the loop's f or g that produced it and the stage time).",
           low=0.0, strict=True),
    KeyDoc("sweep", "seeds", "integer or table", ">= 1, or {start, count}",
           Said("simulation.weights_seed"),
           "Case seeds: a count (0..N-1) or [sweep.seeds] start, count."),
    KeyDoc("sweep", "batch_size", "integer", ">= 1", 500, "Cases per compiled batch.", low=1),
    KeyDoc("sweep", "reaching", "boolean", "true, false", False,
           "Store the reaching columns of every case (entry into the self-consistent layer in "
           "N-time against the corrected Lemma 1 time, the checks (33)-(37) after it): one "
           "traced run more per case (about 40 ms on Example 1 over 10 s, docs/sweeps.md); "
           "summarised by fvsafc sweep --summary."),
    KeyDoc("sweep", "grid", "table", "\"path\" = [values]", {},
           "Cartesian product of the listed values (paths below)."),
    KeyDoc("sweep", "random", "table", "\"path\" = {uniform = [lo, hi]} | {normal = [mean, "
           "sd]} | {spread = r}", {}, "Random draws per case (independent of the weights); a "
           "spread draws uniformly within r of the nominal value, which for controller.GAIN "
           "every loop must share."),
    KeyDoc("sweep.seeds", "start", "integer", "[0, 2^63)", 0, "First case seed.", low=0),
    KeyDoc("sweep.seeds", "count", "integer", ">= 1", REQUIRED, "Number of case seeds.", low=1),
    KeyDoc("falsify", "objective", "string", ", ".join(OBJECTIVES), "reaching_ratio",
           "What the search maximises (fvsafc falsify)."),
    KeyDoc("falsify", "maxiter", "integer", ">= 1", 20, "Generations of the search.", low=1),
    KeyDoc("falsify", "popsize", "integer", ">= 1", 8, "Population per dimension.", low=1),
    KeyDoc("falsify", "seed", "integer", "[0, 2^32)", 0, "Seed of the optimiser.", low=0),
    KeyDoc("falsify", "t_final", "number", "> 0", Said("simulation.t_final"),
           "Horizon of each evaluation (s).", low=0.0, strict=True),
    KeyDoc("falsify", "out", "string", "a path", Said("FILE_worst.toml beside FILE"),
           "Where the worst case is saved as a runnable experiment file."),
    KeyDoc("falsify", "bounds", "table", "\"path\" = [lo, hi], lo < hi, hi - lo finite", REQUIRED,
           "The search box (paths below)."),
    KeyDoc("tuning", "weights", "array of numbers", "one per loop, in [1e-100, 1e100]",
           Said("1 per loop with one unit; 1/RMS_i of FVSAFC's budget run otherwise"),
           "Weights w_i (in 1/unit of loop i) of the objective J = sum_i w_i RMS_i (38) that "
           "tunes the baselines and ranks the controllers (compare, report; docs/tuning.md). "
           "Loops in different units are never summed raw. Changes no run: not part of a "
           "store's fingerprint."),
)

#: User plants shown in full on the page (files of ``analysis/plants``).
WORKED_EXAMPLES = (("One loop with a time-varying delay", "analysis/plants/pendulum.toml"),
                   ("A delay-free plant", "analysis/plants/delay_free.toml"))


def _default(d: KeyDoc) -> str:
    from fvsafc.experiments.toml_writer import dumps_toml

    if isinstance(d.default, Said):
        return str(d.default)
    if isinstance(d.default, dict):
        return "`{}`" if not d.default else f"`{d.default}`"
    # The default as it would be written in the file.
    return "`" + dumps_toml({"x": d.default}).split(" = ", 1)[1].strip() + "`"


def _gain_rows() -> list[str]:
    rows = ["| kind | gains (per loop) | required | whole numbers | > 0 |",
            "| --- | --- | --- | --- | --- |"]
    for name, spec in CONTROLLERS.items():
        g = spec.gains
        required = ", ".join(g.required) or "-"
        if g.partial:
            required = "those of its surface and reaching law, and lambda1, lambda2 (below)"
        rows.append(f"| `{name}` | {', '.join(g.names)} | {required} | "
                    f"{', '.join(sorted(g.integer)) or '-'} | "
                    f"{', '.join(sorted(g.positive)) or '-'} |")
    rows += ["", "The gains of each surface and reaching law of kind `sliding` (its "
             "`validate` output says whether the derived law is singular, continuous, and "
             "whether Lemma 1 applies):", "", "| surface or reaching law | gains |",
             "| --- | --- |"]
    rows += [f"| surface `{k}` | {', '.join(p.name for p in ps)} |"
             for k, (_, ps) in SURFACES.items()]
    rows += [f"| reaching `{k}` | {', '.join(p.name for p in ps)} |"
             for k, (_, ps) in REACHING_LAWS.items()]
    rows += ["", "Beyond > 0, the laws' own admissible sets apply to every kind that uses them, "
             "checked when the file is read (`fvsafc.control.params`, `check_admissible`): "
             "surface (2) 1 < mu2 < 2 and mu1 > mu2; reaching law (15) 1 < omega1 < 3 and "
             "0 < omega2 < 1; adaptive law (14) alpha1 < alpha2, both odd; the terminal "
             "surface 0 < gamma < 1."]
    return rows


def render_reference(root: str | Path = ".") -> str:
    """The Markdown page ``docs/experiment-files.md``.

    Parameters
    ----------
    root : path-like
        The project folder (for the worked examples of ``analysis/plants``).

    Returns
    -------
    str
        The whole page.
    """
    lines = ["# Experiment files", "",
             "<!-- Generated by `python -m fvsafc.experiments.reference docs/experiment-files.md`"
             " from the schema; do not edit by hand. -->", "",
             "An experiment file is TOML. It names a plant of class (1), a controller, a run "
             "and optionally a sweep and a falsification search. Every command that studies a "
             "plant takes one: `fvsafc validate FILE` checks it and prints what it would run; "
             "`fvsafc simulate`, `compare`, `bound`, `verify`, `report`, `sweep` and "
             "`falsify` run it. `fvsafc show example1` prints a built-in example as a complete "
             "file, a template to copy.", "",
             "Every key is checked: unknown keys, wrong types, out-of-range values and "
             "unparsable expressions are refused with the file, the key and the reason. "
             "Expressions use `+ - * / ^ **`, decimal numbers, the names below, the constant "
             "`pi` and the functions " + ", ".join(f"`{f}`" for f in FUNCTIONS)
             + " (parsed by a whitelist grammar, never `eval`).", "",
             "What a run would refuse is refused when the file is read, naming the key: a "
             "delay negative, growing as fast as time or shorter than the integration step "
             "anywhere on the run's own time grid, a disturbance or a reference that is not "
             "finite there or has a pole between two of its instants (tan(t) at pi/2), f or g "
             "with such a pole in a part of time alone (`-x1 + tan(t)`), a "
             "measured-eps filter time of dt/2 or less, f or g not finite (or "
             "complex) at the initial state (the file's, and that of a sweep's first case, "
             "the run `fvsafc simulate` makes), a parameter "
             "no expression uses, a run or a sweep batch over its memory or time ceiling, and a "
             "sweep that could never finish.", ""]
    tables = list(dict.fromkeys(d.table for d in KEY_DOCS))
    for table in tables:
        head = f"[[{table}]]" if table == "controller.loop" else f"[{table}]"
        lines += [f"## `{head}`", "", "| key | type | range | default | meaning |",
                  "| --- | --- | --- | --- | --- |"]
        for d in (d for d in KEY_DOCS if d.table == table):
            lines.append(f"| `{d.key}` | {d.type} | {d.range} | {_default(d)} | "
                         f"{d.description} |")
        if table == "controller":
            lines += ["", "Gains given in `[controller]` apply to every loop; "
                      "`[[controller.loop]]` tables (one per loop) override them. The gains of "
                      "each kind (the fvsafc family's default to the paper's on a built-in "
                      "example; on a user plant only alpha1 = 3 and alpha2 = 5 of (14) have "
                      "defaults):", "", *_gain_rows()]
        lines.append("")
    lines += ["## Paths of `[sweep.grid]`, `[sweep.random]` and `[falsify.bounds]`", "",
              "- `plant.NAME`: a parameter (an example's coefficients a1, ... included);",
              "- `plant.x1`, `plant.x1dot`, ...: one component of the initial state; "
              "`plant.x0` all of them (random draws only);",
              "- `controller.GAIN`: a gain of every loop; `controller.loop2.GAIN` of loop 2 "
              "only;", "- `simulation.seed`: the scenario seed.", "",
              "The scenario seed and the integer gains (alpha1, alpha2) take whole values: "
              "`[sweep.grid]` only (neither drawn nor searched).", "",
              "## Worked examples", ""]
    for title, rel in WORKED_EXAMPLES:
        text = (Path(root) / rel).read_text()
        lines += [f"### {title} (`{rel}`)", "", "```toml", text.rstrip("\n"), "```", "",
                  f"    fvsafc validate {rel}", f"    fvsafc report {rel} --quick --out "
                  f"reports/{Path(rel).stem}", ""]
    return "\n".join(lines).rstrip("\n") + "\n"


if __name__ == "__main__":
    from fvsafc.common.files import write_text_atomic

    page = render_reference()
    if len(sys.argv) > 1:
        write_text_atomic(Path(sys.argv[1]), page)
    else:
        sys.stdout.write(page)
