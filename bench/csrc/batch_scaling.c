/*
 * Time per state of the batch API (<p>_batch.h) against n, from one state
 * to a million (python -m hmgen.bench.batch_scaling drives it).  Sizes and names
 * come from the plant and batch headers, so the same source times any
 * mechanism:
 *
 *   cc -DHM_PLANT_HEADER='"<p>_plant.h"' -DHM_BATCH_HEADER='"<p>_batch.h"' \
 *      -Igenerated/... bench/csrc/batch_scaling.c -l<p> -lm
 *
 * Usage: batch_scaling STATES_FILE STATES_PER_TRIAL TRIALS N...
 *   STATES_FILE: raw little-endian doubles: count, p[HMPLANT_NP], then count
 *     rows of 4 * HMPLANT_NQ (q dq ddq tau), each a consistent, non-singular
 *     state of mode +1; a batch of n states cycles through them.
 * Prints one JSON object: per kernel, per n, the ns per state of each trial;
 * "scalar_..." is a C loop of the scalar calls over the same n states, and
 * "failed" counts states whose status was not OK in the untimed first call
 * of each (must be 0).
 */
#define _POSIX_C_SOURCE 199309L
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#define HM_BATCH_GENERIC_NAMES
#include HM_PLANT_HEADER
#include HM_BATCH_HEADER

#define NQ HMPLANT_NQ
#define ROW (4 * NQ)
#define MAX_TRIALS 51
#define MAX_NS 16

static double now_ns(void) {
    struct timespec ts;
    /* CPU time of this thread: on a shared machine it leaves out the time
     * the thread waits for a core, which wall-clock time does not. */
    clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
    return 1e9 * (double)ts.tv_sec + (double)ts.tv_nsec;
}

static void *need(size_t bytes) {
    void *p = malloc(bytes ? bytes : 1);
    if (!p) {
        fprintf(stderr, "batch_scaling: out of memory (%zu bytes)\n", bytes);
        exit(2);
    }
    return p;
}

static volatile double g_sink;
static long g_failed;

enum { K_ID, K_FD, K_MM, K_REG, K_SCALAR_ID, K_COUNT };
static const char *const NAMES[K_COUNT] = {"inverse_dynamics", "forward_dynamics", "mass_matrix", "regressor",
                                           "scalar_inverse_dynamics"};

static void run(int k, const double *p, size_t n, const double *q, const double *dq, const double *ddq,
                const double *tau, double *out, int *status, int count_failed) {
    size_t i;
    switch (k) {
    case K_ID: HMBATCH_INVERSE_DYNAMICS(p, 1, n, q, dq, ddq, out, status); break;
    case K_FD: HMBATCH_FORWARD_DYNAMICS(p, 1, n, q, dq, tau, out, status); break;
    case K_MM: HMBATCH_MASS_MATRIX(p, 1, n, q, out, status); break;
    case K_REG: HMBATCH_REGRESSOR(p, 1, n, q, dq, ddq, out, status); break;
    default:
        for (i = 0; i < n; ++i)
            status[i] = HMPLANT_INVERSE_DYNAMICS(p, 1, q + NQ * i, dq + NQ * i, ddq + NQ * i, out + NQ * i);
    }
    g_sink += out[0];
    if (count_failed)
        for (i = 0; i < n; ++i) g_failed += status[i] != HMPLANT_OK;
}

int main(int argc, char **argv) {
    FILE *f;
    double head, p[HMPLANT_NP], *rows, *q, *dq, *ddq, *tau, *out;
    int *status, trials, k, t, a;
    long count, i, per_trial;
    size_t nmax = 1, ns[MAX_NS];
    int nn = 0;
    if (argc < 5) {
        fprintf(stderr, "usage: %s STATES_FILE STATES_PER_TRIAL TRIALS N...\n", argv[0]);
        return 2;
    }
    f = fopen(argv[1], "rb");
    if (!f || fread(&head, sizeof head, 1, f) != 1 || fread(p, sizeof p, 1, f) != 1) {
        fprintf(stderr, "batch_scaling: cannot read %s\n", argv[1]);
        return 2;
    }
    count = (long)head;
    rows = need(sizeof(double) * (size_t)count * ROW);
    if (count < 1 || fread(rows, sizeof(double) * ROW, (size_t)count, f) != (size_t)count) {
        fprintf(stderr, "batch_scaling: %s holds fewer than %ld states\n", argv[1], count);
        return 2;
    }
    fclose(f);
    per_trial = atol(argv[2]);
    trials = atoi(argv[3]);
    if (trials < 1 || trials > MAX_TRIALS || per_trial < 1) {
        fprintf(stderr, "batch_scaling: TRIALS must be 1..%d and STATES_PER_TRIAL >= 1\n", MAX_TRIALS);
        return 2;
    }
    for (a = 4; a < argc && nn < MAX_NS; ++a) {
        ns[nn] = (size_t)atol(argv[a]);
        if (ns[nn] > nmax) nmax = ns[nn];
        ++nn;
    }
    q = need(sizeof(double) * NQ * nmax);
    dq = need(sizeof(double) * NQ * nmax);
    ddq = need(sizeof(double) * NQ * nmax);
    tau = need(sizeof(double) * NQ * nmax);
    out = need(sizeof(double) * NQ * HMPLANT_NTHETA * nmax);
    status = need(sizeof(int) * nmax);
    for (i = 0; i < (long)nmax; ++i) {
        const double *r = rows + ROW * (i % count);
        memcpy(q + NQ * i, r, sizeof(double) * NQ);
        memcpy(dq + NQ * i, r + NQ, sizeof(double) * NQ);
        memcpy(ddq + NQ * i, r + 2 * NQ, sizeof(double) * NQ);
        memcpy(tau + NQ * i, r + 3 * NQ, sizeof(double) * NQ);
    }
    printf("{\"isa\": \"%s\", \"ns\": [", HMBATCH_ISA());
    for (a = 0; a < nn; ++a) printf("%s%zu", a ? ", " : "", ns[a]);
    printf("]");
    for (k = 0; k < K_COUNT; ++k) {
        printf(", \"%s\": [", NAMES[k]);
        for (a = 0; a < nn; ++a) {
            const size_t n = ns[a];
            const long calls = per_trial / (long)n > 0 ? per_trial / (long)n : 1;
            long c;
            run(k, p, n, q, dq, ddq, tau, out, status, 1); /* warms caches and the ifunc; checks */
            printf("%s[", a ? ", " : "");
            for (t = 0; t < trials; ++t) {
                const double t0 = now_ns();
                for (c = 0; c < calls; ++c) run(k, p, n, q, dq, ddq, tau, out, status, 0);
                printf("%s%.3f", t ? ", " : "", (now_ns() - t0) / ((double)calls * (double)n));
            }
            printf("]");
        }
        printf("]");
    }
    printf(", \"failed\": %ld}\n", g_failed);
    return 0;
}
