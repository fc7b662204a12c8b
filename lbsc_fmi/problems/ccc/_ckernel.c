/* The CCC problem's per-step constraint assembly as a Python type
 * (lbsc_fmi.problems.ccc._ckernel): a thin wrapper of the plain C kernel lbsc_ccc_ops
 * (kernel.c, kernel.h), which does all the arithmetic and the constants' checks.
 *
 * CccKernel(...) reads its keywords into the flat constant vector (the order of
 * CONSTANT_NAMES), builds the kernel from it and, per step, reads the arguments and returns
 * tuples:
 *   at(y)                  the nominal model f, g, B, J_f at the outputs y (CccProblem.model)
 *   learning_data(t, u)    model errors (model_error) and GP features (CccProblem.features)
 *   rows(mu, sigma)        Barrier.row for h1, h2 (relative degree 2), then the CLF row
 *   model_parts()          f, g, B, J_f of the last at(y) (for tests)
 *   constants()            the flat constant vector the kernel was built with
 * Errors: a keyword's type or a sequence's length TypeError / ValueError as read here, a
 * value init rejects ValueError with init's message, the first in the order the checks were
 * made before the split (held_error).
 */
#include "../_kernel_common.h"
#include "kernel.h"

#define N LBSC_CCC_N
#define Q LBSC_CCC_Q
#define NB LBSC_CCC_NB
#define NIDX LBSC_CCC_NIDX
#define NC LBSC_CCC_N_CONSTANTS
#define OPS lbsc_ccc_ops

typedef struct {
    PyObject_HEAD
    lbsc_ccc_kernel k;
    double constants[NC];
    Py_ssize_t n_y, idx[NIDX];
    double *y; /* n_y: the picked outputs at their places, for OPS.at */
    int ready;
} CccKernel;

/* The place of a failed check of constant `at` in the constructor's order: the scalars (1),
 * reading the margins (2), the margins (3), reading the indices (4), then per index i its
 * reading (5 + 2 i) and its range (6 + 2 i). */
static int rank_of(int at) {
    if (at >= LBSC_CCC_MARGIN && at < LBSC_CCC_MARGIN + NB) return 3;
    if (at >= LBSC_CCC_INDICES && at < LBSC_CCC_INDICES + NIDX)
        return 6 + 2 * (at - LBSC_CCC_INDICES);
    if (at == LBSC_CCC_N_OUTPUTS) return 4;
    return 1;
}

static int CccKernel_init(CccKernel *self, PyObject *args, PyObject *kwds) {
    static char *kwlist[] = {"mass", "rolling", "drag", "k_b", "k_p", "acc_bounds",
                             "optimal_velocity", "headway_min", "headway_max", "alpha1",
                             "alpha2", "desired_velocity", "clf_rate", "c_delta", "margins",
                             "smoothing", "indices", "n_outputs", NULL};
    double c[NC] = {0.0};
    PyObject *margins, *indices;
    Py_ssize_t n_y, idx[NIDX] = {0};
    double *ov = &c[LBSC_CCC_OPTIMAL_VELOCITY];
    if (!PyArg_ParseTupleAndKeywords(
            args, kwds, "dd(ddd)dd(dd)(ddddd)dddddddOdOn:CccKernel", kwlist, &c[LBSC_CCC_MASS],
            &c[LBSC_CCC_ROLLING], &c[LBSC_CCC_DRAG], &c[LBSC_CCC_DRAG + 1],
            &c[LBSC_CCC_DRAG + 2], &c[LBSC_CCC_K_B], &c[LBSC_CCC_K_P], &c[LBSC_CCC_ACC_BOUNDS],
            &c[LBSC_CCC_ACC_BOUNDS + 1], &ov[0], &ov[1], &ov[2], &ov[3], &ov[4],
            &c[LBSC_CCC_HEADWAY_MIN], &c[LBSC_CCC_HEADWAY_MAX], &c[LBSC_CCC_ALPHA1],
            &c[LBSC_CCC_ALPHA2], &c[LBSC_CCC_DESIRED_VELOCITY], &c[LBSC_CCC_CLF_RATE],
            &c[LBSC_CCC_C_DELTA], &margins, &c[LBSC_CCC_SMOOTHING], &indices, &n_y))
        return -1;
    c[LBSC_CCC_N_OUTPUTS] = (double)n_y;
    held_error held = {0};
    int item;
    if (read_doubles(margins, "margins", NB, NULL, 0, &c[LBSC_CCC_MARGIN]) < 0)
        hold_error(&held, 2);
    else if (read_indices(indices, NIDX, "indices: expected a sequence of 8 ints",
                          "indices: expected the output indices of p2, v2, p3, v3, p4, v4, a3, a4",
                          idx, &c[LBSC_CCC_INDICES], &item) < 0)
        hold_error(&held, item < 0 ? 4 : 5 + 2 * item);
    lbsc_ccc_kernel k;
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

static void CccKernel_dealloc(CccKernel *self) {
    PyMem_Free(self->y);
    Py_TYPE(self)->tp_free((PyObject *)self);
}

static PyObject *CccKernel_at(CccKernel *self, PyObject *y) {
    double picked[NIDX];
    if (self->y == NULL) {
        PyErr_SetString(PyExc_RuntimeError, "CccKernel: not initialized");
        return NULL;
    }
    if (read_doubles(y, "y", self->n_y, self->idx, NIDX, picked) < 0) return NULL;
    for (int i = 0; i < NIDX; i++) self->y[self->idx[i]] = picked[i];
    OPS.at(&self->k, self->y);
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
    double errors[Q], features[Q * LBSC_MAX_FEATURES];
    OPS.learning_data(&self->k, t, u, errors, features);
    PyObject *e = float_tuple(errors, Q);
    PyObject *a = float_tuple(features, OPS.feature_dims[0]);
    PyObject *b = float_tuple(features + LBSC_MAX_FEATURES, OPS.feature_dims[1]);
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
    OPS.rows(&self->k, mu, sigma, A, b, values);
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
    double f[N], g[N], B[N * Q], J[N * N];
    OPS.model_parts(&self->k, f, g, B, J);
    return Py_BuildValue("(NNNN)", float_tuple(f, N), rows_of(g, N, 1, 1), rows_of(B, N, Q, Q),
                         rows_of(J, N, N, N));
}

static PyObject *CccKernel_constants(CccKernel *self, PyObject *Py_UNUSED(ignored)) {
    return float_tuple(self->constants, NC);
}

static PyMethodDef CccKernel_methods[] = {
    {"at", (PyCFunction)CccKernel_at, METH_O, "at(y): the nominal model at the outputs y."},
    {"learning_data", (PyCFunction)(void (*)(void))CccKernel_learning_data, METH_FASTCALL,
     "learning_data(t, u_applied) -> (errors, features) per learned channel."},
    {"rows", (PyCFunction)(void (*)(void))CccKernel_rows, METH_FASTCALL,
     "rows(mu, sigma) -> (A, b, values): rows h1, h2, V."},
    {"model_parts", (PyCFunction)CccKernel_model_parts, METH_NOARGS,
     "model_parts() -> (f, g, B, J_f) of the last at(y), as tuples (for tests)."},
    {"constants", (PyCFunction)CccKernel_constants, METH_NOARGS,
     "constants() -> the flat constant vector (floats, in the order of CONSTANT_NAMES) the "
     "plain C kernel was built with: what a native controller passes to its init."},
    {NULL, NULL, 0, NULL},
};

static PyTypeObject CccKernelType = {
    PyVarObject_HEAD_INIT(NULL, 0)
    .tp_name = "lbsc_fmi.problems.ccc._ckernel.CccKernel",
    .tp_doc = "The CCC problem's per-step model, learning data and QP rows (see "
              "CccProblem.step_kernel); constants(): its flat constant vector.",
    .tp_basicsize = sizeof(CccKernel),
    .tp_flags = Py_TPFLAGS_DEFAULT,
    .tp_new = PyType_GenericNew,
    .tp_init = (initproc)CccKernel_init,
    .tp_dealloc = (destructor)CccKernel_dealloc,
    .tp_methods = CccKernel_methods,
};

static struct PyModuleDef module = {
    PyModuleDef_HEAD_INIT, "_ckernel",
    "The CCC problem's compiled constraint assembly: CccKernel, a wrapper of the plain C kernel "
    "(lbsc_fmi/problems/ccc/kernel.c); CONSTANT_NAMES: the names of its flat constant vector "
    "(CccKernel.constants()), in order.",
    -1, NULL, NULL, NULL, NULL, NULL,
};

PyMODINIT_FUNC PyInit__ckernel(void) {
    if (PyType_Ready(&CccKernelType) < 0) return NULL;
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
    Py_INCREF(&CccKernelType);
    if (PyModule_AddObject(m, "CccKernel", (PyObject *)&CccKernelType) < 0) {
        Py_DECREF(&CccKernelType);
        goto fail;
    }
    return m;
fail:
    Py_DECREF(m);
    return NULL;
}
