/* A problem's step kernel loaded at run time (lbsc_fmi.problems._loaded_kernel): one generic
 * Python wrapper of any plain C kernel (problem_kernel.h's contract) compiled into a shared
 * library that exports
 *
 *     const lbsc_problem_ops *lbsc_problem_ops_of_library(void);
 *
 * (a user problem's generated kernel). LoadedKernel(path, constants) opens the library
 * (dlopen(RTLD_NOW | RTLD_LOCAL); LoadLibraryW on Windows), keeps it open for the object's
 * life, builds the kernel (ops->size bytes) from the flat constant vector and, per step, has
 * the built-in wrappers' methods (lbsc_fmi/problems/<name>/_ckernel.c), sized from the ops at
 * run time:
 *   at(y)                  the nominal model at all n_outputs measured outputs y
 *   learning_data(t, u)    (errors, (features of channel 0, ..., of channel q - 1))
 *   rows(mu, sigma)        (A, b, values): nb barrier rows, then the CLF row
 *   model_parts()          (f, g rows of 1, B rows of q, J_f rows of n) of the last at(y)
 *   constants()            the flat constant vector the kernel was built with
 * and the read-only attributes name, constant_names, n_outputs, n_state, n_channels,
 * n_barriers. Errors: the library or its symbol OSError (naming the path, the loader's text,
 * the symbol), ops out of the contract's bounds ValueError, the constants' length ValueError
 * (naming the expected length and the problem), a value init rejects ValueError with init's
 * message, a step method before at(y) RuntimeError.
 */
/* The wrappers' shared readers; the index reading and the held error are the built-in
 * constructors' and unused here. */
#if defined(__GNUC__)
#pragma GCC diagnostic push
#pragma GCC diagnostic ignored "-Wunused-function"
#endif
#include "_kernel_common.h"
#if defined(__GNUC__)
#pragma GCC diagnostic pop
#endif
#include "problem_kernel.h"

#ifdef _WIN32
#include <windows.h>
typedef HMODULE lib_handle;
#else
#include <dlfcn.h>
typedef void *lib_handle;
#endif

#define SYMBOL "lbsc_problem_ops_of_library"
/* Bounds on the sizes a library may declare (the scratch is malloc'd from them). */
#define MAX_DIM 1024
#define MAX_CONSTANTS 65536

typedef const lbsc_problem_ops *(*ops_of_library)(void);

typedef struct {
    PyObject_HEAD
    lib_handle lib;
    const lbsc_problem_ops *ops;
    void *k;           /* ops->size bytes */
    double *constants; /* n_constants */
    double *y;         /* n_outputs, for ops->at */
    double *scratch;   /* the per-step buffers below, one block */
    double *errors, *features, *mu, *sigma, *A, *b, *values, *f, *g, *B, *J;
    int ready;
} LoadedKernel;

static void close_library(lib_handle lib) {
    if (lib == NULL) return;
#ifdef _WIN32
    FreeLibrary(lib);
#else
    dlclose(lib);
#endif
}

/* Open the library at `path` (a str) and find SYMBOL: NULL with OSError set on failure. */
static lib_handle open_library(PyObject *path, ops_of_library *fn) {
#ifdef _WIN32
    wchar_t *wide = PyUnicode_AsWideCharString(path, NULL);
    if (wide == NULL) return NULL;
    HMODULE lib = LoadLibraryW(wide);
    PyMem_Free(wide);
    if (lib == NULL) {
        PyErr_Format(PyExc_OSError, "LoadedKernel: cannot load %U: Windows error %lu", path,
                     (unsigned long)GetLastError());
        return NULL;
    }
    FARPROC sym = GetProcAddress(lib, SYMBOL);
    if (sym == NULL) {
        PyErr_Format(PyExc_OSError,
                     "LoadedKernel: %U does not export " SYMBOL ": Windows error %lu", path,
                     (unsigned long)GetLastError());
        FreeLibrary(lib);
        return NULL;
    }
    *fn = (ops_of_library)(void (*)(void))sym;
    return lib;
#else
    PyObject *bytes = PyUnicode_EncodeFSDefault(path);
    if (bytes == NULL) return NULL;
    void *lib = dlopen(PyBytes_AS_STRING(bytes), RTLD_NOW | RTLD_LOCAL);
    Py_DECREF(bytes);
    if (lib == NULL) {
        const char *why = dlerror();
        PyErr_Format(PyExc_OSError, "LoadedKernel: cannot load %U: %s", path,
                     why ? why : "unknown error");
        return NULL;
    }
    dlerror(); /* clear */
    void *sym = dlsym(lib, SYMBOL);
    if (sym == NULL) {
        const char *why = dlerror();
        PyErr_Format(PyExc_OSError, "LoadedKernel: %U does not export " SYMBOL ": %s", path,
                     why ? why : "the symbol is NULL");
        dlclose(lib);
        return NULL;
    }
    *fn = (ops_of_library)sym;
    return lib;
#endif
}

static int bad_ops(PyObject *path, const char *why) {
    PyErr_Format(PyExc_ValueError, "LoadedKernel: %U: " SYMBOL "() gave ops %s", path, why);
    return -1;
}

/* The ops within the contract and the bounds the scratch is sized by. */
static int check_ops(PyObject *path, const lbsc_problem_ops *ops) {
    if (ops == NULL) return bad_ops(path, "NULL");
    if (ops->name == NULL) return bad_ops(path, "without a name");
    if (ops->size == 0) return bad_ops(path, "of size 0");
    if (!ops->init || !ops->at || !ops->learning_data || !ops->rows || !ops->model_parts)
        return bad_ops(path, "with a NULL function");
    if (ops->n_outputs < 1 || ops->n_outputs > MAX_DIM || ops->n_state < 1 ||
        ops->n_state > MAX_DIM || ops->n_channels < 0 || ops->n_channels > MAX_DIM ||
        ops->n_barriers < 0 || ops->n_barriers > MAX_DIM)
        return bad_ops(path, "with a size out of bounds (n_outputs, n_state >= 1; all <= 1024)");
    if (ops->n_channels > 0 && ops->feature_dims == NULL)
        return bad_ops(path, "without feature_dims");
    for (int j = 0; j < ops->n_channels; j++)
        if (ops->feature_dims[j] < 1 || ops->feature_dims[j] > LBSC_MAX_FEATURES)
            return bad_ops(path, "with a feature dimension out of 1 .. LBSC_MAX_FEATURES");
    if (ops->n_constants < 0 || ops->n_constants > MAX_CONSTANTS)
        return bad_ops(path, "with n_constants out of bounds");
    if (ops->n_constants > 0 && ops->constant_names == NULL)
        return bad_ops(path, "without constant_names");
    for (int i = 0; i < ops->n_constants; i++)
        if (ops->constant_names[i] == NULL) return bad_ops(path, "with a NULL constant name");
    return 0;
}

/* Release what the object holds: the kernel memory first, then the library. */
static void release(LoadedKernel *self) {
    PyMem_Free(self->k);
    PyMem_Free(self->constants);
    PyMem_Free(self->y);
    PyMem_Free(self->scratch);
    self->k = NULL, self->constants = NULL, self->y = NULL, self->scratch = NULL;
    self->ops = NULL;
    self->ready = 0;
    close_library(self->lib);
    self->lib = NULL;
}

static int LoadedKernel_init(LoadedKernel *self, PyObject *args, PyObject *kwds) {
    static char *kwlist[] = {"path", "constants", NULL};
    PyObject *path = NULL, *values;
    if (!PyArg_ParseTupleAndKeywords(args, kwds, "O&O:LoadedKernel", kwlist,
                                     PyUnicode_FSDecoder, &path, &values))
        return -1;
    LoadedKernel made;
    memset(&made, 0, sizeof made);
    ops_of_library fn = NULL;
    made.lib = open_library(path, &fn);
    if (made.lib == NULL) goto fail;
    const lbsc_problem_ops *ops = fn();
    if (check_ops(path, ops) < 0) goto fail;
    made.ops = ops;
    Py_ssize_t nc = ops->n_constants, given = PyObject_Length(values);
    if (given < 0) {
        if (PyErr_ExceptionMatches(PyExc_TypeError)) {
            PyErr_Clear();
            PyErr_Format(PyExc_TypeError,
                         "LoadedKernel: constants: expected a sequence of %zd floats", nc);
        }
        goto fail;
    }
    if (given != nc) {
        PyErr_Format(PyExc_ValueError,
                     "LoadedKernel: problem %s takes %zd constants, got %zd", ops->name, nc,
                     given);
        goto fail;
    }
    made.constants = PyMem_Calloc((size_t)(nc > 0 ? nc : 1), sizeof(double));
    if (made.constants == NULL) {
        PyErr_NoMemory();
        goto fail;
    }
    if (read_doubles(values, "constants", nc, NULL, 0, made.constants) < 0) goto fail;
    made.k = PyMem_Calloc(1, ops->size);
    if (made.k == NULL) {
        PyErr_NoMemory();
        goto fail;
    }
    char err[256] = "";
    if (ops->init(made.k, made.constants, err, sizeof err) != 0) {
        err[sizeof err - 1] = '\0';
        if (err[0])
            PyErr_SetString(PyExc_ValueError, err);
        else
            PyErr_Format(PyExc_ValueError, "LoadedKernel: problem %s rejected its constants",
                         ops->name);
        goto fail;
    }
    size_t n = (size_t)ops->n_state, q = (size_t)ops->n_channels;
    size_t rows = (size_t)ops->n_barriers + 1;
    size_t total = q + q * LBSC_MAX_FEATURES + 2 * q + 3 * rows + 2 * n + n * q + n * n;
    made.y = PyMem_Calloc((size_t)ops->n_outputs, sizeof(double));
    made.scratch = PyMem_Calloc(total, sizeof(double));
    if (made.y == NULL || made.scratch == NULL) {
        PyErr_NoMemory();
        goto fail;
    }
    double *p = made.scratch;
    made.errors = p, p += q;
    made.features = p, p += q * LBSC_MAX_FEATURES;
    made.mu = p, p += q;
    made.sigma = p, p += q;
    made.A = p, p += rows;
    made.b = p, p += rows;
    made.values = p, p += rows;
    made.f = p, p += n;
    made.g = p, p += n;
    made.B = p, p += n * q;
    made.J = p;
    Py_DECREF(path);
    release(self); /* a second __init__: the former kernel, then its library */
    made.ready = 0;
    memcpy((char *)self + offsetof(LoadedKernel, lib), (char *)&made + offsetof(LoadedKernel, lib),
           sizeof(LoadedKernel) - offsetof(LoadedKernel, lib));
    return 0;
fail:
    Py_DECREF(path);
    release(&made);
    return -1;
}

static void LoadedKernel_dealloc(LoadedKernel *self) {
    release(self);
    Py_TYPE(self)->tp_free((PyObject *)self);
}

static int require_init(const LoadedKernel *self) {
    if (self->ops == NULL) {
        PyErr_SetString(PyExc_RuntimeError, "LoadedKernel: not initialized");
        return -1;
    }
    return 0;
}

static int require_ready(const LoadedKernel *self) {
    if (require_init(self) < 0) return -1;
    if (!self->ready) {
        PyErr_SetString(PyExc_RuntimeError, "LoadedKernel: call at(y) first");
        return -1;
    }
    return 0;
}

static PyObject *LoadedKernel_at(LoadedKernel *self, PyObject *y) {
    if (require_init(self) < 0) return NULL;
    if (read_doubles(y, "y", self->ops->n_outputs, NULL, 0, self->y) < 0) return NULL;
    self->ops->at(self->k, self->y);
    self->ready = 1;
    Py_RETURN_NONE;
}

static PyObject *LoadedKernel_learning_data(LoadedKernel *self, PyObject *const *args,
                                            Py_ssize_t nargs) {
    if (nargs != 2) {
        PyErr_SetString(PyExc_TypeError, "learning_data(t, u_applied): 2 arguments");
        return NULL;
    }
    if (require_ready(self) < 0) return NULL;
    double t = PyFloat_AsDouble(args[0]), u;
    if (t == -1.0 && PyErr_Occurred()) return NULL;
    if (read_scalar_or_one(args[1], "u_applied", &u) < 0) return NULL;
    const lbsc_problem_ops *ops = self->ops;
    int q = ops->n_channels;
    ops->learning_data(self->k, t, u, self->errors, self->features);
    PyObject *e = float_tuple(self->errors, q);
    if (e == NULL) return NULL;
    PyObject *features = PyTuple_New(q);
    if (features == NULL) {
        Py_DECREF(e);
        return NULL;
    }
    for (int j = 0; j < q; j++) {
        PyObject *fj = float_tuple(self->features + j * LBSC_MAX_FEATURES, ops->feature_dims[j]);
        if (fj == NULL) {
            Py_DECREF(e), Py_DECREF(features);
            return NULL;
        }
        PyTuple_SET_ITEM(features, j, fj);
    }
    return Py_BuildValue("(NN)", e, features);
}

static PyObject *LoadedKernel_rows(LoadedKernel *self, PyObject *const *args, Py_ssize_t nargs) {
    if (nargs != 2) {
        PyErr_SetString(PyExc_TypeError, "rows(mu, sigma): 2 arguments");
        return NULL;
    }
    if (require_ready(self) < 0) return NULL;
    const lbsc_problem_ops *ops = self->ops;
    int q = ops->n_channels, rows = ops->n_barriers + 1;
    if (read_doubles(args[0], "mu", q, NULL, 0, self->mu) < 0) return NULL;
    if (read_doubles(args[1], "sigma", q, NULL, 0, self->sigma) < 0) return NULL;
    ops->rows(self->k, self->mu, self->sigma, self->A, self->b, self->values);
    PyObject *ta = float_tuple(self->A, rows), *tb = float_tuple(self->b, rows);
    PyObject *tv = float_tuple(self->values, rows);
    if (ta == NULL || tb == NULL || tv == NULL) {
        Py_XDECREF(ta), Py_XDECREF(tb), Py_XDECREF(tv);
        return NULL;
    }
    return Py_BuildValue("(NNN)", ta, tb, tv);
}

static PyObject *LoadedKernel_model_parts(LoadedKernel *self, PyObject *Py_UNUSED(ignored)) {
    if (require_ready(self) < 0) return NULL;
    const lbsc_problem_ops *ops = self->ops;
    int n = ops->n_state, q = ops->n_channels;
    ops->model_parts(self->k, self->f, self->g, self->B, self->J);
    PyObject *f = float_tuple(self->f, n), *g = rows_of(self->g, n, 1, 1);
    PyObject *B = rows_of(self->B, n, q, q), *J = rows_of(self->J, n, n, n);
    if (f == NULL || g == NULL || B == NULL || J == NULL) {
        Py_XDECREF(f), Py_XDECREF(g), Py_XDECREF(B), Py_XDECREF(J);
        return NULL;
    }
    return Py_BuildValue("(NNNN)", f, g, B, J);
}

static PyObject *LoadedKernel_constants(LoadedKernel *self, PyObject *Py_UNUSED(ignored)) {
    if (require_init(self) < 0) return NULL;
    return float_tuple(self->constants, self->ops->n_constants);
}

static PyObject *get_name(LoadedKernel *self, void *Py_UNUSED(closure)) {
    if (require_init(self) < 0) return NULL;
    return PyUnicode_FromString(self->ops->name);
}

static PyObject *get_constant_names(LoadedKernel *self, void *Py_UNUSED(closure)) {
    if (require_init(self) < 0) return NULL;
    PyObject *names = PyTuple_New(self->ops->n_constants);
    if (names == NULL) return NULL;
    for (int i = 0; i < self->ops->n_constants; i++) {
        PyObject *name = PyUnicode_FromString(self->ops->constant_names[i]);
        if (name == NULL) {
            Py_DECREF(names);
            return NULL;
        }
        PyTuple_SET_ITEM(names, i, name);
    }
    return names;
}

/* closure: the offset of the int field in lbsc_problem_ops */
static PyObject *get_size(LoadedKernel *self, void *closure) {
    if (require_init(self) < 0) return NULL;
    return PyLong_FromLong(*(const int *)((const char *)self->ops + (size_t)closure));
}

#define SIZE_FIELD(field, doc)                                                                   \
    {#field, (getter)get_size, NULL, doc, (void *)offsetof(lbsc_problem_ops, field)}

static PyGetSetDef LoadedKernel_getset[] = {
    {"name", (getter)get_name, NULL, "The problem's name (ops->name).", NULL},
    {"constant_names", (getter)get_constant_names, NULL,
     "The names of the flat constant vector, in order (a tuple of str).", NULL},
    SIZE_FIELD(n_outputs, "The number of measured outputs y at(y) takes."),
    SIZE_FIELD(n_state, "The number of states n."),
    SIZE_FIELD(n_channels, "The number of learned channels q."),
    SIZE_FIELD(n_barriers, "The number of barriers nb (rows: nb barriers, then the CLF)."),
    {NULL, NULL, NULL, NULL, NULL},
};

static PyMethodDef LoadedKernel_methods[] = {
    {"at", (PyCFunction)LoadedKernel_at, METH_O,
     "at(y): the nominal model at all n_outputs measured outputs y."},
    {"learning_data", (PyCFunction)(void (*)(void))LoadedKernel_learning_data, METH_FASTCALL,
     "learning_data(t, u_applied) -> (errors, features) per learned channel."},
    {"rows", (PyCFunction)(void (*)(void))LoadedKernel_rows, METH_FASTCALL,
     "rows(mu, sigma) -> (A, b, values): the nb barrier rows, then the CLF row."},
    {"model_parts", (PyCFunction)LoadedKernel_model_parts, METH_NOARGS,
     "model_parts() -> (f, g, B, J_f) of the last at(y), as tuples (for tests)."},
    {"constants", (PyCFunction)LoadedKernel_constants, METH_NOARGS,
     "constants() -> the flat constant vector (floats, in the order of constant_names) the "
     "kernel was built with."},
    {NULL, NULL, 0, NULL},
};

static PyTypeObject LoadedKernelType = {
    PyVarObject_HEAD_INIT(NULL, 0)
    .tp_name = "lbsc_fmi.problems._loaded_kernel.LoadedKernel",
    .tp_doc = "LoadedKernel(path, constants): the step kernel of the shared library at path "
              "(exporting " SYMBOL "), built from the flat constant vector; the built-in "
              "kernels' methods at, learning_data, rows, model_parts, constants.",
    .tp_basicsize = sizeof(LoadedKernel),
    .tp_flags = Py_TPFLAGS_DEFAULT,
    .tp_new = PyType_GenericNew,
    .tp_init = (initproc)LoadedKernel_init,
    .tp_dealloc = (destructor)LoadedKernel_dealloc,
    .tp_methods = LoadedKernel_methods,
    .tp_getset = LoadedKernel_getset,
};

static struct PyModuleDef module = {
    PyModuleDef_HEAD_INIT, "_loaded_kernel",
    "A problem's step kernel loaded at run time from a shared library exporting " SYMBOL
    " (problem_kernel.h's contract): LoadedKernel; SYMBOL: the name it looks up.",
    -1, NULL, NULL, NULL, NULL, NULL,
};

PyMODINIT_FUNC PyInit__loaded_kernel(void) {
    if (PyType_Ready(&LoadedKernelType) < 0) return NULL;
    PyObject *m = PyModule_Create(&module);
    if (m == NULL) return NULL;
    if (PyModule_AddStringConstant(m, "SYMBOL", SYMBOL) < 0) goto fail;
    Py_INCREF(&LoadedKernelType);
    if (PyModule_AddObject(m, "LoadedKernel", (PyObject *)&LoadedKernelType) < 0) {
        Py_DECREF(&LoadedKernelType);
        goto fail;
    }
    return m;
fail:
    Py_DECREF(m);
    return NULL;
}
