/* The sliding-window GP's per-step state in C, as a Python type (lbsc_fmi.control.gp._cwindow).
 *
 * Why: the controller calls update_predict once per channel every 20 ms step; the NumPy
 * reference (window.py) spends most of its ~20 us in interpreter and ufunc dispatch, not in
 * arithmetic. The state and the arithmetic are plain C (lbsc_fmi/native/gp_window.c: the same
 * state as SlidingWindowGP and the same operations in the same order, so the results agree
 * with the reference to rounding; the refit is lbsc_fmi/native/gp_refit.c, SciPy's L-BFGS-B
 * algorithm on the same log marginal likelihood), which a native controller links without
 * Python. This file is only the Python API: argument parsing, the results as Python objects,
 * and gp_window's error codes as exceptions (ConfigError, SolverError, MemoryError,
 * RuntimeError: lbsc_window_error_kind) with their messages (lbsc_window_strerror).
 *
 * Reproducible on every CPU: see gp_window.h (no BLAS or LAPACK, detmath's exp and log,
 * -ffp-contract=off).
 */
#define PY_SSIZE_T_CLEAN
#include <Python.h>
#include <structmember.h>
#include <math.h>
#include <string.h>

#include "gp_window.h"
#include "window_codes.h"

static PyObject *ConfigError, *SolverError;

typedef struct {
    PyObject_HEAD
    lbsc_window w;
} Window;

/* ------------------------------------------------------------------ errors and arguments */

/* gp_window's error code as the exception it stands for; NULL. */
static PyObject *set_error(int code) {
    switch (lbsc_window_error_kind(code)) {
    case LBSC_WINDOW_KIND_MEMORY:
        return PyErr_NoMemory();
    case LBSC_WINDOW_KIND_SOLVER:
        PyErr_SetString(SolverError, lbsc_window_strerror(code));
        return NULL;
    case LBSC_WINDOW_KIND_RUNTIME:
        PyErr_SetString(PyExc_RuntimeError, lbsc_window_strerror(code));
        return NULL;
    default:
        PyErr_SetString(ConfigError, lbsc_window_strerror(code));
        return NULL;
    }
}

/* 0 with an error set if Window.__init__ never ran (no buffers yet). */
static int ready(const Window *s) {
    if (s->w.mem) return 1;
    set_error(LBSC_WINDOW_EUNINIT);
    return 0;
}

/* x (a sequence of d numbers) into s->w.xs; 0 ok, -1 error set. */
static int read_x(Window *s, PyObject *x) {
    if (!ready(s)) return -1;
    PyObject *seq = PySequence_Fast(x, "x must be a sequence of numbers");
    if (!seq) return -1;
    Py_ssize_t len = PySequence_Fast_GET_SIZE(seq);
    if (len != s->w.d) {
        PyErr_Format(ConfigError, "x must have shape (%d,), got (%zd,)", s->w.d, len);
        Py_DECREF(seq);
        return -1;
    }
    PyObject **items = PySequence_Fast_ITEMS(seq);
    for (Py_ssize_t k = 0; k < len; k++) {
        double v = PyFloat_AsDouble(items[k]);
        if (v == -1.0 && PyErr_Occurred()) {
            Py_DECREF(seq);
            return -1;
        }
        s->w.xs[k] = v;
    }
    Py_DECREF(seq);
    return 0;
}

/* ------------------------------------------------------------------ the Python type */

static void Window_dealloc(Window *s) {
    lbsc_window_free(&s->w);
    Py_TYPE(s)->tp_free((PyObject *)s);
}

static int Window_init(Window *s, PyObject *args, PyObject *kw) {
    static char *names[] = {"n_features", "window", "refit_every", "refit_min_points", NULL};
    int d, w;
    long long every = 0, min_points = 2;
    if (!PyArg_ParseTupleAndKeywords(args, kw, "ii|LL", names, &d, &w, &every, &min_points))
        return -1;
    lbsc_window fresh;
    int r = lbsc_window_init(&fresh, d, w, every, min_points);
    if (r) {
        set_error(r);
        return -1;
    }
    lbsc_window_free(&s->w); /* a second __init__: the old buffers go once the new exist */
    s->w = fresh;
    return 0;
}

static PyObject *Window_reset(Window *s, PyObject *Py_UNUSED(ignored)) {
    if (!ready(s)) return NULL;
    lbsc_window_reset(&s->w);
    Py_RETURN_NONE;
}

static PyObject *Window_set_hyperparameters(Window *s, PyObject *args) {
    double s2, noise;
    PyObject *ls;
    if (!PyArg_ParseTuple(args, "dOd", &s2, &ls, &noise)) return NULL;
    if (read_x(s, ls) < 0) {
        PyErr_Clear();
        PyErr_Format(ConfigError, "length_scales must be a sequence of %d numbers", s->w.d);
        return NULL;
    }
    int r = lbsc_window_set_hyperparameters(&s->w, s2, s->w.xs, noise);
    if (r) return set_error(r);
    Py_RETURN_NONE;
}

static PyObject *Window_factorize(Window *s, PyObject *Py_UNUSED(ignored)) {
    if (!ready(s)) return NULL;
    int r = lbsc_window_factorize(&s->w);
    if (r) return set_error(r);
    Py_RETURN_NONE;
}

static PyObject *Window_update(Window *s, PyObject *const *args, Py_ssize_t nargs) {
    if (nargs != 2) return PyErr_Format(PyExc_TypeError, "update(x, y) takes 2 arguments");
    if (read_x(s, args[0]) < 0) return NULL;
    double yv = PyFloat_AsDouble(args[1]);
    if (yv == -1.0 && PyErr_Occurred()) return NULL;
    int r = lbsc_window_update(&s->w, s->w.xs, yv);
    return r < 0 ? set_error(r) : PyLong_FromLong(r);
}

static PyObject *pair(double a, double b) {
    PyObject *x = PyFloat_FromDouble(a), *y = PyFloat_FromDouble(b);
    PyObject *t = x && y ? PyTuple_New(2) : NULL;
    if (!t) {
        Py_XDECREF(x);
        Py_XDECREF(y);
        return NULL;
    }
    PyTuple_SET_ITEM(t, 0, x);
    PyTuple_SET_ITEM(t, 1, y);
    return t;
}

static PyObject *Window_update_predict(Window *s, PyObject *const *args, Py_ssize_t nargs) {
    if (nargs != 2) return PyErr_Format(PyExc_TypeError, "update_predict(x, y) takes 2 arguments");
    if (read_x(s, args[0]) < 0) return NULL;
    double yv = PyFloat_AsDouble(args[1]), mean, std;
    if (yv == -1.0 && PyErr_Occurred()) return NULL;
    int r = lbsc_window_update_predict(&s->w, s->w.xs, yv, &mean, &std);
    if (r < 0) return set_error(r);
    if (r == LBSC_WINDOW_REFIT_DUE) Py_RETURN_NONE;
    return pair(mean, std);
}

static PyObject *Window_predict(Window *s, PyObject *x) {
    double mean, std;
    if (read_x(s, x) < 0) return NULL;
    int r = lbsc_window_predict(&s->w, s->w.xs, &mean, &std);
    if (r) return set_error(r);
    return pair(mean, std);
}

/* predict_batch(X: buffer of q*d doubles) -> (means bytes, stds bytes), as
 * SlidingWindowGP.predict_batch (std = sqrt(max(var, 0)); empty window: the prior). */
static PyObject *Window_predict_batch(Window *s, PyObject *arg) {
    Py_buffer buf;
    if (!ready(s)) return NULL;
    if (PyObject_GetBuffer(arg, &buf, PyBUF_C_CONTIGUOUS) < 0) return NULL;
    const int d = s->w.d, n = s->w.n_obs;
    Py_ssize_t q = buf.len / (Py_ssize_t)(d * sizeof(double));
    if (buf.len != q * (Py_ssize_t)(d * sizeof(double))) {
        PyBuffer_Release(&buf);
        return PyErr_Format(ConfigError, "X must hold a multiple of %d doubles", d);
    }
    if (n && !s->w.factored) { /* before allocating, as lbsc_window_predict_batch checks */
        PyBuffer_Release(&buf);
        return set_error(LBSC_WINDOW_ENOFACTOR);
    }
    PyObject *means = PyBytes_FromStringAndSize(NULL, q * (Py_ssize_t)sizeof(double));
    PyObject *stds = PyBytes_FromStringAndSize(NULL, q * (Py_ssize_t)sizeof(double));
    if (!means || !stds) {
        Py_XDECREF(means);
        Py_XDECREF(stds);
        PyBuffer_Release(&buf);
        return NULL;
    }
    int r = lbsc_window_predict_batch(&s->w, buf.buf, (long)q, (double *)PyBytes_AS_STRING(means),
                                      (double *)PyBytes_AS_STRING(stds));
    PyBuffer_Release(&buf);
    if (r) {
        Py_DECREF(means);
        Py_DECREF(stds);
        return set_error(r);
    }
    return Py_BuildValue("NN", means, stds);
}

/* export() -> (X, y) as bytes: the window in slot order (w x d and w doubles; empty slots
 * zero), for the refit and the X_ / y_ attributes. */
static PyObject *Window_export(Window *s, PyObject *Py_UNUSED(ignored)) {
    if (!ready(s)) return NULL;
    return Py_BuildValue("y#y#", (const char *)s->w.X,
                         (Py_ssize_t)(s->w.w * s->w.d * sizeof(double)), (const char *)s->w.y,
                         (Py_ssize_t)(s->w.w * sizeof(double)));
}

/* load(X, y, n_rejected): an empty window filled with the n <= w rows of the buffers
 * (n*d and n doubles), as SlidingWindowGP.fit does after filtering; not factorized (the
 * caller sets the hyper-parameters, which factorizes, or refits). */
static PyObject *Window_load(Window *s, PyObject *args) {
    Py_buffer bx, by;
    long long rejected;
    if (!ready(s) || !PyArg_ParseTuple(args, "y*y*L", &bx, &by, &rejected)) return NULL;
    Py_ssize_t n = by.len / (Py_ssize_t)sizeof(double);
    PyObject *res = NULL;
    if (by.len != n * (Py_ssize_t)sizeof(double) || n > s->w.w ||
        bx.len != n * s->w.d * (Py_ssize_t)sizeof(double)) {
        PyErr_Format(ConfigError, "load: X must hold n*%d and y n <= %d doubles", s->w.d,
                     s->w.w);
    } else {
        int r = lbsc_window_load(&s->w, bx.buf, by.buf, (int)n, rejected);
        res = r ? set_error(r) : Py_NewRef(Py_None);
    }
    PyBuffer_Release(&bx);
    PyBuffer_Release(&by);
    return res;
}

/* refit(bounds, max_iter, time_limit, max_evaluations, max_line_search)
 *   -> (improved, lml_start, lml_end, nit, nfev, status):
 * the reference's refit (WindowParams._optimized_theta, then set_hyperparameters) in C
 * (lbsc_window_refit). bounds: (s2 low, s2 high, length-scale low, high, noise low, high);
 * time_limit <= 0: none. A window of fewer than 2 points is only factorized (improved False,
 * the counts 0). */
static PyObject *Window_refit(Window *s, PyObject *args) {
    double b[6], time_limit;
    lbsc_refit_limits limits;
    if (!ready(s) ||
        !PyArg_ParseTuple(args, "(dddddd)idii", &b[0], &b[1], &b[2], &b[3], &b[4], &b[5],
                          &limits.max_iter, &time_limit, &limits.max_evaluations,
                          &limits.max_line_search))
        return NULL;
    limits.time_limit = time_limit;
    lbsc_refit_info info = {0.0, 0.0, 0, 0, 0, 0};
    int r = lbsc_window_refit(&s->w, b, &limits, &info);
    if (r < 0) return set_error(r);
    return Py_BuildValue("(Nddiii)", PyBool_FromLong(info.improved), info.lml_start,
                         info.lml_end, info.nit, info.nfev, info.status);
}

static PyObject *Window_length_scales(Window *s, void *Py_UNUSED(closure)) {
    if (!ready(s)) return NULL;
    PyObject *t = PyTuple_New(s->w.d);
    if (!t) return NULL;
    for (int k = 0; k < s->w.d; k++) {
        PyObject *v = PyFloat_FromDouble(s->w.ls[k]);
        if (!v) {
            Py_DECREF(t);
            return NULL;
        }
        PyTuple_SET_ITEM(t, k, v);
    }
    return t;
}

static PyGetSetDef Window_getset[] = {
    {"length_scales", (getter)Window_length_scales, NULL, "the current length scales", NULL},
    {NULL, NULL, NULL, NULL, NULL},
};

/* the lbsc_window fields, read (since_refit also written) in place */
#define MEMBER(name, type, flags, doc) {#name, type, offsetof(Window, w.name), flags, doc}
static PyMemberDef Window_members[] = {
    MEMBER(d, T_INT, READONLY, "number of features"),
    MEMBER(w, T_INT, READONLY, "window size"),
    MEMBER(n_obs, T_INT, READONLY, "observations in the window"),
    MEMBER(head, T_INT, READONLY, "slot the next observation goes to"),
    MEMBER(factored, T_INT, READONLY, "1 if L and beta belong to the current window"),
    MEMBER(n_seen, T_LONGLONG, READONLY, "observations accepted since the reset"),
    MEMBER(n_rejected, T_LONGLONG, READONLY, "non-finite observations skipped"),
    MEMBER(n_jittered, T_LONGLONG, READONLY, "factorizations that needed jitter"),
    MEMBER(since_refit, T_LONGLONG, 0, "accepted observations since the last refit"),
    MEMBER(refit_every, T_LONGLONG, READONLY, "refit schedule (0: never)"),
    MEMBER(refit_min_points, T_LONGLONG, READONLY, "fewest observations for a scheduled refit"),
    MEMBER(s2, T_DOUBLE, READONLY, "signal variance"),
    MEMBER(noise, T_DOUBLE, READONLY, "noise variance"),
    MEMBER(prior_std, T_DOUBLE, READONLY, "sqrt(signal variance)"),
    MEMBER(ybar, T_DOUBLE, READONLY, "window mean (the prior mean)"),
    MEMBER(jitter, T_DOUBLE, READONLY, "relative jitter of the latest factorization"),
    {NULL, 0, 0, 0, NULL},
};

static PyMethodDef Window_methods[] = {
    {"reset", (PyCFunction)Window_reset, METH_NOARGS, "empty the window, zero the counters"},
    {"set_hyperparameters", (PyCFunction)Window_set_hyperparameters, METH_VARARGS,
     "set_hyperparameters(s2, length_scales, noise): recompute the Gram matrix, refactorize"},
    {"factorize", (PyCFunction)Window_factorize, METH_NOARGS, "refactorize the window"},
    {"update", (PyCFunction)(void (*)(void))Window_update, METH_FASTCALL,
     "update(x, y) -> ACCEPTED, REJECTED (non-finite) or REFIT_DUE (not factorized)"},
    {"update_predict", (PyCFunction)(void (*)(void))Window_update_predict, METH_FASTCALL,
     "update_predict(x, y) -> (mean, latent std), or None if the refit schedule is due"},
    {"predict", (PyCFunction)Window_predict, METH_O, "predict(x) -> (mean, latent std)"},
    {"predict_batch", (PyCFunction)Window_predict_batch, METH_O,
     "predict_batch(X buffer) -> (means bytes, stds bytes)"},
    {"export", (PyCFunction)Window_export, METH_NOARGS, "export() -> (X, y) bytes, slot order"},
    {"load", (PyCFunction)Window_load, METH_VARARGS, "load(X, y, n_rejected)"},
    {"refit", (PyCFunction)Window_refit, METH_VARARGS,
     "refit(bounds, max_iter, time_limit) -> (improved, lml_start, lml_end, nit, nfev, status)"},
    {NULL, NULL, 0, NULL},
};

static PyTypeObject WindowType = {
    PyVarObject_HEAD_INIT(NULL, 0)
    .tp_name = "lbsc_fmi.control.gp._cwindow.Window",
    .tp_doc = "Window(n_features, window, refit_every=0, refit_min_points=2): the sliding-window "
              "GP state (see compiled.CompiledWindowGP)",
    .tp_basicsize = sizeof(Window),
    .tp_flags = Py_TPFLAGS_DEFAULT,
    .tp_new = PyType_GenericNew,
    .tp_init = (initproc)Window_init,
    .tp_dealloc = (destructor)Window_dealloc,
    .tp_methods = Window_methods,
    .tp_members = Window_members,
    .tp_getset = Window_getset,
};

/* observe_all(windows, features, errors, band, surprise, mu, sigma) -> None or flags tuple:
 * ChannelLearners' whole step in one call: lbsc_window_observe for every channel, mu/sigma
 * written into the lists; None when no channel wants a refit, else every channel's flags (the
 * caller refits those in Python). */
static PyObject *observe_all(PyObject *Py_UNUSED(m), PyObject *const *args, Py_ssize_t nargs) {
    if (nargs != 7) return PyErr_Format(PyExc_TypeError, "observe_all takes 7 arguments");
    PyObject *wins = args[0], *feats = args[1], *errs = args[2], *mus = args[5],
             *sigmas = args[6];
    if (!PyTuple_Check(wins) || !PyList_Check(mus) || !PyList_Check(sigmas))
        return PyErr_Format(PyExc_TypeError, "observe_all: windows tuple, mu/sigma lists");
    Py_ssize_t q = PyTuple_GET_SIZE(wins);
    double band = PyFloat_AsDouble(args[3]);
    if (band == -1.0 && PyErr_Occurred()) return NULL;
    int surprise = PyObject_IsTrue(args[4]);
    if (surprise < 0) return NULL;
    if (PyObject_Length(feats) != q || PyObject_Length(errs) != q ||
        PyList_GET_SIZE(mus) != q || PyList_GET_SIZE(sigmas) != q) {
        if (!PyErr_Occurred())
            PyErr_Format(ConfigError, "observe_all: features, errors, mu, sigma need %zd entries",
                         q);
        return NULL;
    }
    int any = 0, flags[q > 0 ? q : 1];
    for (Py_ssize_t j = 0; j < q; j++) {
        Window *s = (Window *)PyTuple_GET_ITEM(wins, j);
        if (!PyObject_TypeCheck((PyObject *)s, &WindowType))
            return PyErr_Format(PyExc_TypeError, "observe_all: windows must be Window objects");
        PyObject *x = PySequence_GetItem(feats, j), *e = PySequence_GetItem(errs, j);
        int bad = !x || !e || read_x(s, x) < 0;
        double yv = bad ? 0.0 : PyFloat_AsDouble(e), mu = NAN, sigma = NAN;
        Py_XDECREF(x);
        Py_XDECREF(e);
        if (bad || (yv == -1.0 && PyErr_Occurred())) return NULL;
        flags[j] = lbsc_window_observe(&s->w, s->w.xs, yv, band, surprise, &mu, &sigma);
        if (flags[j] < 0) return set_error(flags[j]);
        any |= flags[j];
        PyObject *a = PyFloat_FromDouble(mu), *b = PyFloat_FromDouble(sigma);
        if (!a || !b) {
            Py_XDECREF(a);
            Py_XDECREF(b);
            return NULL;
        }
        PyList_SetItem(mus, j, a);
        PyList_SetItem(sigmas, j, b);
    }
    if (!any) Py_RETURN_NONE;
    PyObject *t = PyTuple_New(q);
    if (!t) return NULL;
    for (Py_ssize_t j = 0; j < q; j++) PyTuple_SET_ITEM(t, j, PyLong_FromLong(flags[j]));
    return t;
}

static PyMethodDef module_methods[] = {
    {"observe_all", (PyCFunction)(void (*)(void))observe_all, METH_FASTCALL,
     "observe_all(windows, features, errors, band, surprise, mu, sigma) -> None | flags"},
    {NULL, NULL, 0, NULL},
};

static struct PyModuleDef module = {
    PyModuleDef_HEAD_INIT, "_cwindow",
    "The sliding-window GP's per-step core in C (see lbsc_fmi.control.gp.compiled).", -1,
    module_methods, NULL, NULL, NULL, NULL,
};

PyMODINIT_FUNC PyInit__cwindow(void) {
    PyObject *errors = PyImport_ImportModule("lbsc_fmi.errors");
    if (!errors) return NULL;
    ConfigError = PyObject_GetAttrString(errors, "ConfigError");
    SolverError = PyObject_GetAttrString(errors, "SolverError");
    Py_DECREF(errors);
    if (!ConfigError || !SolverError || PyType_Ready(&WindowType) < 0) return NULL;
    PyObject *m = PyModule_Create(&module);
    if (!m) return NULL;
    if (PyModule_AddObjectRef(m, "Window", (PyObject *)&WindowType) < 0) {
        Py_DECREF(m);
        return NULL;
    }
    /* the codes as compiled, for the test that they are the header's */
#define X(name, value, description)                                         \
    if (PyModule_AddIntConstant(m, "UPDATE_" #name, LBSC_WINDOW_##name) < 0) { \
        Py_DECREF(m);                                                          \
        return NULL;                                                           \
    }
    LBSC_GP_UPDATES(X)
#undef X
#define X(name, value, description)                                              \
    if (PyModule_AddIntConstant(m, "REFIT_" #name, LBSC_WINDOW_REFIT_##name) < 0) { \
        Py_DECREF(m);                                                               \
        return NULL;                                                                \
    }
    LBSC_GP_REFIT_FLAGS(X)
#undef X
    return m;
}
