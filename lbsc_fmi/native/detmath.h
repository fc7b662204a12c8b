/*
 * detmath.h -- deterministic double-precision elementary functions.
 *
 * These are ports of musl libc's exp, log, log1p, sin and cos (see detmath.c
 * for the origin and licence notices).  Unlike the platform libm (glibc
 * selects FMA or non-FMA code paths at run time), their results depend only
 * on the source: the same bits on every CPU, provided detmath.c is compiled
 * with -ffp-contract=off and without -ffast-math on a target whose double
 * arithmetic is IEEE binary64 with FLT_EVAL_METHOD == 0 (x86-64, AArch64).
 *
 * Error: below 1 ulp for all inputs (in the default round-to-nearest mode).
 * Special values follow C99 Annex F (exp(-inf) = 0, exp overflow = inf,
 * log(0) = -inf, log(-1) = nan, log1p(-1) = -inf, sin/cos(+-inf) = nan,
 * nan in -> nan out).  No fenv calls; errno is never set.  Thread-safe (no
 * state), no libm needed at link time.
 */
#ifndef LBSC_DETMATH_H
#define LBSC_DETMATH_H

#ifdef __cplusplus
extern "C" {
#endif

double lbsc_exp(double x);
double lbsc_log(double x);
double lbsc_log1p(double x);
double lbsc_sin(double x);
double lbsc_cos(double x);

#ifdef __cplusplus
}
#endif

#endif /* LBSC_DETMATH_H */
