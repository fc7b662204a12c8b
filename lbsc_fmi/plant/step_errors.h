/* The compiled step core's error codes: what _cstep.c passes to on_error(code, status, obj),
 * for fast_io.py to raise what the Python path raises. The one list of them: _cstep.c expands
 * it into its enum, lbsc_fmi.plant.fast_io reads this file at import (lbsc_fmi/_c_codes.py).
 *
 * X(NAME, value, "description"), one per line. */
#ifndef LBSC_STEP_ERRORS_H
#define LBSC_STEP_ERRORS_H

#define LBSC_STEP_ERRORS(X)                                                                 \
    X(CLOSED, 0, "the FMU instance was closed (StepIO used after close)")                   \
    X(SET_EXO, 1, "setting the exogenous inputs returned Discard or worse")                 \
    X(GET_Y, 2, "getting the outputs returned Discard or worse")                            \
    X(NONFINITE, 3, "an output is NaN or infinite")                                         \
    X(SET_U, 4, "setting the controlled inputs returned Discard or worse")                  \
    X(DO_STEP, 5, "doStep returned Discard or worse")                                       \
    X(BAD_EXO, 6, "exo_row is not one number per exogenous input")                          \
    X(BAD_U, 7, "u_row is not one number per controlled input")

#endif
