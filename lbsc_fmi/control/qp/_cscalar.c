/* _cscalar: the scalar (m = 1) lexicographic priority QP in C, the compiled core's per-step QP.
 *
 * The solver is plain C (lbsc_fmi/native/scalar_qp.c: a port of PriorityQP._solve_scalar with
 * scalar_exact=True, to the bit); this module is its Python wrapper: the arguments converted
 * and checked in the order and with the messages of the reference, the result as a tuple.
 *
 * ScalarQP(**data) holds a ScaledQP's scalars and per-group weights, log(2 K) and priorities;
 * ScalarQP.solve(al, bl, counts, u_ref) takes the rows flat (al: slopes in u, bl: constants,
 * counts: rows per group) and the call's reference input u_ref (optional, 0), and returns
 * (u, slacks, objective, n_levels, fast_path, traded) for status "optimal" with n_solves 0,
 * or None ("not handled") where the reference leaves the closed form: non-finite data, sums
 * that overflow, a group of more than MAX_ROWS rows, a traded group past bit 63 of the mask.
 * The Python wrapper (compiled.py) then runs the reference path for that call. Bad counts,
 * rows or u_ref raise the error type given at construction (ConfigError), naming the
 * argument.
 *
 * build_fields(weights, priorities, u_min, u_max, H, rel_accuracy): the numbers
 * lbsc_scalar_qp_build derives (the m = 1 ScaledQP.build in C), for the tests.
 */
#define PY_SSIZE_T_CLEAN
#include <Python.h>
#include <limits.h>
#include <math.h>
#include <stdlib.h>

#include "scalar_qp.h"

typedef struct {
    PyObject_HEAD
    lbsc_scalar_qp *qp;
    Py_ssize_t ng;
    PyObject *err;
    long *counts;    /* ng: the call's row counts */
    double *slacks;  /* ng: the result's slacks */
    double *buf;     /* the call's rows, al then bl, grown as needed */
    size_t cap;
} ScalarQP;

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
static int read_u_ref(ScalarQP *s, PyObject *const *args, Py_ssize_t nargs, double *u_ref)
{
    double q0;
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
    if (lbsc_scalar_qp_linear0(s->qp, *u_ref, &q0, NULL, 0) != LBSC_SCALAR_OK) {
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
    double u_ref;
    if (read_u_ref(s, args, nargs, &u_ref) < 0) return NULL;
    PyObject *fa = NULL, *fb = NULL, *fc = PySequence_Fast(args[2], "counts"), *res = NULL;
    if (fc == NULL || PySequence_Fast_GET_SIZE(fc) != s->ng) {
        counts_error(s, args[2]);
        goto out;
    }
    for (Py_ssize_t g = 0; g < s->ng; g++) {
        Py_ssize_t k = PyNumber_AsSsize_t(PySequence_Fast_GET_ITEM(fc, g), NULL);
        if ((k == -1 && PyErr_Occurred()) || k < 0) {
            counts_error(s, args[2]);
            goto out;
        }
        s->counts[g] = k > LONG_MAX ? LONG_MAX : (long)k;
    }
    long nrows;
    int rc = lbsc_scalar_qp_layout(s->qp, s->counts, &nrows, NULL, 0);
    if (rc < 0) { /* checked above */
        counts_error(s, args[2]);
        goto out;
    }
    Py_ssize_t n = (Py_ssize_t)nrows;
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
    if (rc == LBSC_SCALAR_UNHANDLED) { /* not for the closed form's buffers */
        res = Py_NewRef(Py_None);
        goto out;
    }
    size_t need = 2 * (size_t)n;
    if (need > s->cap) {
        double *nb = (double *)realloc(s->buf, need * sizeof(double));
        if (nb == NULL) {
            PyErr_NoMemory();
            goto out;
        }
        s->buf = nb, s->cap = need;
    }
    double *a = s->buf, *b = a + n;
    if (read_reals(s, fa, "al", a) < 0 || read_reals(s, fb, "bl", b) < 0) goto out;
    lbsc_scalar_result r;
    char msg[256];
    rc = lbsc_scalar_qp_solve(s->qp, a, b, s->counts, u_ref, &r, s->slacks, msg, sizeof msg);
    if (rc == LBSC_SCALAR_UNHANDLED) {
        res = Py_NewRef(Py_None);
    } else if (rc == LBSC_SCALAR_ENOMEM) {
        PyErr_NoMemory();
    } else if (rc != LBSC_SCALAR_OK) { /* checked above */
        PyErr_SetString(s->err, msg);
    } else {
        PyObject *slacks = PyTuple_New(s->ng), *f;
        if (slacks == NULL) goto out;
        for (Py_ssize_t g = 0; g < s->ng; g++) {
            if ((f = PyFloat_FromDouble(s->slacks[g])) == NULL) {
                Py_DECREF(slacks);
                goto out;
            }
            PyTuple_SET_ITEM(slacks, g, f);
        }
        res = Py_BuildValue("(dNdiOK)", r.u, slacks, r.objective, r.n_levels,
                            r.fast_path ? Py_True : Py_False, r.traded);
    }
out:
    Py_XDECREF(fa), Py_XDECREF(fb), Py_XDECREF(fc);
    return res;
}

/* ------------------------------------------------------------------ the type */

static void ScalarQP_dealloc(ScalarQP *s)
{
    lbsc_scalar_qp_free(s->qp);
    PyMem_Free(s->counts), PyMem_Free(s->slacks);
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
    if (ng > LBSC_SCALAR_MAX_GROUPS) return PyErr_Format(PyExc_ValueError, "weights: too many groups");
    ScalarQP *s = (ScalarQP *)type->tp_alloc(type, 0);
    if (s == NULL) return NULL;
    s->ng = ng;
    s->err = Py_NewRef(err);
    size_t m = (size_t)ng + 2;
    double *w = PyMem_Calloc(2 * m, sizeof(double)), *l2k = w + m;
    long *pr = prio != Py_None ? PyMem_Calloc(m, sizeof(long)) : NULL;
    s->counts = PyMem_Calloc(m, sizeof(long));
    s->slacks = PyMem_Calloc(m, sizeof(double));
    if (!w || (prio != Py_None && !pr) || !s->counts || !s->slacks) {
        PyMem_Free(w), PyMem_Free(pr);
        Py_DECREF(s);
        return PyErr_NoMemory();
    }
    if (read_values(weights, ng, w, NULL, "weights") < 0 ||
        read_values(log_2k, ng, l2k, NULL, "log_2k") < 0 ||
        (prio != Py_None && read_values(prio, ng, NULL, pr, "priorities") < 0)) {
        PyMem_Free(w), PyMem_Free(pr);
        Py_DECREF(s);
        return NULL;
    }
    s->qp = lbsc_scalar_qp_new((int)ng, w, l2k, pr, D0, mid0, has_mid, lo0, hi0, h_scalar, thr,
                               lhh, lhl, rel, h_hi, vh0);
    PyMem_Free(w), PyMem_Free(pr);
    if (s->qp == NULL) {
        Py_DECREF(s);
        return PyErr_NoMemory();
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

/* ------------------------------------------------------------------ build_fields */

/* lbsc_fmi.errors.ConfigError (a ValueError), or ValueError if it cannot be imported. */
static PyObject *config_error(void)
{
    PyObject *mod = PyImport_ImportModule("lbsc_fmi.errors"), *e = NULL;
    if (mod != NULL) {
        e = PyObject_GetAttrString(mod, "ConfigError");
        Py_DECREF(mod);
    }
    if (e == NULL) {
        PyErr_Clear();
        e = Py_NewRef(PyExc_ValueError);
    }
    return e;
}

static PyObject *config_error_format(const char *fmt, ...)
{
    PyObject *e = config_error(), *msg;
    va_list ap;
    va_start(ap, fmt);
    msg = PyUnicode_FromFormatV(fmt, ap);
    va_end(ap);
    if (msg != NULL) {
        PyErr_SetObject(e, msg);
        Py_DECREF(msg);
    }
    Py_DECREF(e);
    return NULL;
}

static PyObject *tuple_of(const double *x, int n)
{
    PyObject *t = PyTuple_New(n), *f;
    for (int i = 0; t != NULL && i < n; i++) {
        if ((f = PyFloat_FromDouble(x[i])) == NULL) {
            Py_CLEAR(t);
            break;
        }
        PyTuple_SET_ITEM(t, i, f);
    }
    return t;
}

PyDoc_STRVAR(build_fields_doc,
"build_fields(weights, priorities, u_min, u_max, H, rel_accuracy) -> dict\n\n"
"The numbers lbsc_scalar_qp_build (the m = 1 ScaledQP.build in C) derives: D0, mid0,\n"
"has_mid, lo0, hi0, h_scalar, fast_threshold, log_h_hi, log_h_lo, h_hi, vh0, log_2k and\n"
"weights. Bad input raises ConfigError naming the argument.");

static PyObject *build_fields(PyObject *Py_UNUSED(mod), PyObject *args, PyObject *kwds)
{
    static char *kwlist[] = {"weights", "priorities", "u_min", "u_max", "H", "rel_accuracy",
                             NULL};
    PyObject *weights, *prio, *fw = NULL, *fp = NULL, *res = NULL;
    double u_min, u_max, H, rel;
    if (!PyArg_ParseTupleAndKeywords(args, kwds, "OOdddd", kwlist, &weights, &prio, &u_min,
                                     &u_max, &H, &rel))
        return NULL;
    if ((fw = PySequence_Fast(weights, "")) == NULL) {
        PyErr_Clear();
        return config_error_format("groups must be (name, weight) pairs, got %R", weights);
    }
    Py_ssize_t ng = PySequence_Fast_GET_SIZE(fw);
    double *w = NULL;
    long *pr = NULL;
    if (ng > LBSC_SCALAR_MAX_GROUPS) {
        config_error_format("groups: too many groups (%zd)", ng);
        goto out;
    }
    w = PyMem_Calloc((size_t)ng + 1, sizeof(double));
    pr = PyMem_Calloc((size_t)ng + 1, sizeof(long));
    if (w == NULL || pr == NULL) {
        PyErr_NoMemory();
        goto out;
    }
    for (Py_ssize_t j = 0; j < ng; j++) {
        PyObject *o = PySequence_Fast_GET_ITEM(fw, j);
        if ((w[j] = PyFloat_AsDouble(o)) == -1.0 && PyErr_Occurred()) {
            PyErr_Clear();
            config_error_format("groups: weight %zd must be a number, got %R", j, o);
            goto out;
        }
    }
    if (prio != Py_None) {
        int ok = (fp = PySequence_Fast(prio, "")) != NULL && PySequence_Fast_GET_SIZE(fp) == ng;
        for (Py_ssize_t j = 0; ok && j < ng; j++) {
            PyObject *o = PySequence_Fast_GET_ITEM(fp, j);
            ok = PyLong_Check(o) && !PyBool_Check(o);
            ok = ok && !((pr[j] = PyLong_AsLong(o)) == -1 && PyErr_Occurred());
        }
        if (!ok) {
            PyErr_Clear();
            config_error_format("priorities must be one integer >= 0 per group (%zd), got %R",
                                ng, prio);
            goto out;
        }
    }
    char msg[256];
    lbsc_scalar_qp *qp = lbsc_scalar_qp_build((int)ng, w, prio != Py_None ? pr : NULL, u_min,
                                              u_max, H, rel, msg, sizeof msg);
    if (qp == NULL) {
        config_error_format("%s", msg);
        goto out;
    }
    PyObject *lk = tuple_of(qp->log_2k, qp->ng), *wt = tuple_of(qp->weights, qp->ng);
    if (lk != NULL && wt != NULL)
        res = Py_BuildValue("{sdsdsOsdsdsdsdsdsdsdsdsOsO}", "D0", qp->D0, "mid0", qp->mid0,
                            "has_mid", qp->has_mid ? Py_True : Py_False, "lo0", qp->lo0, "hi0",
                            qp->hi0, "h_scalar", qp->h_scalar, "fast_threshold",
                            qp->fast_threshold, "log_h_hi", qp->log_h_hi, "log_h_lo",
                            qp->log_h_lo, "h_hi", qp->h_hi, "vh0", qp->vh0, "log_2k", lk,
                            "weights", wt);
    Py_XDECREF(lk), Py_XDECREF(wt);
    lbsc_scalar_qp_free(qp);
out:
    PyMem_Free(w), PyMem_Free(pr);
    Py_XDECREF(fw), Py_XDECREF(fp);
    return res;
}

static PyMethodDef module_methods[] = {
    {"build_fields", (PyCFunction)(void (*)(void))build_fields, METH_VARARGS | METH_KEYWORDS,
     build_fields_doc},
    {NULL, NULL, 0, NULL},
};

static struct PyModuleDef module = {
    PyModuleDef_HEAD_INIT,
    .m_name = "_cscalar",
    .m_doc = "The scalar lexicographic priority QP (PriorityQP, m = 1) in C; see compiled.py.",
    .m_size = -1,
    .m_methods = module_methods,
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
