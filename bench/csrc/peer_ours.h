/*
 * Our library's inverse and forward dynamics, timed inside a peer's harness
 * (bench_mujoco.c, bench_pinocchio.cpp), so that every ratio against a peer
 * is measured in one process with the repeats interleaved: a burst of load
 * from other jobs then hits both sides alike.
 *
 * The model calls and sizes come from the plant header of the default
 * mechanism (-DHM_PLANT_HEADER='"<p>_plant.h"'), linked against build/lib<p>.so.
 * Header-only, C99 and C++ (both harnesses include it once).
 */
#ifndef BENCH_PEER_OURS_H
#define BENCH_PEER_OURS_H

#define _POSIX_C_SOURCE 199309L
#include <stdio.h>
#include <time.h>

#ifndef HM_PLANT_HEADER
#define HM_PLANT_HEADER "fivebar_plant.h"
#endif
#include HM_PLANT_HEADER

#define OURS_NQ HMPLANT_NQ
/* Our part of one state row: q dq ddq tau, OURS_NQ doubles each. */
#define OURS_ROW (4 * OURS_NQ)

/* Thread CPU time, not wall time: on a machine shared with other jobs the
 * time this thread spends descheduled is not the cost of the calls (it
 * still counts cache and core sharing, so medians stay noisy under load). */
static double peer_now_ns(void) {
    struct timespec ts;
    clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
    return (double)ts.tv_sec * 1e9 + (double)ts.tv_nsec;
}

/* Which of our calls to time: the flat form checks the parameters on every
 * call, the validated-model form (HMPLANT_MODEL_INIT once) only the state. */
enum ours_call { OURS_INVERSE, OURS_FORWARD, OURS_MODEL_INVERSE, OURS_MODEL_FORWARD, OURS_NCALLS };
static const char *const OURS_NAMES[OURS_NCALLS] = {"ours_inverse", "ours_forward", "ours_model_inverse",
                                                    "ours_model_forward"};

/* ns per call of `which` over `calls` calls cycling through n rows of
 * stride `stride` doubles, our block at offset `off` of each row; a
 * non-OK status makes the result negative (the caller refuses it). */
static double ours_time(int which, const double *p, const HMPLANT_MODEL *model, const double *rows, long n,
                        long stride, long off, long calls, volatile double *sink) {
    double acc = 0.0, t0, t1, out[OURS_NQ];
    long c, i = 0;
    int bad = 0;
    t0 = peer_now_ns();
    for (c = 0; c < calls; ++c) {
        const double *r = rows + i * stride + off;
        switch (which) {
        case OURS_INVERSE:
            bad |= HMPLANT_INVERSE_DYNAMICS(p, 1, r, r + OURS_NQ, r + 2 * OURS_NQ, out);
            break;
        case OURS_FORWARD:
            bad |= HMPLANT_FORWARD_DYNAMICS(p, 1, r, r + OURS_NQ, r + 3 * OURS_NQ, out);
            break;
        case OURS_MODEL_INVERSE:
            bad |= HMPLANT_MODEL_INVERSE_DYNAMICS(model, r, r + OURS_NQ, r + 2 * OURS_NQ, out);
            break;
        default:
            bad |= HMPLANT_MODEL_FORWARD_DYNAMICS(model, r, r + OURS_NQ, r + 3 * OURS_NQ, out);
            break;
        }
        acc += out[0];
        if (++i == n) i = 0;
    }
    t1 = peer_now_ns();
    *sink = acc;
    return bad ? -1.0 : (t1 - t0) / (double)calls;
}

#endif /* BENCH_PEER_OURS_H */
