/* Reading resources/lbsc_native.txt (config.h). */
#include "config.h"

#include <locale.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

static const char *const DIAG_NAMES[N_DIAG_KINDS] = {
    "barrier", "clf", "slack_safety", "slack_stability", "safety_residual", "u_ref",
    "intervention", "stability_traded", "mu", "sigma", "qp_status", "step_time", "step_cpu",
    "qp_time"};

/* strtod in the "C" locale, whatever the host's LC_NUMERIC (as the plant FMUs read files). */
static int parse_double(const char *text, double *value) {
    char buffer[128];
    const char *point = localeconv()->decimal_point;
    size_t length = strlen(text), k;
    char *end;
    if (length == 0 || length >= sizeof buffer) return -1;
    if (strcmp(text, "nan") == 0) {
        *value = NAN;
        return 0;
    }
    for (k = 0; k < length; k++) {
        buffer[k] = text[k];
        if (text[k] == ',') return -1;
        if (text[k] == '.' && point != NULL && point[0] != '\0' && point[1] == '\0')
            buffer[k] = point[0];
    }
    buffer[length] = '\0';
    *value = strtod(buffer, &end);
    return end == buffer + length ? 0 : -1;
}

#define MAX_TOKENS 8192

typedef struct {
    const char *path;
    int line;
    char *err;
    size_t len;
} Where;

static int fail(const Where *w, const char *what, const char *key) {
    snprintf(w->err, w->len, "%s, line %d: %s (%s)", w->path, w->line, what, key);
    return -1;
}

static int numbers(const Where *w, char **tok, int n, double **out, int *count) {
    double *v = malloc((size_t)(n > 0 ? n : 1) * sizeof(double));
    if (v == NULL) return fail(w, "out of memory", tok[-1]);
    for (int i = 0; i < n; i++)
        if (parse_double(tok[i], &v[i])) {
            free(v);
            return fail(w, "not a number", tok[i]);
        }
    free(*out);
    *out = v;
    if (count) *count = n;
    return 0;
}

static int one_number(const Where *w, char **tok, int n, double *out) {
    if (n != 1 || parse_double(tok[0], out)) return fail(w, "expected one number", tok[-1]);
    return 0;
}

static int parse_param(const Where *w, char **tok, int n, lbsc_native_config *c) {
    if (n != 8) return fail(w, "a param line has 8 fields", "param");
    lbsc_param *grown = realloc(c->params, (size_t)(c->n_params + 1) * sizeof *grown);
    if (grown == NULL) return fail(w, "out of memory", "param");
    c->params = grown;
    lbsc_param *p = &c->params[c->n_params];
    memset(p, 0, sizeof *p);
    if (strlen(tok[0]) >= sizeof p->name) return fail(w, "name too long", tok[0]);
    strcpy(p->name, tok[0]);
    p->kind = tok[1][0];
    if (strlen(tok[1]) != 1 || !strchr("RIB", p->kind)) return fail(w, "kind R, I or B", tok[1]);
    double strict[2];
    if (parse_double(tok[2], &p->start) || parse_double(tok[3], &p->min) ||
        parse_double(tok[4], &p->max) || parse_double(tok[5], &strict[0]) ||
        parse_double(tok[6], &strict[1]))
        return fail(w, "not a number", tok[0]);
    p->min_strict = strict[0] != 0.0, p->max_strict = strict[1] != 0.0;
    for (char *role = tok[7], *end; role != NULL; role = end) {
        end = strchr(role, ',');
        if (end != NULL) *end++ = '\0';
        if (p->n_roles == LBSC_MAX_ROLES || strlen(role) >= sizeof p->roles[0] || !*role)
            return fail(w, "too many, empty or too long roles", tok[0]);
        strcpy(p->roles[p->n_roles++], role);
    }
    c->n_params++;
    return 0;
}

static int parse_diag(const Where *w, char **tok, int n, lbsc_native_config *c) {
    int kind = -1;
    for (int k = 0; k < N_DIAG_KINDS && n >= 1; k++)
        if (strcmp(tok[0], DIAG_NAMES[k]) == 0) kind = k;
    if (kind < 0 || n > 2) return fail(w, "unknown diagnostic", n ? tok[0] : "diag");
    int *k2 = realloc(c->diag_kind, (size_t)(c->n_diag + 1) * sizeof(int));
    if (k2 != NULL) c->diag_kind = k2;
    int *i2 = realloc(c->diag_index, (size_t)(c->n_diag + 1) * sizeof(int));
    if (i2 != NULL) c->diag_index = i2;
    if (k2 == NULL || i2 == NULL) return fail(w, "out of memory", "diag");
    c->diag_kind[c->n_diag] = kind;
    c->diag_index[c->n_diag++] = n == 2 ? atoi(tok[1]) : 0;
    return 0;
}

static int parse_line(const Where *w, char **tok, int n, lbsc_native_config *c) {
    const char *key = tok[0];
    char **v = tok + 1;
    int nv = n - 1, count = 0;
    double x, *values = NULL;
    if (strcmp(key, "format") == 0) {
        if (one_number(w, v, nv, &x)) return -1;
        return x == 1.0 ? 0 : fail(w, "this FMU reads format 1", key);
    }
    if (strcmp(key, "problem") == 0 || strcmp(key, "controller") == 0) {
        char *dest = key[0] == 'p' ? c->problem : c->controller;
        if (nv != 1 || strlen(v[0]) >= sizeof c->problem) return fail(w, "expected a name", key);
        strcpy(dest, v[0]);
        return 0;
    }
    if (strcmp(key, "reference") == 0) {
        static const char *const kinds[] = {"none", "signal", "fmu"};
        for (int k = 0; k < 3 && nv == 1; k++)
            if (strcmp(v[0], kinds[k]) == 0) return c->reference = k, 0;
        return fail(w, "none, signal or fmu", key);
    }
    if (strcmp(key, "param") == 0) return parse_param(w, v, nv, c);
    if (strcmp(key, "diag") == 0) return parse_diag(w, v, nv, c);
    struct { const char *key; double *dest; } scalars[] = {
        {"period", &c->period}, {"u_min", &c->u_min}, {"u_max", &c->u_max}, {"H", &c->H}};
    for (size_t k = 0; k < sizeof scalars / sizeof scalars[0]; k++)
        if (strcmp(key, scalars[k].key) == 0) return one_number(w, v, nv, scalars[k].dest);
    struct { const char *key; int *dest; } ints[] = {
        {"measurements", &c->n_measurements}, {"reference_inputs", &c->n_reference_inputs},
        {"learn", &c->learn}, {"jacobi", &c->jacobi}};
    for (size_t k = 0; k < sizeof ints / sizeof ints[0]; k++)
        if (strcmp(key, ints[k].key) == 0) {
            if (one_number(w, v, nv, &x) || x != floor(x) || x < 0)
                return fail(w, "expected an integer >= 0", key);
            *ints[k].dest = (int)x;
            return 0;
        }
    struct { const char *key; double **dest; int *count; } arrays[] = {
        {"initial_outputs", &c->initial_outputs, NULL},
        {"reference_values", &c->reference_values, &c->n_reference_values},
        {"noise", &c->noise, NULL},
        {"error_map", &c->error_map, &c->n_error_map},
        {"constants", &c->constants, &c->n_constants}};
    for (size_t k = 0; k < sizeof arrays / sizeof arrays[0]; k++)
        if (strcmp(key, arrays[k].key) == 0) {
            if ((k == 0 || k == 2) && nv != c->n_measurements)
                return fail(w, "one value per measurement (after `measurements`)", key);
            return numbers(w, v, nv, arrays[k].dest, arrays[k].count);
        }
    if (strcmp(key, "watched") == 0) {
        if (nv != c->n_measurements) return fail(w, "one flag per measurement", key);
        if (numbers(w, v, nv, &values, &count)) return -1;
        free(c->watched);
        c->watched = malloc((size_t)(nv > 0 ? nv : 1) * sizeof(int));
        if (c->watched == NULL) {
            free(values);
            return fail(w, "out of memory", key);
        }
        for (int i = 0; i < nv; i++) c->watched[i] = values[i] != 0.0;
        free(values);
        return 0;
    }
    return fail(w, "unknown key", key);
}

int lbsc_config_read(const char *path, lbsc_native_config *out, char *err, size_t err_len) {
    memset(out, 0, sizeof *out);
    Where w = {path, 0, err, err_len};
    FILE *f = fopen(path, "rb");
    if (f == NULL) {
        snprintf(err, err_len, "%s: cannot open the controller's configuration", path);
        return -1;
    }
    size_t cap = 1 << 16, used = 0;
    char *text = malloc(cap);
    for (size_t got; text != NULL && (got = fread(text + used, 1, cap - used - 1, f)) > 0;) {
        used += got;
        if (used + 1 == cap) {
            char *grown = realloc(text, cap *= 2);
            if (grown == NULL) free(text);
            text = grown;
        }
    }
    fclose(f);
    if (text == NULL) {
        snprintf(err, err_len, "%s: out of memory", path);
        return -1;
    }
    text[used] = '\0';
    char **tok = malloc(MAX_TOKENS * sizeof(char *));
    int rc = tok == NULL ? fail(&w, "out of memory", "file") : 0;
    for (char *line = text, *next; rc == 0 && line != NULL && *line; line = next) {
        next = strchr(line, '\n');
        if (next != NULL) *next++ = '\0';
        w.line++;
        char *hash = strchr(line, '#');
        if (hash != NULL) *hash = '\0';
        int n = 0;
        for (char *t = line; rc == 0;) { /* split at blanks (strtok is not reentrant) */
            while (*t == ' ' || *t == '\t' || *t == '\r') *t++ = '\0';
            if (!*t) break;
            if (n == MAX_TOKENS) rc = fail(&w, "too many values", "line");
            else tok[n++] = t;
            while (*t && *t != ' ' && *t != '\t' && *t != '\r') t++;
        }
        if (rc == 0 && n > 0) rc = parse_line(&w, tok, n, out);
    }
    free(tok);
    free(text);
    if (rc == 0 && (out->problem[0] == '\0' || out->controller[0] == '\0' ||
                    !(out->period > 0) || out->initial_outputs == NULL ||
                    out->watched == NULL || out->constants == NULL)) {
        snprintf(err, err_len, "%s: incomplete (problem, controller, period, initial_outputs, "
                 "watched and constants are required)", path);
        rc = -1;
    }
    if (rc) lbsc_config_free(out);
    return rc;
}

void lbsc_config_free(lbsc_native_config *c) {
    free(c->initial_outputs), free(c->watched), free(c->reference_values), free(c->noise);
    free(c->error_map), free(c->constants), free(c->diag_kind), free(c->diag_index);
    free(c->params);
    memset(c, 0, sizeof *c);
}
