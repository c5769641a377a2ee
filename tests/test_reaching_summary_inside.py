"""The printed reaching summary of a sweep whose cases all start inside their layer says so,
instead of "no entry" beside "0 never in the layer"."""

from __future__ import annotations

from fvsafc.experiments.sweep_reaching import QUANTILES, format_reaching_summary


def _share(k, n):
    return {"count": k, "of": n, "share": k / n if n else None}


def _rs(reached: int, ratios: int, never: int = 0):
    dist = ({"n": ratios, **{name: 0.99 for name, _ in QUANTILES}} if ratios else None)
    shares = {k: _share(0, reached) for k in ("theta_ratio_above_1", "theta_ratio_low_above_1",
                                               "layer_invariance_violated",
                                               "error_bounds_violated")}
    return {"quantiles": [name for name, _ in QUANTILES],
            "per_loop": [{"loop": 1, "cases": reached + never, "reached": reached,
                          "never_reached": never, "distributions": {"theta_ratio": dist},
                          "shares": shares}]}


def test_cases_inside_their_layer_at_the_start_are_named():
    line = format_reaching_summary(_rs(reached=8, ratios=0))[0]
    assert "theta(t_r)/T: none (8 of 8 entering with |s(0)| in the layer: no ratio)" in line
    assert "no entry" not in line
    some = format_reaching_summary(_rs(reached=8, ratios=5))[0]
    assert "(3 of 8 entering with |s(0)| in the layer: no ratio)" in some
    assert "theta(t_r)/T min 0.99 p5 0.99 p50 0.99 p95 0.99 max 0.99 (3 of 8" in some
    none = format_reaching_summary(_rs(reached=0, ratios=0, never=4))[0]
    assert "theta(t_r)/T: none (no entry)" in none and "4 never in the layer" in none
