/* scalar_qp.c -- the scalar (m = 1) lexicographic priority QP in closed form (scalar_qp.h).
 *
 * A faithful port of PriorityQP._solve_scalar with scalar_exact=True (lbsc_fmi/control/qp:
 * solver.py, scalar.py ScalarClosedForm, levels.py level_structure, problem.py _log_curvature,
 * outcome.py Outcomes.finish_scalar) and of the m = 1 ScaledQP.build (config.py): the same
 * operations in the same order on doubles, so u and the slacks are those of the reference to
 * the bit (given IEEE doubles without FMA contraction, which the pragma below asks for;
 * Python's min/max/sort tie rules kept).
 *
 * The solve takes the rows flat (al: slopes in u, bl: constants, counts: rows per group) and
 * the call's reference input u_ref, whose linear term q0 = D0 (h (mid0 - u_ref)) and
 * a_fast0 = q0 / h_hi it derives as config.py's ScaledQP.linear0 does, and gives u, the
 * slacks, the objective, n_levels, fast_path and traded for status "optimal" with n_solves
 * 0, or LBSC_SCALAR_UNHANDLED where the reference leaves the closed form: non-finite data
 * (outcomes.invalid), sums that overflow (quadprog stages), a group of more than MAX_ROWS
 * rows, a traded group past bit 63 of the mask, or a level structure without the input cost
 * (never happens). The caller then runs the reference path for that call.
 *
 * Plain C99: no Python, the elementary functions from detmath.c.
 */
#if defined(__clang__)
#pragma STDC FP_CONTRACT OFF
#elif defined(__GNUC__)
#pragma GCC optimize("fp-contract=off")
#endif
#include "scalar_qp.h"

#include <limits.h>
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "detmath.h"

#define FLAT 1e-300                /* problem._FLAT */
#define EPS_ 2.220446049250313e-16 /* problem._EPS = 2**-52 */
#define MAX_ROWS LBSC_SCALAR_MAX_ROWS

struct lbsc_scalar_part { /* one group of a weighted level: gam_j = K_j / K_max, its rows */
    double gam;
    const double *x, *y;
    long k;
};
typedef lbsc_scalar_part Part;
typedef lbsc_scalar_qp ScalarQP;

/* ------------------------------------------------------------------ messages */

static void set_err(char *err, size_t err_len, const char *fmt, ...)
{
    if (err == NULL || err_len == 0) return;
    va_list ap;
    va_start(ap, fmt);
    vsnprintf(err, err_len, fmt, ap);
    va_end(ap);
}

/* x as its shortest round-trip decimal (Python's repr up to the layout of the exponent). */
static const char *real_str(char buf[40], double x)
{
    if (isnan(x)) return "nan";
    if (isinf(x)) return x > 0 ? "inf" : "-inf";
    for (int p = 1; p <= 17; p++) {
        snprintf(buf, 40, "%.*g", p, x);
        if (strtod(buf, NULL) == x) break;
    }
    return buf;
}

/* Python's min / max of a list: the first, unless a later one is strictly beyond. */
#define SPAN_ADD(v, n, lo, hi)                  \
    do {                                        \
        if ((n) == 0 || (v) < (lo)) (lo) = (v); \
        if ((n) == 0 || (v) > (hi)) (hi) = (v); \
        (n)++;                                  \
    } while (0)

/* ------------------------------------------------------------------ scalar.py */

/* _add_kinks: append the rows' roots and pairwise crossings inside (lo, hi). */
static size_t add_kinks(double *out, size_t n, const double *x, const double *y, long k,
                        double lo, double hi)
{
    for (long i = 0; i < k; i++) {
        double x1 = x[i], y1 = y[i], r;
        if (x1 != 0.0) {
            r = -y1 / x1;
            if (lo < r && r < hi) out[n++] = r;
        }
        for (long j = i + 1; j < k; j++)
            if (x1 != x[j]) {
                r = (y[j] - y1) / (x1 - x[j]);
                if (lo < r && r < hi) out[n++] = r;
            }
    }
    return n;
}

/* _slacks at one point: max(0, max_i (x_i v + y_i)). */
static double slack_at(const double *x, const double *y, long k, double v)
{
    double t = 0.0;
    for (long i = 0; i < k; i++) {
        double s = x[i] * v + y[i];
        if (s > t) t = s;
    }
    return t;
}

/* _row_scale: max_i |x_i v| + |y_i|. */
static double row_scale(const double *x, const double *y, long k, double v)
{
    double m = 0.0;
    for (long i = 0; i < k; i++) {
        double s = fabs(x[i] * v) + fabs(y[i]);
        if (s > m) m = s;
    }
    return m;
}

/* _min_slack_interval on [*lo, *hi], with scratch cands / vals of the candidates' bound. */
static void min_slack_interval(const double *x, const double *y, long k, double *lo,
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
            for (long r = 0; r < pp[p].k; r++)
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
static void log_curvature(const double *nl, long a, long b, double log_2k, double *out_hi,
                          double *out_lo)
{
    double hi = b > a ? nl[a] : 0.0, lo;
    for (long i = a + 1; i < b; i++)
        if (nl[i] > hi) hi = nl[i];
    if (!(hi > FLAT)) {
        *out_hi = *out_lo = -INFINITY;
        return;
    }
    lo = nl[a];
    for (long i = a + 1; i < b; i++)
        if (nl[i] < lo) lo = nl[i];
    if (!(lo > FLAT)) {
        int have = 0;
        for (long i = a; i < b; i++)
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
    int ng = s->ng, nlev = 0, m = 0, n = 0, *idx = s->lev_idx, *st = s->lev_start;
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
    for (int g = 0; g < s->ng; g++)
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
        long a = s->starts[g];
        min_slack_interval(xv + a, cv + a, s->starts[g + 1] - a, &lo, &hi, scratch, scratch + P);
    }
    return -1;
}

/* Outcomes.finish_scalar: u from v (clipped), the group slacks and the objective on the rows
 * (r: scratch for the row values), the input cost measured from u_ref. */
static void finish(const ScalarQP *s, const double *al, const double *bl, double *r, double v0,
                   double u_ref, int n_levels, int fast, unsigned long long traded,
                   lbsc_scalar_result *out, double *slacks)
{
    double u0 = v0 * s->D0 + s->mid0;
    u0 = u0 < s->lo0 ? s->lo0 : u0 > s->hi0 ? s->hi0 : u0;
    for (long i = 0; i < s->starts[s->ng]; i++) r[i] = al[i] * u0 + bl[i];
    double e = u0 - u_ref, J = 0.5 * s->h_scalar * e * e;
    for (int g = 0; g < s->ng; g++) {
        long a = s->starts[g], b = s->starts[g + 1];
        double v = b > a ? r[a] : 0.0;
        for (long i = a + 1; i < b; i++)
            if (r[i] > v) v = r[i];
        if (v > 0.0)
            J += s->weights[g] * v * v;
        else
            v = 0.0;
        slacks[g] = v;
    }
    out->u = u0, out->objective = J, out->n_levels = n_levels, out->fast_path = fast;
    out->traded = traded;
}

int lbsc_scalar_qp_linear0(const lbsc_scalar_qp *s, double u_ref, double *q0, char *err,
                           size_t err_len)
{
    char b[40];
    if (!isfinite(u_ref)) {
        set_err(err, err_len, "u_ref: must be a finite real number, got %s", real_str(b, u_ref));
        return LBSC_SCALAR_EUREF;
    }
    *q0 = s->D0 * (s->h_scalar * (s->mid0 - u_ref));
    if (!isfinite(*q0)) {
        set_err(err, err_len,
                "u_ref: %s is too far from the bounds for this H (the input cost's slope "
                "overflows)",
                real_str(b, u_ref));
        return LBSC_SCALAR_EOVERFLOW;
    }
    return LBSC_SCALAR_OK;
}

int lbsc_scalar_qp_layout(lbsc_scalar_qp *s, const long *counts, long *n_rows, char *err,
                          size_t err_len)
{
    unsigned long long n = 0;
    size_t P = 2; /* bound on the candidate points: 2 + the rows' roots and crossings */
    int big = 0;
    if (s->ng > 0 && counts == NULL) {
        set_err(err, err_len, "counts: NULL for %d groups", s->ng);
        return LBSC_SCALAR_ECOUNTS;
    }
    s->starts[0] = 0;
    for (int g = 0; g < s->ng; g++) {
        long k = counts[g];
        if (k < 0) {
            set_err(err, err_len,
                    "counts: one row count (an integer >= 0) per group (%d groups), got %ld "
                    "for group %d",
                    s->ng, k, g);
            return LBSC_SCALAR_ECOUNTS;
        }
        big |= k > MAX_ROWS;
        n = n + (unsigned long long)k > (unsigned long long)LONG_MAX ? (unsigned long long)LONG_MAX
                                                                      : n + (unsigned long long)k;
        P += big ? 0 : (size_t)k + (size_t)k * (size_t)(k > 0 ? k - 1 : 0) / 2;
        s->starts[g + 1] = (long)n;
    }
    *n_rows = (long)n;
    s->n_rows = (long)n, s->n_cands = P;
    /* not for the closed form's buffers: the bound on 5 n + 4 P doubles of the Python
     * wrapper's (rows copied) scratch, kept as the criterion */
    if (big || n > ((unsigned long long)1 << 26) || 5 * (size_t)n + 4 * P > (size_t)1 << 26)
        return LBSC_SCALAR_UNHANDLED;
    return LBSC_SCALAR_OK;
}

int lbsc_scalar_qp_solve(lbsc_scalar_qp *s, const double *al, const double *bl,
                         const long *counts, double u_ref, lbsc_scalar_result *out,
                         double *slacks, char *err, size_t err_len)
{
    double q0;
    long n;
    int rc = lbsc_scalar_qp_linear0(s, u_ref, &q0, err, err_len);
    if (rc != LBSC_SCALAR_OK) return rc;
    if ((rc = lbsc_scalar_qp_layout(s, counts, &n, err, err_len)) != LBSC_SCALAR_OK) return rc;
    if ((n > 0 && (al == NULL || bl == NULL)) || out == NULL || (s->ng > 0 && slacks == NULL)) {
        set_err(err, err_len, "al, bl, out, slacks: NULL where %ld rows and %d groups need them",
                n, s->ng);
        return LBSC_SCALAR_EARG;
    }
    size_t P = s->n_cands, need = 3 * (size_t)n + 4 * P;
    if (need > s->cap) {
        double *nb = (double *)realloc(s->buf, need * sizeof(double));
        if (nb == NULL) {
            set_err(err, err_len, "out of memory");
            return LBSC_SCALAR_ENOMEM;
        }
        s->buf = nb, s->cap = need;
    }
    const double *a = al, *b = bl;
    double *c = s->buf, *xv = c + n, *nl = xv + n, *scratch = nl + n;
    for (long i = 0; i < n; i++) c[i] = s->has_mid ? a[i] * s->mid0 + b[i] : b[i];
    /* norms in v, the interval the all-hard rows leave for w = -v, the least curvature */
    double low = INFINITY, w_lo = -1.0, w_hi = 1.0, s1 = 0.0, s2 = 0.0, v0;
    for (int g = 0; g < s->ng; g++) {
        double kk = 2.0 * s->weights[g];
        for (long i = s->starts[g]; i < s->starts[g + 1]; i++) {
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
    for (long i = 0; i < n; i++) s1 += nl[i];
    for (long i = 0; i < n; i++) s2 += c[i];
    int n_levels;
    unsigned long long traded;
    if (!isfinite(s1 + s2)) /* invalid data or overflow: the reference's outcomes */
        return LBSC_SCALAR_UNHANDLED;
    if (n > 0 && low >= s->fast_threshold && w_lo <= w_hi) { /* the all-hard QP */
        double w0 = q0 / s->h_hi;                            /* a_fast0 */
        finish(s, a, b, xv, -(w0 < w_lo ? w_lo : w0 > w_hi ? w_hi : w0), u_ref, 1, 1, 0, out,
               slacks);
        return LBSC_SCALAR_OK;
    }
    if (closed_solve(s, xv, c, nl, q0, scratch, P, &v0, &n_levels, &traded) < 0)
        return LBSC_SCALAR_UNHANDLED;
    finish(s, a, b, xv, v0, u_ref, n_levels, 0, traded, out, slacks);
    return LBSC_SCALAR_OK;
}

/* ------------------------------------------------------------------ construction */

void lbsc_scalar_qp_free(lbsc_scalar_qp *s)
{
    if (s == NULL) return;
    free(s->weights), free(s->log_2k), free(s->prio), free(s->starts);
    free(s->lev_idx), free(s->ghi), free(s->parts), free(s->buf);
    free(s);
}

int lbsc_scalar_qp_groups(const lbsc_scalar_qp *s) { return s->ng; }

lbsc_scalar_qp *lbsc_scalar_qp_new(int ng, const double *weights, const double *log_2k,
                                   const long *priorities, double D0, double mid0, int has_mid,
                                   double lo0, double hi0, double h_scalar, double fast_threshold,
                                   double log_h_hi, double log_h_lo, double rel_accuracy,
                                   double h_hi, double vh0)
{
    if (ng < 0 || ng > LBSC_SCALAR_MAX_GROUPS || (ng > 0 && (weights == NULL || log_2k == NULL)))
        return NULL;
    ScalarQP *s = (ScalarQP *)calloc(1, sizeof(ScalarQP));
    if (s == NULL) return NULL;
    s->ng = ng, s->D0 = D0, s->mid0 = mid0, s->has_mid = has_mid != 0, s->lo0 = lo0, s->hi0 = hi0;
    s->h_scalar = h_scalar, s->fast_threshold = fast_threshold, s->log_h_hi = log_h_hi;
    s->log_h_lo = log_h_lo, s->rel_accuracy = rel_accuracy, s->h_hi = h_hi, s->vh0 = vh0;
    size_t m = (size_t)ng + 2;
    s->weights = (double *)calloc(m, sizeof(double));
    s->log_2k = (double *)calloc(m, sizeof(double));
    s->starts = (long *)calloc(m, sizeof(long));
    s->lev_idx = (int *)calloc(3 * m, sizeof(int)); /* lev_idx, lev_start, cost_j */
    s->ghi = (double *)calloc(5 * m, sizeof(double)); /* ghi, glo, chi, clo, suffix */
    s->parts = (Part *)calloc(m, sizeof(Part));
    if (priorities != NULL) s->prio = (long *)calloc(m, sizeof(long));
    if (!s->weights || !s->log_2k || !s->starts || !s->lev_idx || !s->ghi || !s->parts ||
        (priorities != NULL && !s->prio)) {
        lbsc_scalar_qp_free(s);
        return NULL;
    }
    s->lev_start = s->lev_idx + m, s->cost_j = s->lev_idx + 2 * m;
    s->glo = s->ghi + m, s->chi = s->ghi + 2 * m, s->clo = s->ghi + 3 * m;
    s->suffix = s->ghi + 4 * m;
    for (int j = 0; j < ng; j++) {
        s->weights[j] = weights[j], s->log_2k[j] = log_2k[j];
        if (priorities != NULL) s->prio[j] = priorities[j];
    }
    return s;
}

/* config.py's ScaledQP.build and _input_cost for m = 1, in their order: _checked_groups,
 * _checked_bounds, _checked_priorities, rel_accuracy, then H (_checked_H, positive definite;
 * the eigenvalues of the 1 x 1 D H D are itself). */
lbsc_scalar_qp *lbsc_scalar_qp_build(int ng, const double *weights, const long *priorities,
                                     double u_min, double u_max, double H,
                                     double rel_accuracy, char *err, size_t err_len)
{
    char b1[40], b2[40];
    if (ng < 0 || ng > LBSC_SCALAR_MAX_GROUPS || (ng > 0 && weights == NULL)) {
        set_err(err, err_len, "groups: need 0 to %d (name, weight) pairs, got %d%s",
                LBSC_SCALAR_MAX_GROUPS, ng, ng > 0 ? " and no weights" : "");
        return NULL;
    }
    for (int j = 0; j < ng; j++)
        if (!(isfinite(weights[j]) && weights[j] > 0.0)) {
            set_err(err, err_len, "groups: weight of group %d must be positive and finite, got %s",
                    j, real_str(b1, weights[j]));
            return NULL;
        }
    if (!(isfinite(u_min) && isfinite(u_max))) {
        set_err(err, err_len, "u_min and u_max must be finite, got [%s], [%s]",
                real_str(b1, u_min), real_str(b2, u_max));
        return NULL;
    }
    if (!(u_min < u_max)) {
        set_err(err, err_len, "u_min must be < u_max componentwise, got [%s], [%s]",
                real_str(b1, u_min), real_str(b2, u_max));
        return NULL;
    }
    for (int j = 0; priorities != NULL && j < ng; j++)
        if (priorities[j] < 0) {
            set_err(err, err_len,
                    "priorities must be one integer >= 0 per group (%d), got %ld for group %d",
                    ng, priorities[j], j);
            return NULL;
        }
    if (!(isfinite(rel_accuracy) && 0.0 < rel_accuracy && rel_accuracy < 1.0)) {
        set_err(err, err_len, "rel_accuracy must be in (0, 1), got %s",
                real_str(b1, rel_accuracy));
        return NULL;
    }
    double D = 0.5 * (u_max - u_min), mid = 0.5 * (u_max + u_min);
    double rho = 1.0 / (0.99 * rel_accuracy);
    if (!isfinite(H)) {
        set_err(err, err_len, "H must be finite, got [[%s]]", real_str(b1, H));
        return NULL;
    }
    double Hm = 0.5 * (H + H);  /* _checked_H: symmetrized */
    double vh = Hm * (D * D);   /* Hm * np.outer(D, D) */
    if (!(vh > 0.0)) {          /* eigvalsh of a 1 x 1 matrix: its entry */
        set_err(err, err_len, "H must be positive definite, got [[%s]]", real_str(b1, Hm));
        return NULL;
    }
    double h_lo = vh, h_hi = vh;
    double *log_2k = (double *)malloc(((size_t)ng + 1) * sizeof(double));
    if (log_2k == NULL) {
        set_err(err, err_len, "out of memory");
        return NULL;
    }
    for (int j = 0; j < ng; j++) log_2k[j] = lbsc_log(2.0 * weights[j]);
    lbsc_scalar_qp *s = lbsc_scalar_qp_new(ng, weights, log_2k, priorities, D, mid, mid != 0.0,
                                           u_min, u_max, Hm, rho * h_hi, lbsc_log(h_hi),
                                           lbsc_log(h_lo), rel_accuracy, h_hi, vh);
    free(log_2k);
    if (s == NULL) set_err(err, err_len, "out of memory");
    return s;
}
