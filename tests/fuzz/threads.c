/*
 * Thread-safety check for the fivebar API.
 *
 * usage: threads NTHREADS NREPEAT
 *
 * Computes every exported function serially on a fixed set of inputs (valid
 * states, non-assembling states, bad inputs), then runs NTHREADS threads that
 * each evaluate the whole set NREPEAT times in a thread-specific order and
 * compare status and output bits with the serial result.  Built plain and
 * under -fsanitize=thread (which also reports any data race on shared state).
 * Prints "threads: N calls, M mismatches" and exits non-zero on a mismatch.
 */
#define _POSIX_C_SOURCE 200809L
#include "fivebar.h"

#include <pthread.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#define N_FUNC 12
#define N_STATE 96
#define MAX_OUT (2 * FIVEBAR_NTHETA)

typedef struct {
    double p[FIVEBAR_NP];
    int mode;
    double q[2], dq[2], ddq[2], kp[2], kv[2], qd[2], dqd[2], ddqd[2], phi;
} State;

static State states[N_STATE];
static int ref_status[N_FUNC][N_STATE];
static double ref_out[N_FUNC][N_STATE][MAX_OUT];
static int n_repeat;

static uint64_t rng_s = 12345;
static double urand(void) {
    uint64_t z = (rng_s += 0x9E3779B97F4A7C15ULL);
    z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ULL;
    z = (z ^ (z >> 27)) * 0x94D049BB133111EBULL;
    z ^= z >> 31;
    return (double)(z >> 11) * (1.0 / 9007199254740992.0);
}
static double uni(double a, double b) { return a + (b - a) * urand(); }

static int eval(int f, const State *s, double *out) {
    switch (f) {
    case 0: return fivebar_dependent_angles(s->p, s->mode, s->q, out);
    case 1: return fivebar_mass_matrix(s->p, s->mode, s->q, out);
    case 2: return fivebar_coriolis_matrix(s->p, s->mode, s->q, s->dq, out);
    case 3: return fivebar_gravity_vector(s->p, s->mode, s->q, out);
    case 4: return fivebar_mass_matrix_dot(s->p, s->mode, s->q, s->dq, out);
    case 5: return fivebar_inverse_dynamics(s->p, s->mode, s->q, s->dq, s->ddq, out);
    case 6: return fivebar_forward_dynamics(s->p, s->mode, s->q, s->dq, s->ddq, out);
    case 7: return fivebar_energy(s->p, s->mode, s->q, s->dq, out);
    case 8: return fivebar_base_parameters(s->p, out);
    case 9: return fivebar_regressor(s->p, s->mode, s->q, s->dq, s->ddq, out);
    case 10: return fivebar_computed_torque(s->p, s->mode, s->kp, s->kv, s->q, s->dq, s->qd, s->dqd, s->ddqd, out);
    default:
        return fivebar_sliding_mode(s->p, s->mode, s->kv, s->kp, s->phi, s->q, s->dq, s->qd, s->dqd, s->ddqd, out);
    }
}

static void *worker(void *arg) {
    long id = (long)(intptr_t)arg, bad = 0;
    int r, k;
    for (r = 0; r < n_repeat; ++r)
        for (k = 0; k < N_FUNC * N_STATE; ++k) {
            int idx = (int)((k * 7 + id * 131 + r * 17) % (N_FUNC * N_STATE));
            int f = idx % N_FUNC, i = idx / N_FUNC;
            double out[MAX_OUT];
            int st;
            memset(out, 0, sizeof out);
            st = eval(f, &states[i], out);
            if (st != ref_status[f][i] || memcmp(out, ref_out[f][i], sizeof out) != 0) ++bad;
        }
    return (void *)(intptr_t)bad;
}

int main(int argc, char **argv) {
    static const double T1[FIVEBAR_NP] = {0.08, 0.1, 0.25, 0.25, 0.25, 0.006, 0.028, 0.125, 0.125,
                                          0.91, 0.28, 0.38, 0.38, 0.000847, 0.00063, 0.004002, 0.004002, 9.81};
    pthread_t th[64];
    int nthreads, i, f, n_ok = 0;
    long bad = 0;
    if (argc < 3) {
        fprintf(stderr, "usage: %s NTHREADS NREPEAT\n", argv[0]);
        return 2;
    }
    nthreads = atoi(argv[1]);
    n_repeat = atoi(argv[2]);
    if (nthreads < 1 || nthreads > 64) return 2;
    for (i = 0; i < N_STATE; ++i) {
        State *s = &states[i];
        int j;
        memcpy(s->p, T1, sizeof T1);
        if (i % 3 == 1) s->p[2] = s->p[3] = 0.2; /* loop does not close everywhere */
        if (i % 16 == 5) s->p[9] = s->p[10] = s->p[11] = s->p[12] = s->p[13] = s->p[14] = s->p[15] = s->p[16] = 0.0;
        s->mode = (i & 1) ? 1 : -1;
        if (i % 24 == 7) s->mode = 0; /* an error path too */
        for (j = 0; j < 2; ++j) {
            s->q[j] = uni(-3.2, 3.2);
            s->dq[j] = uni(-8.0, 8.0);
            s->ddq[j] = uni(-40.0, 40.0);
            s->kp[j] = uni(0.0, 400.0);
            s->kv[j] = uni(0.0, 40.0);
            s->qd[j] = s->q[j] + uni(-0.3, 0.3);
            s->dqd[j] = uni(-8.0, 8.0);
            s->ddqd[j] = uni(-40.0, 40.0);
        }
        s->phi = (i % 4 == 0) ? 0.0 : uni(0.0, 0.5);
    }
    for (f = 0; f < N_FUNC; ++f)
        for (i = 0; i < N_STATE; ++i) {
            memset(ref_out[f][i], 0, sizeof ref_out[f][i]);
            ref_status[f][i] = eval(f, &states[i], ref_out[f][i]);
            n_ok += ref_status[f][i] == FIVEBAR_OK;
        }
    for (i = 0; i < nthreads; ++i)
        if (pthread_create(&th[i], NULL, worker, (void *)(intptr_t)i) != 0) {
            fprintf(stderr, "pthread_create failed\n");
            return 2;
        }
    for (i = 0; i < nthreads; ++i) {
        void *r;
        pthread_join(th[i], &r);
        bad += (long)(intptr_t)r;
    }
    printf("threads: %d threads, %ld calls (%d of %d serial results OK), %ld mismatches\n", nthreads,
           (long)nthreads * n_repeat * N_FUNC * N_STATE, n_ok, N_FUNC * N_STATE, bad);
    return bad ? 1 : 0;
}
