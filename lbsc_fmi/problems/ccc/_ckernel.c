/* The CCC problem's per-step constraint assembly (lbsc_fmi.problems.ccc._ckernel).
 *
 * CccKernel(...) holds what CccProblem holds (nominal resistances, the human driver's
 * optimal-velocity law, force bounds, headway limits, CBF gains, v_d, the CLF rate) plus
 * c_delta, the barrier margins and the CLF smoothing. Per step:
 *   at(y)                  the nominal model f, g, B, J_f at the outputs y (CccProblem.model)
 *   learning_data(t, u)    model errors (model_error) and GP features (CccProblem.features)
 *   rows(mu, sigma)        Barrier.row for h1, h2 (relative degree 2), then the CLF row
 * The arithmetic follows lbsc_fmi/problems/ccc/problem.py and lbsc_fmi/control/constraints.py
 * operation by operation (the same association; no libm: V is d * d on both sides), so the
 * results agree with the reference to the last bit (the products the reference sums in order,
 * lbsc_fmi.numerics, are the loops here). Compiled with -ffp-contract=off (pyproject.toml):
 * no FMA contraction on any target, so the same bits on every CPU.
 */
#include "../_kernel_common.h"

#define N 4 /* state x = (p3, v3, p4, v4) */
#define Q 2 /* learned channels car4 (v4'), car3 (v3') */
#define NB 2
enum { P3, V3, P4, V4 };
enum { I_P2, I_V2, I_P3, I_V3, I_P4, I_V4, I_A3, I_A4, NIDX };
static const char *const INDEX_NAMES[NIDX] = {"p2", "v2", "p3", "v3", "p4", "v4", "a3", "a4"};

typedef struct {
    PyObject_HEAD
    double mass, g4, rolling, c0, c1, c2, kb, kp, acc_lo, acc_hi;
    double b_st, b_go, v_max, slope, length, head_lo, head_hi;
    double alpha1, alpha2, vd, rate, c_delta, smoothing, margin[NB];
    Py_ssize_t n_y, idx[NIDX];
    int ready;
    double yv[NIDX];       /* the picked outputs at the last at() */
    double x[N];           /* the state */
    double fgB[N][2 + Q];  /* [f | g | B] */
    double jac[N][N];      /* J_f */
} CccKernel;


/* ---- the reference's arithmetic ------------------------------------------------------ */

/* ErrorBound.worst: coef . mu + sign * c_delta * sum_j size(coef_j) sigma_j */
static double worst(const double *coef, const double *mu, const double *sigma, double c_delta,
                    double sign, double smoothing) {
    double total = 0.0, spread = 0.0;
    for (int j = 0; j < Q; j++) {
        double c = coef[j];
        total += c * mu[j];
        double size = fabs(c) >= smoothing ? fabs(c) : c * c / smoothing;
        spread += size * sigma[j];
    }
    return total + sign * c_delta * spread;
}

/* terms = vec @ [f | g | B] */
static void lie_terms(const CccKernel *k, const double *vec, double *terms) {
    for (int j = 0; j < 2 + Q; j++) {
        double s = 0.0;
        for (int i = 0; i < N; i++) s = i ? s + vec[i] * k->fgB[i][j] : vec[i] * k->fgB[i][j];
        terms[j] = s;
    }
}

/* Barrier.row, relative degree 2, no Hessian, no disturbances. */
static void barrier_row2(const CccKernel *k, const double *grad, double value, double margin,
                         const double *mu, const double *sigma, double *A, double *b) {
    double h = value - margin;
    double lf_h = 0.0, grad_lf_h[N], terms[2 + Q];
    for (int i = 0; i < N; i++) lf_h = i ? lf_h + grad[i] * k->fgB[i][0] : grad[i] * k->fgB[i][0];
    for (int j = 0; j < N; j++) {
        double s = 0.0;
        for (int i = 0; i < N; i++) s = i ? s + grad[i] * k->jac[i][j] : grad[i] * k->jac[i][j];
        grad_lf_h[j] = s;
    }
    lie_terms(k, grad_lf_h, terms);
    double extra = k->alpha1 * lf_h + k->alpha2 * (lf_h + k->alpha1 * h);
    double w = worst(terms + 2, mu, sigma, k->c_delta, -1.0, 0.0) - 0.0;
    *A = -terms[1];
    *b = -(terms[0] + w + extra);
}

/* ---- the type ----------------------------------------------------------------------- */


static int CccKernel_init(CccKernel *self, PyObject *args, PyObject *kwds) {
    static char *kwlist[] = {"mass", "rolling", "drag", "k_b", "k_p", "acc_bounds",
                             "optimal_velocity", "headway_min", "headway_max", "alpha1",
                             "alpha2", "desired_velocity", "clf_rate", "c_delta", "margins",
                             "smoothing", "indices", "n_outputs", NULL};
    PyObject *margins, *indices;
    if (!PyArg_ParseTupleAndKeywords(
            args, kwds, "dd(ddd)dd(dd)(ddddd)dddddddOdOn:CccKernel", kwlist, &self->mass,
            &self->rolling, &self->c0, &self->c1, &self->c2, &self->kb, &self->kp,
            &self->acc_lo, &self->acc_hi, &self->b_st, &self->b_go, &self->v_max, &self->slope,
            &self->length, &self->head_lo, &self->head_hi, &self->alpha1, &self->alpha2,
            &self->vd, &self->rate, &self->c_delta, &margins, &self->smoothing, &indices,
            &self->n_y))
        return -1;
    struct { const char *name; double v; int positive; } checks[] = {
        {"mass", self->mass, 1}, {"rolling", self->rolling, 0}, {"drag[0]", self->c0, 0},
        {"drag[1]", self->c1, 0}, {"drag[2]", self->c2, 0}, {"k_b", self->kb, 0},
        {"k_p", self->kp, 0}, {"acc_bounds[0]", self->acc_lo, 0},
        {"acc_bounds[1]", self->acc_hi, 0}, {"optimal_velocity[0]", self->b_st, 0},
        {"optimal_velocity[1]", self->b_go, 0}, {"optimal_velocity[2]", self->v_max, 0},
        {"optimal_velocity[3]", self->slope, 0}, {"optimal_velocity[4]", self->length, 0},
        {"headway_min", self->head_lo, 0}, {"headway_max", self->head_hi, 0},
        {"alpha1", self->alpha1, 1}, {"alpha2", self->alpha2, 1},
        {"desired_velocity", self->vd, 0}, {"clf_rate", self->rate, 1},
        {"c_delta", self->c_delta, 0}, {"smoothing", self->smoothing, 0},
    };
    for (size_t i = 0; i < sizeof checks / sizeof checks[0]; i++)
        if (check_finite(checks[i].name, checks[i].v, checks[i].positive) < 0) return -1;
    if (self->c_delta < 0.0 || self->smoothing < 0.0) {
        PyErr_SetString(PyExc_ValueError, "c_delta, smoothing: must be >= 0");
        return -1;
    }
    if (read_doubles(margins, "margins", NB, NULL, 0, self->margin) < 0) return -1;
    for (int i = 0; i < NB; i++)
        if (!isfinite(self->margin[i]) || self->margin[i] < 0.0) {
            PyErr_SetString(PyExc_ValueError, "margins: must be finite and >= 0");
            return -1;
        }
    PyObject *seq = PySequence_Fast(indices, "indices: expected a sequence of 8 ints");
    if (seq == NULL) return -1;
    if (PySequence_Fast_GET_SIZE(seq) != NIDX) {
        PyErr_SetString(PyExc_ValueError,
                        "indices: expected the output indices of p2, v2, p3, v3, p4, v4, a3, a4");
        Py_DECREF(seq);
        return -1;
    }
    for (int i = 0; i < NIDX; i++) {
        Py_ssize_t j = PyLong_AsSsize_t(PySequence_Fast_GET_ITEM(seq, i));
        if (j == -1 && PyErr_Occurred()) {
            Py_DECREF(seq);
            return -1;
        }
        if (j < 0 || j >= self->n_y) {
            PyErr_Format(PyExc_ValueError, "indices: %s at %zd is outside 0..%zd",
                         INDEX_NAMES[i], j, self->n_y - 1);
            Py_DECREF(seq);
            return -1;
        }
        self->idx[i] = j;
    }
    Py_DECREF(seq);
    self->g4 = 1.0 / self->mass;
    self->ready = 0;
    return 0;
}

static PyObject *CccKernel_at(CccKernel *self, PyObject *y) {
    double *v = self->yv;
    if (read_doubles(y, "y", self->n_y, self->idx, NIDX, v) < 0) return NULL;
    double p2 = v[I_P2], v2 = v[I_V2], p3 = v[I_P3], v3 = v[I_V3], v4 = v[I_V4];
    double lo = self->acc_lo, hi = self->acc_hi, c0 = self->c0, c1 = self->c1, c2 = self->c2;
    double gap = p2 - p3 - self->length;
    int in_ramp = self->b_st < gap && gap < self->b_go;
    double v_opt = in_ramp ? self->slope * (gap - self->b_st) : (gap <= self->b_st ? 0.0 : self->v_max);
    double raw = self->kb * (v_opt - v3) + self->kp * (v2 - v3);
    int saturated = !(lo < raw && raw < hi);
    double clipped = lo > raw ? lo : raw; /* Python's min(max(raw, lo), hi) */
    clipped = hi < clipped ? hi : clipped;
    double a3 = clipped - (self->rolling + c0 + c1 * v3 + c2 * v3 * v3);
    self->x[P3] = p3, self->x[V3] = v3, self->x[P4] = v[I_P4], self->x[V4] = v4;
    memset(self->fgB, 0, sizeof self->fgB);
    self->fgB[P3][0] = v3;
    self->fgB[V3][0] = a3;
    self->fgB[P4][0] = v4;
    self->fgB[V4][0] = -(self->rolling + c0 + c1 * v4 + c2 * v4 * v4);
    self->fgB[V4][1] = self->g4;
    self->fgB[V4][2] = 1.0; /* B: car4 -> v4' */
    self->fgB[V3][3] = 1.0; /* car3 -> v3' */
    memset(self->jac, 0, sizeof self->jac);
    self->jac[P3][V3] = 1.0;
    self->jac[P4][V4] = 1.0;
    self->jac[V3][P3] = (saturated || !in_ramp) ? 0.0 : -self->kb * self->slope;
    self->jac[V3][V3] = (saturated ? 0.0 : -(self->kb + self->kp)) - (c1 + 2.0 * c2 * v3);
    self->jac[V4][V4] = -(c1 + 2.0 * c2 * v4);
    self->ready = 1;
    Py_RETURN_NONE;
}

static int require_ready(const CccKernel *self) {
    if (!self->ready) {
        PyErr_SetString(PyExc_RuntimeError, "CccKernel: call at(y) first");
        return -1;
    }
    return 0;
}

static PyObject *CccKernel_learning_data(CccKernel *self, PyObject *const *args,
                                         Py_ssize_t nargs) {
    if (nargs != 2) {
        PyErr_SetString(PyExc_TypeError, "learning_data(t, u_applied): 2 arguments");
        return NULL;
    }
    if (require_ready(self) < 0) return NULL;
    double t = PyFloat_AsDouble(args[0]), u;
    if (t == -1.0 && PyErr_Occurred()) return NULL;
    if (read_scalar_or_one(args[1], "u_applied", &u) < 0) return NULL;
    const double *v = self->yv;
    double measured[N] = {v[I_V3], v[I_A3], v[I_V4], v[I_A4]}, residual[N], errors[Q];
    for (int i = 0; i < N; i++) residual[i] = measured[i] - self->fgB[i][0] - self->fgB[i][1] * u;
    for (int j = 0; j < Q; j++) { /* error_map = B^T */
        double s = 0.0;
        for (int i = 0; i < N; i++)
            s = i ? s + self->fgB[i][2 + j] * residual[i] : self->fgB[i][2 + j] * residual[i];
        errors[j] = s;
    }
    double f4[2] = {t, v[I_V4]}, f3[3] = {t, v[I_V3], v[I_V2] - v[I_V3]};
    PyObject *e = float_tuple(errors, Q), *a = float_tuple(f4, 2), *b = float_tuple(f3, 3);
    if (e == NULL || a == NULL || b == NULL) {
        Py_XDECREF(e), Py_XDECREF(a), Py_XDECREF(b);
        return NULL;
    }
    return Py_BuildValue("(N(NN))", e, a, b);
}

static PyObject *CccKernel_rows(CccKernel *self, PyObject *const *args, Py_ssize_t nargs) {
    if (nargs != 2) {
        PyErr_SetString(PyExc_TypeError, "rows(mu, sigma): 2 arguments");
        return NULL;
    }
    if (require_ready(self) < 0) return NULL;
    double mu[Q], sigma[Q], A[NB + 1], b[NB + 1], values[NB + 1];
    if (read_doubles(args[0], "mu", Q, NULL, 0, mu) < 0) return NULL;
    if (read_doubles(args[1], "sigma", Q, NULL, 0, sigma) < 0) return NULL;
    const double *x = self->x;
    static const double up[N] = {1.0, 0.0, -1.0, 0.0}, down[N] = {-1.0, 0.0, 1.0, 0.0};
    values[0] = x[P3] - x[P4] - self->length - self->head_lo;
    values[1] = self->head_hi - (x[P3] - x[P4] - self->length);
    barrier_row2(self, up, values[0], self->margin[0], mu, sigma, &A[0], &b[0]);
    barrier_row2(self, down, values[1], self->margin[1], mu, sigma, &A[1], &b[1]);
    /* ControlLyapunovFunction.row: V = 1/2 (v4 - v_d)^2 */
    double d = x[V4] - self->vd, grad[N] = {0.0, 0.0, 0.0, d}, terms[2 + Q];
    values[NB] = 0.5 * (d * d);
    lie_terms(self, grad, terms);
    double bv = terms[0] + worst(terms + 2, mu, sigma, self->c_delta, 1.0, self->smoothing) + 0.0;
    bv += self->rate * values[NB];
    A[NB] = terms[1];
    b[NB] = bv;
    PyObject *ta = float_tuple(A, NB + 1), *tb = float_tuple(b, NB + 1);
    PyObject *tv = float_tuple(values, NB + 1);
    if (ta == NULL || tb == NULL || tv == NULL) {
        Py_XDECREF(ta), Py_XDECREF(tb), Py_XDECREF(tv);
        return NULL;
    }
    return Py_BuildValue("(NNN)", ta, tb, tv);
}


static PyObject *CccKernel_model_parts(CccKernel *self, PyObject *Py_UNUSED(ignored)) {
    if (require_ready(self) < 0) return NULL;
    double f[N];
    for (int i = 0; i < N; i++) f[i] = self->fgB[i][0];
    return Py_BuildValue("(NNNN)", float_tuple(f, N), rows_of(&self->fgB[0][1], N, 1, 2 + Q),
                         rows_of(&self->fgB[0][2], N, Q, 2 + Q), rows_of(&self->jac[0][0], N, N, N));
}

static PyMethodDef CccKernel_methods[] = {
    {"at", (PyCFunction)CccKernel_at, METH_O, "at(y): the nominal model at the outputs y."},
    {"learning_data", (PyCFunction)(void (*)(void))CccKernel_learning_data, METH_FASTCALL,
     "learning_data(t, u_applied) -> (errors, features) per learned channel."},
    {"rows", (PyCFunction)(void (*)(void))CccKernel_rows, METH_FASTCALL,
     "rows(mu, sigma) -> (A, b, values): rows h1, h2, V."},
    {"model_parts", (PyCFunction)CccKernel_model_parts, METH_NOARGS,
     "model_parts() -> (f, g, B, J_f) of the last at(y), as tuples (for tests)."},
    {NULL, NULL, 0, NULL},
};

static PyTypeObject CccKernelType = {
    PyVarObject_HEAD_INIT(NULL, 0)
    .tp_name = "lbsc_fmi.problems.ccc._ckernel.CccKernel",
    .tp_doc = "The CCC problem's per-step model, learning data and QP rows (see CccProblem.step_kernel).",
    .tp_basicsize = sizeof(CccKernel),
    .tp_flags = Py_TPFLAGS_DEFAULT,
    .tp_new = PyType_GenericNew,
    .tp_init = (initproc)CccKernel_init,
    .tp_methods = CccKernel_methods,
};

static struct PyModuleDef module = {
    PyModuleDef_HEAD_INIT, "_ckernel", "The CCC problem's compiled constraint assembly.", -1,
    NULL, NULL, NULL, NULL, NULL,
};

PyMODINIT_FUNC PyInit__ckernel(void) {
    if (PyType_Ready(&CccKernelType) < 0) return NULL;
    PyObject *m = PyModule_Create(&module);
    if (m == NULL) return NULL;
    Py_INCREF(&CccKernelType);
    if (PyModule_AddObject(m, "CccKernel", (PyObject *)&CccKernelType) < 0) {
        Py_DECREF(&CccKernelType);
        Py_DECREF(m);
        return NULL;
    }
    return m;
}
