/* lbsc_fmi._cdetmath: the deterministic elementary functions of lbsc_fmi/native/detmath.c for
 * Python (lbsc_fmi.numerics), scalar and over float64 buffers. Python's math module and NumPy
 * call the platform's libm or their own SIMD loops, whose last bits differ between CPUs; the
 * scenario signals, the QP's level structure and the monitors use these instead, so the same
 * scenario gives the same numbers everywhere. */
#define PY_SSIZE_T_CLEAN
#include <Python.h>
#include <string.h>

#include "detmath.h"

typedef double (*unary_fn)(double);

static PyObject *scalar(PyObject *arg, unary_fn f) {
    double x = PyFloat_AsDouble(arg);
    if (x == -1.0 && PyErr_Occurred()) return NULL;
    return PyFloat_FromDouble(f(x));
}

/* f over a C-contiguous buffer of doubles, into a new bytes object of the same length. */
static PyObject *array(PyObject *arg, unary_fn f) {
    Py_buffer in;
    if (PyObject_GetBuffer(arg, &in, PyBUF_C_CONTIGUOUS | PyBUF_FORMAT) < 0) return NULL;
    if (in.itemsize != sizeof(double) || (in.format && strcmp(in.format, "d") != 0)) {
        PyBuffer_Release(&in);
        PyErr_SetString(PyExc_TypeError, "expected a contiguous buffer of float64");
        return NULL;
    }
    Py_ssize_t n = in.len / (Py_ssize_t)sizeof(double);
    PyObject *out = PyBytes_FromStringAndSize(NULL, in.len);
    if (out) {
        const double *x = in.buf;
        double *y = (double *)PyBytes_AS_STRING(out);
        for (Py_ssize_t i = 0; i < n; i++) y[i] = f(x[i]);
    }
    PyBuffer_Release(&in);
    return out;
}

#define UNARY(name)                                                                            \
    static PyObject *py_##name(PyObject *Py_UNUSED(m), PyObject *x) {                          \
        return scalar(x, lbsc_##name);                                                          \
    }                                                                                          \
    static PyObject *py_##name##_array(PyObject *Py_UNUSED(m), PyObject *x) {                  \
        return array(x, lbsc_##name);                                                           \
    }

UNARY(exp)
UNARY(log)
UNARY(log1p)
UNARY(sin)
UNARY(cos)

#define METHODS(name)                                                                          \
    {#name, py_##name, METH_O, #name "(x): deterministic (detmath.c)"},                        \
    {#name "_array", py_##name##_array, METH_O, #name "_array(float64 buffer) -> bytes"}

static PyMethodDef methods[] = {
    METHODS(exp), METHODS(log), METHODS(log1p), METHODS(sin), METHODS(cos),
    {NULL, NULL, 0, NULL},
};

static struct PyModuleDef module = {
    PyModuleDef_HEAD_INIT, "_cdetmath",
    "Deterministic exp, log, log1p, sin, cos (lbsc_fmi/native/detmath.c); see lbsc_fmi.numerics.",
    -1, methods, NULL, NULL, NULL, NULL,
};

PyMODINIT_FUNC PyInit__cdetmath(void) { return PyModule_Create(&module); }
