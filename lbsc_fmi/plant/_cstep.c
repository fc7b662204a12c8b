/* The plant FMU's per-step FMI calls in one foreign call each (lbsc_fmi.plant._cstep).
 *
 * Why: the Python path (RealPort.write/read, FmuSlave.step) pays a ctypes call, fmpy's Python
 * status check and a few Python frames per FMI call, five FMI calls per co-simulation step.
 * Core.observe() and Core.advance() make the same FMI calls, in the same order, with the same
 * arguments, straight through the FMU's function pointers.
 *
 * What stays in Python: every error message. The values live in the RealPorts' own buffers
 * (given here through the buffer protocol), and the communication clock in FmuSlave's own
 * attributes, so when an FMI call returns Discard/Error/Fatal (status > Warning, as fmpy's
 * check), an output is non-finite, an argument is malformed or the instance was closed, the
 * core calls on_error(code, status, obj) and the Python side raises exactly the exception
 * the Python path raises, built by the same code. on_error must raise.
 *
 * Pure CPython C API, no NumPy C API; C99; no library beyond libm.
 */
#define PY_SSIZE_T_CLEAN
#include <Python.h>

#include <math.h>
#include <stdbool.h>
#include <stdint.h>
#include <string.h>

#include "step_errors.h"

/* FMI 2.0 and 3.0 signatures (fmi2Boolean is int, fmi3Boolean is C bool). */
typedef int (*fmi2SetRealF)(void *, const unsigned int *, size_t, const double *);
typedef int (*fmi2GetRealF)(void *, const unsigned int *, size_t, double *);
typedef int (*fmi2DoStepF)(void *, double, double, int);
typedef int (*fmi3SetFloat64F)(void *, const uint32_t *, size_t, const double *, size_t);
typedef int (*fmi3GetFloat64F)(void *, const uint32_t *, size_t, double *, size_t);
typedef int (*fmi3DoStepF)(void *, double, double, bool, bool *, bool *, bool *, double *);
typedef void (*AnyF)(void); /* a function address, cast to its FMI type at the call */

/* on_error codes: step_errors.h, which fast_io.py reads too */
enum {
#define X(name, value, description) E_##name = value,
    LBSC_STEP_ERRORS(X)
#undef X
};

#define WARNING_STATUS 1 /* statuses above this fail, as fmpy's _call check */

typedef struct {
    uint32_t *refs;
    Py_ssize_t n;
    Py_buffer view; /* the port's float64 values (writable), held for the core's lifetime */
    int has_view;
} Port;

typedef struct {
    PyObject_HEAD
    int version;
    AnyF set_fn, get_fn, step_fn;
    void *component;
    Port exo, u, y;
    PyObject *y_obj;    /* returned by observe(): the outputs array the caller gave */
    PyObject *slave;    /* FmuSlave: its _fmu identity tells that the instance is alive */
    PyObject *fmu;      /* slave._fmu at construction */
    PyObject *on_error; /* callable(code, status, obj) -> raises */
} Core;

static PyObject *s_fmu, *s_time, *s_start, *s_step_size, *s_n_steps, *one;

/* -- helpers ------------------------------------------------------------------------------ */

static uintptr_t address(PyObject *obj, const char *what) {
    unsigned long long a = PyLong_AsUnsignedLongLong(obj);
    if (a == (unsigned long long)-1 && PyErr_Occurred()) return 0;
    if (a == 0 || a > UINTPTR_MAX) {
        PyErr_Format(PyExc_ValueError, "Core: %s is not a valid address", what);
        return 0;
    }
    return (uintptr_t)a;
}

static int port_init(Port *port, PyObject *refs, PyObject *values, const char *name) {
    PyObject *seq = PySequence_Fast(refs, "Core: value references must be a sequence");
    if (seq == NULL) return -1;
    Py_ssize_t n = PySequence_Fast_GET_SIZE(seq);
    port->refs = PyMem_Malloc((size_t)(n > 0 ? n : 1) * sizeof(uint32_t));
    if (port->refs == NULL) { Py_DECREF(seq); PyErr_NoMemory(); return -1; }
    for (Py_ssize_t i = 0; i < n; i++) {
        unsigned long r = PyLong_AsUnsignedLong(PySequence_Fast_GET_ITEM(seq, i));
        if (PyErr_Occurred() || r > UINT32_MAX) {
            Py_DECREF(seq);
            if (!PyErr_Occurred())
                PyErr_Format(PyExc_ValueError, "Core: %s value reference out of range", name);
            return -1;
        }
        port->refs[i] = (uint32_t)r;
    }
    Py_DECREF(seq);
    port->n = n;
    if (PyObject_GetBuffer(values, &port->view, PyBUF_WRITABLE | PyBUF_FORMAT | PyBUF_C_CONTIGUOUS) < 0)
        return -1;
    port->has_view = 1;
    const char *f = port->view.format;
    if (*f == '<' || *f == '=' || *f == '@') f++;
    if (port->view.itemsize != 8 || strcmp(f, "d") != 0 || port->view.len != n * 8) {
        PyErr_Format(PyExc_ValueError,
                     "Core: %s values must be a writable C-contiguous float64 buffer of %zd values",
                     name, n);
        return -1;
    }
    return 0;
}

static void port_free(Port *port) {
    if (port->has_view) PyBuffer_Release(&port->view);
    port->has_view = 0;
    PyMem_Free(port->refs);
    port->refs = NULL;
}

/* Report to on_error, which raises; NULL (with its exception) either way. */
static PyObject *fail(Core *self, int code, long status, PyObject *obj) {
    PyObject *res = PyObject_CallFunction(self->on_error, "ilO", code, status, obj ? obj : Py_None);
    if (res != NULL) {
        Py_DECREF(res);
        PyErr_SetString(PyExc_RuntimeError, "Core: on_error returned instead of raising");
    }
    return NULL;
}

static int alive(Core *self) {
    PyObject *fmu = PyObject_GetAttr(self->slave, s_fmu);
    if (fmu == NULL) return 0;
    Py_DECREF(fmu);
    return fmu == self->fmu;
}

/* Copy a row of port->n numbers into the port's buffer: float64 1-D buffers by memcpy, any
 * other sequence item by item (float(item)). -1 if it is not such a row (error cleared). */
static int copy_row(Port *port, PyObject *row) {
    double *dst = port->view.buf;
    Py_buffer b;
    if (PyObject_GetBuffer(row, &b, PyBUF_FORMAT | PyBUF_C_CONTIGUOUS) == 0) {
        const char *f = b.format;
        if (*f == '<' || *f == '=' || *f == '@') f++;
        int ok = b.ndim == 1 && b.itemsize == 8 && strcmp(f, "d") == 0 && b.len == port->n * 8;
        if (ok) memcpy(dst, b.buf, (size_t)b.len);
        PyBuffer_Release(&b);
        if (ok) return 0;
    } else {
        PyErr_Clear();
    }
    PyObject *seq = PySequence_Fast(row, "");
    if (seq == NULL) { PyErr_Clear(); return -1; }
    if (PySequence_Fast_GET_SIZE(seq) != port->n) { Py_DECREF(seq); return -1; }
    for (Py_ssize_t i = 0; i < port->n; i++) {
        double v = PyFloat_AsDouble(PySequence_Fast_GET_ITEM(seq, i));
        if (v == -1.0 && PyErr_Occurred()) { PyErr_Clear(); Py_DECREF(seq); return -1; }
        dst[i] = v;
    }
    Py_DECREF(seq);
    return 0;
}

static int set_port(Core *self, Port *p) {
    const double *v = p->view.buf;
    size_t n = (size_t)p->n;
    if (self->version == 2) return ((fmi2SetRealF)self->set_fn)(self->component, p->refs, n, v);
    return ((fmi3SetFloat64F)self->set_fn)(self->component, p->refs, n, v, n);
}

static int get_port(Core *self, Port *p) {
    double *v = p->view.buf;
    size_t n = (size_t)p->n;
    if (self->version == 2) return ((fmi2GetRealF)self->get_fn)(self->component, p->refs, n, v);
    return ((fmi3GetFloat64F)self->get_fn)(self->component, p->refs, n, v, n);
}

/* -- the type ----------------------------------------------------------------------------- */

static int Core_init(Core *self, PyObject *args, PyObject *kwds) {
    static char *kw[] = {"version", "set_real", "get_real", "do_step", "component",
                         "exo_refs", "exo_values", "u_refs", "u_values", "y_refs", "y_values",
                         "slave", "on_error", NULL};
    PyObject *set_a, *get_a, *step_a, *comp_a, *er, *ev, *ur, *uv, *yr, *yv, *slave, *on_error;
    if (self->slave != NULL) {
        PyErr_SetString(PyExc_RuntimeError, "Core: already initialized");
        return -1;
    }
    if (!PyArg_ParseTupleAndKeywords(args, kwds, "iOOOOOOOOOOOO", kw, &self->version, &set_a,
                                     &get_a, &step_a, &comp_a, &er, &ev, &ur, &uv, &yr, &yv,
                                     &slave, &on_error))
        return -1;
    if (self->version != 2 && self->version != 3) {
        PyErr_Format(PyExc_ValueError, "Core: version must be 2 or 3, got %d", self->version);
        return -1;
    }
    if (!PyCallable_Check(on_error)) {
        PyErr_SetString(PyExc_TypeError, "Core: on_error must be callable");
        return -1;
    }
    uintptr_t set_p = address(set_a, "set_real"), get_p, step_p, comp_p;
    if (!set_p || !(get_p = address(get_a, "get_real")) || !(step_p = address(step_a, "do_step")) ||
        !(comp_p = address(comp_a, "component")))
        return -1;
    self->set_fn = (AnyF)set_p;
    self->get_fn = (AnyF)get_p;
    self->step_fn = (AnyF)step_p;
    self->component = (void *)comp_p;
    if (port_init(&self->exo, er, ev, "exo") < 0 || port_init(&self->u, ur, uv, "u") < 0 ||
        port_init(&self->y, yr, yv, "y") < 0)
        return -1;
    PyObject *fmu = PyObject_GetAttr(slave, s_fmu);
    if (fmu == NULL) return -1;
    self->fmu = fmu;
    Py_INCREF(yv);
    self->y_obj = yv;
    Py_INCREF(slave);
    self->slave = slave;
    Py_INCREF(on_error);
    self->on_error = on_error;
    return 0;
}

static int Core_traverse(Core *self, visitproc visit, void *arg) {
    Py_VISIT(self->y_obj);
    Py_VISIT(self->slave);
    Py_VISIT(self->fmu);
    Py_VISIT(self->on_error);
    return 0;
}

static int Core_clear(Core *self) {
    Py_CLEAR(self->y_obj);
    Py_CLEAR(self->slave);
    Py_CLEAR(self->fmu);
    Py_CLEAR(self->on_error);
    return 0;
}

static void Core_dealloc(Core *self) {
    PyObject_GC_UnTrack(self);
    port_free(&self->exo);
    port_free(&self->u);
    port_free(&self->y);
    Core_clear(self);
    Py_TYPE(self)->tp_free((PyObject *)self);
}

/* observe(exo_row_or_None, exo_first) -> outputs array */
static PyObject *Core_observe(Core *self, PyObject *const *args, Py_ssize_t nargs) {
    if (nargs != 2) {
        PyErr_Format(PyExc_TypeError, "observe() takes 2 arguments (%zd given)", nargs);
        return NULL;
    }
    if (self->slave == NULL) {
        PyErr_SetString(PyExc_RuntimeError, "Core: not initialized");
        return NULL;
    }
    PyObject *exo = args[0];
    int first = PyObject_IsTrue(args[1]);
    if (first < 0) return NULL;
    int with_exo = exo != Py_None && self->exo.n > 0;
    if (!alive(self)) return PyErr_Occurred() ? NULL : fail(self, E_CLOSED, 0, NULL);
    int st;
    if (with_exo && first) {
        if (copy_row(&self->exo, exo) < 0) return fail(self, E_BAD_EXO, 0, exo);
        if ((st = set_port(self, &self->exo)) > WARNING_STATUS) return fail(self, E_SET_EXO, st, NULL);
    } else if (exo != Py_None && PyObject_Length(exo) != self->exo.n) {
        PyErr_Clear();
        return fail(self, E_BAD_EXO, 0, exo);
    }
    if ((st = get_port(self, &self->y)) > WARNING_STATUS) return fail(self, E_GET_Y, st, NULL);
    const double *y = self->y.view.buf;
    for (Py_ssize_t i = 0; i < self->y.n; i++)
        if (!isfinite(y[i])) return fail(self, E_NONFINITE, 0, NULL);
    if (with_exo && !first) {
        if (copy_row(&self->exo, exo) < 0) return fail(self, E_BAD_EXO, 0, exo);
        if ((st = set_port(self, &self->exo)) > WARNING_STATUS) return fail(self, E_SET_EXO, st, NULL);
    }
    Py_INCREF(self->y_obj);
    return self->y_obj;
}

/* One doStep of size h with FmuSlave's clock (attributes time, _start_time, _step_size,
 * _n_steps), updated with Python arithmetic exactly as FmuSlave.step does. */
static PyObject *do_step(Core *self, PyObject *h) {
    PyObject *t = NULL, *start = NULL, *size = NULL, *n = NULL, *n1 = NULL, *nh = NULL, *t1 = NULL;
    PyObject *result = NULL;
    double hd = PyFloat_AsDouble(h);
    if (hd == -1.0 && PyErr_Occurred()) return NULL;
    if ((t = PyObject_GetAttr(self->slave, s_time)) == NULL) goto done;
    if ((size = PyObject_GetAttr(self->slave, s_step_size)) == NULL) goto done;
    int changed = PyObject_RichCompareBool(h, size, Py_NE);
    if (changed < 0) goto done;
    if (changed) {
        n = PyLong_FromLong(0);
        if (n == NULL || PyObject_SetAttr(self->slave, s_start, t) < 0 ||
            PyObject_SetAttr(self->slave, s_step_size, h) < 0 ||
            PyObject_SetAttr(self->slave, s_n_steps, n) < 0)
            goto done;
        Py_INCREF(t);
        start = t;
    } else if ((start = PyObject_GetAttr(self->slave, s_start)) == NULL ||
               (n = PyObject_GetAttr(self->slave, s_n_steps)) == NULL) {
        goto done;
    }
    double td = PyFloat_AsDouble(t);
    if (td == -1.0 && PyErr_Occurred()) goto done;
    int st;
    if (self->version == 2) {
        st = ((fmi2DoStepF)self->step_fn)(self->component, td, hd, 1);
    } else {
        bool event = false, terminate = false, early = false;
        double last = 0.0;
        st = ((fmi3DoStepF)self->step_fn)(self->component, td, hd, true, &event, &terminate,
                                          &early, &last);
    }
    if (st > WARNING_STATUS) {
        fail(self, E_DO_STEP, st, h);
        goto done;
    }
    if ((n1 = PyNumber_Add(n, one)) == NULL || (nh = PyNumber_Multiply(n1, h)) == NULL ||
        (t1 = PyNumber_Add(start, nh)) == NULL)
        goto done;
    if (PyObject_SetAttr(self->slave, s_n_steps, n1) < 0 ||
        PyObject_SetAttr(self->slave, s_time, t1) < 0)
        goto done;
    Py_INCREF(Py_None);
    result = Py_None;
done:
    Py_XDECREF(t); Py_XDECREF(start); Py_XDECREF(size); Py_XDECREF(n);
    Py_XDECREF(n1); Py_XDECREF(nh); Py_XDECREF(t1);
    return result;
}

/* advance(u_row, h[, exo_row]): [set the exogenous inputs,] set the controlled inputs, doStep */
static PyObject *Core_advance(Core *self, PyObject *const *args, Py_ssize_t nargs) {
    if (nargs != 2 && nargs != 3) {
        PyErr_Format(PyExc_TypeError, "advance() takes 2 or 3 arguments (%zd given)", nargs);
        return NULL;
    }
    if (self->slave == NULL) {
        PyErr_SetString(PyExc_RuntimeError, "Core: not initialized");
        return NULL;
    }
    PyObject *u = args[0], *h = args[1], *exo = nargs == 3 ? args[2] : Py_None;
    if (!alive(self)) return PyErr_Occurred() ? NULL : fail(self, E_CLOSED, 0, NULL);
    int st;
    if (exo != Py_None && self->exo.n > 0) {
        if (copy_row(&self->exo, exo) < 0) return fail(self, E_BAD_EXO, 0, exo);
        if ((st = set_port(self, &self->exo)) > WARNING_STATUS) return fail(self, E_SET_EXO, st, NULL);
    } else if (exo != Py_None && PyObject_Length(exo) != self->exo.n) {
        PyErr_Clear();
        return fail(self, E_BAD_EXO, 0, exo);
    }
    if (copy_row(&self->u, u) < 0) return fail(self, E_BAD_U, 0, u);
    if ((st = set_port(self, &self->u)) > WARNING_STATUS) return fail(self, E_SET_U, st, NULL);
    return do_step(self, h);
}

static PyMethodDef Core_methods[] = {
    {"observe", (PyCFunction)(void (*)(void))Core_observe, METH_FASTCALL,
     "observe(exo_row_or_None, exo_first) -> outputs: set the exogenous inputs before "
     "(exo_first) or after reading the outputs; the outputs array given at construction."},
    {"advance", (PyCFunction)(void (*)(void))Core_advance, METH_FASTCALL,
     "advance(u_row, h[, exo_row]): [set the exogenous inputs,] set the controlled inputs, "
     "doStep(time, h) with the slave's clock."},
    {NULL, NULL, 0, NULL},
};

static PyTypeObject CoreType = {
    PyVarObject_HEAD_INIT(NULL, 0)
    .tp_name = "lbsc_fmi.plant._cstep.Core",
    .tp_basicsize = sizeof(Core),
    .tp_flags = Py_TPFLAGS_DEFAULT | Py_TPFLAGS_HAVE_GC,
    .tp_doc = "One FMU instance's per-step FMI calls (see lbsc_fmi.plant.fast_io).",
    .tp_new = PyType_GenericNew,
    .tp_init = (initproc)Core_init,
    .tp_dealloc = (destructor)Core_dealloc,
    .tp_traverse = (traverseproc)Core_traverse,
    .tp_clear = (inquiry)Core_clear,
    .tp_methods = Core_methods,
};

static struct PyModuleDef module = {
    PyModuleDef_HEAD_INIT, "_cstep",
    "The plant FMU's per-step FMI calls in one foreign call each (see fast_io.py).", -1, NULL,
    NULL, NULL, NULL, NULL,
};

PyMODINIT_FUNC PyInit__cstep(void) {
    if (PyType_Ready(&CoreType) < 0) return NULL;
    s_fmu = PyUnicode_InternFromString("_fmu");
    s_time = PyUnicode_InternFromString("time");
    s_start = PyUnicode_InternFromString("_start_time");
    s_step_size = PyUnicode_InternFromString("_step_size");
    s_n_steps = PyUnicode_InternFromString("_n_steps");
    one = PyLong_FromLong(1);
    if (!s_fmu || !s_time || !s_start || !s_step_size || !s_n_steps || !one) return NULL;
    PyObject *m = PyModule_Create(&module);
    if (m == NULL) return NULL;
    Py_INCREF(&CoreType);
    if (PyModule_AddObject(m, "Core", (PyObject *)&CoreType) < 0) {
        Py_DECREF(&CoreType);
        Py_DECREF(m);
        return NULL;
    }
    /* the codes as compiled, E_<NAME>, for the test that they are the header's */
#define X(name, value, description) \
    if (PyModule_AddIntConstant(m, "E_" #name, E_##name) < 0) { Py_DECREF(m); return NULL; }
    LBSC_STEP_ERRORS(X)
#undef X
    return m;
}
