/*
 * hmbatch: inverse and forward dynamics of the five-bar for n states in one
 * call (build/libhmbatch.so, loaded by sim/batch.py).
 *
 * Every array is row-major with one row per state: q, dq, ddq, tau are
 * (n, FIVEBAR_NQ).  All rows share one parameter vector p and one assembly
 * mode.  Each row is one call of the public fivebar_* function, so every
 * check of the library applies row by row.
 *
 * On the first row whose call fails the loop stops: rows 0..k-1 of the output
 * are written, row k and later are untouched, *failed_row = k and the
 * function returns that row's status.  On success *failed_row = -1 and the
 * return value is FIVEBAR_OK.  A NULL pointer returns FIVEBAR_ERR_NULL_POINTER
 * with *failed_row = -1 (when failed_row itself is not NULL); n <= 0 does
 * nothing and returns FIVEBAR_OK.
 *
 * Nothing allocates; the functions are thread-safe like the library.
 */
#include "fivebar.h"

#if defined(__GNUC__)
#define HMBATCH_API __attribute__((visibility("default")))
#else
#define HMBATCH_API
#endif

HMBATCH_API int hmbatch_inverse_dynamics(const double p[FIVEBAR_NP], int mode, long n, const double *q,
                                         const double *dq, const double *ddq, double *tau, long *failed_row);
HMBATCH_API int hmbatch_forward_dynamics(const double p[FIVEBAR_NP], int mode, long n, const double *q,
                                         const double *dq, const double *tau, double *ddq, long *failed_row);

int hmbatch_inverse_dynamics(const double p[FIVEBAR_NP], int mode, long n, const double *q, const double *dq,
                             const double *ddq, double *tau, long *failed_row) {
    long k;
    if (!failed_row) return FIVEBAR_ERR_NULL_POINTER;
    *failed_row = -1;
    if (n <= 0) return FIVEBAR_OK;
    if (!p || !q || !dq || !ddq || !tau) return FIVEBAR_ERR_NULL_POINTER;
    for (k = 0; k < n; ++k) {
        const long o = k * FIVEBAR_NQ;
        int st = fivebar_inverse_dynamics(p, mode, q + o, dq + o, ddq + o, tau + o);
        if (st != FIVEBAR_OK) {
            *failed_row = k;
            return st;
        }
    }
    return FIVEBAR_OK;
}

int hmbatch_forward_dynamics(const double p[FIVEBAR_NP], int mode, long n, const double *q, const double *dq,
                             const double *tau, double *ddq, long *failed_row) {
    long k;
    if (!failed_row) return FIVEBAR_ERR_NULL_POINTER;
    *failed_row = -1;
    if (n <= 0) return FIVEBAR_OK;
    if (!p || !q || !dq || !tau || !ddq) return FIVEBAR_ERR_NULL_POINTER;
    for (k = 0; k < n; ++k) {
        const long o = k * FIVEBAR_NQ;
        int st = fivebar_forward_dynamics(p, mode, q + o, dq + o, tau + o, ddq + o);
        if (st != FIVEBAR_OK) {
            *failed_row = k;
            return st;
        }
    }
    return FIVEBAR_OK;
}
