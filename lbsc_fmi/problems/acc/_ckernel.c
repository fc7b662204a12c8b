/* The ACC problem's per-step constraint assembly as a Python type
 * (lbsc_fmi.problems.acc._ckernel): a thin wrapper of the plain C kernel lbsc_acc_ops
 * (kernel.c, kernel.h), which does all the arithmetic and the constants' checks.
 *
 * AccKernel(...) reads its keywords into the flat constant vector (the order of
 * CONSTANT_NAMES), builds the kernel from it and, per step, reads the arguments and returns
 * tuples:
 *   at(y)                  the nominal model f, g, B, J_f at the outputs y
 *                          (ControlAffineProblem.model with AccProblem's f, g, f_jacobian)
 *   learning_data(t, u)    the model error (model_error) and GP features (features)
 *   rows(mu, sigma)        Barrier.row for h (relative degree 1, robust to the bounded lead
 *                          acceleration), then the CLF row
 *   model_parts()          f, g, B, J_f of the last at(y) (for tests)
 *   constants()            the flat constant vector the kernel was built with
 * Errors: a keyword's type or a sequence's length TypeError / ValueError as read here, a
 * value init rejects ValueError with init's message, the first in the order the checks were
 * made before the split (held_error).
 */
#include "../_kernel_common.h"
#include "kernel.h"

#define N LBSC_ACC_N
#define Q LBSC_ACC_Q
#define NB LBSC_ACC_NB
#define NIDX LBSC_ACC_NIDX
#define NC LBSC_ACC_N_CONSTANTS
#define OPS lbsc_acc_ops

typedef struct {
    PyObject_HEAD
    lbsc_acc_kernel k;
    double constants[NC];
    Py_ssize_t n_y, idx[NIDX];
    double *y; /* n_y: the picked outputs at their places, for OPS.at */
    int ready;
} AccKernel;

/* The place of a failed check of constant `at` in the constructor's order: the scalars (1),
 * reading the margin (2), the margin (3), reading the error map (4), the error map (5),
 * reading the indices (6), then per index i its reading (7 + 2 i) and its range (8 + 2 i). */
static int rank_of(int at) {
    if (at >= LBSC_ACC_MARGIN && at < LBSC_ACC_MARGIN + NB) return 3;
    if (at >= LBSC_ACC_ERROR_MAP && at < LBSC_ACC_ERROR_MAP + N) return 5;
    if (at >= LBSC_ACC_INDICES && at < LBSC_ACC_INDICES + NIDX)
        return 8 + 2 * (at - LBSC_ACC_INDICES);
    if (at == LBSC_ACC_N_OUTPUTS) return 6;
    return 1;
}

static int AccKernel_init(AccKernel *self, PyObject *args, PyObject *kwds) {
    static char *kwlist[] = {"mass", "drag", "time_headway", "brake", "desired_speed",
                             "alpha1", "clf_rate", "lead_accel_max", "error_map", "c_delta",
                             "margins", "smoothing", "indices", "n_outputs", NULL};
    double c[NC] = {0.0};
    PyObject *margins, *error_map, *indices;
    Py_ssize_t n_y, idx[NIDX] = {0};
    if (!PyArg_ParseTupleAndKeywords(
            args, kwds, "d(ddd)ddddddOdOdOn:AccKernel", kwlist, &c[LBSC_ACC_MASS],
            &c[LBSC_ACC_DRAG], &c[LBSC_ACC_DRAG + 1], &c[LBSC_ACC_DRAG + 2],
            &c[LBSC_ACC_TIME_HEADWAY], &c[LBSC_ACC_BRAKE], &c[LBSC_ACC_DESIRED_SPEED],
            &c[LBSC_ACC_ALPHA1], &c[LBSC_ACC_CLF_RATE], &c[LBSC_ACC_LEAD_ACCEL_MAX], &error_map,
            &c[LBSC_ACC_C_DELTA], &margins, &c[LBSC_ACC_SMOOTHING], &indices, &n_y))
        return -1;
    c[LBSC_ACC_N_OUTPUTS] = (double)n_y;
    held_error held = {0};
    int item;
    if (read_doubles(margins, "margins", NB, NULL, 0, &c[LBSC_ACC_MARGIN]) < 0)
        hold_error(&held, 2);
    else if (read_doubles(error_map, "error_map", N, NULL, 0, &c[LBSC_ACC_ERROR_MAP]) < 0)
        hold_error(&held, 4);
    else if (read_indices(indices, NIDX, "indices: expected a sequence of 5 ints",
                          "indices: expected the output indices of p, v, z, a, z_dot", idx,
                          &c[LBSC_ACC_INDICES], &item) < 0)
        hold_error(&held, item < 0 ? 6 : 7 + 2 * item);
    lbsc_acc_kernel k;
    char err[256] = "";
    memset(&k, 0, sizeof k);
    int failed = OPS.init(&k, c, err, sizeof err);
    if (constructor_error(&held, failed, failed ? rank_of(failed - 1) : 0, err) < 0) return -1;
    double *y = PyMem_Calloc((size_t)n_y, sizeof(double)); /* n_y >= 1: the indices are in it */
    if (y == NULL) {
        PyErr_NoMemory();
        return -1;
    }
    PyMem_Free(self->y);
    self->y = y;
    self->k = k;
    memcpy(self->constants, c, sizeof c);
    self->n_y = n_y;
    memcpy(self->idx, idx, sizeof idx);
    self->ready = 0;
    return 0;
}

static void AccKernel_dealloc(AccKernel *self) {
    PyMem_Free(self->y);
    Py_TYPE(self)->tp_free((PyObject *)self);
}

static PyObject *AccKernel_at(AccKernel *self, PyObject *y) {
    double picked[NIDX];
    if (self->y == NULL) {
        PyErr_SetString(PyExc_RuntimeError, "AccKernel: not initialized");
        return NULL;
    }
    if (read_doubles(y, "y", self->n_y, self->idx, NIDX, picked) < 0) return NULL;
    for (int i = 0; i < NIDX; i++) self->y[self->idx[i]] = picked[i];
    OPS.at(&self->k, self->y);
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
    double errors[Q], features[Q * LBSC_MAX_FEATURES];
    OPS.learning_data(&self->k, t, u, errors, features);
    PyObject *e = float_tuple(errors, Q), *a = float_tuple(features, OPS.feature_dims[0]);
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
    double mu[Q], sigma[Q], A[NB + 1], b[NB + 1], values[NB + 1];
    if (read_doubles(args[0], "mu", Q, NULL, 0, mu) < 0) return NULL;
    if (read_doubles(args[1], "sigma", Q, NULL, 0, sigma) < 0) return NULL;
    OPS.rows(&self->k, mu, sigma, A, b, values);
    PyObject *ta = float_tuple(A, NB + 1), *tb = float_tuple(b, NB + 1);
    PyObject *tv = float_tuple(values, NB + 1);
    if (ta == NULL || tb == NULL || tv == NULL) {
        Py_XDECREF(ta), Py_XDECREF(tb), Py_XDECREF(tv);
        return NULL;
    }
    return Py_BuildValue("(NNN)", ta, tb, tv);
}

static PyObject *AccKernel_model_parts(AccKernel *self, PyObject *Py_UNUSED(ignored)) {
    if (require_ready(self) < 0) return NULL;
    double f[N], g[N], B[N * Q], J[N * N];
    OPS.model_parts(&self->k, f, g, B, J);
    return Py_BuildValue("(NNNN)", float_tuple(f, N), rows_of(g, N, 1, 1), rows_of(B, N, Q, Q),
                         rows_of(J, N, N, N));
}

static PyObject *AccKernel_constants(AccKernel *self, PyObject *Py_UNUSED(ignored)) {
    return float_tuple(self->constants, NC);
}

static PyMethodDef AccKernel_methods[] = {
    {"at", (PyCFunction)AccKernel_at, METH_O, "at(y): the nominal model at the outputs y."},
    {"learning_data", (PyCFunction)(void (*)(void))AccKernel_learning_data, METH_FASTCALL,
     "learning_data(t, u_applied) -> (errors, features) of the learned channel."},
    {"rows", (PyCFunction)(void (*)(void))AccKernel_rows, METH_FASTCALL,
     "rows(mu, sigma) -> (A, b, values): rows h, V."},
    {"model_parts", (PyCFunction)AccKernel_model_parts, METH_NOARGS,
     "model_parts() -> (f, g, B, J_f) of the last at(y), as tuples (for tests)."},
    {"constants", (PyCFunction)AccKernel_constants, METH_NOARGS,
     "constants() -> the flat constant vector (floats, in the order of CONSTANT_NAMES) the "
     "plain C kernel was built with: what a native controller passes to its init."},
    {NULL, NULL, 0, NULL},
};

static PyTypeObject AccKernelType = {
    PyVarObject_HEAD_INIT(NULL, 0)
    .tp_name = "lbsc_fmi.problems.acc._ckernel.AccKernel",
    .tp_doc = "The ACC problem's per-step model, learning data and QP rows (see "
              "AccProblem.step_kernel); constants(): its flat constant vector.",
    .tp_basicsize = sizeof(AccKernel),
    .tp_flags = Py_TPFLAGS_DEFAULT,
    .tp_new = PyType_GenericNew,
    .tp_init = (initproc)AccKernel_init,
    .tp_dealloc = (destructor)AccKernel_dealloc,
    .tp_methods = AccKernel_methods,
};

static struct PyModuleDef module = {
    PyModuleDef_HEAD_INIT, "_ckernel",
    "The ACC problem's compiled constraint assembly: AccKernel, a wrapper of the plain C kernel "
    "(lbsc_fmi/problems/acc/kernel.c); CONSTANT_NAMES: the names of its flat constant vector "
    "(AccKernel.constants()), in order.",
    -1, NULL, NULL, NULL, NULL, NULL,
};

PyMODINIT_FUNC PyInit__ckernel(void) {
    if (PyType_Ready(&AccKernelType) < 0) return NULL;
    PyObject *m = PyModule_Create(&module);
    if (m == NULL) return NULL;
    PyObject *names = PyTuple_New(OPS.n_constants);
    if (names == NULL) goto fail;
    for (int i = 0; i < OPS.n_constants; i++) {
        PyObject *name = PyUnicode_FromString(OPS.constant_names[i]);
        if (name == NULL) {
            Py_DECREF(names);
            goto fail;
        }
        PyTuple_SET_ITEM(names, i, name);
    }
    if (PyModule_AddObject(m, "CONSTANT_NAMES", names) < 0) {
        Py_DECREF(names);
        goto fail;
    }
    Py_INCREF(&AccKernelType);
    if (PyModule_AddObject(m, "AccKernel", (PyObject *)&AccKernelType) < 0) {
        Py_DECREF(&AccKernelType);
        goto fail;
    }
    return m;
fail:
    Py_DECREF(m);
    return NULL;
}
