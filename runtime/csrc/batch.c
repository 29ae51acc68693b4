/*
 * hmbatch: the generated batch API of one mechanism (<p>_batch.h) under
 * generic names, so that runtime/batch.py binds every mechanism the same way
 * (build/libhmbatch_<p>.so).  Compiled against the plant and batch headers:
 *
 *     cc -DHM_PLANT_HEADER='"<p>_plant.h"' -DHM_BATCH_HEADER='"<p>_batch.h"' \
 *        -Igenerated/... sim/csrc/batch.c -l<p>
 *
 * Every function is the generated one: states interleaved (q[NQ*i + k]),
 * one status per state, NaN outputs for a failed state, the first failing
 * state's status returned (<p>_batch.h).  The work, vectorised across
 * states, happens in lib<p>.so.  Nothing allocates.
 */
#ifndef HM_PLANT_HEADER
#error "compile with -DHM_PLANT_HEADER='\"<p>_plant.h\"' (the generated plant header, docs/contract.md)"
#endif
#ifndef HM_BATCH_HEADER
#error "compile with -DHM_BATCH_HEADER='\"<p>_batch.h\"' (the generated batch header)"
#endif
#define HM_BATCH_GENERIC_NAMES
#include HM_PLANT_HEADER
#include HM_BATCH_HEADER

#if defined(__GNUC__)
#define HMBATCH_API __attribute__((visibility("default")))
#else
#define HMBATCH_API
#endif

#define NQ HMPLANT_NQ

HMBATCH_API int hmbatch_inverse_dynamics(const double p[HMPLANT_NP], int mode, size_t n, const double *q,
                                         const double *dq, const double *ddq, double *tau, int *status);
HMBATCH_API int hmbatch_forward_dynamics(const double p[HMPLANT_NP], int mode, size_t n, const double *q,
                                         const double *dq, const double *tau, double *ddq, int *status);
HMBATCH_API int hmbatch_mass_matrix(const double p[HMPLANT_NP], int mode, size_t n, const double *q, double *D,
                                    int *status);
HMBATCH_API int hmbatch_regressor(const double p[HMPLANT_NP], int mode, size_t n, const double *q, const double *dq,
                                  const double *ddq, double *Y, int *status);
/* nq, np, ntheta the library was compiled with (for the caller's shape checks). */
HMBATCH_API void hmbatch_dimensions(int dims[3]);
/* The instruction set the state loops run with (<p>_batch_isa). */
HMBATCH_API const char *hmbatch_isa(void);

int hmbatch_inverse_dynamics(const double p[HMPLANT_NP], int mode, size_t n, const double *q, const double *dq,
                             const double *ddq, double *tau, int *status) {
    return HMBATCH_INVERSE_DYNAMICS(p, mode, n, q, dq, ddq, tau, status);
}

int hmbatch_forward_dynamics(const double p[HMPLANT_NP], int mode, size_t n, const double *q, const double *dq,
                             const double *tau, double *ddq, int *status) {
    return HMBATCH_FORWARD_DYNAMICS(p, mode, n, q, dq, tau, ddq, status);
}

int hmbatch_mass_matrix(const double p[HMPLANT_NP], int mode, size_t n, const double *q, double *D, int *status) {
    return HMBATCH_MASS_MATRIX(p, mode, n, q, D, status);
}

int hmbatch_regressor(const double p[HMPLANT_NP], int mode, size_t n, const double *q, const double *dq,
                      const double *ddq, double *Y, int *status) {
    return HMBATCH_REGRESSOR(p, mode, n, q, dq, ddq, Y, status);
}

void hmbatch_dimensions(int dims[3]) {
    if (!dims) return;
    dims[0] = NQ;
    dims[1] = HMPLANT_NP;
    dims[2] = HMPLANT_NTHETA;
}

const char *hmbatch_isa(void) {
    return HMBATCH_ISA();
}
