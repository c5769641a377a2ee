"""The fixed C text of the embedded controller: fuzzy basis (5)-(7), estimates, Euler step of (14).

:mod:`fvsafc.codegen.c_export` writes this text into ``fvsafc_controller.c`` before the step
it generates per experiment. These are algorithms, not expressions of the derivation, so there
is nothing to print: each function is the C statement of the numba kernel named in its comment
(:mod:`fvsafc.control.fuzzy_kernels`, :mod:`fvsafc.control.adaptive_law`), the same operations
in the same order, so that double-precision C reproduces the simulator's rounding. The
exception is the two sums (the estimate and the weight norm): the simulator's kernels let the
compiler reassociate them (so they vectorise); here they are summed in rule order, which
differs from the simulator's sum in the last bits only.

``FVSAFC_N_INPUTS`` and ``FVSAFC_N_SETS`` (the shape of every basis), ``FVSAFC_N_RULES``,
``fvsafc_real`` and the ``fvsafc_exp``/``fvsafc_fabs`` macros come from the generated header.
"""

from __future__ import annotations

__all__ = ["RUNTIME_C"]

RUNTIME_C = r"""
/* ------------------------------------------------------------------ fuzzy basis (6) */
/* Scalar log-ratio log(mu_l/mu_m) in factored form (fuzzy_kernels._log_ratio_scalar). */
static fvsafc_real fvsafc_log_ratio(fvsafc_real x, fvsafc_real d_l, fvsafc_real c_l,
                                    fvsafc_real iw_l, fvsafc_real d_m, fvsafc_real cw_m,
                                    fvsafc_real iw_m)
{
    const fvsafc_real a = x * (iw_l - iw_m) - (c_l * iw_l - cw_m);
    if (a == 0) {
        return 0;
    }
    return -a * ((fvsafc_real)0.5 * d_l + (fvsafc_real)0.5 * d_m);
}

/* Equally spaced route, first part (fuzzy_kernels._uniform_prepare): nearest set r, side
   of x, the exponent of the route's one exp in work[j][0], the case -1 - (2 r + up) in
   work[j][1] and q in work[j][2]. */
static void fvsafc_uniform_prepare(fvsafc_real xj, const fvsafc_real *centres, int j,
                                   fvsafc_real kappa, fvsafc_real q,
                                   fvsafc_real work[][FVSAFC_N_SETS])
{
    const int m = FVSAFC_N_SETS;
    const fvsafc_real *c = centres + j * m;
    const fvsafc_real half = (fvsafc_real)0.5 * (c[1] - c[0]);
    int r = 0;
    fvsafc_real diff;
    fvsafc_real delta;
    int up;
    while (r < m - 1 && xj > c[r] + half) {
        r += 1;
    }
    diff = xj - c[r];
    delta = fvsafc_fabs(diff);
    up = diff >= 0;
    if (up ? (r < m - 1) : (r > 0)) {
        work[j][0] = kappa * (delta - half);
    } else {
        work[j][0] = -kappa * (delta + half);
    }
    if (m > 1) {
        work[j][m > 1 ? 1 : 0] = (fvsafc_real)-1.0 - (fvsafc_real)(2 * r + (up ? 1 : 0));
    }
    if (m > 2) {
        work[j][m > 2 ? 2 : 0] = q;
    }
}

/* Equally spaced route, second part (fuzzy_kernels._uniform_finish): the exps, then the
   weights walking outwards from the nearest set, normalised. */
static void fvsafc_uniform_finish(fvsafc_real work[][FVSAFC_N_SETS])
{
    const int n = FVSAFC_N_INPUTS;
    const int m = FVSAFC_N_SETS;
    const int c1 = m > 1 ? 1 : 0;
    const int c2 = m > 2 ? 2 : 0;
    int j;
    if (m < 2) {
        return;
    }
    for (j = 0; j < n; ++j) {
        if (work[j][c1] < 0) {
            work[j][0] = fvsafc_exp(work[j][0]);
        }
    }
    for (j = 0; j < n; ++j) {
        fvsafc_real e;
        fvsafc_real q;
        int rule_case;
        if (!(work[j][c1] < 0)) {
            continue;
        }
        e = work[j][0];
        rule_case = (int)((fvsafc_real)-1.0 - work[j][c1]);
        q = m > 2 ? work[j][c2] : 0;
        if (m == 3) {
            fvsafc_real w0;
            fvsafc_real w1;
            fvsafc_real w2;
            fvsafc_real scale;
            if (rule_case <= 1) {
                w0 = 1;
                w2 = e * e * q;
            } else if (rule_case == 2) {
                w0 = e * e;
                w2 = q;
            } else if (rule_case == 3) {
                w0 = q;
                w2 = e * e;
            } else {
                w0 = e * e * q;
                w2 = 1;
            }
            w1 = e;
            scale = (fvsafc_real)1.0 / (w0 + w1 + w2);
            work[j][0] = w0 * scale;
            work[j][c1] = w1 * scale;
            work[j][c2] = w2 * scale;
            continue;
        }
        {
            const int r = rule_case >> 1;
            const int up = (rule_case & 1) == 1;
            const int n_same = up ? m - 1 - r : r;
            const int side = up ? 1 : -1;
            fvsafc_real g;
            fvsafc_real h;
            fvsafc_real total = 1;
            fvsafc_real scale;
            int pass;
            int l;
            if (n_same > 0) {
                g = e;
                h = q / g;
            } else {
                g = 0;
                h = e;
            }
            work[j][r] = 1;
            for (pass = 0; pass < 2; ++pass) {
                const int step = pass == 0 ? side : -side;
                const int count = pass == 0 ? n_same : m - 1 - n_same;
                fvsafc_real w = 1;
                fvsafc_real f = pass == 0 ? g : h;
                int k;
                l = r;
                for (k = 0; k < count; ++k) {
                    w *= f;
                    f *= q;
                    l += step;
                    work[j][l] = w;
                    total += w;
                }
            }
            scale = (fvsafc_real)1.0 / total;
            for (l = 0; l < m; ++l) {
                work[j][l] *= scale;
            }
        }
    }
}

/* General route (fuzzy_kernels._memberships_general): max-shifted softmax of factored
   log-ratios; iw_tmp holds 1/w between the passes. */
static void fvsafc_memberships_general(fvsafc_real xj, const fvsafc_real *centres,
                                       const fvsafc_real *widths, int j,
                                       fvsafc_real work[][FVSAFC_N_SETS], fvsafc_real *iw_tmp)
{
    const int m = FVSAFC_N_SETS;
    const fvsafc_real *c = centres + j * m;
    const fvsafc_real *w = widths + j * m;
    int best = 0;
    fvsafc_real dm = 0;
    fvsafc_real iwm = 0;
    fvsafc_real cwm = 0;
    fvsafc_real top = 0;
    fvsafc_real total = 0;
    fvsafc_real scale;
    int l;
    for (l = 0; l < m; ++l) {
        const fvsafc_real iw = (fvsafc_real)1.0 / w[l];
        const fvsafc_real d = (xj - c[l]) * iw;
        iw_tmp[l] = iw;
        work[j][l] = d;
        if (l == 0 || fvsafc_log_ratio(xj, d, c[l], iw, dm, cwm, iwm) > 0) {
            best = l;
            dm = d;
            iwm = iw;
            cwm = c[l] * iw;
        }
    }
    for (l = 0; l < m; ++l) {
        fvsafc_real lr = 0;
        if (l != best) {
            lr = fvsafc_log_ratio(xj, work[j][l], c[l], iw_tmp[l], dm, cwm, iwm);
        }
        work[j][l] = lr;
        if (lr > top) {
            top = lr;
        }
    }
    if (top == (fvsafc_real)INFINITY) {
        for (l = 0; l < m; ++l) {
            const fvsafc_real p = work[j][l] == (fvsafc_real)INFINITY ? 1 : 0;
            work[j][l] = p;
            total += p;
        }
    } else {
        for (l = 0; l < m; ++l) {
            const fvsafc_real lr = work[j][l] - top;
            const fvsafc_real p = lr == 0 ? 1 : fvsafc_exp(lr);
            work[j][l] = p;
            total += p;
        }
    }
    scale = (fvsafc_real)1.0 / total;
    for (l = 0; l < m; ++l) {
        work[j][l] *= scale;
    }
}

/* Full-grid product of the rows of work, first input slowest (fuzzy_kernels._grid_product,
   with its written-out route for three sets). */
static void fvsafc_grid_product(fvsafc_real work[][FVSAFC_N_SETS], fvsafc_real *out)
{
    const int n = FVSAFC_N_INPUTS;
    const int m = FVSAFC_N_SETS;
    int size;
    int i;
    int j;
    int l;
    if (m == 3 && n >= 2) {
        fvsafc_real q[9];
        int a;
        int b;
        for (a = 0; a < 3; ++a) {
            for (b = 0; b < 3; ++b) {
                q[3 * a + b] = work[n - 2][a < m ? a : 0] * work[n - 1][b < m ? b : 0];
            }
        }
        out[0] = 1;
        size = 1;
        for (j = 0; j < n - 2; ++j) {
            for (i = size - 1; i >= 0; --i) {
                const fvsafc_real v = out[i];
                for (l = 0; l < m; ++l) {
                    out[m * i + l] = v * work[j][l];
                }
            }
            size *= 3;
        }
        for (i = size - 1; i >= 0; --i) {
            const fvsafc_real v = out[i];
            for (l = 0; l < 9; ++l) {
                out[9 * i + l] = v * q[l];
            }
        }
        return;
    }
    for (l = 0; l < m; ++l) {
        out[l] = work[0][l];
    }
    size = m;
    for (j = 1; j < n; ++j) {
        for (i = size - 1; i >= 0; --i) {
            const fvsafc_real v = out[i];
            for (l = 0; l < m; ++l) {
                out[i * m + l] = v * work[j][l];
            }
        }
        size *= m;
    }
}

/* phi(z) of (6) into out (fuzzy_kernels.basis_into_layout): layout row j is (kappa, q) of
   an equally spaced input, (0, 0) for the general route. */
static void fvsafc_basis(const fvsafc_real *z, const fvsafc_real *centres,
                         const fvsafc_real *widths, const fvsafc_real *layout, fvsafc_real *out)
{
    fvsafc_real work[FVSAFC_N_INPUTS][FVSAFC_N_SETS];
    int j;
    for (j = 0; j < FVSAFC_N_INPUTS; ++j) {
        const fvsafc_real kappa = layout[2 * j];
        if (kappa > 0 && FVSAFC_N_SETS > 1) {
            fvsafc_uniform_prepare(z[j], centres, j, kappa, layout[2 * j + 1], work);
        } else {
            /* out is free until the product below; it lends m slots for 1/w. */
            fvsafc_memberships_general(z[j], centres, widths, j, work, out);
        }
    }
    fvsafc_uniform_finish(work);
    fvsafc_grid_product(work, out);
}

/* ------------------------------------------------------------- estimates and (14) */
/* v^T phi of (5)/(7) (adaptive_law.estimate), summed in rule order. */
static fvsafc_real fvsafc_estimate(const fvsafc_real *v, const fvsafc_real *phi)
{
    fvsafc_real acc = 0;
    int r;
    for (r = 0; r < FVSAFC_N_RULES; ++r) {
        acc += v[r] * phi[r];
    }
    return acc;
}

/* v <- v + step phi, one explicit-Euler step (adaptive_law.update_weights); returns the new
   ||v||^2. */
static fvsafc_real fvsafc_update_weights(fvsafc_real *v, const fvsafc_real *phi,
                                         fvsafc_real step)
{
    fvsafc_real acc = 0;
    int r;
    for (r = 0; r < FVSAFC_N_RULES; ++r) {
        const fvsafc_real w = v[r] + step * phi[r];
        v[r] = w;
        acc += w * w;
    }
    return acc;
}
"""
