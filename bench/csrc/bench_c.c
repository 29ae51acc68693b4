/*
 * C-level timings of the public fivebar_* API (python -m bench drives it).
 *
 * Usage: bench_c STATES_FILE REPEATS CALLS
 *   STATES_FILE: raw little-endian doubles written by bench/states.py:
 *     n, p[FIVEBAR_NP], then n rows of BENCH_ROW doubles
 *     (q1 q2 dq1 dq2 ddq1 ddq2 tau1 tau2 qdes1 qdes2 dqdes1 dqdes2 ddqdes1 ddqdes2),
 *     every row a consistent, non-singular state of mode +1.
 *   REPEATS: timed rounds (at most BENCH_MAX_REPEATS); CALLS: calls per kernel per round.
 * Prints one JSON object: {"name": [ns per call of each repeat], ...}.
 *
 * Each timed loop cycles through the n states so that no call can be hoisted
 * out of the loop, and folds one output into a volatile sink so that none
 * can be dropped.
 *
 * Built two ways (bench/bench.mk):
 *   build/bench_c      linked against build/libfivebar.so (what a user links);
 *   build/bench_c_raw  compiled together with the generated C sources, without
 *                      -fvisibility=hidden, with BENCH_RAW defined, so it can
 *                      also call the internal CasADi body
 *                      fivebar_cg_inverse_dynamics directly (no input checks).
 */
#define _POSIX_C_SOURCE 199309L
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "fivebar.h"
#ifdef BENCH_RAW
#include "fivebar_model.h"
#endif

#define BENCH_ROW 14
#define BENCH_MAX_STATES 65536
#define BENCH_MAX_REPEATS 101

static double g_p[FIVEBAR_NP];
static double g_rows[BENCH_MAX_STATES][BENCH_ROW];
static long g_n;
static volatile double g_sink;

/* Gains of the paper's scenario (sim/scenarios/paper.toml). */
static const double KP[2] = {50.0, 100.0}, KV[2] = {10.0, 40.0};
static const double SM_P[2] = {100.0, 200.0}, SM_KS[2] = {2.0, 8.0}, SM_PHI = 0.2;

static double now_ns(void) {
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (double)ts.tv_sec * 1e9 + (double)ts.tv_nsec;
}

#define Q(i) (&g_rows[(i)][0])
#define DQ(i) (&g_rows[(i)][2])
#define DDQ(i) (&g_rows[(i)][4])
#define TAU(i) (&g_rows[(i)][6])
#define QDES(i) (&g_rows[(i)][8])
#define DQDES(i) (&g_rows[(i)][10])
#define DDQDES(i) (&g_rows[(i)][12])

/* One kernel: body of the timed loop for state index i; returns a status
 * (checked once per repeat: a failing call would make the timing meaningless). */
typedef int (*kernel_fn)(long i, double *acc);

static int k_dependent_angles(long i, double *acc) {
    double o[2];
    int st = fivebar_dependent_angles(g_p, 1, Q(i), o);
    *acc += o[0];
    return st;
}
static int k_mass_matrix(long i, double *acc) {
    double o[4];
    int st = fivebar_mass_matrix(g_p, 1, Q(i), o);
    *acc += o[0];
    return st;
}
static int k_coriolis_matrix(long i, double *acc) {
    double o[4];
    int st = fivebar_coriolis_matrix(g_p, 1, Q(i), DQ(i), o);
    *acc += o[0];
    return st;
}
static int k_gravity_vector(long i, double *acc) {
    double o[2];
    int st = fivebar_gravity_vector(g_p, 1, Q(i), o);
    *acc += o[0];
    return st;
}
static int k_inverse_dynamics(long i, double *acc) {
    double o[2];
    int st = fivebar_inverse_dynamics(g_p, 1, Q(i), DQ(i), DDQ(i), o);
    *acc += o[0];
    return st;
}
static int k_forward_dynamics(long i, double *acc) {
    double o[2];
    int st = fivebar_forward_dynamics(g_p, 1, Q(i), DQ(i), TAU(i), o);
    *acc += o[0];
    return st;
}
static int k_regressor(long i, double *acc) {
    double o[2 * FIVEBAR_NTHETA];
    int st = fivebar_regressor(g_p, 1, Q(i), DQ(i), DDQ(i), o);
    *acc += o[0];
    return st;
}
static int k_computed_torque(long i, double *acc) {
    double o[2];
    int st = fivebar_computed_torque(g_p, 1, KP, KV, Q(i), DQ(i), QDES(i), DQDES(i), DDQDES(i), o);
    *acc += o[0];
    return st;
}
static int k_sliding_mode(long i, double *acc) {
    double o[2];
    int st = fivebar_sliding_mode(g_p, 1, SM_P, SM_KS, SM_PHI, Q(i), DQ(i), QDES(i), DQDES(i), DDQDES(i), o);
    *acc += o[0];
    return st;
}

/* One closed-loop step as hmsim does it with the controller sampled at dt:
 * one sliding-mode call, then classical RK4 with the torque held, i.e. four
 * forward-dynamics evaluations.  dt = 1e-4 s as in the paper's scenario. */
static int k_rk4_step(long i, double *acc) {
    const double dt = 1e-4;
    double x[4], k[4][4], xs[4], tau[2];
    int s, j, st;
    memcpy(x, Q(i), 2 * sizeof(double));
    memcpy(x + 2, DQ(i), 2 * sizeof(double));
    st = fivebar_sliding_mode(g_p, 1, SM_P, SM_KS, SM_PHI, x, x + 2, QDES(i), DQDES(i), DDQDES(i), tau);
    if (st != FIVEBAR_OK) return st;
    for (s = 0; s < 4; ++s) {
        const double h = (s == 0) ? 0.0 : (s == 3 ? dt : 0.5 * dt);
        for (j = 0; j < 4; ++j) xs[j] = x[j] + (s == 0 ? 0.0 : h * k[s - 1][j]);
        k[s][0] = xs[2];
        k[s][1] = xs[3];
        st = fivebar_forward_dynamics(g_p, 1, xs, xs + 2, tau, &k[s][2]);
        if (st != FIVEBAR_OK) return st;
    }
    for (j = 0; j < 4; ++j) x[j] += dt / 6.0 * (k[0][j] + 2.0 * k[1][j] + 2.0 * k[2][j] + k[3][j]);
    *acc += x[0];
    return FIVEBAR_OK;
}

#ifdef BENCH_RAW
/* The CasADi body alone, called the way generated/fivebar.c calls it but
 * without the input checks, the guard checks and the output copy. */
static int k_inverse_dynamics_body(long i, double *acc) {
    const double *arg[fivebar_cg_inverse_dynamics_SZ_ARG];
    double *res[fivebar_cg_inverse_dynamics_SZ_RES];
    double tau[2], guard[2], sigma = 1.0;
    int st;
    arg[0] = g_p;
    arg[1] = &sigma;
    arg[2] = Q(i);
    arg[3] = DQ(i);
    arg[4] = DDQ(i);
    res[0] = tau;
    res[1] = guard;
    st = fivebar_cg_inverse_dynamics(arg, res, 0, 0, 0);
    *acc += tau[0] + guard[0];
    return st;
}
#endif

/* Transcendental calls on varied arguments taken from the states, for the
 * operation-count floor.  Independent calls (throughput, as an optimising
 * compiler can overlap them in straight-line generated code). */
static int k_sin(long i, double *acc) {
    *acc += sin(g_rows[i][0]);
    return 0;
}
static int k_cos(long i, double *acc) {
    *acc += cos(g_rows[i][0]);
    return 0;
}
static int k_atan2(long i, double *acc) {
    *acc += atan2(g_rows[i][2], g_rows[i][3] + 0.5);
    return 0;
}
static int k_sqrt(long i, double *acc) {
    *acc += sqrt(fabs(g_rows[i][2]) + 0.1);
    return 0;
}
/* Arithmetic costs: 8 independent operations per call, summed as a tree so
 * that only one addition per call is on the loop-carried chain; these measure
 * throughput (8 muls + 8 adds, or 8 divs + 8 adds, per call). */
static int k_mul8(long i, double *acc) {
    const double *r = g_rows[i];
    *acc += ((r[0] * r[1] + r[2] * r[3]) + (r[4] * r[5] + r[6] * r[7]))
            + ((r[8] * r[9] + r[10] * r[11]) + (r[12] * r[13] + r[0] * r[13]));
    return 0;
}
static int k_div8(long i, double *acc) {
    const double *r = g_rows[i];
    *acc += ((r[0] / (r[1] + 3.0) + r[2] / (r[3] + 3.0)) + (r[4] / (r[5] + 9.0) + r[6] / (r[7] + 3.0)))
            + ((r[8] / (r[9] + 3.0) + r[10] / (r[11] + 3.0)) + (r[12] / (r[13] + 9.0) + r[1] / (r[0] + 9.0)));
    return 0;
}
/* The loop itself (index arithmetic, sink), subtracted by nobody: reported
 * so a reader can see it is negligible. */
static int k_empty(long i, double *acc) {
    *acc += g_rows[i][0];
    return 0;
}

struct kernel {
    const char *name;
    kernel_fn fn;
    int calls_divisor; /* heavy kernels run CALLS / divisor times */
};

static const struct kernel KERNELS[] = {
    {"empty_loop", k_empty, 1},
    {"sin", k_sin, 1},
    {"cos", k_cos, 1},
    {"atan2", k_atan2, 1},
    {"sqrt", k_sqrt, 1},
    {"mul_add_x8", k_mul8, 1},
    {"div_add_x8", k_div8, 1},
    {"fivebar_dependent_angles", k_dependent_angles, 1},
    {"fivebar_mass_matrix", k_mass_matrix, 1},
    {"fivebar_coriolis_matrix", k_coriolis_matrix, 1},
    {"fivebar_gravity_vector", k_gravity_vector, 1},
    {"fivebar_inverse_dynamics", k_inverse_dynamics, 1},
    {"fivebar_forward_dynamics", k_forward_dynamics, 1},
    {"fivebar_regressor", k_regressor, 1},
    {"fivebar_computed_torque", k_computed_torque, 1},
    {"fivebar_sliding_mode", k_sliding_mode, 1},
    {"rk4_step_sliding_mode", k_rk4_step, 4},
#ifdef BENCH_RAW
    {"fivebar_cg_inverse_dynamics", k_inverse_dynamics_body, 1},
#endif
};

static int load_states(const char *path) {
    FILE *f = fopen(path, "rb");
    double n;
    int ok;
    if (!f) return 0;
    ok = fread(&n, sizeof n, 1, f) == 1 && n >= 1 && n <= BENCH_MAX_STATES;
    if (ok) {
        g_n = (long)n;
        ok = fread(g_p, sizeof(double), FIVEBAR_NP, f) == FIVEBAR_NP
             && fread(g_rows, sizeof(double) * BENCH_ROW, (size_t)g_n, f) == (size_t)g_n;
    }
    fclose(f);
    return ok;
}

int main(int argc, char **argv) {
    long repeats, calls;
    size_t k;
    if (argc != 4 || !load_states(argv[1])) {
        fprintf(stderr, "usage: %s STATES_FILE REPEATS CALLS (states file unreadable or malformed)\n", argv[0]);
        return 2;
    }
    repeats = strtol(argv[2], NULL, 10);
    calls = strtol(argv[3], NULL, 10);
    if (repeats < 1 || calls < 1) {
        fprintf(stderr, "REPEATS and CALLS must be >= 1\n");
        return 2;
    }
    {
        /* Repeats are interleaved (every kernel once per round) so that a
         * burst of load from other jobs hits all kernels alike. */
        const size_t nk = sizeof KERNELS / sizeof KERNELS[0];
        static double ns[sizeof KERNELS / sizeof KERNELS[0]][BENCH_MAX_REPEATS];
        long r;
        if (repeats > BENCH_MAX_REPEATS) repeats = BENCH_MAX_REPEATS;
        for (r = -1; r < repeats; ++r) { /* r = -1: warm-up, not reported */
            for (k = 0; k < nk; ++k) {
                const struct kernel *kn = &KERNELS[k];
                long ncalls = calls / kn->calls_divisor, c, i;
                double acc = 0.0, t0, t1;
                int bad = 0;
                if (ncalls < 1) ncalls = 1;
                t0 = now_ns();
                for (c = 0, i = 0; c < ncalls; ++c) {
                    bad |= kn->fn(i, &acc);
                    if (++i == g_n) i = 0;
                }
                t1 = now_ns();
                g_sink = acc;
                if (bad) {
                    fprintf(stderr, "%s: a call returned a non-OK status\n", kn->name);
                    return 1;
                }
                if (r >= 0) ns[k][r] = (t1 - t0) / (double)ncalls;
            }
        }
        printf("{\"n_states\": %ld, \"calls\": %ld, \"repeats\": %ld", g_n, calls, repeats);
        for (k = 0; k < nk; ++k) {
            printf(", \"%s\": [", KERNELS[k].name);
            for (r = 0; r < repeats; ++r) printf("%s%.4f", r ? ", " : "", ns[k][r]);
            printf("]");
        }
    }
    printf("}\n");
    return 0;
}
