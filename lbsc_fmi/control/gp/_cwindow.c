/* The sliding-window GP's per-step state and arithmetic in C (lbsc_fmi.control.gp._cwindow).
 *
 * Why: the controller calls update_predict once per channel every 20 ms step; the NumPy
 * reference (window.py) spends most of its ~20 us in interpreter and ufunc dispatch, not in
 * arithmetic. This type holds the same state as SlidingWindowGP (circular buffer in slot
 * order, the Gram matrix K/s2 + (noise/s2) I kept one row and column per observation, its
 * Cholesky factor recomputed on every update, beta = L^-1 (y - ybar)) and performs the same
 * operations in the same order, so the results agree with the reference to rounding. The
 * hyper-parameter refit is C too (refit(): lbsc_fmi/native/gp_refit.c, SciPy's L-BFGS-B
 * algorithm on the same log marginal likelihood as the reference's).
 *
 * Reproducible on every CPU: no BLAS or LAPACK (whose kernels OpenBLAS picks per CPU), the
 * Cholesky factorization and the triangular solves written out with fixed summation orders,
 * exp and log from lbsc_fmi/native/detmath.c (glibc picks FMA or non-FMA variants per CPU),
 * and everything compiled with -ffp-contract=off. A failed factorization is retried with the
 * reference's jitter sequence (kernel.py: 1e-12 .. 1e-4 times the largest diagonal entry).
 */
#define PY_SSIZE_T_CLEAN
#include <Python.h>
#include <structmember.h>
#include <math.h>
#include <string.h>

#include "detmath.h"
#include "gp_refit.h"
#include "window_codes.h"

/* Kernel values below this are flushed to 0 (kernel._TINY: keeps products out of the slow
 * subnormal range). */
#define TINY 1e-100
static const double JITTERS[] = {1e-12, 1e-10, 1e-8, 1e-6, 1e-4};
#define N_JITTERS 5

static PyObject *ConfigError, *SolverError;

typedef struct {
    PyObject_HEAD
    int d, w;
    int n_obs, head, factored;
    long long n_seen, n_rejected, n_jittered, since_refit;
    long long refit_every, refit_min_points;
    double s2, noise, c, prior_std, ybar, jitter;
    double *ls, *inv_ls, *xs;      /* d each */
    double *X, *Z;                 /* w x d: inputs, inputs * inv_ls */
    double *y, *beta, *kv, *inv_diag; /* w each */
    double *K, *U;                 /* w x w, row-major; U = L^T upper (slot order, stride w) */
    double *mem;
} Window;

/* ------------------------------------------------------------------ arithmetic */

static inline double dot(const double *a, const double *b, int n) {
    double s0 = 0.0, s1 = 0.0;
    int i = 0;
    for (; i + 1 < n; i += 2) {
        s0 += a[i] * b[i];
        s1 += a[i + 1] * b[i + 1];
    }
    if (i < n) s0 += a[i] * b[i];
    return s0 + s1;
}

/* exp(-|z_i - zs|^2) for the first n slots, flushed below TINY (NaN stays NaN). */
static void kernel_row(const Window *s, const double *zs, int n, double *out) {
    const int d = s->d;
    for (int i = 0; i < n; i++) {
        const double *zi = s->Z + (size_t)i * d;
        double r = 0.0;
        for (int k = 0; k < d; k++) {
            double t = zi[k] - zs[k];
            r += t * t;
        }
        double e = lbsc_exp(-r);
        out[i] = e < TINY ? 0.0 : e;
    }
}

/* Cholesky factor of K[:n,:n] + add*I as U = L^T, row-major (U[j][i] = L[i][j], j <= i):
 * right-looking, each step a contiguous update of the rows below (a fixed order: the same bits
 * on every CPU). 0, or the failing pivot (1-based, as dpotrf's info). Measured at n = 30: about
 * 2 us, against 1.6 us for OpenBLAS's dpotrf (whose kernels, and so whose bits, vary by CPU). */
static int cholesky(Window *s, int n, double add) {
    const int w = s->w;
    double *U = s->U;
    for (int i = 0; i < n; i++) {
        memcpy(U + (size_t)i * w, s->K + (size_t)i * w, (size_t)n * sizeof(double));
        U[(size_t)i * w + i] += add;
    }
    for (int j = 0; j < n; j++) {
        double *Uj = U + (size_t)j * w;
        const double p = Uj[j];
        if (!(p > 0.0)) return j + 1;
        const double r = sqrt(p), inv = 1.0 / r;
        Uj[j] = r;
        for (int m = j + 1; m < n; m++) Uj[m] *= inv;
        for (int i = j + 1; i < n; i++) {
            double *Ui = U + (size_t)i * w;
            const double a = Uj[i];
            for (int m = i; m < n; m++) Ui[m] -= a * Uj[m];
        }
    }
    for (int i = 0; i < n; i++) s->inv_diag[i] = 1.0 / U[(size_t)i * w + i];
    return 0;
}

/* v = L^-1 v in place (forward substitution, column-oriented on U = L^T). */
static void lsolve(const Window *s, int n, double *restrict v) {
    const double *restrict U = s->U;
    for (int j = 0; j < n; j++) {
        const double *Uj = U + (size_t)j * s->w;
        const double vj = v[j] * s->inv_diag[j];
        v[j] = vj;
        for (int m = j + 1; m < n; m++) v[m] -= vj * Uj[m];
    }
}

/* ybar, the (jittered if need be) factor and beta; -1 with SolverError set on failure. */
static int factorize(Window *s) {
    const int n = s->n_obs;
    double sum = 0.0;
    for (int i = 0; i < s->w; i++) sum += s->y[i]; /* empty slots hold 0 */
    s->ybar = sum / n;
    s->factored = 0;
    if (cholesky(s, n, 0.0)) {
        double scale = 0.0;
        for (int i = 0; i < n; i++) {
            double a = fabs(s->K[(size_t)i * s->w + i]);
            if (a > scale) scale = a;
        }
        if (scale < 1e-300) scale = 1e-300;
        int k = 0;
        for (; k < N_JITTERS; k++)
            if (!cholesky(s, n, JITTERS[k] * scale)) break;
        if (k == N_JITTERS) {
            PyErr_Format(SolverError,
                         "Gram matrix is not positive definite even with diagonal jitter "
                         "%g x its largest diagonal entry", JITTERS[N_JITTERS - 1]);
            return -1;
        }
        s->jitter = JITTERS[k];
        s->n_jittered++;
    } else {
        s->jitter = 0.0;
    }
    for (int i = 0; i < n; i++) s->beta[i] = s->y[i] - s->ybar;
    lsolve(s, n, s->beta);
    s->factored = 1;
    return 0;
}

/* mean and latent std from the kernel vector kv (first n entries); overwrites kv. */
static void posterior(Window *s, double *mean, double *std) {
    const int n = s->n_obs;
    lsolve(s, n, s->kv);
    double var = 1.0 - dot(s->kv, s->kv, n);
    *mean = s->ybar + dot(s->kv, s->beta, n);
    *std = var > 0.0 ? s->prior_std * sqrt(var) : (var <= 0.0 ? 0.0 : NAN);
}

static void set_gram(Window *s) {
    const int n = s->n_obs, w = s->w, d = s->d;
    for (int i = 0; i < w; i++)
        for (int k = 0; k < d; k++) s->Z[(size_t)i * d + k] = s->X[(size_t)i * d + k] * s->inv_ls[k];
    for (int i = 0; i < n; i++) {
        double *Ki = s->K + (size_t)i * w;
        kernel_row(s, s->Z + (size_t)i * d, i, Ki);
        for (int j = 0; j < i; j++) s->K[(size_t)j * w + i] = Ki[j];
        Ki[i] = s->c;
    }
}

/* ------------------------------------------------------------------ argument parsing */

/* 0 with an error set if Window.__init__ never ran (no buffers yet). */
static int ready(const Window *s) {
    if (s->mem) return 1;
    PyErr_SetString(PyExc_RuntimeError, "Window.__init__ was not called");
    return 0;
}

/* x (a sequence of d numbers) into s->xs; 0 ok, -1 error set. */
static int read_x(Window *s, PyObject *x) {
    if (!ready(s)) return -1;
    PyObject *seq = PySequence_Fast(x, "x must be a sequence of numbers");
    if (!seq) return -1;
    Py_ssize_t len = PySequence_Fast_GET_SIZE(seq);
    if (len != s->d) {
        PyErr_Format(ConfigError, "x must have shape (%d,), got (%zd,)", s->d, len);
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
        s->xs[k] = v;
    }
    Py_DECREF(seq);
    return 0;
}

static int finite_sum(const double *x, int d) {
    double r = 0.0;
    for (int k = 0; k < d; k++) r += x[k];
    return isfinite(r);
}

/* ------------------------------------------------------------------ per-step operations */

/* update_core's results and observe_core's flags: window_codes.h, which codes.py reads too */
enum {
#define X(name, value, description) name = value,
    LBSC_GP_UPDATES(X)
#undef X
};
enum {
#define X(name, value, description) REFIT_##name = value,
    LBSC_GP_REFIT_FLAGS(X)
#undef X
};

/* The observation in s->xs with target y: write it into the window, then factorize unless
 * the refit schedule is due (the caller refits, which factorizes). */
static int update_core(Window *s, double yv) {
    const int d = s->d, w = s->w, j = s->head;
    if (!(isfinite(yv) && finite_sum(s->xs, d))) {
        s->n_rejected++;
        return REJECTED;
    }
    double *xj = s->X + (size_t)j * d, *zj = s->Z + (size_t)j * d;
    for (int k = 0; k < d; k++) {
        xj[k] = s->xs[k];
        zj[k] = s->xs[k] * s->inv_ls[k];
    }
    int n = s->n_obs < w ? s->n_obs + 1 : w;
    double *Kj = s->K + (size_t)j * w;
    kernel_row(s, zj, n, Kj);
    for (int i = 0; i < n; i++) s->K[(size_t)i * w + j] = Kj[i];
    Kj[j] = s->c;
    s->y[j] = yv;
    s->n_obs = n;
    s->head = j + 1 < w ? j + 1 : 0;
    s->n_seen++;
    s->since_refit++;
    if (s->refit_every > 0 && s->since_refit >= s->refit_every && n >= s->refit_min_points)
        return REFIT_DUE;
    return factorize(s) ? -1 : ACCEPTED;
}

/* predict at s->xs; -1 with an error set if there is no valid factor. */
static int predict_core(Window *s, double *mean, double *std) {
    const int d = s->d, n = s->n_obs;
    if (n == 0) {
        double r = 0.0;
        for (int k = 0; k < d; k++) r += s->xs[k] * s->xs[k];
        if (isfinite(r)) {
            *mean = 0.0;
            *std = s->prior_std;
        } else {
            *mean = *std = NAN;
        }
        return 0;
    }
    if (!s->factored) {
        PyErr_SetString(SolverError, "the window has no valid Cholesky factor");
        return -1;
    }
    double zs[d];
    for (int k = 0; k < d; k++) zs[k] = s->xs[k] * s->inv_ls[k];
    kernel_row(s, zs, n, s->kv);
    posterior(s, mean, std);
    return 0;
}

/* update then predict at the same x; the kernel row is the Gram row just written. */
static int update_predict_core(Window *s, double yv, double *mean, double *std) {
    int r = update_core(s, yv);
    if (r == REJECTED) return predict_core(s, mean, std) ? -1 : REJECTED;
    if (r != ACCEPTED) return r;
    const int n = s->n_obs, j = s->head ? s->head - 1 : s->w - 1;
    memcpy(s->kv, s->K + (size_t)j * s->w, (size_t)n * sizeof(double));
    s->kv[j] = 1.0; /* the Gram diagonal holds 1 + noise/s2; the kernel itself is 1 at x */
    posterior(s, mean, std);
    return ACCEPTED;
}

/* ChannelLearners' per-channel step: update_predict, sigma = sqrt(latent^2 + noise), and
 * whether a refit is wanted (the REFIT_ flags; 0: none). -1: error set. */
static int observe_core(Window *s, double yv, double band, int surprise, double *mu,
                        double *sigma) {
    double latent;
    int r = update_predict_core(s, yv, mu, &latent);
    if (r < 0) return -1;
    if (r == REFIT_DUE) return REFIT_SCHEDULE_DUE;
    *sigma = sqrt(latent * latent + s->noise);
    int flags = s->n_seen == s->w ? REFIT_FIRST_FULL : 0;
    if (surprise && fabs(yv - *mu) > band * *sigma && s->n_obs >= 3) flags |= REFIT_SURPRISE;
    return flags;
}

/* ------------------------------------------------------------------ the Python type */

static void Window_dealloc(Window *s) {
    PyMem_Free(s->mem);
    Py_TYPE(s)->tp_free((PyObject *)s);
}

static void clear_state(Window *s) {
    const size_t w = (size_t)s->w, d = (size_t)s->d;
    memset(s->X, 0, w * d * sizeof(double));
    memset(s->Z, 0, w * d * sizeof(double));
    memset(s->y, 0, w * sizeof(double));
    memset(s->beta, 0, w * sizeof(double));
    memset(s->K, 0, w * w * sizeof(double));
    memset(s->U, 0, w * w * sizeof(double));
    s->n_obs = s->head = s->factored = 0;
    s->n_seen = s->n_rejected = s->n_jittered = s->since_refit = 0;
    s->ybar = s->jitter = 0.0;
}

static int Window_init(Window *s, PyObject *args, PyObject *kw) {
    static char *names[] = {"n_features", "window", "refit_every", "refit_min_points", NULL};
    int d, w;
    long long every = 0, min_points = 2;
    if (!PyArg_ParseTupleAndKeywords(args, kw, "ii|LL", names, &d, &w, &every, &min_points))
        return -1;
    if (d < 1 || w < 1 || every < 0) {
        PyErr_SetString(ConfigError, "n_features and window must be >= 1, refit_every >= 0");
        return -1;
    }
    size_t need = 3 * (size_t)d + 2 * (size_t)w * d + 4 * (size_t)w + 2 * (size_t)w * w;
    double *mem = PyMem_Calloc(need, sizeof(double));
    if (!mem) {
        PyErr_NoMemory();
        return -1;
    }
    PyMem_Free(s->mem);
    s->mem = mem;
    s->d = d;
    s->w = w;
    s->refit_every = every;
    s->refit_min_points = min_points;
    double **parts[] = {&s->ls, &s->inv_ls, &s->xs, &s->X, &s->Z, &s->y,
                        &s->beta, &s->kv, &s->inv_diag, &s->K, &s->U};
    size_t sizes[] = {d, d, d, (size_t)w * d, (size_t)w * d, w, w, w, w,
                      (size_t)w * w, (size_t)w * w};
    for (size_t k = 0; k < sizeof sizes / sizeof sizes[0]; k++) {
        *parts[k] = mem;
        mem += sizes[k];
    }
    s->s2 = s->prior_std = s->c = 1.0;
    s->noise = 0.0;
    for (int k = 0; k < d; k++) s->ls[k] = s->inv_ls[k] = 1.0;
    clear_state(s);
    return 0;
}

static PyObject *Window_reset(Window *s, PyObject *Py_UNUSED(ignored)) {
    if (!ready(s)) return NULL;
    clear_state(s);
    Py_RETURN_NONE;
}

static PyObject *Window_set_hyperparameters(Window *s, PyObject *args) {
    double s2, noise;
    PyObject *ls;
    if (!PyArg_ParseTuple(args, "dOd", &s2, &ls, &noise)) return NULL;
    if (read_x(s, ls) < 0) {
        PyErr_Clear();
        PyErr_Format(ConfigError, "length_scales must be a sequence of %d numbers", s->d);
        return NULL;
    }
    if (!(s2 > 0.0 && noise > 0.0 && isfinite(s2) && isfinite(noise))) {
        PyErr_SetString(ConfigError, "signal_variance and noise_variance must be > 0 and finite");
        return NULL;
    }
    for (int k = 0; k < s->d; k++) {
        if (!(s->xs[k] > 0.0 && isfinite(s->xs[k]))) {
            PyErr_SetString(ConfigError, "length_scales must be > 0 and finite");
            return NULL;
        }
        s->ls[k] = s->xs[k];
        s->inv_ls[k] = 1.0 / (sqrt(2.0) * s->xs[k]);
    }
    s->s2 = s2;
    s->noise = noise;
    s->c = 1.0 + noise / s2;
    s->prior_std = sqrt(s2);
    set_gram(s);
    if (s->n_obs && factorize(s)) return NULL;
    Py_RETURN_NONE;
}

static PyObject *Window_factorize(Window *s, PyObject *Py_UNUSED(ignored)) {
    if (!ready(s)) return NULL;
    if (s->n_obs && factorize(s)) return NULL;
    Py_RETURN_NONE;
}

static PyObject *Window_update(Window *s, PyObject *const *args, Py_ssize_t nargs) {
    if (nargs != 2) return PyErr_Format(PyExc_TypeError, "update(x, y) takes 2 arguments");
    if (read_x(s, args[0]) < 0) return NULL;
    double yv = PyFloat_AsDouble(args[1]);
    if (yv == -1.0 && PyErr_Occurred()) return NULL;
    int r = update_core(s, yv);
    return r < 0 ? NULL : PyLong_FromLong(r);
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
    int r = update_predict_core(s, yv, &mean, &std);
    if (r < 0) return NULL;
    if (r == REFIT_DUE) Py_RETURN_NONE;
    return pair(mean, std);
}

static PyObject *Window_predict(Window *s, PyObject *x) {
    double mean, std;
    if (read_x(s, x) < 0 || predict_core(s, &mean, &std) < 0) return NULL;
    return pair(mean, std);
}

/* predict_batch(X: buffer of q*d doubles) -> (means bytes, stds bytes), as
 * SlidingWindowGP.predict_batch (std = sqrt(max(var, 0)); empty window: the prior). */
static PyObject *Window_predict_batch(Window *s, PyObject *arg) {
    Py_buffer buf;
    if (!ready(s)) return NULL;
    if (PyObject_GetBuffer(arg, &buf, PyBUF_C_CONTIGUOUS) < 0) return NULL;
    const int d = s->d, n = s->n_obs;
    Py_ssize_t q = buf.len / (Py_ssize_t)(d * sizeof(double));
    if (buf.len != q * (Py_ssize_t)(d * sizeof(double))) {
        PyBuffer_Release(&buf);
        return PyErr_Format(ConfigError, "X must hold a multiple of %d doubles", d);
    }
    if (n && !s->factored) {
        PyBuffer_Release(&buf);
        PyErr_SetString(SolverError, "the window has no valid Cholesky factor");
        return NULL;
    }
    PyObject *means = PyBytes_FromStringAndSize(NULL, q * (Py_ssize_t)sizeof(double));
    PyObject *stds = PyBytes_FromStringAndSize(NULL, q * (Py_ssize_t)sizeof(double));
    if (!means || !stds) {
        Py_XDECREF(means);
        Py_XDECREF(stds);
        PyBuffer_Release(&buf);
        return NULL;
    }
    double *m = (double *)PyBytes_AS_STRING(means), *sd = (double *)PyBytes_AS_STRING(stds);
    const double *Q = buf.buf;
    double zs[d];
    for (Py_ssize_t r = 0; r < q; r++) {
        const double *x = Q + r * d;
        if (n == 0) {
            int ok = 1;
            for (int k = 0; k < d; k++) ok &= isfinite(x[k]) != 0;
            m[r] = ok ? 0.0 : NAN;
            sd[r] = ok ? s->prior_std : NAN;
            continue;
        }
        for (int k = 0; k < d; k++) zs[k] = x[k] * s->inv_ls[k];
        kernel_row(s, zs, n, s->kv);
        posterior(s, m + r, sd + r);
    }
    PyBuffer_Release(&buf);
    return Py_BuildValue("NN", means, stds);
}

/* export() -> (X, y) as bytes: the window in slot order (w x d and w doubles; empty slots
 * zero), for the refit and the X_ / y_ attributes. */
static PyObject *Window_export(Window *s, PyObject *Py_UNUSED(ignored)) {
    if (!ready(s)) return NULL;
    return Py_BuildValue("y#y#", (const char *)s->X, (Py_ssize_t)(s->w * s->d * sizeof(double)),
                         (const char *)s->y, (Py_ssize_t)(s->w * sizeof(double)));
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
    if (by.len != n * (Py_ssize_t)sizeof(double) || n > s->w ||
        bx.len != n * s->d * (Py_ssize_t)sizeof(double)) {
        PyErr_Format(ConfigError, "load: X must hold n*%d and y n <= %d doubles", s->d, s->w);
    } else {
        clear_state(s);
        memcpy(s->X, bx.buf, (size_t)bx.len);
        memcpy(s->y, by.buf, (size_t)by.len);
        s->n_obs = (int)n;
        s->n_seen = s->since_refit = n;
        s->head = (int)(n % s->w);
        s->n_rejected = rejected;
        set_gram(s);
        res = Py_NewRef(Py_None);
    }
    PyBuffer_Release(&bx);
    PyBuffer_Release(&by);
    return res;
}

/* refit(bounds, max_iter, time_limit) -> (improved, lml_start, lml_end, nit, nfev, status):
 * the reference's refit (WindowParams._optimized_theta, then set_hyperparameters) in C. bounds:
 * (s2 low, s2 high, length-scale low, high, noise low, high); time_limit <= 0: none. The window
 * in slot order (as SlidingWindowGP._centred_window gives it), theta = log of the current
 * values, lbsc_gp_refit; when it improves, the new values (exp of theta) are set and the Gram
 * matrix recomputed; either way the window is factorized. A window of fewer than 2 points is
 * only factorized (improved False, the counts 0). */
static PyObject *Window_refit(Window *s, PyObject *args) {
    double b[6], time_limit;
    int max_iter;
    if (!ready(s) ||
        !PyArg_ParseTuple(args, "(dddddd)id", &b[0], &b[1], &b[2], &b[3], &b[4], &b[5],
                          &max_iter, &time_limit))
        return NULL;
    for (int k = 0; k < 6; k += 2) {
        if (!(b[k] > 0.0 && b[k] <= b[k + 1] && isfinite(b[k + 1])) || max_iter < 1) {
            PyErr_SetString(ConfigError, "refit: bounds must satisfy 0 < low <= high < inf, "
                                         "max_iter >= 1");
            return NULL;
        }
    }
    const int d = s->d, n = s->n_obs, np = d + 2;
    lbsc_refit_info info = {0.0, 0.0, 0, 0, 0, 0};
    if (n >= 2) {
        double theta[np], lo[np], hi[np];
        theta[0] = lbsc_log(s->s2);
        theta[np - 1] = lbsc_log(s->noise);
        lo[0] = lbsc_log(b[0]);
        hi[0] = lbsc_log(b[1]);
        lo[np - 1] = lbsc_log(b[4]);
        hi[np - 1] = lbsc_log(b[5]);
        for (int k = 0; k < d; k++) {
            theta[1 + k] = lbsc_log(s->ls[k]);
            lo[1 + k] = lbsc_log(b[2]);
            hi[1 + k] = lbsc_log(b[3]);
        }
        int r = lbsc_gp_refit(n, d, s->X, s->y, theta, lo, hi, max_iter, time_limit, &info);
        if (r < 0) return PyErr_NoMemory();
        if (r == 1) {
            s->s2 = lbsc_exp(theta[0]);
            s->noise = lbsc_exp(theta[np - 1]);
            for (int k = 0; k < d; k++) {
                s->ls[k] = lbsc_exp(theta[1 + k]);
                s->inv_ls[k] = 1.0 / (sqrt(2.0) * s->ls[k]);
            }
            s->c = 1.0 + s->noise / s->s2;
            s->prior_std = sqrt(s->s2);
            set_gram(s);
        }
    }
    s->since_refit = 0;
    if (n && factorize(s)) return NULL;
    return Py_BuildValue("(Nddiii)", PyBool_FromLong(info.improved), info.lml_start,
                         info.lml_end, info.nit, info.nfev, info.status);
}

static PyObject *Window_length_scales(Window *s, void *Py_UNUSED(closure)) {
    if (!ready(s)) return NULL;
    PyObject *t = PyTuple_New(s->d);
    if (!t) return NULL;
    for (int k = 0; k < s->d; k++) {
        PyObject *v = PyFloat_FromDouble(s->ls[k]);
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

#define MEMBER(name, type, flags, doc) {#name, type, offsetof(Window, name), flags, doc}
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
 * ChannelLearners' whole step in one call: observe_core for every channel, mu/sigma written
 * into the lists; None when no channel wants a refit, else every channel's flags (the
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
        flags[j] = observe_core(s, yv, band, surprise, &mu, &sigma);
        if (flags[j] < 0) return NULL;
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
#define X(name, value, description) \
    if (PyModule_AddIntConstant(m, "UPDATE_" #name, name) < 0) { Py_DECREF(m); return NULL; }
    LBSC_GP_UPDATES(X)
#undef X
#define X(name, value, description)                                      \
    if (PyModule_AddIntConstant(m, "REFIT_" #name, REFIT_##name) < 0) { \
        Py_DECREF(m);                                                   \
        return NULL;                                                    \
    }
    LBSC_GP_REFIT_FLAGS(X)
#undef X
    return m;
}
