/* The native code's two clocks, one place for them: a monotonic wall clock (deadlines, the
 * QP's and the step's wall time) and the calling thread's CPU time. A file that includes this
 * must define _POSIX_C_SOURCE before its first system header on POSIX systems (C99 has no
 * clock_gettime). */
#ifndef LBSC_CLOCKS_H
#define LBSC_CLOCKS_H

#include <math.h>

#ifdef _WIN32
#include <windows.h>
static inline double lbsc_wall_seconds(void) {
    LARGE_INTEGER f, c;
    QueryPerformanceFrequency(&f);
    QueryPerformanceCounter(&c);
    return (double)c.QuadPart / (double)f.QuadPart;
}
static inline double lbsc_cpu_seconds(void) {
    FILETIME created, ended, kernel, user;
    if (!GetThreadTimes(GetCurrentThread(), &created, &ended, &kernel, &user)) return NAN;
    unsigned long long k = ((unsigned long long)kernel.dwHighDateTime << 32) | kernel.dwLowDateTime;
    unsigned long long u = ((unsigned long long)user.dwHighDateTime << 32) | user.dwLowDateTime;
    return 1e-7 * (double)(k + u);
}
#else
#include <time.h>
static inline double lbsc_clock_seconds(clockid_t id) {
    struct timespec ts;
    if (clock_gettime(id, &ts) != 0) return NAN;
    return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}
static inline double lbsc_wall_seconds(void) { return lbsc_clock_seconds(CLOCK_MONOTONIC); }
static inline double lbsc_cpu_seconds(void) { return lbsc_clock_seconds(CLOCK_THREAD_CPUTIME_ID); }
#endif

#endif
