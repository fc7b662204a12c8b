/* The compiled GP window's result codes. The one list of each: _cwindow.c expands them into
 * its enums, lbsc_fmi.control.gp.codes reads this file at import (lbsc_fmi/_c_codes.py).
 *
 * X(NAME, value, "description"), one per line. */
#ifndef LBSC_WINDOW_CODES_H
#define LBSC_WINDOW_CODES_H

/* Window.update's result */
#define LBSC_GP_UPDATES(X)                                                                  \
    X(ACCEPTED, 0, "the observation is in the window, factorized")                          \
    X(REJECTED, 1, "the observation is not finite: skipped and counted")                    \
    X(REFIT_DUE, 2, "the observation is in the window and the refit schedule is due; not factorized")

/* observe_all's per-channel flags: why the channel wants a refit (bits) */
#define LBSC_GP_REFIT_FLAGS(X)                                                              \
    X(FIRST_FULL, 1, "the window just filled for the first time")                          \
    X(SURPRISE, 2, "the observation lies outside mu +- c_delta sigma")                      \
    X(SCHEDULE_DUE, 4, "the refit schedule is due; nothing was predicted")

#endif
