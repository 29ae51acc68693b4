/*
 * Fuzz harness for the public fivebar API (generated/fivebar.h).
 *
 * usage: fuzz_api SEED NCALLS [-v]     run NCALLS checked calls, print a table
 *        fuzz_api --list               print the functions this harness covers
 *
 * Every call gets freshly drawn inputs of one "input class" (valid states,
 * near-singular states, NULL pointers, bad mode, bad parameters, NaN/Inf,
 * negative gains, extreme magnitudes, raw random bit patterns, ...).  For
 * each call the harness checks, independently of the library:
 *
 *   1. the status is one of the fivebar_status values;
 *   2. the status is allowed by the documented rules: if the inputs break a
 *      rule (NULL, mode, parameters, non-finite input, negative gain/phi) the
 *      status is one of the broken rules' statuses; otherwise it is OK or a
 *      runtime fault (not assembled, singular, singular inertia for forward
 *      dynamics only, non-finite output only for extreme-magnitude inputs);
 *   3. on OK every output is finite (the outputs are prefilled with NaN
 *      sentinels, so this also proves every element was written);
 *   4. on failure every output still holds its sentinel, bit for bit;
 *   5. no input buffer was modified;
 *   6. (near-)singular and non-assembled verdicts agree across functions:
 *      a geometry status from any function equals fivebar_dependent_angles'
 *      verdict on the same (p, mode, q).
 *
 * Buffers are heap arrays of exactly the documented length, so a read or
 * write one element past the end is an AddressSanitizer finding.  The PRNG is
 * splitmix64 seeded from the command line: a run is reproducible bit for bit.
 */
#include "fivebar.h"

#include <float.h>
#include <limits.h>
#include <math.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#define FZ_PI 3.14159265358979323846

/* ------------------------------------------------------------------ PRNG */
static uint64_t rng_s;

static uint64_t next_u64(void) {
    uint64_t z = (rng_s += 0x9E3779B97F4A7C15ULL);
    z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ULL;
    z = (z ^ (z >> 27)) * 0x94D049BB133111EBULL;
    return z ^ (z >> 31);
}
static double urand(void) { return (double)(next_u64() >> 11) * (1.0 / 9007199254740992.0); }
static double uni(double a, double b) { return a + (b - a) * urand(); }
static int irand(int n) { return (int)(next_u64() % (uint64_t)n); }
static double bits_to_double(uint64_t u) {
    double d;
    memcpy(&d, &u, sizeof d);
    return d;
}
static int is_finite(double x) { return x - x == 0.0; }

/* ------------------------------------------------------------------ API table */
enum { B_P, B_Q, B_DQ, B_DDQ, B_TAU, B_KP, B_KV, B_PS, B_KS, B_QDES, B_DQDES, B_DDQDES, N_BUF };
static const char *const BUF_NAME[N_BUF] = {"p", "q", "dq", "ddq", "tau", "Kp", "Kv", "P", "Ks",
                                            "q_des", "dq_des", "ddq_des"};
static const int BUF_LEN[N_BUF] = {FIVEBAR_NP, 2, 2, 2, 2, 2, 2, 2, 2, 2, 2, 2};
static int buf_is_gain(int b) { return b == B_KP || b == B_KV || b == B_PS || b == B_KS; }

enum {
    F_DEP, F_MM, F_COR, F_GRAV, F_MMDOT, F_ID, F_FD, F_EN, F_BASE, F_REG, F_CT, F_SMC, N_FUNC,
    F_MSG = N_FUNC /* fivebar_status_message, fuzzed separately */
};
typedef struct {
    const char *name;
    int has_mode, has_phi;
    int n_in;           /* pointer inputs, in call order */
    int in[9];          /* buffer ids */
    const char *out_name;
    int n_out;          /* output length */
} FuncDesc;

static const FuncDesc FN[N_FUNC] = {
    {"fivebar_dependent_angles", 1, 0, 2, {B_P, B_Q}, "q34", 2},
    {"fivebar_mass_matrix", 1, 0, 2, {B_P, B_Q}, "D", 4},
    {"fivebar_coriolis_matrix", 1, 0, 3, {B_P, B_Q, B_DQ}, "C", 4},
    {"fivebar_gravity_vector", 1, 0, 2, {B_P, B_Q}, "G", 2},
    {"fivebar_mass_matrix_dot", 1, 0, 3, {B_P, B_Q, B_DQ}, "Ddot", 4},
    {"fivebar_inverse_dynamics", 1, 0, 4, {B_P, B_Q, B_DQ, B_DDQ}, "tau", 2},
    {"fivebar_forward_dynamics", 1, 0, 4, {B_P, B_Q, B_DQ, B_TAU}, "ddq", 2},
    {"fivebar_energy", 1, 0, 3, {B_P, B_Q, B_DQ}, "kinetic_potential", 2},
    {"fivebar_base_parameters", 0, 0, 1, {B_P}, "theta", FIVEBAR_NTHETA},
    {"fivebar_regressor", 1, 0, 4, {B_P, B_Q, B_DQ, B_DDQ}, "Y", 2 * FIVEBAR_NTHETA},
    {"fivebar_computed_torque", 1, 0, 8, {B_P, B_KP, B_KV, B_Q, B_DQ, B_QDES, B_DQDES, B_DDQDES}, "tau", 2},
    {"fivebar_sliding_mode", 1, 1, 8, {B_P, B_PS, B_KS, B_Q, B_DQ, B_QDES, B_DQDES, B_DDQDES}, "tau", 2},
};

/* One call with the given argument pointers (any may be NULL). */
static int call(int f, const double *const a[9], int mode, double phi, double *out) {
    switch (f) {
    case F_DEP: return fivebar_dependent_angles(a[0], mode, a[1], out);
    case F_MM: return fivebar_mass_matrix(a[0], mode, a[1], out);
    case F_COR: return fivebar_coriolis_matrix(a[0], mode, a[1], a[2], out);
    case F_GRAV: return fivebar_gravity_vector(a[0], mode, a[1], out);
    case F_MMDOT: return fivebar_mass_matrix_dot(a[0], mode, a[1], a[2], out);
    case F_ID: return fivebar_inverse_dynamics(a[0], mode, a[1], a[2], a[3], out);
    case F_FD: return fivebar_forward_dynamics(a[0], mode, a[1], a[2], a[3], out);
    case F_EN: return fivebar_energy(a[0], mode, a[1], a[2], out);
    case F_BASE: return fivebar_base_parameters(a[0], out);
    case F_REG: return fivebar_regressor(a[0], mode, a[1], a[2], a[3], out);
    case F_CT: return fivebar_computed_torque(a[0], mode, a[1], a[2], a[3], a[4], a[5], a[6], a[7], out);
    case F_SMC: return fivebar_sliding_mode(a[0], mode, a[1], a[2], phi, a[3], a[4], a[5], a[6], a[7], out);
    default: abort();
    }
}

/* ------------------------------------------------------------------ statuses */
#define N_STATUS 10 /* 0 .. -9 */
static const char *const ST_NAME[N_STATUS] = {"OK", "NULL_POINTER", "NONFINITE_INPUT", "INVALID_PARAMETERS",
                                              "INVALID_MODE", "NOT_ASSEMBLED", "SINGULAR", "SINGULAR_INERTIA",
                                              "NONFINITE_OUTPUT", "INVALID_GAIN"};
#define BIT(st) (1u << (unsigned)(-(st)))

/* ------------------------------------------------------------------ input classes */
enum {
    C_VALID, C_NEAR_SINGULAR, C_NULL, C_MODE, C_BAD_PARAM, C_NONFINITE, C_BAD_GAIN, C_EXTREME_STATE,
    C_EXTREME_PARAM, C_DENORMAL, C_ZERO_INERTIA, C_RANDOM_BITS, C_SEARCH, N_CLASS
};
static const char *const CLASS_NAME[N_CLASS] = {
    "valid random state", "near-singular (|P1P2| ~ L3+L4 or |L3-L4|)", "NULL pointer (one argument)",
    "invalid mode (0, 7, +-2, INT_MIN/MAX, random)", "invalid parameter (one rule broken)",
    "NaN/+-Inf in one input element or phi", "negative gain or phi", "huge angles/velocities (1e17..1e300)",
    "extreme but legal parameters (1e150..1e300, 1e-300)", "denormal inputs/parameters",
    "all masses and inertias zero", "random 64-bit patterns everywhere",
    "boundary search (bisection on q1, start-up)"};
/* class weights (per mille); the start-up search is not drawn */
static const int CLASS_W[N_CLASS] = {250, 100, 70, 50, 110, 110, 60, 70, 40, 40, 30, 70, 0};

/* Base parameter sets: Table 1, Table 2, and two geometries whose loop does
 * not close everywhere (outer boundary L3 + L4 < max|P1P2|; inner boundary
 * |L3 - L4| > min|P1P2| as well). */
#define N_BASE 4
static const double BASE_P[N_BASE][FIVEBAR_NP] = {
    {0.08, 0.1, 0.25, 0.25, 0.25, 0.006, 0.028, 0.125, 0.125, 0.91, 0.28, 0.38, 0.38, 0.000847, 0.00063,
     0.004002, 0.004002, 9.81},
    {0.08, 0.11, 0.24, 0.26, 0.25, 0.007, 0.03, 0.12, 0.13, 1.0, 0.3, 0.4, 0.42, 0.0009, 0.0007, 0.0038, 0.0043,
     9.81},
    {0.08, 0.1, 0.2, 0.2, 0.25, 0.006, 0.028, 0.1, 0.1, 0.91, 0.28, 0.3, 0.3, 0.000847, 0.00063, 0.002, 0.002,
     9.81},
    {0.08, 0.1, 0.3, 0.12, 0.25, 0.006, 0.028, 0.15, 0.06, 0.91, 0.28, 0.45, 0.18, 0.000847, 0.00063, 0.0068,
     0.0004, 9.81},
};

typedef struct {
    double v[N_BUF][FIVEBAR_NP];
    int mode;
    double phi;
    int null_arg; /* -1: none; 0..n_in-1: input; n_in: the output */
    int extreme;  /* magnitudes that may legitimately overflow */
} Inputs;

/* near-boundary configurations found at start-up: (base set, mode, q1, q2) */
#define MAX_NB 512
static struct { int base, mode; double q[2]; } nb[MAX_NB];
static int n_nb;

static double special_nonfinite(void) {
    switch (irand(4)) {
    case 0: return NAN;
    case 1: return -NAN;
    case 2: return INFINITY;
    default: return -INFINITY;
    }
}
static double huge_value(void) {
    static const double H[] = {1e300, -1e300, 1e17, -1e17, 1e154, -1e154, DBL_MAX, -DBL_MAX, 4.5e15, 1e200};
    return H[irand((int)(sizeof H / sizeof H[0]))];
}
static double denormal(void) {
    static const double D[] = {4.9406564584124654e-324, -4.9406564584124654e-324, 2.2250738585072009e-308,
                               1e-310, -1e-310, 0.0, -0.0};
    return D[irand((int)(sizeof D / sizeof D[0]))];
}

static void valid_inputs(Inputs *in, int f, int base) {
    int i;
    memset(in, 0, sizeof *in);
    memcpy(in->v[B_P], BASE_P[base], sizeof BASE_P[base]);
    if (irand(4) == 0) { /* random physically valid variation */
        for (i = 0; i < 5; ++i) in->v[B_P][i] *= uni(0.8, 1.25);
        for (i = 9; i < 17; ++i) in->v[B_P][i] *= uni(0.5, 2.0);
        for (i = 5; i < 9; ++i) in->v[B_P][i] *= uni(-1.0, 2.0); /* Lc may be negative */
        in->v[B_P][17] = uni(-20.0, 20.0);
    }
    in->mode = irand(2) ? 1 : -1;
    in->v[B_Q][0] = uni(-7.0, 7.0);
    in->v[B_Q][1] = uni(-7.0, 7.0);
    for (i = 0; i < 2; ++i) {
        in->v[B_DQ][i] = uni(-10.0, 10.0);
        in->v[B_DDQ][i] = uni(-50.0, 50.0);
        in->v[B_TAU][i] = uni(-5.0, 5.0);
        in->v[B_KP][i] = uni(0.0, 400.0);
        in->v[B_KV][i] = uni(0.0, 40.0);
        in->v[B_PS][i] = uni(0.0, 40.0);
        in->v[B_KS][i] = uni(0.0, 5.0);
        in->v[B_QDES][i] = in->v[B_Q][i] + uni(-0.5, 0.5);
        in->v[B_DQDES][i] = uni(-10.0, 10.0);
        in->v[B_DDQDES][i] = uni(-50.0, 50.0);
    }
    in->phi = irand(5) == 0 ? 0.0 : uni(0.0, 1.0);
    if (irand(50) == 0) in->v[B_KP][irand(2)] = -0.0; /* -0.0 is not negative */
    if (f == F_SMC && irand(50) == 0) in->phi = -0.0;
    in->null_arg = -1;
}

/* Buffer id of a random non-parameter input of f (gain or state), or -1. */
static int random_vector_input(int f) {
    if (FN[f].n_in <= 1) return -1;
    return FN[f].in[1 + irand(FN[f].n_in - 1)];
}
static int random_gain_input(int f) {
    int k, g[8], n = 0;
    for (k = 0; k < FN[f].n_in; ++k)
        if (buf_is_gain(FN[f].in[k])) g[n++] = FN[f].in[k];
    return n ? g[irand(n)] : -1;
}

static void break_one_parameter(double p[]) {
    int i = irand(FIVEBAR_NP);
    if (i < 5) { /* lengths: must be > 0 */
        static const double BAD[] = {0.0, -0.0, -1.0, -1e-300, -4.9406564584124654e-324, -1e300};
        p[i] = irand(3) == 0 ? special_nonfinite() : BAD[irand(6)];
    } else if (i >= 9 && i < 17) { /* masses, inertias: must be >= 0 */
        static const double BAD[] = {-1.0, -1e-300, -4.9406564584124654e-324, -1e300, -0.5};
        p[i] = irand(3) == 0 ? special_nonfinite() : BAD[irand(5)];
    } else { /* Lc, g: only finiteness is required */
        p[i] = special_nonfinite();
    }
}

static int draw_class(void) {
    int r = irand(1000), c;
    for (c = 0; c < N_CLASS; ++c) {
        if (r < CLASS_W[c]) return c;
        r -= CLASS_W[c];
    }
    return C_VALID;
}

static int make_inputs(Inputs *in, int f, int cls) {
    int b, i, k;
    valid_inputs(in, f, irand(N_BASE));
    switch (cls) {
    case C_VALID: break;
    case C_NEAR_SINGULAR: {
        if (n_nb == 0) return C_VALID;
        k = irand(n_nb);
        valid_inputs(in, f, nb[k].base);
        memcpy(in->v[B_P], BASE_P[nb[k].base], sizeof BASE_P[0]);
        in->mode = nb[k].mode;
        in->v[B_Q][0] = nb[k].q[0];
        in->v[B_Q][1] = nb[k].q[1];
        /* step a log-uniform number of ulps (up to 2^16) either way */
        {
            int steps = (int)ldexp(1.0, irand(17)) + irand(8);
            double dir = irand(2) ? INFINITY : -INFINITY;
            int j = irand(2);
            for (i = 0; i < steps; ++i) in->v[B_Q][j] = nextafter(in->v[B_Q][j], dir);
        }
        break;
    }
    case C_NULL: in->null_arg = irand(FN[f].n_in + 1); break;
    case C_MODE: {
        static const int M[] = {0, 7, 2, -2, INT_MIN, INT_MAX, -7};
        if (!FN[f].has_mode) return C_VALID;
        in->mode = irand(4) == 0 ? (int)(uint32_t)next_u64() : M[irand(7)];
        break;
    }
    case C_BAD_PARAM: break_one_parameter(in->v[B_P]); break;
    case C_NONFINITE:
        b = random_vector_input(f);
        if (b < 0) return C_VALID;
        if (FN[f].has_phi && irand(8) == 0) in->phi = special_nonfinite();
        else in->v[b][irand(2)] = special_nonfinite();
        break;
    case C_BAD_GAIN: {
        static const double NEG[] = {-1.0, -1e-300, -4.9406564584124654e-324, -1e300, -DBL_MAX};
        b = random_gain_input(f);
        if (b < 0) return C_VALID;
        if (FN[f].has_phi && irand(3) == 0) in->phi = NEG[irand(5)];
        else in->v[b][irand(2)] = NEG[irand(5)];
        break;
    }
    case C_EXTREME_STATE:
        for (k = 0, i = 1 + irand(3); k < i; ++k) {
            b = random_vector_input(f);
            if (b < 0) return C_VALID;
            in->v[b][irand(2)] = buf_is_gain(b) ? fabs(huge_value()) : huge_value();
            /* A huge angle enters only through sin/cos, so it must never
             * overflow - except through e = q - q_des in the controllers. */
            if (b != B_Q || f == F_CT || f == F_SMC) in->extreme = 1;
        }
        if (FN[f].has_phi && irand(4) == 0) in->phi = irand(2) ? DBL_MAX : 1e300;
        break;
    case C_EXTREME_PARAM:
        in->extreme = 1;
        for (k = 0, i = 1 + irand(3); k < i; ++k) {
            int j = irand(FIVEBAR_NP);
            double h = irand(2) ? fabs(huge_value()) : 1e-300;
            in->v[B_P][j] = (j >= 5 && j < 9) || j == 17 ? (irand(2) ? h : -h) : h;
        }
        if (irand(3) == 0) /* scale the whole mechanism: it still closes */
            for (i = 0; i < 9; ++i) in->v[B_P][i] *= irand(2) ? 1e150 : 1e-150;
        break;
    case C_DENORMAL:
        in->extreme = 1;
        for (k = 0, i = 1 + irand(4); k < i; ++k) {
            if (irand(2)) {
                int j = irand(FIVEBAR_NP);
                double d = denormal();
                if (j < 5 || (j >= 9 && j < 17)) d = fabs(d);
                in->v[B_P][j] = d;
            } else {
                b = random_vector_input(f);
                if (b >= 0) in->v[b][irand(2)] = buf_is_gain(b) ? fabs(denormal()) : denormal();
            }
        }
        if (FN[f].has_phi && irand(4) == 0) in->phi = fabs(denormal());
        break;
    case C_ZERO_INERTIA:
        for (i = 9; i < 17; ++i) in->v[B_P][i] = 0.0;
        break;
    case C_RANDOM_BITS:
        in->extreme = 1;
        for (b = 0; b < N_BUF; ++b)
            for (i = 0; i < BUF_LEN[b]; ++i)
                if (irand(3) == 0) in->v[b][i] = bits_to_double(next_u64());
        if (irand(3) == 0) in->phi = bits_to_double(next_u64());
        if (irand(4) == 0) in->mode = (int)(uint32_t)next_u64();
        if (irand(10) == 0) in->null_arg = irand(FN[f].n_in + 1);
        break;
    default: break;
    }
    return cls;
}

/* The statuses the documented rules allow for these inputs. */
static unsigned allowed_statuses(const Inputs *in, int f) {
    unsigned broken = 0;
    int k, i;
    const double *p = in->v[B_P];
    if (in->null_arg >= 0) broken |= BIT(FIVEBAR_ERR_NULL_POINTER);
    if (FN[f].has_mode && in->mode != 1 && in->mode != -1) broken |= BIT(FIVEBAR_ERR_INVALID_MODE);
    for (i = 0; i < FIVEBAR_NP; ++i)
        if (!is_finite(p[i])) broken |= BIT(FIVEBAR_ERR_INVALID_PARAMETERS);
    for (i = 0; i < 5; ++i)
        if (!(p[i] > 0.0)) broken |= BIT(FIVEBAR_ERR_INVALID_PARAMETERS);
    for (i = 9; i < 17; ++i)
        if (!(p[i] >= 0.0)) broken |= BIT(FIVEBAR_ERR_INVALID_PARAMETERS);
    for (k = 1; k < FN[f].n_in; ++k) {
        int b = FN[f].in[k];
        for (i = 0; i < BUF_LEN[b]; ++i) {
            if (!is_finite(in->v[b][i])) broken |= BIT(FIVEBAR_ERR_NONFINITE_INPUT);
            else if (buf_is_gain(b) && in->v[b][i] < 0.0) broken |= BIT(FIVEBAR_ERR_INVALID_GAIN);
        }
    }
    if (FN[f].has_phi) {
        if (!is_finite(in->phi)) broken |= BIT(FIVEBAR_ERR_NONFINITE_INPUT);
        else if (in->phi < 0.0) broken |= BIT(FIVEBAR_ERR_INVALID_GAIN);
    }
    if (broken) return broken;
    {
        unsigned ok = BIT(FIVEBAR_OK);
        if (f != F_BASE) ok |= BIT(FIVEBAR_ERR_NOT_ASSEMBLED) | BIT(FIVEBAR_ERR_SINGULAR);
        if (f == F_FD) ok |= BIT(FIVEBAR_ERR_SINGULAR_INERTIA);
        if (in->extreme) ok |= BIT(FIVEBAR_ERR_NONFINITE_OUTPUT);
        return ok;
    }
}

/* ------------------------------------------------------------------ buffers */
static double *buf[N_BUF];  /* exact-length heap inputs */
static double *outbuf[N_FUNC]; /* exact-length heap outputs */
static uint64_t sentinel(int i) { return 0x7FF4DEAD00000000ULL + (uint64_t)i; } /* NaN payloads */

static long n_calls, n_fail;
static long cnt[N_CLASS][N_STATUS];
static long cnt_fn[N_FUNC + 1];
static long n_disagree_geom;
static int verbose;

static void dump_inputs(const Inputs *in, int f) {
    int k, i;
    fprintf(stderr, "  %s(mode=%d, phi=%a, null_arg=%d)\n", FN[f].name, in->mode, in->phi, in->null_arg);
    for (k = 0; k < FN[f].n_in; ++k) {
        int b = FN[f].in[k];
        fprintf(stderr, "    %s =", BUF_NAME[b]);
        for (i = 0; i < BUF_LEN[b]; ++i) fprintf(stderr, " %a", in->v[b][i]);
        fprintf(stderr, "\n");
    }
}

static void fail(const char *what, const Inputs *in, int f, int cls, int st) {
    ++n_fail;
    if (n_fail <= 20) {
        fprintf(stderr, "FAIL [%s] %s: status %d (%s)\n", CLASS_NAME[cls], what, st,
                st <= 0 && st > -N_STATUS ? ST_NAME[-st] : "?");
        dump_inputs(in, f);
    }
}

/* Run one checked call; returns the status. */
static int checked_call(const Inputs *in, int f, int cls) {
    const double *a[9];
    double saved[N_BUF][FIVEBAR_NP];
    double *out = outbuf[f];
    int k, i, st;
    unsigned allowed;

    for (k = 0; k < N_BUF; ++k) {
        memcpy(buf[k], in->v[k], (size_t)BUF_LEN[k] * sizeof(double));
        memcpy(saved[k], in->v[k], (size_t)BUF_LEN[k] * sizeof(double));
    }
    for (k = 0; k < FN[f].n_in; ++k) a[k] = (k == in->null_arg) ? NULL : buf[FN[f].in[k]];
    for (i = 0; i < FN[f].n_out; ++i) {
        uint64_t s = sentinel(i);
        memcpy(&out[i], &s, sizeof s);
    }
    st = call(f, a, in->mode, in->phi, in->null_arg == FN[f].n_in ? NULL : out);
    ++n_calls;
    ++cnt_fn[f];

    if (st > 0 || st <= -N_STATUS) {
        fail("status outside the enum", in, f, cls, st);
        return st;
    }
    ++cnt[cls][-st];
    allowed = allowed_statuses(in, f);
    if (!(allowed & BIT(st))) fail("status not allowed by the documented rules", in, f, cls, st);
    if (cls == C_ZERO_INERTIA && f == F_FD && st == FIVEBAR_OK)
        fail("forward dynamics OK with all masses and inertias zero", in, f, cls, st);
    for (k = 0; k < N_BUF; ++k)
        if (memcmp(buf[k], saved[k], (size_t)BUF_LEN[k] * sizeof(double)) != 0)
            fail("an input buffer was modified", in, f, cls, st);
    if (in->null_arg == FN[f].n_in) return st;
    if (st == FIVEBAR_OK) {
        for (i = 0; i < FN[f].n_out; ++i)
            if (!is_finite(out[i])) {
                fail("OK with a non-finite (or unwritten) output", in, f, cls, st);
                break;
            }
    } else {
        for (i = 0; i < FN[f].n_out; ++i) {
            uint64_t s = sentinel(i), o;
            memcpy(&o, &out[i], sizeof o);
            if (o != s) {
                fail("output written on failure", in, f, cls, st);
                break;
            }
        }
    }
    return st;
}

/* Geometry verdicts must not depend on which function is asked. */
static void check_geometry_agrees(const Inputs *in, int f, int cls, int st) {
    Inputs d;
    int sd;
    if (f == F_DEP || f == F_BASE || in->null_arg >= 0) return;
    if (!(allowed_statuses(in, f) & BIT(FIVEBAR_OK))) return;
    d = *in;
    sd = checked_call(&d, F_DEP, cls);
    if (st == FIVEBAR_ERR_NOT_ASSEMBLED || st == FIVEBAR_ERR_SINGULAR || sd == FIVEBAR_ERR_NOT_ASSEMBLED
        || sd == FIVEBAR_ERR_SINGULAR) {
        if (st != sd) {
            ++n_disagree_geom;
            if (verbose || n_disagree_geom <= 5) {
                fprintf(stderr, "NOTE [%s] geometry verdict differs: %s -> %d, dependent_angles -> %d\n",
                        CLASS_NAME[cls], FN[f].name, st, sd);
                dump_inputs(in, f);
            }
            if (cls != C_NEAR_SINGULAR && cls != C_EXTREME_PARAM && cls != C_DENORMAL && cls != C_RANDOM_BITS)
                fail("geometry verdict differs from fivebar_dependent_angles", in, f, cls, st);
        }
    }
}

static void fuzz_status_message(void) {
    int s;
    const char *m;
    switch (irand(4)) {
    case 0: s = -irand(N_STATUS); break;
    case 1: s = irand(2) ? INT_MIN : INT_MAX; break;
    case 2: s = -irand(40) + 20; break;
    default: s = (int)(uint32_t)next_u64(); break;
    }
    m = fivebar_status_message(s);
    ++n_calls;
    ++cnt_fn[N_FUNC];
    if (!m || strlen(m) == 0) {
        ++n_fail;
        fprintf(stderr, "FAIL fivebar_status_message(%d) returned NULL or empty\n", s);
        return;
    }
    if ((s <= 0 && s > -N_STATUS) != (strcmp(m, "unknown status") != 0)) {
        ++n_fail;
        fprintf(stderr, "FAIL fivebar_status_message(%d) = \"%s\"\n", s, m);
    }
}

/* Find configurations just inside the assembly boundary by bisection on q1. */
static void find_near_boundary(void) {
    int base, mode, t, j;
    for (base = 2; base < N_BASE; ++base)
        for (mode = -1; mode <= 1; mode += 2)
            for (t = 0; t < 24 && n_nb < MAX_NB; ++t) {
                Inputs in;
                double q2 = uni(-FZ_PI, FZ_PI), prev_q1 = -FZ_PI;
                int prev_st = 99;
                for (j = 0; j <= 32 && n_nb < MAX_NB; ++j) {
                    double q1 = -FZ_PI + 2.0 * FZ_PI * j / 32;
                    int st;
                    valid_inputs(&in, F_DEP, base);
                    memcpy(in.v[B_P], BASE_P[base], sizeof BASE_P[0]);
                    in.mode = mode;
                    in.v[B_Q][0] = q1;
                    in.v[B_Q][1] = q2;
                    st = checked_call(&in, F_DEP, C_SEARCH);
                    if (prev_st != 99 && (st == FIVEBAR_OK) != (prev_st == FIVEBAR_OK)) {
                        double lo = st == FIVEBAR_OK ? q1 : prev_q1, hi = st == FIVEBAR_OK ? prev_q1 : q1;
                        int it;
                        for (it = 0; it < 80; ++it) { /* lo: OK, hi: not OK */
                            double mid = 0.5 * (lo + hi);
                            if (mid == lo || mid == hi) break;
                            in.v[B_Q][0] = mid;
                            if (checked_call(&in, F_DEP, C_SEARCH) == FIVEBAR_OK) lo = mid;
                            else hi = mid;
                        }
                        nb[n_nb].base = base;
                        nb[n_nb].mode = mode;
                        nb[n_nb].q[0] = lo;
                        nb[n_nb].q[1] = q2;
                        ++n_nb;
                    }
                    prev_st = st;
                    prev_q1 = q1;
                }
            }
}

int main(int argc, char **argv) {
    long ncalls, i;
    int f, c, s;
    if (argc >= 2 && strcmp(argv[1], "--list") == 0) {
        for (f = 0; f < N_FUNC; ++f) {
            int k;
            printf("%s", FN[f].name);
            for (k = 0; k < FN[f].n_in; ++k) {
                printf(" %s", BUF_NAME[FN[f].in[k]]);
                if (k == 0 && FN[f].has_mode) printf(" mode");
                if (k == 2 && FN[f].has_phi) printf(" phi");
            }
            printf(" %s\n", FN[f].out_name);
        }
        printf("fivebar_status_message\n");
        return 0;
    }
    if (argc < 3) {
        fprintf(stderr, "usage: %s SEED NCALLS [-v] | --list\n", argv[0]);
        return 2;
    }
    rng_s = strtoull(argv[1], NULL, 0);
    ncalls = strtol(argv[2], NULL, 0);
    verbose = argc > 3 && strcmp(argv[3], "-v") == 0;
    for (i = 0; i < N_BUF; ++i) buf[i] = malloc((size_t)BUF_LEN[i] * sizeof(double));
    for (f = 0; f < N_FUNC; ++f) outbuf[f] = malloc((size_t)FN[f].n_out * sizeof(double));

    find_near_boundary();
    while (n_calls < ncalls) {
        Inputs in;
        int cls, st;
        if (irand(50) == 0) {
            fuzz_status_message();
            continue;
        }
        f = irand(N_FUNC);
        cls = make_inputs(&in, f, draw_class());
        st = checked_call(&in, f, cls);
        if (cls == C_VALID || cls == C_NEAR_SINGULAR || (irand(8) == 0)) check_geometry_agrees(&in, f, cls, st);
    }

    printf("fuzz_api seed=%s calls=%ld near-boundary seeds=%d\n", argv[1], n_calls, n_nb);
    printf("%-52s %9s  %s\n", "input class", "calls", "statuses returned");
    for (c = 0; c < N_CLASS; ++c) {
        long tot = 0;
        for (s = 0; s < N_STATUS; ++s) tot += cnt[c][s];
        printf("%-52s %9ld ", CLASS_NAME[c], tot);
        for (s = 0; s < N_STATUS; ++s)
            if (cnt[c][s]) printf(" %s=%ld", ST_NAME[s], cnt[c][s]);
        printf("\n");
    }
    printf("calls per function:");
    for (f = 0; f <= N_FUNC; ++f) printf(" %s=%ld", f < N_FUNC ? FN[f].name + 8 : "status_message", cnt_fn[f]);
    printf("\ngeometry verdict disagreements: %ld\n", n_disagree_geom);
    printf("violations: %ld\n", n_fail);
    for (i = 0; i < N_BUF; ++i) free(buf[i]);
    for (f = 0; f < N_FUNC; ++f) free(outbuf[f]);
    return n_fail ? 1 : 0;
}
