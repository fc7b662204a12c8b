/*
 * scalar_qp.h -- the scalar (m = 1) lexicographic priority QP in closed form, plain C99.
 *
 * A port of PriorityQP._solve_scalar with scalar_exact=True (lbsc_fmi/control/qp: solver.py,
 * scalar.py, levels.py, problem.py, outcome.py) and of the m = 1 ScaledQP.build (config.py):
 * the same operations in the same order on doubles, so u, the slacks and the objective are
 * those of the reference to the bit (IEEE binary64, FLT_EVAL_METHOD == 0, compiled with
 * -ffp-contract=off, which scalar_qp.c also asks for with a pragma; logs and exps through
 * detmath.h). No Python, no allocation after the buffers have grown to the largest call.
 *
 * A lbsc_scalar_qp holds scratch space: one object must not be solved from two threads at
 * once (distinct objects are independent).
 */
#ifndef LBSC_SCALAR_QP_H
#define LBSC_SCALAR_QP_H

#include <stddef.h>

#ifdef __cplusplus
extern "C" {
#endif

/* lbsc_scalar_qp_solve's return codes (and those of the checks it is made of) */
enum {
    LBSC_SCALAR_OK = 0,        /* solved */
    LBSC_SCALAR_UNHANDLED = 1, /* not handled: the reference path's case */
    LBSC_SCALAR_EUREF = -1,    /* u_ref not finite */
    LBSC_SCALAR_EOVERFLOW = -2, /* u_ref's linear term D0 (h (mid0 - u_ref)) overflows */
    LBSC_SCALAR_ECOUNTS = -3,  /* a row count < 0 */
    LBSC_SCALAR_ENOMEM = -4,   /* no memory for the scratch */
    LBSC_SCALAR_EARG = -5      /* a NULL array where one is needed */
};

#define LBSC_SCALAR_MAX_GROUPS (1 << 20)
#define LBSC_SCALAR_MAX_ROWS 2048 /* per group: beyond, the call is not handled */

typedef struct lbsc_scalar_part lbsc_scalar_part; /* scratch: one group of a weighted level */

typedef struct lbsc_scalar_qp {
    /* the ScaledQP fields (config.py) the solve uses */
    int ng;
    double *weights, *log_2k; /* per group: K_j and log(2 K_j) */
    long *prio;               /* per group, or NULL: levels from the weights */
    double D0, mid0, lo0, hi0, h_scalar, fast_threshold, log_h_hi, log_h_lo, rel_accuracy;
    double h_hi, vh0;
    int has_mid;
    /* fixed-size scratch (ng + 2): row offsets, levels, log-curvatures, weighted parts */
    long *starts;
    int *lev_idx, *lev_start, *cost_j;
    double *ghi, *glo, *chi, *clo, *suffix;
    lbsc_scalar_part *parts;
    /* the last layout (lbsc_scalar_qp_layout): rows and the candidate points' bound */
    long n_rows;
    size_t n_cands;
    double *buf; /* per call scratch, grown as needed */
    size_t cap;
} lbsc_scalar_qp;

typedef struct {
    double u, objective;
    int n_levels, fast_path;
    unsigned long long traded; /* bit j: group j traded against the input cost */
} lbsc_scalar_result;

/* The raw constructor: the fields of ScaledQP that the Python wrapper passes (copied).
 * NULL if out of memory or ng is outside [0, LBSC_SCALAR_MAX_GROUPS] (or an array is NULL
 * with ng > 0). */
lbsc_scalar_qp *lbsc_scalar_qp_new(int ng, const double *weights, const double *log_2k,
                                   const long *priorities /* NULL: from weights */, double D0,
                                   double mid0, int has_mid, double lo0, double hi0,
                                   double h_scalar, double fast_threshold, double log_h_hi,
                                   double log_h_lo, double rel_accuracy, double h_hi,
                                   double vh0);

/* The m = 1 ScaledQP.build (config.py): the arguments checked in its order and the derived
 * numbers, to the bit (logs via detmath's lbsc_log, as numerics.log), from the groups'
 * weights, priorities (NULL: from the weights), bounds, H (a scalar) and rel_accuracy
 * (PriorityQP's default: 1e-7). NULL and a message in err naming the argument ("groups",
 * "u_min and u_max", "priorities", "rel_accuracy", "H") for bad input, or "out of memory". */
lbsc_scalar_qp *lbsc_scalar_qp_build(int ng, const double *weights, const long *priorities,
                                     double u_min, double u_max, double H,
                                     double rel_accuracy, char *err, size_t err_len);

void lbsc_scalar_qp_free(lbsc_scalar_qp *qp); /* NULL: nothing */

int lbsc_scalar_qp_groups(const lbsc_scalar_qp *qp);

/* The call's input cost linear term q0 = D0 (h (mid0 - u_ref)) (ScaledQP.linear0): 0, or
 * LBSC_SCALAR_EUREF / LBSC_SCALAR_EOVERFLOW with a message in err. */
int lbsc_scalar_qp_linear0(const lbsc_scalar_qp *qp, double u_ref, double *q0, char *err,
                           size_t err_len);

/* The rows' layout from counts[ng]: 0 (handled), LBSC_SCALAR_UNHANDLED (a group of more
 * than LBSC_SCALAR_MAX_ROWS rows, or scratch past 2^26 doubles) or LBSC_SCALAR_ECOUNTS (a
 * count < 0; message in err); *n_rows: the sum of the counts (saturated at LONG_MAX) unless
 * ECOUNTS. lbsc_scalar_qp_solve does it too; exposed for the callers that check their
 * arguments in the Python wrapper's order. */
int lbsc_scalar_qp_layout(lbsc_scalar_qp *qp, const long *counts, long *n_rows, char *err,
                          size_t err_len);

/* The solve on the rows given flat (al: slopes in u, bl: constants, counts[ng]: rows per
 * group, sum(counts) each) for the reference input u_ref.
 * 0: solved (out, slacks[ng] filled); 1: not handled (non-finite data, overflowing sums, too
 * many rows, a traded group past bit 63): run the reference path; negative: an error (bad
 * counts, non-finite u_ref, u_ref whose linear term overflows, no memory), message in err. */
int lbsc_scalar_qp_solve(lbsc_scalar_qp *qp, const double *al, const double *bl,
                         const long *counts, double u_ref, lbsc_scalar_result *out,
                         double *slacks, char *err, size_t err_len);

#ifdef __cplusplus
}
#endif

#endif /* LBSC_SCALAR_QP_H */
