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

/* Both public functions take (p, mode, q, dq, x, out) with x and out one
 * row each, so one row loop serves both. */
typedef int (*row_fn)(const double p[], int mode, const double q[2], const double dq[2], const double x[2],
                      double out[2]);

static int rows(row_fn fn, const double *p, int mode, long n, const double *q, const double *dq, const double *x,
                double *out, long *failed_row) {
    long k;
    if (!failed_row) return FIVEBAR_ERR_NULL_POINTER;
    *failed_row = -1;
    if (n <= 0) return FIVEBAR_OK;
    if (!p || !q || !dq || !x || !out) return FIVEBAR_ERR_NULL_POINTER;
    for (k = 0; k < n; ++k) {
        const long o = k * FIVEBAR_NQ;
        int st = fn(p, mode, q + o, dq + o, x + o, out + o);
        if (st != FIVEBAR_OK) {
            *failed_row = k;
            return st;
        }
    }
    return FIVEBAR_OK;
}

int hmbatch_inverse_dynamics(const double p[FIVEBAR_NP], int mode, long n, const double *q, const double *dq,
                             const double *ddq, double *tau, long *failed_row) {
    return rows(fivebar_inverse_dynamics, p, mode, n, q, dq, ddq, tau, failed_row);
}

int hmbatch_forward_dynamics(const double p[FIVEBAR_NP], int mode, long n, const double *q, const double *dq,
                             const double *tau, double *ddq, long *failed_row) {
    return rows(fivebar_forward_dynamics, p, mode, n, q, dq, tau, ddq, failed_row);
}
