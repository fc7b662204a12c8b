/* A built-in problem's per-step constraint assembly as plain C (no Python): the contract
 * between a problem's kernel (lbsc_fmi/problems/<name>/kernel.c) and its two users, the
 * Python extension lbsc_fmi.problems.<name>._ckernel (the compiled core) and the native
 * controller FMU (lbsc_fmi/native/controller.c).
 *
 * A kernel is a struct of `size` bytes the caller allocates (zeroed). `init` reads the flat
 * constant vector (`n_constants` doubles, in the order `constant_names` lists them: first
 * c_delta, smoothing and one margin per barrier, then the problem's own constants) and
 * checks it; a bad value gives a nonzero return and a message naming the constant in `err`.
 * Per step: `at(y)` (y: all `n_outputs` measured outputs) evaluates the nominal model and
 * keeps it; `learning_data` and `rows` use the model of the last `at`.
 */
#ifndef LBSC_PROBLEM_KERNEL_H
#define LBSC_PROBLEM_KERNEL_H

#include <stddef.h>

#define LBSC_MAX_FEATURES 8

typedef struct lbsc_problem_ops {
    const char *name;            /* the problem's name: "ccc", "acc" */
    size_t size;                 /* bytes of the kernel struct */
    int n_outputs;               /* measured outputs y */
    int n_state;                 /* state x */
    int n_channels;              /* learned channels q */
    int n_barriers;              /* barriers nb (rows: nb barriers, then the CLF) */
    const int *feature_dims;     /* GP features per channel (the first is time) */
    int n_constants;
    const char *const *constant_names;
    int (*init)(void *kernel, const double *constants, char *err, size_t err_len);
    void (*at)(void *kernel, const double *y);
    /* errors[q]; features: channel j's features at features + j * LBSC_MAX_FEATURES */
    void (*learning_data)(const void *kernel, double t, double u_applied, double *errors,
                          double *features);
    /* A[nb + 1], b[nb + 1], values[nb + 1] (h_1 .. h_nb, V) for the bound mu +- c sigma */
    void (*rows)(const void *kernel, const double *mu, const double *sigma, double *A,
                 double *b, double *values);
    /* f[n], g[n] (m = 1), B[n * q] by rows, J_f[n * n] by rows, of the last at() */
    void (*model_parts)(const void *kernel, double *f, double *g, double *B, double *J);
} lbsc_problem_ops;

#endif
