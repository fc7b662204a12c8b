/* The built-in kernels' constant checks and their messages (Python's repr of a number, as
 * the Python constructors' messages were): static functions, included by each kernel.c (and
 * staged beside it into a native FMU's sources). */
#ifndef LBSC_KERNEL_CHECKS_H
#define LBSC_KERNEL_CHECKS_H

#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

/* Python's repr of a double: the shortest digits that read back to it, in exponent form when
 * the decimal point is 4 or more places left of the first digit or more than 16 right. */
static void lbsc_repr(double v, char *out, size_t len) {
    char e[40], digits[24], r[48];
    int n = 0, p, exp10, decpt, i;
    size_t k = 0;
    const char *s;
    if (isnan(v)) {
        snprintf(out, len, "nan");
        return;
    }
    if (isinf(v)) {
        snprintf(out, len, "%sinf", v < 0.0 ? "-" : "");
        return;
    }
    for (p = 0;; p++) { /* 17 significant digits always read back */
        snprintf(e, sizeof e, "%.*e", p, v);
        if (p == 16 || strtod(e, NULL) == v) break;
    }
    s = e;
    if (*s == '-') r[k++] = *s++;
    for (; *s && *s != 'e'; s++)
        if (*s != '.') digits[n++] = *s;
    exp10 = atoi(s + 1);
    while (n > 1 && digits[n - 1] == '0') n--;
    decpt = exp10 + 1; /* digits[0 .. decpt - 1] are the integer part */
    if (decpt <= -4 || decpt > 16) {
        r[k++] = digits[0];
        if (n > 1) {
            r[k++] = '.';
            for (i = 1; i < n; i++) r[k++] = digits[i];
        }
        snprintf(r + k, sizeof r - k, "e%c%02d", exp10 < 0 ? '-' : '+', abs(exp10));
    } else {
        if (decpt <= 0) {
            r[k++] = '0', r[k++] = '.';
            for (i = 0; i < -decpt; i++) r[k++] = '0';
        }
        for (i = 0; i < n || i < decpt; i++) {
            if (i == decpt && i > 0) r[k++] = '.';
            r[k++] = i < n ? digits[i] : '0';
        }
        if (decpt >= n) r[k++] = '.', r[k++] = '0';
        r[k] = '\0';
    }
    snprintf(out, len, "%s", r);
}

/* A failed check: the message in err (when there is room), 1 + the constant's position. */
static int lbsc_fail(char *err, size_t err_len, int position, const char *format, ...) {
    va_list args;
    va_start(args, format);
    if (err != NULL && err_len > 0) vsnprintf(err, err_len, format, args);
    va_end(args);
    return 1 + position;
}

/* finite (and > 0 when positive); else the failure naming it */
static int lbsc_check_finite(const char *name, double v, int positive, int position, char *err,
                             size_t err_len) {
    char repr[48];
    if (isfinite(v) && (!positive || v > 0.0)) return 0;
    lbsc_repr(v, repr, sizeof repr);
    return lbsc_fail(err, err_len, position, "%s: must be finite%s, got %s", name,
                     positive ? " and > 0" : "", repr);
}

/* an integer, and one a long long holds (|v| < 2^63) */
static int lbsc_is_integer(double v) {
    return fabs(v) < 9223372036854775808.0 && v == floor(v);
}

#endif
