/* The ACC problem's per-step constraint assembly (lbsc_fmi.problems.acc._ckernel).
 *
 * AccKernel(...) holds what AccProblem holds (nominal mass and resistance, time headway,
 * braking deceleration, v_d, the CBF gain, the CLF rate, the bound on the lead car's
 * acceleration, the error map B^+) plus c_delta, the barrier margin and the CLF smoothing.
 * Per step:
 *   at(y)                  the nominal model f, g, B, J_f at the outputs y
 *                          (ControlAffineProblem.model with AccProblem's f, g, f_jacobian)
 *   learning_data(t, u)    the model error (model_error) and GP features (features)
 *   rows(mu, sigma)        Barrier.row for h (relative degree 1, robust to the bounded lead
 *                          acceleration D w, |w| <= w_max), then the CLF row
 * The arithmetic follows lbsc_fmi/problems/acc/problem.py, lbsc_fmi/control/affine.py and
 * lbsc_fmi/control/constraints.py operation by operation; dot products are summed in index
 * order, as the reference's (lbsc_fmi.numerics: no BLAS) are, and V is d * d on both sides
 * (no libm). Compiled with -ffp-contract=off (pyproject.toml): the same bits on every CPU.
 */
#include "../_kernel_common.h"

#define N 4 /* state x = (p, v, z, v0) */
#define Q 1 /* learned channel ego (v') */
#define NB 1
enum { P, V, Z, V0 };
enum { I_P, I_V, I_Z, I_A, I_ZDOT, NIDX };
static const char *const INDEX_NAMES[NIDX] = {"p", "v", "z", "a", "z_dot"};

typedef struct {
    PyObject_HEAD
    double mass, g1, f0, f1, f2, t_h, brake, vd, alpha1, rate, w_max;
    double c_delta, smoothing, margin[NB], error_map[N];
    Py_ssize_t n_y, idx[NIDX];
    int ready;
    double yv[NIDX];       /* the picked outputs at the last at() */
    double x[N];           /* the state */
    double fgB[N][2 + Q];  /* [f | g | B] */
    double jac[N][N];      /* J_f */
} AccKernel;

static const double D[N] = {0.0, 0.0, 0.0, 1.0}; /* the lead's acceleration enters v0' */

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

/* vec . column j of [f | g | B], summed in index order */
static double lie(const AccKernel *k, const double *vec, int j) {
    double s = vec[0] * k->fgB[0][j];
    for (int i = 1; i < N; i++) s += vec[i] * k->fgB[i][j];
    return s;
}

/* AffineModel.disturbance_spread: |vec . D| w_max */
static double disturbance_spread(const AccKernel *k, const double *vec) {
    double s = vec[0] * D[0];
    for (int i = 1; i < N; i++) s += vec[i] * D[i];
    return fabs(s) * k->w_max;
}


static int AccKernel_init(AccKernel *self, PyObject *args, PyObject *kwds) {
    static char *kwlist[] = {"mass", "drag", "time_headway", "brake", "desired_speed",
                             "alpha1", "clf_rate", "lead_accel_max", "error_map", "c_delta",
                             "margins", "smoothing", "indices", "n_outputs", NULL};
    PyObject *margins, *error_map, *indices;
    if (!PyArg_ParseTupleAndKeywords(args, kwds, "d(ddd)ddddddOdOdOn:AccKernel", kwlist,
                                     &self->mass, &self->f0, &self->f1, &self->f2, &self->t_h,
                                     &self->brake, &self->vd, &self->alpha1, &self->rate,
                                     &self->w_max, &error_map, &self->c_delta, &margins,
                                     &self->smoothing, &indices, &self->n_y))
        return -1;
    struct { const char *name; double v; int positive; } checks[] = {
        {"mass", self->mass, 1}, {"drag[0]", self->f0, 0}, {"drag[1]", self->f1, 0},
        {"drag[2]", self->f2, 0}, {"time_headway", self->t_h, 0}, {"brake", self->brake, 1},
        {"desired_speed", self->vd, 0}, {"alpha1", self->alpha1, 1},
        {"clf_rate", self->rate, 1}, {"lead_accel_max", self->w_max, 0},
        {"c_delta", self->c_delta, 0}, {"smoothing", self->smoothing, 0},
    };
    for (size_t i = 0; i < sizeof checks / sizeof checks[0]; i++)
        if (check_finite(checks[i].name, checks[i].v, checks[i].positive) < 0) return -1;
    if (self->c_delta < 0.0 || self->smoothing < 0.0 || self->w_max < 0.0) {
        PyErr_SetString(PyExc_ValueError, "c_delta, smoothing, lead_accel_max: must be >= 0");
        return -1;
    }
    if (read_doubles(margins, "margins", NB, NULL, 0, self->margin) < 0) return -1;
    for (int i = 0; i < NB; i++)
        if (!isfinite(self->margin[i]) || self->margin[i] < 0.0) {
            PyErr_SetString(PyExc_ValueError, "margins: must be finite and >= 0");
            return -1;
        }
    if (read_doubles(error_map, "error_map", N, NULL, 0, self->error_map) < 0) return -1;
    for (int i = 0; i < N; i++)
        if (!isfinite(self->error_map[i])) {
            PyErr_SetString(PyExc_ValueError, "error_map: must be finite");
            return -1;
        }
    PyObject *seq = PySequence_Fast(indices, "indices: expected a sequence of 5 ints");
    if (seq == NULL) return -1;
    if (PySequence_Fast_GET_SIZE(seq) != NIDX) {
        PyErr_SetString(PyExc_ValueError,
                        "indices: expected the output indices of p, v, z, a, z_dot");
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
    self->g1 = 1.0 / self->mass;
    self->ready = 0;
    return 0;
}

static PyObject *AccKernel_at(AccKernel *self, PyObject *y) {
    double *v = self->yv;
    if (read_doubles(y, "y", self->n_y, self->idx, NIDX, v) < 0) return NULL;
    double *x = self->x;
    x[P] = v[I_P], x[V] = v[I_V], x[Z] = v[I_Z], x[V0] = v[I_V] + v[I_ZDOT];
    double s = x[V];
    memset(self->fgB, 0, sizeof self->fgB);
    self->fgB[P][0] = s;
    self->fgB[V][0] = -(self->f0 + self->f1 * s + self->f2 * s * s) / self->mass;
    self->fgB[Z][0] = x[V0] - s;
    self->fgB[V][1] = self->g1;
    self->fgB[V][2] = 1.0; /* B: ego -> v' */
    memset(self->jac, 0, sizeof self->jac);
    self->jac[P][V] = 1.0;
    self->jac[V][V] = -(self->f1 + 2.0 * self->f2 * s) / self->mass;
    self->jac[Z][V] = -1.0;
    self->jac[Z][V0] = 1.0;
    self->ready = 1;
    Py_RETURN_NONE;
}

static int require_ready(const AccKernel *self) {
    if (!self->ready) {
        PyErr_SetString(PyExc_RuntimeError, "AccKernel: call at(y) first");
        return -1;
    }
    return 0;
}

static PyObject *AccKernel_learning_data(AccKernel *self, PyObject *const *args,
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
    double measured[N] = {v[I_V], v[I_A], v[I_ZDOT], 0.0}, error = 0.0;
    for (int i = 0; i < N; i++) {
        double residual = measured[i] - self->fgB[i][0] - self->fgB[i][1] * u;
        error = i ? error + self->error_map[i] * residual : self->error_map[i] * residual;
    }
    double features[2] = {t, self->x[V]};
    PyObject *e = float_tuple(&error, Q), *a = float_tuple(features, 2);
    if (e == NULL || a == NULL) {
        Py_XDECREF(e), Py_XDECREF(a);
        return NULL;
    }
    return Py_BuildValue("(N(N))", e, a);
}

static PyObject *AccKernel_rows(AccKernel *self, PyObject *const *args, Py_ssize_t nargs) {
    if (nargs != 2) {
        PyErr_SetString(PyExc_TypeError, "rows(mu, sigma): 2 arguments");
        return NULL;
    }
    if (require_ready(self) < 0) return NULL;
    double mu[Q], sigma[Q], A[NB + 1], b[NB + 1], values[NB + 1], tb[Q];
    if (read_doubles(args[0], "mu", Q, NULL, 0, mu) < 0) return NULL;
    if (read_doubles(args[1], "sigma", Q, NULL, 0, sigma) < 0) return NULL;
    const double *x = self->x;
    /* Barrier.row, relative degree 1: h = z - T_h v - (v0 - v)^2 / (2 c_d g) */
    double closing = x[V0] - x[V];
    values[0] = x[Z] - self->t_h * x[V] - closing * closing / (2.0 * self->brake);
    double h = values[0] - self->margin[0];
    double grad[N] = {0.0, -self->t_h + closing / self->brake, 1.0, -closing / self->brake};
    for (int j = 0; j < Q; j++) tb[j] = lie(self, grad, 2 + j);
    double w = worst(tb, mu, sigma, self->c_delta, -1.0, 0.0) - disturbance_spread(self, grad);
    A[0] = -lie(self, grad, 1);
    b[0] = -(lie(self, grad, 0) + w + self->alpha1 * h);
    /* ControlLyapunovFunction.row: V = (v - v_d)^2 */
    double d = x[V] - self->vd;
    double vgrad[N] = {0.0, 2.0 * d, 0.0, 0.0};
    values[NB] = d * d;
    for (int j = 0; j < Q; j++) tb[j] = lie(self, vgrad, 2 + j);
    double bv = lie(self, vgrad, 0) + worst(tb, mu, sigma, self->c_delta, 1.0, self->smoothing) +
                disturbance_spread(self, vgrad);
    bv += self->rate * values[NB];
    A[NB] = lie(self, vgrad, 1);
    b[NB] = bv;
    PyObject *ta = float_tuple(A, NB + 1), *tbb = float_tuple(b, NB + 1);
    PyObject *tv = float_tuple(values, NB + 1);
    if (ta == NULL || tbb == NULL || tv == NULL) {
        Py_XDECREF(ta), Py_XDECREF(tbb), Py_XDECREF(tv);
        return NULL;
    }
    return Py_BuildValue("(NNN)", ta, tbb, tv);
}


static PyObject *AccKernel_model_parts(AccKernel *self, PyObject *Py_UNUSED(ignored)) {
    if (require_ready(self) < 0) return NULL;
    double f[N];
    for (int i = 0; i < N; i++) f[i] = self->fgB[i][0];
    return Py_BuildValue("(NNNN)", float_tuple(f, N), rows_of(&self->fgB[0][1], N, 1, 2 + Q),
                         rows_of(&self->fgB[0][2], N, Q, 2 + Q), rows_of(&self->jac[0][0], N, N, N));
}

static PyMethodDef AccKernel_methods[] = {
    {"at", (PyCFunction)AccKernel_at, METH_O, "at(y): the nominal model at the outputs y."},
    {"learning_data", (PyCFunction)(void (*)(void))AccKernel_learning_data, METH_FASTCALL,
     "learning_data(t, u_applied) -> (errors, features) of the learned channel."},
    {"rows", (PyCFunction)(void (*)(void))AccKernel_rows, METH_FASTCALL,
     "rows(mu, sigma) -> (A, b, values): rows h, V."},
    {"model_parts", (PyCFunction)AccKernel_model_parts, METH_NOARGS,
     "model_parts() -> (f, g, B, J_f) of the last at(y), as tuples (for tests)."},
    {NULL, NULL, 0, NULL},
};

static PyTypeObject AccKernelType = {
    PyVarObject_HEAD_INIT(NULL, 0)
    .tp_name = "lbsc_fmi.problems.acc._ckernel.AccKernel",
    .tp_doc = "The ACC problem's per-step model, learning data and QP rows (see AccProblem.step_kernel).",
    .tp_basicsize = sizeof(AccKernel),
    .tp_flags = Py_TPFLAGS_DEFAULT,
    .tp_new = PyType_GenericNew,
    .tp_init = (initproc)AccKernel_init,
    .tp_methods = AccKernel_methods,
};

static struct PyModuleDef module = {
    PyModuleDef_HEAD_INIT, "_ckernel", "The ACC problem's compiled constraint assembly.", -1,
    NULL, NULL, NULL, NULL, NULL,
};

PyMODINIT_FUNC PyInit__ckernel(void) {
    if (PyType_Ready(&AccKernelType) < 0) return NULL;
    PyObject *m = PyModule_Create(&module);
    if (m == NULL) return NULL;
    Py_INCREF(&AccKernelType);
    if (PyModule_AddObject(m, "AccKernel", (PyObject *)&AccKernelType) < 0) {
        Py_DECREF(&AccKernelType);
        Py_DECREF(m);
        return NULL;
    }
    return m;
}
