/*
 * hmbatch: inverse and forward dynamics of one generated mechanism for n
 * states in one call (build/libhmbatch_<p>.so, loaded by sim/batch.py).
 * Compiled against the mechanism's plant header (docs/contract.md):
 *
 *     cc -DHM_PLANT_HEADER='"<p>_plant.h"' -Igenerated/... sim/csrc/batch.c -l<p>
 *
 * Every array is row-major with one row per state: q, dq, ddq, tau are
 * (n, HMPLANT_NQ).  All rows share one parameter vector p and one assembly
 * mode.  Each row is one call of the public library function, so every
 * check of the library applies row by row.
 *
 * On the first row whose call fails the loop stops: rows 0..k-1 of the output
 * are written, row k and later are untouched, *failed_row = k and the
 * function returns that row's status.  On success *failed_row = -1 and the
 * return value is HMPLANT_OK.  A NULL pointer returns HMPLANT_ERR_NULL_POINTER
 * with *failed_row = -1 (when failed_row itself is not NULL); n <= 0 does
 * nothing and returns HMPLANT_OK.
 *
 * Nothing allocates; the functions are thread-safe like the library.
 */
#ifndef HM_PLANT_HEADER
#error "compile with -DHM_PLANT_HEADER='\"<p>_plant.h\"' (the generated plant header, docs/contract.md)"
#endif
#include HM_PLANT_HEADER

#if defined(__GNUC__)
#define HMBATCH_API __attribute__((visibility("default")))
#else
#define HMBATCH_API
#endif

#define NQ HMPLANT_NQ

HMBATCH_API int hmbatch_inverse_dynamics(const double p[HMPLANT_NP], int mode, long n, const double *q,
                                         const double *dq, const double *ddq, double *tau, long *failed_row);
HMBATCH_API int hmbatch_forward_dynamics(const double p[HMPLANT_NP], int mode, long n, const double *q,
                                         const double *dq, const double *tau, double *ddq, long *failed_row);
/* nq, np the library was compiled with (for the caller's shape checks). */
HMBATCH_API void hmbatch_dimensions(int dims[2]);

/* Both public functions take (p, mode, q, dq, x, out) with x and out one
 * row each, so one row loop serves both. */
typedef int (*row_fn)(const double p[HMPLANT_NP], int mode, const double q[NQ], const double dq[NQ],
                      const double x[NQ], double out[NQ]);

static int rows(row_fn fn, const double *p, int mode, long n, const double *q, const double *dq, const double *x,
                double *out, long *failed_row) {
    long k;
    if (!failed_row) return HMPLANT_ERR_NULL_POINTER;
    *failed_row = -1;
    if (n <= 0) return HMPLANT_OK;
    if (!p || !q || !dq || !x || !out) return HMPLANT_ERR_NULL_POINTER;
    for (k = 0; k < n; ++k) {
        const long o = k * NQ;
        int st = fn(p, mode, q + o, dq + o, x + o, out + o);
        if (st != HMPLANT_OK) {
            *failed_row = k;
            return st;
        }
    }
    return HMPLANT_OK;
}

int hmbatch_inverse_dynamics(const double p[HMPLANT_NP], int mode, long n, const double *q, const double *dq,
                             const double *ddq, double *tau, long *failed_row) {
    return rows(HMPLANT_INVERSE_DYNAMICS, p, mode, n, q, dq, ddq, tau, failed_row);
}

int hmbatch_forward_dynamics(const double p[HMPLANT_NP], int mode, long n, const double *q, const double *dq,
                             const double *tau, double *ddq, long *failed_row) {
    return rows(HMPLANT_FORWARD_DYNAMICS, p, mode, n, q, dq, tau, ddq, failed_row);
}

void hmbatch_dimensions(int dims[2]) {
    if (!dims) return;
    dims[0] = NQ;
    dims[1] = HMPLANT_NP;
}
