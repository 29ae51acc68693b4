/*
 * C-level timings of a generated library's public API (python -m hmgen.bench
 * drives it).  The model calls and sizes come from the library's plant
 * header (compiled with -DHM_PLANT_HEADER='"<p>_plant.h"'), so the same
 * source times any mechanism.
 *
 * Usage: bench_c STATES_FILE REPEATS CALLS
 *   STATES_FILE: raw little-endian doubles written by bench/harness.py:
 *     n, p[HMPLANT_NP], the gains Kp Kv P Ks [HMPLANT_NQ each] and phi,
 *     then n rows of BENCH_ROW doubles (q dq ddq tau q_des dq_des ddq_des,
 *     HMPLANT_NQ each), every row a consistent, non-singular state of mode +1.
 *   REPEATS: timed rounds (at most BENCH_MAX_REPEATS); CALLS: calls per kernel per round.
 * Prints one JSON object: {"name": [ns per call of each repeat], ...}.
 *
 * Each timed loop cycles through the n states so that no call can be hoisted
 * out of the loop, and folds one output into a volatile sink so that none
 * can be dropped.
 *
 * Built two ways (bench/bench.mk):
 *   build/bench_c      linked against build/lib<p>.so (what a user links);
 *   build/bench_c_raw  with the checking layer compiled in
 *                      (-DBENCH_RAW_SOURCE='"<p>.c"') and BENCH_RAW_BODY naming
 *                      its internal CasADi body of inverse dynamics
 *                      (<p>_cg_inverse_dynamics), so it can also call that
 *                      body directly (no input checks).
 */
#define _POSIX_C_SOURCE 199309L
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#ifndef HM_PLANT_HEADER
#define HM_PLANT_HEADER "fivebar_plant.h"
#endif
#include HM_PLANT_HEADER
#ifdef BENCH_RAW_SOURCE
/* The bodies are static to the checking layer, so the raw build compiles
 * that layer (<p>.c) into this translation unit. */
#include BENCH_RAW_SOURCE
#endif

#define NQ HMPLANT_NQ
#define BENCH_ROW (7 * NQ)
#define BENCH_MAX_STATES 65536
#define BENCH_MAX_REPEATS 101

static double g_p[HMPLANT_NP];
static double g_rows[BENCH_MAX_STATES][BENCH_ROW];
static long g_n;
static volatile double g_sink;

/* Controller gains, from the states file (python -m hmgen.bench takes them from
 * the scenario). */
static double KP[NQ], KV[NQ], SM_P[NQ], SM_KS[NQ], SM_PHI;

/* Thread CPU time: time spent descheduled on a shared machine is not the
 * cost of a call (bench/csrc/peer_ours.h uses the same clock). */
static double now_ns(void) {
    struct timespec ts;
    clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
    return (double)ts.tv_sec * 1e9 + (double)ts.tv_nsec;
}

#define Q(i) (&g_rows[(i)][0])
#define DQ(i) (&g_rows[(i)][NQ])
#define DDQ(i) (&g_rows[(i)][2 * NQ])
#define TAU(i) (&g_rows[(i)][3 * NQ])
#define QDES(i) (&g_rows[(i)][4 * NQ])
#define DQDES(i) (&g_rows[(i)][5 * NQ])
#define DDQDES(i) (&g_rows[(i)][6 * NQ])

/* One kernel: body of the timed loop for state index i; returns a status
 * (checked once per repeat: a failing call would make the timing meaningless). */
typedef int (*kernel_fn)(long i, double *acc);

static int k_dependent_angles(long i, double *acc) {
    double o[HMPLANT_NDEP];
    int st = HMPLANT_DEPENDENT_ANGLES(g_p, 1, Q(i), o);
    *acc += o[0];
    return st;
}
static int k_mass_matrix(long i, double *acc) {
    double o[NQ * NQ];
    int st = HMPLANT_MASS_MATRIX(g_p, 1, Q(i), o);
    *acc += o[0];
    return st;
}
static int k_coriolis_matrix(long i, double *acc) {
    double o[NQ * NQ];
    int st = HMPLANT_CORIOLIS_MATRIX(g_p, 1, Q(i), DQ(i), o);
    *acc += o[0];
    return st;
}
static int k_gravity_vector(long i, double *acc) {
    double o[NQ];
    int st = HMPLANT_GRAVITY_VECTOR(g_p, 1, Q(i), o);
    *acc += o[0];
    return st;
}
static int k_inverse_dynamics(long i, double *acc) {
    double o[NQ];
    int st = HMPLANT_INVERSE_DYNAMICS(g_p, 1, Q(i), DQ(i), DDQ(i), o);
    *acc += o[0];
    return st;
}
/* The validated-model forms: parameters and mode checked once, in
 * HMPLANT_MODEL_INIT (load_states), so a call checks only the state. */
static HMPLANT_MODEL g_model;
static int k_model_inverse_dynamics(long i, double *acc) {
    double o[NQ];
    int st = HMPLANT_MODEL_INVERSE_DYNAMICS(&g_model, Q(i), DQ(i), DDQ(i), o);
    *acc += o[0];
    return st;
}
static int k_model_forward_dynamics(long i, double *acc) {
    double o[NQ];
    int st = HMPLANT_MODEL_FORWARD_DYNAMICS(&g_model, Q(i), DQ(i), TAU(i), o);
    *acc += o[0];
    return st;
}
static int k_forward_dynamics(long i, double *acc) {
    double o[NQ];
    int st = HMPLANT_FORWARD_DYNAMICS(g_p, 1, Q(i), DQ(i), TAU(i), o);
    *acc += o[0];
    return st;
}
static int k_regressor(long i, double *acc) {
    double o[NQ * HMPLANT_NTHETA];
    int st = HMPLANT_REGRESSOR(g_p, 1, Q(i), DQ(i), DDQ(i), o);
    *acc += o[0];
    return st;
}
static int k_computed_torque(long i, double *acc) {
    double o[NQ];
    int st = HMPLANT_COMPUTED_TORQUE(g_p, 1, KP, KV, Q(i), DQ(i), QDES(i), DQDES(i), DDQDES(i), o);
    *acc += o[0];
    return st;
}
static int k_sliding_mode(long i, double *acc) {
    double o[NQ];
    int st = HMPLANT_SLIDING_MODE(g_p, 1, SM_P, SM_KS, SM_PHI, Q(i), DQ(i), QDES(i), DQDES(i), DDQDES(i), o);
    *acc += o[0];
    return st;
}

/* One closed-loop step as hmsim does it with the controller sampled at dt:
 * one sliding-mode call, then classical RK4 with the torque held, i.e. four
 * forward-dynamics evaluations.  dt = 1e-4 s as in the paper's scenario. */
static int k_rk4_step(long i, double *acc) {
    const double dt = 1e-4;
    double x[2 * NQ], k[4][2 * NQ], xs[2 * NQ], tau[NQ];
    int s, j, st;
    memcpy(x, Q(i), NQ * sizeof(double));
    memcpy(x + NQ, DQ(i), NQ * sizeof(double));
    st = HMPLANT_SLIDING_MODE(g_p, 1, SM_P, SM_KS, SM_PHI, x, x + NQ, QDES(i), DQDES(i), DDQDES(i), tau);
    if (st != HMPLANT_OK) return st;
    for (s = 0; s < 4; ++s) {
        const double h = (s == 0) ? 0.0 : (s == 3 ? dt : 0.5 * dt);
        for (j = 0; j < 2 * NQ; ++j) xs[j] = x[j] + (s == 0 ? 0.0 : h * k[s - 1][j]);
        for (j = 0; j < NQ; ++j) k[s][j] = xs[NQ + j];
        st = HMPLANT_FORWARD_DYNAMICS(g_p, 1, xs, xs + NQ, tau, &k[s][NQ]);
        if (st != HMPLANT_OK) return st;
    }
    for (j = 0; j < 2 * NQ; ++j) x[j] += dt / 6.0 * (k[0][j] + 2.0 * k[1][j] + 2.0 * k[2][j] + k[3][j]);
    *acc += x[0];
    return HMPLANT_OK;
}

/* The same step through the validated-model API (parameters and mode
 * checked once, in HMPLANT_MODEL_INIT): what hmsim would cost per step if
 * it held a model for the plant and one for the controller. */
static int k_rk4_step_model(long i, double *acc) {
    const double dt = 1e-4;
    double x[2 * NQ], k[4][2 * NQ], xs[2 * NQ], tau[NQ];
    int s, j, st;
    memcpy(x, Q(i), NQ * sizeof(double));
    memcpy(x + NQ, DQ(i), NQ * sizeof(double));
    st = HMPLANT_MODEL_SLIDING_MODE(&g_model, SM_P, SM_KS, SM_PHI, x, x + NQ, QDES(i), DQDES(i), DDQDES(i), tau);
    if (st != HMPLANT_OK) return st;
    for (s = 0; s < 4; ++s) {
        const double h = (s == 0) ? 0.0 : (s == 3 ? dt : 0.5 * dt);
        for (j = 0; j < 2 * NQ; ++j) xs[j] = x[j] + (s == 0 ? 0.0 : h * k[s - 1][j]);
        for (j = 0; j < NQ; ++j) k[s][j] = xs[NQ + j];
        st = HMPLANT_MODEL_FORWARD_DYNAMICS(&g_model, xs, xs + NQ, tau, &k[s][NQ]);
        if (st != HMPLANT_OK) return st;
    }
    for (j = 0; j < 2 * NQ; ++j) x[j] += dt / 6.0 * (k[0][j] + 2.0 * k[1][j] + 2.0 * k[2][j] + k[3][j]);
    *acc += x[0];
    return HMPLANT_OK;
}

#ifdef BENCH_RAW_BODY
/* The CasADi body alone, called the way the checking layer calls it but
 * without the input checks, the guard checks and the output copy. */
static int k_inverse_dynamics_body(long i, double *acc) {
    /* Generous scratch: the body needs a few hundred doubles (WORK_W in the
     * generated checking layer); too small would be an out-of-bounds write. */
    static double w[1 << 16];
    const double *arg[16];
    double *res[8];
    double tau[NQ], guard[64], sigma = 1.0;
    int st;
    arg[0] = g_p;
    arg[1] = &sigma;
    arg[2] = Q(i);
    arg[3] = DQ(i);
    arg[4] = DDQ(i);
    res[0] = tau;
    res[1] = guard;
    st = BENCH_RAW_BODY(arg, res, 0, w, 0);
    *acc += tau[0] + guard[0];
    return st;
}
#endif

/* Unit costs for the operation-count floor.  Each primitive comes at two
 * sizes, k and 2k independent operations per call, summed as a tree so that
 * one addition per call sits on the loop-carried chain.  A call's time is
 * not its operations' cost plus the loop's: the out-of-order core overlaps
 * cheap operations with the loop's own chain (a store and reload of *acc),
 * so subtracting the empty loop gives about zero for an addition.  The
 * difference of the two sizes over k cancels the loop and that overlap
 * (both sizes exceed the chain), leaving the throughput cost of one more
 * operation.  Arguments are varied, taken from the states. */
/* Element j of state row i, for kernels that want more values than a row has. */
#define R(j) g_rows[i][(j) % BENCH_ROW]
/* A distinct constant per term (no two terms are the same expression). */
#define C(j) (1.0 + (j) * 0.0078125)
static int k_sin2(long i, double *acc) {
    *acc += sin(R(0)) + sin(R(1));
    return 0;
}
static int k_sin4(long i, double *acc) {
    *acc += (sin(R(0)) + sin(R(1))) + (sin(R(8)) + sin(R(9)));
    return 0;
}
static int k_cos2(long i, double *acc) {
    *acc += cos(R(0)) + cos(R(1));
    return 0;
}
static int k_cos4(long i, double *acc) {
    *acc += (cos(R(0)) + cos(R(1))) + (cos(R(8)) + cos(R(9)));
    return 0;
}
static int k_atan2_2(long i, double *acc) {
    *acc += atan2(R(2), R(3) + 0.5) + atan2(R(4), R(5) + 0.5);
    return 0;
}
static int k_atan2_4(long i, double *acc) {
    *acc += (atan2(R(2), R(3) + 0.5) + atan2(R(4), R(5) + 0.5))
            + (atan2(R(10), R(11) + 0.5) + atan2(R(12), R(13) + 0.5));
    return 0;
}
#define SQ(j) sqrt(fabs(R(j)) + C(j))
static int k_sqrt4(long i, double *acc) {
    *acc += (SQ(2) + SQ(3)) + (SQ(4) + SQ(5));
    return 0;
}
static int k_sqrt8(long i, double *acc) {
    *acc += ((SQ(2) + SQ(3)) + (SQ(4) + SQ(5))) + ((SQ(10) + SQ(11)) + (SQ(12) + SQ(13)));
    return 0;
}
/* k multiplications and k additions */
#define MA4(j) ((R(j) * C(j) + R((j) + 1) * C((j) + 1)) + (R((j) + 2) * C((j) + 2) + R((j) + 3) * C((j) + 3)))
#define MA16(j) ((MA4(j) + MA4((j) + 4)) + (MA4((j) + 8) + MA4((j) + 12)))
#define MA32(j) (MA16(j) + MA16((j) + 16))
static int k_mul32(long i, double *acc) {
    *acc += MA32(0);
    return 0;
}
static int k_mul64(long i, double *acc) {
    *acc += MA32(0) + MA32(32);
    return 0;
}
/* k divisions, each with two additions (denominator and sum) */
#define DV(j) (R(j) / (fabs(R((j) + 5)) + 3.0 * C(j)))
#define DV4(j) ((DV(j) + DV((j) + 1)) + (DV((j) + 2) + DV((j) + 3)))
static int k_div8(long i, double *acc) {
    *acc += DV4(0) + DV4(4);
    return 0;
}
static int k_div16(long i, double *acc) {
    *acc += (DV4(0) + DV4(4)) + (DV4(8) + DV4(12));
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
    {"sin_x2", k_sin2, 1},
    {"sin_x4", k_sin4, 1},
    {"cos_x2", k_cos2, 1},
    {"cos_x4", k_cos4, 1},
    {"atan2_x2", k_atan2_2, 1},
    {"atan2_x4", k_atan2_4, 1},
    {"sqrt_x4", k_sqrt4, 1},
    {"sqrt_x8", k_sqrt8, 1},
    {"mul_add_x32", k_mul32, 1},
    {"mul_add_x64", k_mul64, 1},
    {"div_add_x8", k_div8, 1},
    {"div_add_x16", k_div16, 1},
    {HMPLANT_PREFIX "_dependent_angles", k_dependent_angles, 1},
    {HMPLANT_PREFIX "_mass_matrix", k_mass_matrix, 1},
    {HMPLANT_PREFIX "_coriolis_matrix", k_coriolis_matrix, 1},
    {HMPLANT_PREFIX "_gravity_vector", k_gravity_vector, 1},
    {HMPLANT_PREFIX "_inverse_dynamics", k_inverse_dynamics, 1},
    {HMPLANT_PREFIX "_forward_dynamics", k_forward_dynamics, 1},
    {HMPLANT_PREFIX "_model_inverse_dynamics", k_model_inverse_dynamics, 1},
    {HMPLANT_PREFIX "_model_forward_dynamics", k_model_forward_dynamics, 1},
    {HMPLANT_PREFIX "_regressor", k_regressor, 1},
    {HMPLANT_PREFIX "_computed_torque", k_computed_torque, 1},
    {HMPLANT_PREFIX "_sliding_mode", k_sliding_mode, 1},
    {"rk4_step_sliding_mode", k_rk4_step, 4},
    {"rk4_step_model", k_rk4_step_model, 4},
#ifdef BENCH_RAW_BODY
    {HMPLANT_PREFIX "_cg_inverse_dynamics", k_inverse_dynamics_body, 1},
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
        ok = fread(g_p, sizeof(double), HMPLANT_NP, f) == HMPLANT_NP
             && fread(KP, sizeof(double), NQ, f) == NQ && fread(KV, sizeof(double), NQ, f) == NQ
             && fread(SM_P, sizeof(double), NQ, f) == NQ && fread(SM_KS, sizeof(double), NQ, f) == NQ
             && fread(&SM_PHI, sizeof(double), 1, f) == 1
             && fread(g_rows, sizeof(double) * BENCH_ROW, (size_t)g_n, f) == (size_t)g_n
             && HMPLANT_MODEL_INIT(&g_model, g_p, 1) == HMPLANT_OK;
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
