/* _cscalar: the scalar (m = 1) lexicographic priority QP in C, the compiled core's per-step QP.
 *
 * A faithful port of PriorityQP._solve_scalar with scalar_exact=True (lbsc_fmi/control/qp:
 * solver.py, scalar.py ScalarClosedForm, levels.py level_structure, problem.py _log_curvature,
 * outcome.py Outcomes.finish_scalar): the same operations in the same order on doubles, so u
 * and the slacks are those of the reference to the bit (given IEEE doubles without FMA
 * contraction, which the pragma below asks for; Python's min/max/sort tie rules kept).
 *
 * ScalarQP(**data) holds a ScaledQP's scalars and per-group weights, log(2 K) and priorities;
 * ScalarQP.solve(al, bl, counts, u_ref) takes the rows flat (al: slopes in u, bl: constants,
 * counts: rows per group) and the call's reference input u_ref (optional, 0), whose linear
 * term q0 = D0 (h (mid0 - u_ref)) and a_fast0 = q0 / h_hi it derives as config.py's
 * ScaledQP.linear0 does, and returns (u, slacks, objective, n_levels, fast_path, traded) for
 * status "optimal" with n_solves 0, or None ("not handled") where the reference leaves the
 * closed form: non-finite data (outcomes.invalid), sums that overflow (quadprog stages), a
 * group of more than MAX_ROWS rows, a traded group past bit 63 of the mask, or a level
 * structure without the input cost (never happens). The Python wrapper (compiled.py) then runs
 * the reference path for that call. Bad counts, rows or u_ref raise the error type given at
 * construction (ConfigError), naming the argument.
 */
#if defined(__clang__)
#pragma STDC FP_CONTRACT OFF
#elif defined(__GNUC__)
#pragma GCC optimize("fp-contract=off")
#endif
#define PY_SSIZE_T_CLEAN
#include <Python.h>
#include <math.h>

#include "detmath.h"
#include <stdlib.h>

#define FLAT 1e-300                /* problem._FLAT */
#define EPS_ 2.220446049250313e-16 /* problem._EPS = 2**-52 */
#define MAX_ROWS 2048              /* per group: beyond, the reference takes the call */

typedef struct { /* one group of a weighted level: gam_j = K_j / K_max and its rows in v */
    double gam;
    const double *x, *y;
    Py_ssize_t k;
} Part;

typedef struct {
    PyObject_HEAD
    Py_ssize_t ng;
    double *weights, *log_2k;
    long *prio; /* NULL: levels from the weights */
    double D0, mid0, lo0, hi0, h_scalar, fast_threshold, log_h_hi, log_h_lo, rel_accuracy;
    double h_hi, vh0;
    int has_mid;
    PyObject *err;
    /* fixed-size scratch (ng + 2): row offsets, levels, log-curvatures, weighted parts */
    Py_ssize_t *starts;
    int *lev_idx, *lev_start, *cost_j;
    double *ghi, *glo, *chi, *clo, *suffix;
    Part *parts;
    double *buf; /* per call scratch, grown as needed */
    size_t cap;
} ScalarQP;

/* Python's min / max of a list: the first, unless a later one is strictly beyond. */
#define SPAN_ADD(v, n, lo, hi)                  \
    do {                                        \
        if ((n) == 0 || (v) < (lo)) (lo) = (v); \
        if ((n) == 0 || (v) > (hi)) (hi) = (v); \
        (n)++;                                  \
    } while (0)

/* ------------------------------------------------------------------ scalar.py */

/* _add_kinks: append the rows' roots and pairwise crossings inside (lo, hi). */
static size_t add_kinks(double *out, size_t n, const double *x, const double *y, Py_ssize_t k,
                        double lo, double hi)
{
    for (Py_ssize_t i = 0; i < k; i++) {
        double x1 = x[i], y1 = y[i], r;
        if (x1 != 0.0) {
            r = -y1 / x1;
            if (lo < r && r < hi) out[n++] = r;
        }
        for (Py_ssize_t j = i + 1; j < k; j++)
            if (x1 != x[j]) {
                r = (y[j] - y1) / (x1 - x[j]);
                if (lo < r && r < hi) out[n++] = r;
            }
    }
    return n;
}

/* _slacks at one point: max(0, max_i (x_i v + y_i)). */
static double slack_at(const double *x, const double *y, Py_ssize_t k, double v)
{
    double t = 0.0;
    for (Py_ssize_t i = 0; i < k; i++) {
        double s = x[i] * v + y[i];
        if (s > t) t = s;
    }
    return t;
}

/* _row_scale: max_i |x_i v| + |y_i|. */
static double row_scale(const double *x, const double *y, Py_ssize_t k, double v)
{
    double m = 0.0;
    for (Py_ssize_t i = 0; i < k; i++) {
        double s = fabs(x[i] * v) + fabs(y[i]);
        if (s > m) m = s;
    }
    return m;
}

/* _min_slack_interval on [*lo, *hi], with scratch cands / vals of the candidates' bound. */
static void min_slack_interval(const double *x, const double *y, Py_ssize_t k, double *lo,
                               double *hi, double *cands, double *vals)
{
    double L = *lo, U = *hi;
    cands[0] = L, cands[1] = U;
    vals[0] = slack_at(x, y, k, L), vals[1] = slack_at(x, y, k, U);
    if (vals[0] == 0.0 && vals[1] == 0.0) return;
    size_t n = add_kinks(cands, 2, x, y, k, L, U), imin = 0, m = 0;
    for (size_t i = 2; i < n; i++) vals[i] = slack_at(x, y, k, cands[i]);
    for (size_t i = 1; i < n; i++)
        if (vals[i] < vals[imin]) imin = i;
    double cut = vals[imin] + EPS_ * row_scale(x, y, k, cands[imin]);
    for (size_t i = 0; i < n; i++)
        if (vals[i] <= cut) SPAN_ADD(cands[i], m, L, U);
    *lo = L, *hi = U;
}

/* F / K_max at v (scalar._level_values): the input cost part h/2 (v - v_ref)^2, then the
 * groups' in order. */
static double F_at(const Part *pp, int np, double h, double v_ref, double v)
{
    double e = v - v_ref, f = 0.5 * h * e * e;
    for (int p = 0; p < np; p++) {
        double t = slack_at(pp[p].x, pp[p].y, pp[p].k, v);
        if (t > 0.0) f += pp[p].gam * t * t;
    }
    return f;
}

/* ScalarClosedForm._weighted_level on [*lo, *hi] (q0: the input cost's linear term); scratch
 * of 4 candidate bounds P. */
static void weighted_level(const ScalarQP *s, const int *level, int len, double *lo, double *hi,
                           const double *xv, const double *cv, double q0, double *scratch,
                           size_t P)
{
    Part *pp = s->parts;
    int np = 0, with_input = 0;
    double kmax = 0.0;
    for (int i = 0; i < len; i++) {
        int g = level[i];
        if (g < 0) {
            with_input = 1;
            continue;
        }
        if (np == 0 || s->weights[g] > kmax) kmax = s->weights[g];
        pp[np].x = xv + s->starts[g], pp[np].y = cv + s->starts[g];
        pp[np++].k = s->starts[g + 1] - s->starts[g];
    }
    for (int i = 0, p = 0; i < len; i++)
        if (level[i] >= 0) pp[p++].gam = s->weights[level[i]] / kmax;
    double h = with_input ? s->vh0 / kmax : 0.0, q = with_input ? q0 / kmax : 0.0;
    double v_ref = with_input ? -q0 / s->vh0 : 0.0;
    double L = *lo, U = *hi, best_f, best_v;
    double *bps = scratch, *vals = scratch + P, *verts = scratch + 2 * P, *vvals = scratch + 3 * P;
    size_t n = 2, nb = 1, nv = 0, ib = 0;
    bps[0] = L, bps[1] = U;
    for (int p = 0; p < np; p++) n = add_kinks(bps, n, pp[p].x, pp[p].y, pp[p].k, L, U);
    for (size_t i = 1; i < n; i++) { /* sorted(set(pts)): stable sort, first of equal runs */
        double t = bps[i];
        size_t j = i;
        for (; j > 0 && bps[j - 1] > t; j--) bps[j] = bps[j - 1];
        bps[j] = t;
    }
    for (size_t i = 1; i < n; i++)
        if (bps[i] != bps[nb - 1]) bps[nb++] = bps[i];
    for (size_t i = 0; i < nb; i++) vals[i] = F_at(pp, np, h, v_ref, bps[i]);
    for (size_t i = 1; i < nb; i++)
        if (vals[i] < vals[ib]) ib = i;
    best_f = vals[ib], best_v = bps[ib];
    for (size_t i = 0; i + 1 < nb; i++) { /* every piece's vertex, from the rows at its middle */
        double p0 = bps[i], p1 = bps[i + 1], mid = 0.5 * (p0 + p1), A = h, B = q;
        for (int p = 0; p < np; p++) {
            double x = pp[p].x[0], y = pp[p].y[0];
            for (Py_ssize_t r = 0; r < pp[p].k; r++)
                if (pp[p].x[r] * mid + pp[p].y[r] > x * mid + y) x = pp[p].x[r], y = pp[p].y[r];
            if (x * mid + y > 0.0) {
                A += 2.0 * pp[p].gam * x * x;
                B += 2.0 * pp[p].gam * x * y;
            }
        }
        if (A > 0.0) {
            double w = -B / A;
            if (p0 > w) w = p0; /* max(w, p0) */
            if (p1 < w) w = p1; /* min(w, p1) */
            verts[nv++] = w;
        }
    }
    for (size_t i = 0; i < nv; i++) {
        double f = vvals[i] = F_at(pp, np, h, v_ref, verts[i]);
        if (f < best_f || (f == best_f && fabs(verts[i]) < fabs(best_v)))
            best_v = verts[i], best_f = f;
    }
    *lo = *hi = best_v;
    if (with_input) return;
    /* F constant at its minimum on an interval: the span of the points attaining it, to the
     * rounding of F (scalar.py: (t + e)^2 - t^2 per group, e one ulp of its row terms) */
    double cut = best_f;
    for (int p = 0; p < np; p++) {
        double t = slack_at(pp[p].x, pp[p].y, pp[p].k, best_v);
        double e = EPS_ * row_scale(pp[p].x, pp[p].y, pp[p].k, best_v);
        cut += pp[p].gam * e * (2.0 * t + e);
    }
    size_t nf = 0, nz = 0;
    for (size_t i = 0; i < nb; i++)
        if (vals[i] <= cut) SPAN_ADD(bps[i], nf, L, U);
    for (size_t i = 0; i < nv; i++)
        if (vvals[i] <= cut) SPAN_ADD(verts[i], nf, L, U);
    if (best_f > 0.0 && nf > 1) {
        *lo = L, *hi = U;
        return;
    }
    for (size_t i = 0; i < nb; i++) { /* F = 0 to the rounding of the rows on an interval? */
        int zero = 1;
        for (int p = 0; p < np && zero; p++)
            zero = !(slack_at(pp[p].x, pp[p].y, pp[p].k, bps[i]) >
                     EPS_ * row_scale(pp[p].x, pp[p].y, pp[p].k, bps[i]));
        if (zero) SPAN_ADD(bps[i], nz, L, U);
    }
    if (nz) *lo = L, *hi = U;
}

/* ------------------------------------------------------------------ levels.py */

/* _log_curvature of rows [a, b) with norms nl: log(2 K n^2) for the largest and smallest. */
static void log_curvature(const double *nl, Py_ssize_t a, Py_ssize_t b, double log_2k,
                          double *out_hi, double *out_lo)
{
    double hi = b > a ? nl[a] : 0.0, lo;
    for (Py_ssize_t i = a + 1; i < b; i++)
        if (nl[i] > hi) hi = nl[i];
    if (!(hi > FLAT)) {
        *out_hi = *out_lo = -INFINITY;
        return;
    }
    lo = nl[a];
    for (Py_ssize_t i = a + 1; i < b; i++)
        if (nl[i] < lo) lo = nl[i];
    if (!(lo > FLAT)) {
        int have = 0;
        for (Py_ssize_t i = a; i < b; i++)
            if (nl[i] > FLAT && (!have || nl[i] < lo)) lo = nl[i], have = 1;
    }
    double lh = log_2k + 2.0 * lbsc_log(hi);
    *out_hi = lh;
    *out_lo = lo == hi ? lh : log_2k + 2.0 * lbsc_log(lo);
}

/* level_structure on s->ghi / s->glo: level i is lev_idx[lev_start[i] .. lev_start[i + 1]]
 * (group j, input cost -1); returns the number of levels. */
static int level_structure(ScalarQP *s)
{
    int ng = (int)s->ng, nlev = 0, m = 0, n = 0, *idx = s->lev_idx, *st = s->lev_start;
    if (s->prio != NULL) { /* the active groups' distinct priorities, ascending */
        long last = 0, r = 0;
        for (int have_last = 0;; last = r, have_last = 1) {
            int found = 0;
            for (int j = 0; j < ng; j++) {
                long p = s->prio[j];
                if (s->ghi[j] > -INFINITY && (!have_last || p > last) && (!found || p < r))
                    r = p, found = 1;
            }
            if (!found) break;
            st[nlev++] = m;
            for (int j = 0; j < ng; j++)
                if (s->ghi[j] > -INFINITY && s->prio[j] == r) idx[m++] = j;
        }
        st[nlev++] = m;
        idx[m++] = -1;
        st[nlev] = m;
        return nlev;
    }
    double *chi = s->chi, *clo = s->clo, *suffix = s->suffix;
    int *cj = s->cost_j;
    for (int j = 0; j < ng; j++)
        if (s->ghi[j] > -INFINITY) chi[n] = s->ghi[j], clo[n] = s->glo[j], cj[n++] = j;
    chi[n] = s->log_h_hi, clo[n] = s->log_h_lo, cj[n++] = -1;
    for (int i = 1; i < n; i++) { /* stable sort by the largest curvature, descending */
        double th = chi[i], tl = clo[i];
        int tj = cj[i], k = i;
        for (; k > 0 && chi[k - 1] < th; k--) chi[k] = chi[k - 1], clo[k] = clo[k - 1], cj[k] = cj[k - 1];
        chi[k] = th, clo[k] = tl, cj[k] = tj;
    }
    double x = -INFINITY; /* suffix[i]: log of the sum of the largest curvatures of i.. */
    suffix[0] = 0.0;
    for (int i = n - 1; i > 0; i--) {
        double y = chi[i];
        x = x == -INFINITY ? y : (y > x ? y : x) + lbsc_log1p(lbsc_exp(-fabs(x - y)));
        suffix[i] = x;
    }
    double budget = 0.99 * s->rel_accuracy, used = 0.0, low = clo[0];
    st[nlev++] = 0;
    idx[m++] = cj[0];
    for (int i = 1; i < n; i++) {
        double d = suffix[i] - low, r = d < 0.0 ? lbsc_exp(d) : INFINITY;
        if (used + r <= budget) {
            used += r;
            st[nlev++] = m;
            low = clo[i];
        } else if (clo[i] < low) {
            low = clo[i];
        }
        idx[m++] = cj[i];
    }
    st[nlev] = m;
    return nlev;
}

/* ------------------------------------------------------------------ the solve */

/* ScalarClosedForm.solve: the level-by-level solve on [-1, 1]: 0 with v, the levels resolved
 * and the traded groups' mask, or -1 (not handled) if a traded group is past bit 63 or the
 * structure has no input cost (the reference asserts it never does). */
static int closed_solve(ScalarQP *s, const double *xv, const double *cv, const double *nl,
                        double q0, double *scratch, size_t P, double *v_out, int *levels_out,
                        unsigned long long *traded_out)
{
    for (Py_ssize_t g = 0; g < s->ng; g++)
        log_curvature(nl, s->starts[g], s->starts[g + 1], s->log_2k[g], &s->ghi[g], &s->glo[g]);
    int nlev = level_structure(s);
    double lo = -1.0, hi = 1.0;
    *traded_out = 0;
    for (int depth = 0; depth < nlev; depth++) {
        const int *level = s->lev_idx + s->lev_start[depth];
        int len = s->lev_start[depth + 1] - s->lev_start[depth], has_input = 0, g = level[0];
        for (int i = 0; i < len; i++) has_input |= level[i] < 0;
        *levels_out = depth + 1;
        if (lo == hi) { /* u pinned: every level below keeps it */
            if (!has_input) continue;
            *v_out = lo;
            return 0;
        }
        if (len > 1) {
            weighted_level(s, level, len, &lo, &hi, xv, cv, q0, scratch, P);
            if (!has_input) continue;
            for (int i = 0; i < len; i++) {
                if (level[i] >= 64) return -1;
                if (level[i] >= 0) *traded_out |= 1ULL << level[i];
            }
            *v_out = lo;
            return 0;
        }
        if (g < 0) {
            double v0 = -q0 / s->vh0;
            *v_out = v0 < lo ? lo : v0 > hi ? hi : v0;
            return 0;
        }
        Py_ssize_t a = s->starts[g];
        min_slack_interval(xv + a, cv + a, s->starts[g + 1] - a, &lo, &hi, scratch, scratch + P);
    }
    return -1;
}

/* Outcomes.finish_scalar: u from v (clipped), the group slacks and the objective on the rows
 * (r: scratch for the row values), the input cost measured from u_ref. */
static PyObject *finish(ScalarQP *s, const double *al, const double *bl, double *r, double v0,
                        double u_ref, int n_levels, int fast, unsigned long long traded)
{
    double u0 = v0 * s->D0 + s->mid0;
    u0 = u0 < s->lo0 ? s->lo0 : u0 > s->hi0 ? s->hi0 : u0;
    for (Py_ssize_t i = 0; i < s->starts[s->ng]; i++) r[i] = al[i] * u0 + bl[i];
    double e = u0 - u_ref, J = 0.5 * s->h_scalar * e * e;
    PyObject *slacks = PyTuple_New(s->ng), *f;
    if (slacks == NULL) return NULL;
    for (Py_ssize_t g = 0; g < s->ng; g++) {
        Py_ssize_t a = s->starts[g], b = s->starts[g + 1];
        double v = b > a ? r[a] : 0.0;
        for (Py_ssize_t i = a + 1; i < b; i++)
            if (r[i] > v) v = r[i];
        if (v > 0.0)
            J += s->weights[g] * v * v;
        else
            v = 0.0;
        if ((f = PyFloat_FromDouble(v)) == NULL) {
            Py_DECREF(slacks);
            return NULL;
        }
        PyTuple_SET_ITEM(slacks, g, f);
    }
    return Py_BuildValue("(dNdiOK)", u0, slacks, J, n_levels, fast ? Py_True : Py_False, traded);
}

/* A sequence of reals into out (as PyFloat_AsDouble converts); -1 with s->err naming it. */
static int read_reals(ScalarQP *s, PyObject *fast, const char *name, double *out)
{
    Py_ssize_t n = PySequence_Fast_GET_SIZE(fast);
    PyObject **items = PySequence_Fast_ITEMS(fast);
    for (Py_ssize_t i = 0; i < n; i++) {
        PyObject *o = items[i];
        out[i] = PyFloat_CheckExact(o) ? PyFloat_AS_DOUBLE(o) : PyFloat_AsDouble(o);
        if (out[i] == -1.0 && PyErr_Occurred()) {
            PyErr_Clear();
            PyErr_Format(s->err, "%s[%zd]: must be a real number, got %R", name, i, o);
            return -1;
        }
    }
    return 0;
}

static PyObject *counts_error(ScalarQP *s, PyObject *counts)
{
    PyErr_Clear();
    return PyErr_Format(s->err,
                        "counts: one row count (an integer >= 0) per group (%zd groups), got %R",
                        s->ng, counts);
}

/* The reference input: 0 if not given, else a finite real (-1 with s->err naming it); its
 * linear term q0 = D0 (h (mid0 - u_ref)) (ScaledQP.linear0: -1 if it overflows). */
static int read_u_ref(ScalarQP *s, PyObject *const *args, Py_ssize_t nargs, double *u_ref,
                      double *q0)
{
    *u_ref = 0.0;
    if (nargs == 4) {
        PyObject *o = args[3];
        double x = PyFloat_CheckExact(o) ? PyFloat_AS_DOUBLE(o) : PyFloat_AsDouble(o);
        if (x == -1.0 && PyErr_Occurred()) {
            PyErr_Clear();
            x = NAN;
        }
        if (!isfinite(x)) {
            PyErr_Format(s->err, "u_ref: must be a finite real number, got %R", o);
            return -1;
        }
        *u_ref = x;
    }
    *q0 = s->D0 * (s->h_scalar * (s->mid0 - *u_ref));
    if (!isfinite(*q0)) {
        PyObject *f = PyFloat_FromDouble(*u_ref);
        if (f != NULL) {
            PyErr_Format(s->err,
                         "u_ref: %R is too far from the bounds for this H (the input cost's "
                         "slope overflows)",
                         f);
            Py_DECREF(f);
        }
        return -1;
    }
    return 0;
}

PyDoc_STRVAR(solve_doc,
"solve(al, bl, counts, u_ref=0.0)\n"
"    -> (u, slacks, objective, n_levels, fast_path, traded) | None\n\n"
"PriorityQP._solve_scalar (scalar_exact) on the rows given flat: al the slopes in u, bl the\n"
"constants, counts the rows per group; u_ref the reference input of the input cost. None:\n"
"not handled here (non-finite data, sums that overflow, too many rows): run the reference\n"
"path for this call.");

static PyObject *ScalarQP_solve(ScalarQP *s, PyObject *const *args, Py_ssize_t nargs)
{
    if (nargs != 3 && nargs != 4) {
        PyErr_SetString(PyExc_TypeError, "solve(al, bl, counts[, u_ref]) takes 3 or 4 arguments");
        return NULL;
    }
    double u_ref, q0;
    if (read_u_ref(s, args, nargs, &u_ref, &q0) < 0) return NULL;
    PyObject *fa = NULL, *fb = NULL, *fc = PySequence_Fast(args[2], "counts"), *res = NULL;
    if (fc == NULL || PySequence_Fast_GET_SIZE(fc) != s->ng) {
        counts_error(s, args[2]);
        goto out;
    }
    Py_ssize_t n = 0;
    size_t P = 2; /* bound on the candidate points: 2 + the rows' roots and crossings */
    int big = 0;
    s->starts[0] = 0;
    for (Py_ssize_t g = 0; g < s->ng; g++) {
        Py_ssize_t k = PyNumber_AsSsize_t(PySequence_Fast_GET_ITEM(fc, g), NULL);
        if ((k == -1 && PyErr_Occurred()) || k < 0) {
            counts_error(s, args[2]);
            goto out;
        }
        big |= k > MAX_ROWS;
        n += k;
        P += big ? 0 : (size_t)k + (size_t)k * (size_t)(k > 0 ? k - 1 : 0) / 2;
        s->starts[g + 1] = n;
    }
    for (int i = 0; i < 2; i++) {
        PyObject *f = PySequence_Fast(args[i], "");
        if (f == NULL) {
            PyErr_Clear();
            PyErr_Format(s->err, "%s: must be a sequence of real numbers, got %R",
                         i ? "bl" : "al", args[i]);
            goto out;
        }
        *(i ? &fb : &fa) = f;
    }
    if (PySequence_Fast_GET_SIZE(fa) != n || PySequence_Fast_GET_SIZE(fb) != n) {
        PyErr_Format(s->err, "al, bl: need sum(counts) = %zd values each, got %zd and %zd", n,
                     PySequence_Fast_GET_SIZE(fa), PySequence_Fast_GET_SIZE(fb));
        goto out;
    }
    size_t need = 5 * (size_t)n + 4 * P;
    if (big || need > (size_t)1 << 26) { /* not for the closed form's buffers */
        res = Py_NewRef(Py_None);
        goto out;
    }
    if (need > s->cap) {
        double *nb = (double *)realloc(s->buf, need * sizeof(double));
        if (nb == NULL) {
            PyErr_NoMemory();
            goto out;
        }
        s->buf = nb, s->cap = need;
    }
    double *a = s->buf, *b = a + n, *c = b + n, *xv = c + n, *nl = xv + n, *scratch = nl + n;
    if (read_reals(s, fa, "al", a) < 0 || read_reals(s, fb, "bl", b) < 0) goto out;
    for (Py_ssize_t i = 0; i < n; i++) c[i] = s->has_mid ? a[i] * s->mid0 + b[i] : b[i];
    /* norms in v, the interval the all-hard rows leave for w = -v, the least curvature */
    double low = INFINITY, w_lo = -1.0, w_hi = 1.0, s1 = 0.0, s2 = 0.0, v0;
    for (Py_ssize_t g = 0; g < s->ng; g++) {
        double kk = 2.0 * s->weights[g];
        for (Py_ssize_t i = s->starts[g]; i < s->starts[g + 1]; i++) {
            double x = a[i], nx = fabs(x) * s->D0, r = nx != 0.0 ? c[i] / nx : INFINITY;
            nl[i] = nx, xv[i] = x * s->D0;
            if (x > 0.0) {
                if (r > w_lo) w_lo = r;
            } else if (-r < w_hi) {
                w_hi = -r;
            }
            double cv = kk * nx * nx;
            if (cv < low) low = cv;
        }
    }
    for (Py_ssize_t i = 0; i < n; i++) s1 += nl[i];
    for (Py_ssize_t i = 0; i < n; i++) s2 += c[i];
    int n_levels;
    unsigned long long traded;
    if (!isfinite(s1 + s2)) { /* invalid data or overflow: the reference's outcomes */
        res = Py_NewRef(Py_None);
    } else if (n > 0 && low >= s->fast_threshold && w_lo <= w_hi) { /* the all-hard QP */
        double w0 = q0 / s->h_hi; /* a_fast0 */
        res = finish(s, a, b, xv, -(w0 < w_lo ? w_lo : w0 > w_hi ? w_hi : w0), u_ref, 1, 1, 0);
    } else if (closed_solve(s, xv, c, nl, q0, scratch, P, &v0, &n_levels, &traded) < 0) {
        res = Py_NewRef(Py_None);
    } else {
        res = finish(s, a, b, xv, v0, u_ref, n_levels, 0, traded);
    }
out:
    Py_XDECREF(fa), Py_XDECREF(fb), Py_XDECREF(fc);
    return res;
}

/* ------------------------------------------------------------------ the type */

static void ScalarQP_dealloc(ScalarQP *s)
{
    PyMem_Free(s->weights), PyMem_Free(s->log_2k), PyMem_Free(s->prio), PyMem_Free(s->starts);
    PyMem_Free(s->lev_idx), PyMem_Free(s->ghi), PyMem_Free(s->parts);
    free(s->buf);
    Py_XDECREF(s->err);
    Py_TYPE(s)->tp_free((PyObject *)s);
}

/* n doubles (or longs, if lout) from a sequence; -1 with an exception naming it. */
static int read_values(PyObject *seq, Py_ssize_t n, double *out, long *lout, const char *name)
{
    PyObject *f = PySequence_Fast(seq, name);
    if (f == NULL) return -1;
    int rc = PySequence_Fast_GET_SIZE(f) == n ? 0 : -1;
    if (rc < 0) PyErr_Format(PyExc_ValueError, "%s: need %zd values", name, n);
    for (Py_ssize_t i = 0; i < n && rc == 0; i++) {
        PyObject *o = PySequence_Fast_GET_ITEM(f, i);
        if (lout != NULL)
            rc = ((lout[i] = PyLong_AsLong(o)) == -1 && PyErr_Occurred()) ? -1 : 0;
        else
            rc = ((out[i] = PyFloat_AsDouble(o)) == -1.0 && PyErr_Occurred()) ? -1 : 0;
    }
    Py_DECREF(f);
    return rc;
}

static PyObject *ScalarQP_new(PyTypeObject *type, PyObject *args, PyObject *kwds)
{
    static char *kwlist[] = {"weights", "log_2k", "priorities", "D0", "mid0", "has_mid", "lo0",
                             "hi0", "h_scalar", "fast_threshold", "log_h_hi", "log_h_lo",
                             "rel_accuracy", "h_hi", "vh0", "error", NULL};
    PyObject *weights, *log_2k, *prio, *err;
    double D0, mid0, lo0, hi0, h_scalar, thr, lhh, lhl, rel, h_hi, vh0;
    int has_mid;
    if (!PyArg_ParseTupleAndKeywords(args, kwds, "OOOddpdddddddddO", kwlist, &weights, &log_2k,
                                     &prio, &D0, &mid0, &has_mid, &lo0, &hi0, &h_scalar, &thr,
                                     &lhh, &lhl, &rel, &h_hi, &vh0, &err))
        return NULL;
    Py_ssize_t ng = PyObject_Length(weights);
    if (ng < 0) return NULL;
    if (ng > 1 << 20) return PyErr_Format(PyExc_ValueError, "weights: too many groups");
    ScalarQP *s = (ScalarQP *)type->tp_alloc(type, 0);
    if (s == NULL) return NULL;
    s->ng = ng, s->D0 = D0, s->mid0 = mid0, s->has_mid = has_mid, s->lo0 = lo0, s->hi0 = hi0;
    s->h_scalar = h_scalar, s->fast_threshold = thr, s->log_h_hi = lhh, s->log_h_lo = lhl;
    s->rel_accuracy = rel, s->h_hi = h_hi, s->vh0 = vh0;
    s->err = Py_NewRef(err);
    size_t m = (size_t)ng + 2;
    s->weights = PyMem_Calloc(m, sizeof(double));
    s->log_2k = PyMem_Calloc(m, sizeof(double));
    s->starts = PyMem_Calloc(m, sizeof(Py_ssize_t));
    s->lev_idx = PyMem_Calloc(3 * m, sizeof(int)); /* lev_idx, lev_start, cost_j */
    s->ghi = PyMem_Calloc(5 * m, sizeof(double));  /* ghi, glo, chi, clo, suffix */
    s->parts = PyMem_Calloc(m, sizeof(Part));
    if (prio != Py_None) s->prio = PyMem_Calloc(m, sizeof(long));
    if (!s->weights || !s->log_2k || !s->starts || !s->lev_idx || !s->ghi || !s->parts ||
        (prio != Py_None && !s->prio)) {
        Py_DECREF(s);
        return PyErr_NoMemory();
    }
    s->lev_start = s->lev_idx + m, s->cost_j = s->lev_idx + 2 * m;
    s->glo = s->ghi + m, s->chi = s->ghi + 2 * m, s->clo = s->ghi + 3 * m;
    s->suffix = s->ghi + 4 * m;
    if (read_values(weights, ng, s->weights, NULL, "weights") < 0 ||
        read_values(log_2k, ng, s->log_2k, NULL, "log_2k") < 0 ||
        (prio != Py_None && read_values(prio, ng, NULL, s->prio, "priorities") < 0)) {
        Py_DECREF(s);
        return NULL;
    }
    return (PyObject *)s;
}

static PyMethodDef ScalarQP_methods[] = {
    {"solve", (PyCFunction)(void (*)(void))ScalarQP_solve, METH_FASTCALL, solve_doc},
    {NULL, NULL, 0, NULL},
};

PyDoc_STRVAR(ScalarQP_doc,
"ScalarQP(weights, log_2k, priorities, D0, mid0, has_mid, lo0, hi0, h_scalar,\n"
"         fast_threshold, log_h_hi, log_h_lo, rel_accuracy, h_hi, vh0, error)\n\n"
"A ScaledQP's m = 1 data for the compiled closed-form solve (see solve); ``error`` is the\n"
"exception type for bad counts or rows (ConfigError).");

static PyTypeObject ScalarQPType = {
    PyVarObject_HEAD_INIT(NULL, 0)
    .tp_name = "lbsc_fmi.control.qp._cscalar.ScalarQP",
    .tp_basicsize = sizeof(ScalarQP),
    .tp_dealloc = (destructor)ScalarQP_dealloc,
    .tp_flags = Py_TPFLAGS_DEFAULT,
    .tp_doc = ScalarQP_doc,
    .tp_methods = ScalarQP_methods,
    .tp_new = ScalarQP_new,
};

static struct PyModuleDef module = {
    PyModuleDef_HEAD_INIT,
    .m_name = "_cscalar",
    .m_doc = "The scalar lexicographic priority QP (PriorityQP, m = 1) in C; see compiled.py.",
    .m_size = -1,
};

PyMODINIT_FUNC PyInit__cscalar(void)
{
    if (PyType_Ready(&ScalarQPType) < 0) return NULL;
    PyObject *m = PyModule_Create(&module);
    if (m == NULL) return NULL;
    Py_INCREF(&ScalarQPType);
    if (PyModule_AddObject(m, "ScalarQP", (PyObject *)&ScalarQPType) < 0) {
        Py_DECREF(&ScalarQPType);
        Py_DECREF(m);
        return NULL;
    }
    return m;
}
