"""The C step kernel of a :class:`~lbsc_fmi.symbolic.model.SymbolicModel`: ``kernel.h`` and
``kernel.c`` implementing ``lbsc_fmi/problems/problem_kernel.h``, as the built-in problems'
hand-written kernels do.

The model's expressions (x from y, f, g, J_f, x' measured, each barrier's h, gradient and
Hessian, V and its gradient, the features) are printed by SymPy's C99 printer after common
subexpression elimination, small integer powers written out as products, exp/log/sin/cos
from ``detmath.c`` (the same bits on every CPU). The rows are C that follows
:mod:`lbsc_fmi.control.constraints` operation by operation (the same sums in the same order as
its NumPy reference for states of fewer than 8 components), so the compiled core and the
reference agree to rounding.

The constant vector: ``c_delta``, ``smoothing``, ``margin:<barrier>`` each, then
``alpha1:<barrier>``, ``alpha2:<barrier>`` each, ``rate``, the named parameters, then the
numbers the problem states (``error_map``, ``B``, the disturbances): what a native FMU passes
to ``init``, and where a design value that feeds one of them lands.
"""

from __future__ import annotations

import re
from typing import Any

import numpy as np
import sympy
from sympy.printing.c import C99CodePrinter

from lbsc_fmi.symbolic.model import Derived

__all__ = ["constant_names", "generate_kernel"]


class _Printer(C99CodePrinter):
    """C99 with detmath's deterministic exp, log, sin and cos, and small integer powers as
    products (no libm pow: ``v * v`` is what the NumPy reference computes too)."""

    def _print_Pow(self, expr: Any) -> str:
        base, exponent = expr.args
        if exponent.is_Integer and 2 <= int(exponent) <= 4:
            b = self.parenthesize(base, 100)  # always parenthesized: no precedence surprises
            return "(" + "*".join([f"({b})"] * int(exponent)) + ")"
        if exponent.is_Integer and -4 <= int(exponent) <= -1:
            return f"(1.0/{self._print(sympy.Pow(base, -exponent))})"
        return str(super()._print_Pow(expr))

    def __init__(self) -> None:
        super().__init__(
            {
                "user_functions": {
                    "exp": "lbsc_exp",
                    "log": "lbsc_log",
                    "sin": "lbsc_sin",
                    "cos": "lbsc_cos",
                }
            }
        )


def constant_names(derived: Derived, error_map: np.ndarray) -> list[str]:
    model = derived.model
    names = ["c_delta", "smoothing"]
    names += [f"margin:{b.name}" for b in model.barriers]
    for b in model.barriers:
        names += [f"alpha1:{b.name}", f"alpha2:{b.name}"]
    names.append("rate")
    names += [str(p) for p in derived.p]
    q, n = error_map.shape
    names += [f"error_map[{j}][{i}]" for j in range(q) for i in range(n)]
    names += [f"B[{i}][{j}]" for i in range(n) for j in range(q)]
    D = model.disturbance_basis
    if D is not None:
        r = len(D[0])
        names += [f"D[{i}][{k}]" for i in range(n) for k in range(r)]
        names += [f"w_max[{k}]" for k in range(r)]
    return names


def _c_name(text: str) -> str:
    return re.sub(r"[^A-Za-z0-9_]", "_", text)


def _block(printer: _Printer, outputs: list[tuple[str, Any]], renames: dict[Any, Any]) -> list[str]:
    """``target = expression;`` lines with common subexpressions hoisted (``w<k>``)."""
    exprs = [sympy.sympify(e).xreplace(renames) for _, e in outputs]
    temps, reduced = sympy.cse(exprs, symbols=sympy.numbered_symbols("w"))
    lines = [f"    const double {printer.doprint(s)} = {printer.doprint(e)};" for s, e in temps]
    lines += [
        f"    {target} = {printer.doprint(e)};"
        for (target, _), e in zip(outputs, reduced, strict=True)
    ]
    return lines


def generate_kernel(derived: Derived, name: str, error_map: np.ndarray) -> tuple[str, str]:
    """``(kernel.h, kernel.c)`` of the problem, its ops named ``lbsc_<name>_ops``."""
    model = derived.model
    printer = _Printer()
    n, q, nb, ny = len(derived.x), len(model.channels), len(model.barriers), len(derived.y)
    r = len(model.disturbance_bound) if model.disturbance_bound is not None else 0
    names = constant_names(derived, error_map)
    p_at = 3 + 3 * nb
    renames: dict[Any, Any] = {s: sympy.Symbol(f"y_{i}") for i, s in enumerate(derived.y)}
    renames |= {s: sympy.Symbol(f"x_{i}") for i, s in enumerate(derived.x)}
    renames |= {s: sympy.Symbol(f"p_{i}") for i, s in enumerate(derived.p)}
    renames[model.time] = sympy.Symbol("t")
    inputs = [f"    const double y_{i} = y[{i}];" for i in range(ny)]
    inputs += [f"    const double p_{i} = k->c[{p_at + i}];" for i in range(len(derived.p))]
    unused = [f"    (void)y_{i};" for i in range(ny)] + [
        f"    (void)p_{i};" for i in range(len(derived.p))
    ]
    states = _block(printer, [(f"k->x[{i}]", e) for i, e in enumerate(derived.state_of)], renames)
    state_vars = [f"    const double x_{i} = k->x[{i}];" for i in range(n)] + [
        f"    (void)x_{i};" for i in range(n)
    ]
    outputs: list[tuple[str, Any]] = [(f"k->f[{i}]", e) for i, e in enumerate(derived.f)]
    outputs += [(f"k->g[{i}]", e) for i, e in enumerate(derived.g)]
    outputs += [
        (f"k->J[{i * n + j}]", e)
        for i, row in enumerate(derived.jacobian)
        for j, e in enumerate(row)
    ]
    outputs += [(f"k->xdot[{i}]", e) for i, e in enumerate(derived.derivative)]
    for b in range(nb):
        outputs.append((f"k->h[{b}]", derived.h[b]))
        outputs += [(f"k->gh[{b * n + i}]", e) for i, e in enumerate(derived.grad_h[b])]
        hess = derived.hess_h[b]
        if hess is not None:
            outputs += [
                (f"k->hh[{(b * n + i) * n + j}]", e)
                for i, row in enumerate(hess)
                for j, e in enumerate(row)
            ]
    outputs.append(("k->V", derived.V))
    outputs += [(f"k->gV[{i}]", e) for i, e in enumerate(derived.grad_V)]
    model_lines = _block(printer, outputs, renames)
    feature_lines = _block(
        printer,
        [
            (f"out[{j * 8 + i}]", e)
            for j, exprs in enumerate(derived.features)
            for i, e in enumerate(exprs)
        ],
        renames,
    )
    dims = ", ".join(str(len(f)) for f in derived.features)
    rd2 = ", ".join("1" if h is not None else "0" for h in derived.hess_h)
    guard = f"LBSC_{name.upper()}_KERNEL_H"
    header = f"""/* Generated by lbsc-fmi from a SymbolicModel (lbsc_fmi/symbolic/codegen.py); do not edit. */
#ifndef {guard}
#define {guard}
#include "problem_kernel.h"

typedef struct {{
    double c[{len(names)}];
    double x[{n}], f[{n}], g[{n}], J[{n * n}], xdot[{n}];
    double h[{nb}], gh[{nb * n}], hh[{nb * n * n}];
    double V, gV[{n}];
    int ready;
}} lbsc_{name}_kernel;

extern const lbsc_problem_ops lbsc_{name}_ops;
#endif
"""
    c_names = ", ".join(f'"{s}"' for s in names)
    source = _SOURCE.format(
        name=name,
        N=n,
        Q=q,
        NB=nb,
        NY=ny,
        R=r,
        NC=len(names),
        P_AT=p_at,
        N_P=len(derived.p),
        EMAP_AT=p_at + len(derived.p),
        B_AT=p_at + len(derived.p) + q * n,
        D_AT=p_at + len(derived.p) + 2 * q * n,
        DIMS=dims,
        RD2=rd2,
        NAMES=c_names,
        INPUTS="\n".join(inputs + unused),
        STATES="\n".join(states),
        STATE_VARS="\n".join(state_vars),
        MODEL="\n".join(model_lines),
        FEATURE_STATES="\n".join(state_vars),
        FEATURES="\n".join(feature_lines),
    )
    return header, source


_SOURCE = r"""/* Generated by lbsc-fmi from a SymbolicModel (lbsc_fmi/symbolic/codegen.py); do not edit.
 * The rows follow lbsc_fmi/control/constraints.py operation by operation. */
#if defined(__clang__)
#pragma STDC FP_CONTRACT OFF
#elif defined(__GNUC__)
#pragma GCC optimize("fp-contract=off")
#endif
#include "kernel.h"

#include <math.h>
#include <stdio.h>
#include <string.h>

#include "detmath.h"

#define N {N}
#define Q {Q}
#define NB {NB}
#define NY {NY}
#define R {R}
#define NC {NC}
typedef lbsc_{name}_kernel K;

static const int FEATURE_DIMS[Q] = {{{DIMS}}};
static const int RELATIVE_DEGREE_2[NB] = {{{RD2}}};
static const char *const NAMES[NC] = {{{NAMES}}};

static int init(void *kernel, const double *c, char *err, size_t len) {{
    K *k = kernel;
    for (int i = 0; i < NC; i++) {{
        int positive = i >= 2 + NB && i < {P_AT};  /* alphas and the rate */
        int nonnegative = i < 2 + NB;
        if (!isfinite(c[i]) || (positive && !(c[i] > 0.0)) || (nonnegative && c[i] < 0.0)) {{
            snprintf(err, len, "%s: must be finite%s, got %.17g", NAMES[i],
                     positive ? " and > 0" : nonnegative ? " and >= 0" : "", c[i]);
            return i + 1;
        }}
    }}
    memcpy(k->c, c, sizeof k->c);
    k->ready = 0;
    return 0;
}}

static void at(void *kernel, const double *y) {{
    K *k = kernel;
{INPUTS}
{STATES}
{STATE_VARS}
{MODEL}
    k->ready = 1;
}}

static void features(const K *k, double t, double *out) {{
{FEATURE_STATES}
    (void)t;
    for (int i = 0; i < {N_P}; i++) (void)k->c[{P_AT} + i];
{FEATURES}
}}

static double fgB(const K *k, int i, int j) {{ /* [f | g | B] */
    return j == 0 ? k->f[i] : j == 1 ? k->g[i] : k->c[{B_AT} + i * Q + (j - 2)];
}}

static void learning_data(const void *kernel, double t, double u, double *errors,
                          double *feats) {{
    const K *k = kernel;
    double residual[N];
    for (int i = 0; i < N; i++) residual[i] = k->xdot[i] - k->f[i] - k->g[i] * u;
    for (int j = 0; j < Q; j++) {{
        const double *e = k->c + {EMAP_AT} + j * N;
        double s = e[0] * residual[0];
        for (int i = 1; i < N; i++) s = s + e[i] * residual[i];
        errors[j] = s;
    }}
    features(k, t, feats);
}}

/* ErrorBound.worst */
static double worst(const double *coef, const double *mu, const double *sigma, double c_delta,
                    double sign, double smoothing) {{
    double total = 0.0, spread = 0.0;
    for (int j = 0; j < Q; j++) {{
        double c = coef[j];
        total += c * mu[j];
        double size = fabs(c) >= smoothing ? fabs(c) : c * c / smoothing;
        spread += size * sigma[j];
    }}
    return total + sign * c_delta * spread;
}}

/* terms = vec @ [f | g | B] (vecmat: the products summed over the state in order) */
static void lie(const K *k, const double *vec, double *terms) {{
    for (int j = 0; j < 2 + Q; j++) {{
        double s = vec[0] * fgB(k, 0, j);
        for (int i = 1; i < N; i++) s = s + vec[i] * fgB(k, i, j);
        terms[j] = s;
    }}
}}

/* AffineModel.disturbance_spread: sum_r |coef . D_r| w_max_r */
static double disturbance(const K *k, const double *coef) {{
    if (R == 0) return 0.0;
    double total = 0.0;
    for (int r = 0; r < R; r++) {{
        double s = coef[0] * k->c[{D_AT} + r];
        for (int i = 1; i < N; i++) s = s + coef[i] * k->c[{D_AT} + i * R + r];
        double term = fabs(s) * k->c[{D_AT} + N * R + r];
        total = r ? total + term : term;
    }}
    return total;
}}

static void rows(const void *kernel, const double *mu, const double *sigma, double *A,
                 double *b, double *values) {{
    const K *k = kernel;
    const double c_delta = k->c[0], smoothing = k->c[1];
    double terms[2 + Q], coef[N];
    for (int m = 0; m < NB; m++) {{
        const double value = k->h[m], h = value - k->c[2 + m];
        const double a1 = k->c[2 + NB + 2 * m], a2 = k->c[3 + NB + 2 * m];
        const double *grad = k->gh + m * N;
        double extra;
        if (!RELATIVE_DEGREE_2[m]) {{
            for (int i = 0; i < N; i++) coef[i] = grad[i];
            extra = a1 * h;
        }} else {{ /* grad(L_f h) = J_f^T grad h + Hess h f */
            double lf = grad[0] * k->f[0];
            for (int i = 1; i < N; i++) lf = lf + grad[i] * k->f[i];
            for (int j = 0; j < N; j++) {{
                double s = grad[0] * k->J[j];
                for (int i = 1; i < N; i++) s = s + grad[i] * k->J[i * N + j];
                const double *hess = k->hh + (m * N + j) * N;
                double t = hess[0] * k->f[0];
                for (int l = 1; l < N; l++) t = t + hess[l] * k->f[l];
                coef[j] = s + t;
            }}
            extra = a1 * lf + a2 * (lf + a1 * h);
        }}
        lie(k, coef, terms);
        const double w = worst(terms + 2, mu, sigma, c_delta, -1.0, 0.0) - disturbance(k, coef);
        A[m] = -terms[1];
        b[m] = -(terms[0] + w + extra);
        values[m] = value;
    }}
    lie(k, k->gV, terms);
    double bv = terms[0] + worst(terms + 2, mu, sigma, c_delta, 1.0, smoothing) +
                disturbance(k, k->gV);
    bv += k->c[2 + 3 * NB] * k->V;
    A[NB] = terms[1];
    b[NB] = bv;
    values[NB] = k->V;
}}

static void model_parts(const void *kernel, double *f, double *g, double *B, double *J) {{
    const K *k = kernel;
    for (int i = 0; i < N; i++) {{
        f[i] = k->f[i];
        g[i] = k->g[i];
        for (int j = 0; j < Q; j++) B[i * Q + j] = k->c[{B_AT} + i * Q + j];
    }}
    memcpy(J, k->J, sizeof k->J);
}}

const lbsc_problem_ops lbsc_{name}_ops = {{
    "{name}", sizeof(K), NY, N, Q, NB, FEATURE_DIMS, NC, NAMES,
    init, at, learning_data, rows, model_parts,
}};

#ifdef LBSC_KERNEL_LIBRARY
#if defined(_WIN32)
__declspec(dllexport)
#else
__attribute__((visibility("default")))
#endif
const lbsc_problem_ops *lbsc_problem_ops_of_library(void) {{ return &lbsc_{name}_ops; }}
#endif
"""
