/* Shared by the problems' step kernels' Python wrappers (lbsc_fmi.problems.*._ckernel):
 * reading the per-step arguments (a 1-D float64 buffer or a sequence of numbers), building
 * float tuples, reading the integer indices, and holding a Python reading error back until the
 * plain kernel's init has checked the constants, so a wrapper reports the first error in the
 * order its constructor checked them before the arithmetic moved to kernel.c. Static
 * functions: each kernel is its own extension module, compiled with its own copy. (The plain
 * kernels, kernel.c, include nothing of this: they are built alone into the native FMU.)
 */
#ifndef LBSC_KERNEL_COMMON_H
#define LBSC_KERNEL_COMMON_H
#define PY_SSIZE_T_CLEAN
#include <Python.h>
#include <math.h>
#include <string.h>

static int is_float64_format(const char *format) {
    if (format == NULL) return 1;
    if (strcmp(format, "d") == 0 || strcmp(format, "@d") == 0 || strcmp(format, "=d") == 0)
        return 1;
    {
        const unsigned int one = 1;
        int little = *(const unsigned char *)&one == 1;
        return strcmp(format, little ? "<d" : ">d") == 0;
    }
}

/* Read n doubles (or those at idx[0..k-1] when idx is not NULL) from a 1-D float64 buffer
 * or a sequence of numbers of length n. */
static int read_doubles(PyObject *obj, const char *label, Py_ssize_t n, const Py_ssize_t *idx,
                        int k, double *out) {
    int count = idx ? k : (int)n;
    if (PyObject_CheckBuffer(obj)) {
        Py_buffer view;
        if (PyObject_GetBuffer(obj, &view, PyBUF_STRIDES | PyBUF_FORMAT) < 0) return -1;
        if (view.ndim != 1 || view.itemsize != 8 || !is_float64_format(view.format)) {
            PyErr_Format(PyExc_TypeError, "%s: expected a 1-D float64 buffer", label);
            PyBuffer_Release(&view);
            return -1;
        }
        if (view.shape[0] != n) {
            PyErr_Format(PyExc_ValueError, "%s: expected %zd values, got %zd", label, n,
                         view.shape[0]);
            PyBuffer_Release(&view);
            return -1;
        }
        for (int i = 0; i < count; i++) {
            Py_ssize_t j = idx ? idx[i] : i;
            memcpy(&out[i], (const char *)view.buf + j * view.strides[0], sizeof(double));
        }
        PyBuffer_Release(&view);
        return 0;
    }
    PyObject *seq = PySequence_Fast(obj, label);
    if (seq == NULL) return -1;
    if (PySequence_Fast_GET_SIZE(seq) != n) {
        PyErr_Format(PyExc_ValueError, "%s: expected %zd values, got %zd", label, n,
                     PySequence_Fast_GET_SIZE(seq));
        Py_DECREF(seq);
        return -1;
    }
    PyObject **items = PySequence_Fast_ITEMS(seq);
    for (int i = 0; i < count; i++) {
        double v = PyFloat_AsDouble(items[idx ? idx[i] : i]);
        if (v == -1.0 && PyErr_Occurred()) {
            Py_DECREF(seq);
            return -1;
        }
        out[i] = v;
    }
    Py_DECREF(seq);
    return 0;
}

static int read_scalar_or_one(PyObject *obj, const char *label, double *out) {
    if (PyFloat_Check(obj) || PyLong_Check(obj)) {
        *out = PyFloat_AsDouble(obj);
        return (*out == -1.0 && PyErr_Occurred()) ? -1 : 0;
    }
    return read_doubles(obj, label, 1, NULL, 0, out);
}

static PyObject *float_tuple(const double *values, int n) {
    PyObject *t = PyTuple_New(n);
    if (t == NULL) return NULL;
    for (int i = 0; i < n; i++) {
        PyObject *v = PyFloat_FromDouble(values[i]);
        if (v == NULL) {
            Py_DECREF(t);
            return NULL;
        }
        PyTuple_SET_ITEM(t, i, v);
    }
    return t;
}

static PyObject *rows_of(const double *m, int rows, int cols, int stride) {
    PyObject *t = PyTuple_New(rows);
    if (t == NULL) return NULL;
    for (int i = 0; i < rows; i++) {
        PyObject *r = float_tuple(m + i * stride, cols);
        if (r == NULL) {
            Py_DECREF(t);
            return NULL;
        }
        PyTuple_SET_ITEM(t, i, r);
    }
    return t;
}

/* n ints from the sequence obj into idx (and as doubles into out): -1 with the error set and
 * *failed = the item that failed (-1: the sequence itself or its length). */
static int read_indices(PyObject *obj, int n, const char *not_a_sequence,
                        const char *wrong_length, Py_ssize_t *idx, double *out, int *failed) {
    *failed = -1;
    PyObject *seq = PySequence_Fast(obj, not_a_sequence);
    if (seq == NULL) return -1;
    if (PySequence_Fast_GET_SIZE(seq) != n) {
        PyErr_SetString(PyExc_ValueError, wrong_length);
        Py_DECREF(seq);
        return -1;
    }
    for (int i = 0; i < n; i++) {
        Py_ssize_t j = PyLong_AsSsize_t(PySequence_Fast_GET_ITEM(seq, i));
        if (j == -1 && PyErr_Occurred()) {
            *failed = i;
            Py_DECREF(seq);
            return -1;
        }
        idx[i] = j;
        out[i] = (double)j;
    }
    Py_DECREF(seq);
    return 0;
}

/* A Python reading error held back while init checks what the former constructor checked
 * before that reading; rank: its place in that order (0: none). */
typedef struct {
    int rank;
#if PY_VERSION_HEX >= 0x030C0000
    PyObject *exc;
#else
    PyObject *type, *value, *traceback;
#endif
} held_error;

static void hold_error(held_error *held, int rank) {
    held->rank = rank;
#if PY_VERSION_HEX >= 0x030C0000
    held->exc = PyErr_GetRaisedException();
#else
    PyErr_Fetch(&held->type, &held->value, &held->traceback);
#endif
}

/* The constructor's outcome: init's failure (a ValueError with its message; failed_rank: the
 * place of its check) when it comes before the held error, else the held error; 0 when
 * neither. */
static int constructor_error(held_error *held, int failed, int failed_rank, const char *message) {
    if (failed && (held->rank == 0 || failed_rank < held->rank)) {
#if PY_VERSION_HEX >= 0x030C0000
        if (held->rank) Py_XDECREF(held->exc);
#else
        if (held->rank) Py_XDECREF(held->type), Py_XDECREF(held->value), Py_XDECREF(held->traceback);
#endif
        PyErr_SetString(PyExc_ValueError, message);
        return -1;
    }
    if (held->rank) {
#if PY_VERSION_HEX >= 0x030C0000
        PyErr_SetRaisedException(held->exc);
#else
        PyErr_Restore(held->type, held->value, held->traceback);
#endif
        return -1;
    }
    return 0;
}

#endif
