/* The native scenario source FMU's runtime (runtime.h): lbsc_fmi/export/source.py's
 * SourceRuntime in C. The table, resources/lbsc_source.txt, written at export:
 *
 *   format 1
 *   period T
 *   signals N
 *   steps K
 *   values v_0_1 .. v_0_N v_1_1 ..        (K rows of N, row-major)
 *
 * Outputs (Real, value references 0 .. N-1; FMI 3.0: 1 .. N, `time` 0): row k over
 * [t_k, t_k+1); in initialization mode and after a step that ends at t_k the row of step k;
 * after the last step the last row.
 */
#include <locale.h>
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "runtime.h"

struct lbsc_runtime {
    unsigned vr0;
    lbsc_log_fn log;
    void *env;
    int debug, n, k;
    double period, start_time, time;
    double *values; /* k x n */
    long row;
};

static int report(lbsc_runtime *r, const char *format, ...) {
    char text[1024];
    va_list args;
    va_start(args, format);
    vsnprintf(text, sizeof text, format, args);
    va_end(args);
    if (r->log != NULL) r->log(r->env, LBSC_LOG_ERROR, "logStatusError", text);
    return -1;
}

/* One number of the file (the "C" locale's decimal point, whatever the host's). */
static int next_number(char **cursor, double *value) {
    char buffer[128], *p = *cursor, *end;
    const char *point = localeconv()->decimal_point;
    size_t n = 0;
    while (*p == ' ' || *p == '\t' || *p == '\r' || *p == '\n') p++;
    while (*p && *p != ' ' && *p != '\t' && *p != '\r' && *p != '\n' && n + 1 < sizeof buffer) {
        char c = *p++;
        if (c == '.' && point != NULL && point[0] != '\0' && point[1] == '\0') c = point[0];
        buffer[n++] = c;
    }
    buffer[n] = '\0';
    *cursor = p;
    if (n == 0) return -1;
    *value = strtod(buffer, &end);
    return *end == '\0' ? 0 : -1;
}

static int expect(char **cursor, const char *key) {
    char *p = *cursor;
    while (*p == ' ' || *p == '\t' || *p == '\r' || *p == '\n') p++;
    size_t n = strlen(key);
    if (strncmp(p, key, n) != 0) return -1;
    *cursor = p + n;
    return 0;
}

static char *read_text(const char *path) {
    FILE *f = fopen(path, "rb");
    if (f == NULL) return NULL;
    size_t cap = 1 << 16, used = 0, got;
    char *text = malloc(cap);
    while (text != NULL && (got = fread(text + used, 1, cap - used - 1, f)) > 0) {
        used += got;
        if (used + 1 == cap) {
            char *grown = realloc(text, cap *= 2);
            if (grown == NULL) free(text);
            text = grown;
        }
    }
    fclose(f);
    if (text != NULL) text[used] = '\0';
    return text;
}

lbsc_runtime *lbsc_runtime_new(const char *resource_dir, int fmi_version, lbsc_log_fn log,
                               void *env) {
    char path[4096];
    lbsc_runtime *r = calloc(1, sizeof *r);
    if (r == NULL) return NULL;
    r->log = log, r->env = env, r->vr0 = fmi_version == 3 ? 1u : 0u;
    snprintf(path, sizeof path, "%s/lbsc_source.txt", resource_dir ? resource_dir : ".");
    char *text = read_text(path), *p = text;
    double format = 0, n = 0, k = 0;
    int ok = text != NULL && !expect(&p, "format") && !next_number(&p, &format) &&
             format == 1.0 && !expect(&p, "period") && !next_number(&p, &r->period) &&
             r->period > 0 && !expect(&p, "signals") && !next_number(&p, &n) && n >= 1 &&
             n == floor(n) && !expect(&p, "steps") && !next_number(&p, &k) && k >= 1 &&
             k == floor(k) && n * k < 1e9 && !expect(&p, "values");
    if (ok) {
        r->n = (int)n, r->k = (int)k;
        r->values = malloc((size_t)r->n * (size_t)r->k * sizeof(double));
        ok = r->values != NULL;
        for (long i = 0; ok && i < (long)r->n * r->k; i++)
            ok = !next_number(&p, &r->values[i]) && isfinite(r->values[i]);
    }
    free(text);
    if (!ok) {
        report(r, "%s: not a readable lbsc-fmi source table (format 1)", path);
        lbsc_runtime_free(r);
        return NULL;
    }
    return r;
}

void lbsc_runtime_free(lbsc_runtime *r) {
    if (r == NULL) return;
    free(r->values);
    free(r);
}

void lbsc_runtime_reset(lbsc_runtime *r) { r->row = 0, r->start_time = r->time = 0.0; }
void lbsc_runtime_set_debug_logging(lbsc_runtime *r, int on) { r->debug = on; }
double lbsc_runtime_time(const lbsc_runtime *r) { return r->time; }

int lbsc_runtime_setup(lbsc_runtime *r, double start_time) {
    r->start_time = r->time = start_time;
    return 0;
}

int lbsc_runtime_enter_initialization(lbsc_runtime *r) {
    r->row = 0;
    return 0;
}

int lbsc_runtime_exit_initialization(lbsc_runtime *r) {
    r->row = 0;
    return 0;
}

int lbsc_runtime_do_step(lbsc_runtime *r, double current_time, double step_size) {
    double end = (current_time + step_size - r->start_time) / r->period;
    /* a time within 1e-6 periods of a sample instant is that instant (the importer's float) */
    double k = floor(end + 1e-6);
    r->row = k < 0 ? 0 : k > r->k - 1 ? r->k - 1 : (long)k;
    r->time = current_time + step_size;
    return 0;
}

int lbsc_runtime_get_real(lbsc_runtime *r, unsigned vr, double *value) {
    if (r->vr0 && vr == 0) {
        *value = r->time;
        return 0;
    }
    long j = (long)vr - (long)r->vr0;
    if (j < 0 || j >= r->n) return report(r, "value reference %u: no such Real variable", vr);
    *value = r->values[r->row * r->n + j];
    return 0;
}

int lbsc_runtime_set_real(lbsc_runtime *r, unsigned vr, double value) {
    (void)value;
    return report(r, "value reference %u: the source has no inputs (outputs only)", vr);
}

static int no_variable(lbsc_runtime *r, unsigned vr, const char *type) {
    return report(r, "value reference %u: the source has no %s variables", vr, type);
}
int lbsc_runtime_get_integer(lbsc_runtime *r, unsigned vr, int *value) {
    (void)value;
    return no_variable(r, vr, "Integer");
}
int lbsc_runtime_set_integer(lbsc_runtime *r, unsigned vr, int value) {
    (void)value;
    return no_variable(r, vr, "Integer");
}
int lbsc_runtime_get_boolean(lbsc_runtime *r, unsigned vr, int *value) {
    (void)value;
    return no_variable(r, vr, "Boolean");
}
int lbsc_runtime_set_boolean(lbsc_runtime *r, unsigned vr, int value) {
    (void)value;
    return no_variable(r, vr, "Boolean");
}
