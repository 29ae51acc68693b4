/*
 * Fuzz harness for the public API of any generated library.  The function
 * table, the buffers, the parameter roles, the parameter sets and the status
 * codes come from the header tests/drivertable.py writes from the library's
 * meta.json (compiled with -DDRV_TABLE_HEADER='"<p>_drivertable.h"').
 *
 * usage: fuzz_api SEED NCALLS [-v]     run NCALLS checked calls, print a table
 *        fuzz_api --list               print the functions this harness covers
 *
 * Every call gets freshly drawn inputs of one "input class" (valid states,
 * near-singular states, NULL pointers, bad mode, bad parameters, NaN/Inf,
 * negative gains, extreme magnitudes, raw random bit patterns, ...).  For
 * each call the harness checks, independently of the library:
 *
 *   1. the status is one of the status enum's values;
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
 *      a geometry status from any function equals dependent_angles'
 *      verdict on the same (p, mode, q).
 *
 * Buffers are heap arrays of exactly the documented length, so a read or
 * write one element past the end is an AddressSanitizer finding.  The PRNG is
 * splitmix64 seeded from the command line: a run is reproducible bit for bit.
 */
#ifndef DRV_TABLE_HEADER
#define DRV_TABLE_HEADER "drivertable.h"
#endif
#include DRV_TABLE_HEADER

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
/* Buffers and functions are the table's; these are the few the rules below
 * single out, looked up by name at start-up. */
static int B_P, B_Q;              /* the parameter vector, the independent coordinates */
static int F_DEP;                /* dependent_angles (-1 if absent) */
static int buf_is_gain(int b) { return DRV_BUF_ROLE[b] == DRV_ROLE_GAIN; }
static int has_gain[DRV_N_FUNC];  /* a controller: q also enters through e = q - q_des */

static int buf_named(const char *name) {
    int b;
    for (b = 0; b < DRV_N_BUF; ++b)
        if (strcmp(DRV_BUF_NAME[b], name) == 0) return b;
    return -1;
}

/* ------------------------------------------------------------------ statuses */
#define N_STATUS DRV_N_STATUS
#define ST_NAME(s) (DRV_STATUS_NAME[s] + ((s) ? 4 : 0)) /* without "ERR_" */
#define BIT(st) (1u << (unsigned)(-(st)))

/* ------------------------------------------------------------------ input classes */
enum {
    C_VALID, C_NEAR_SINGULAR, C_NULL, C_MODE, C_BAD_PARAM, C_NONFINITE, C_BAD_GAIN, C_EXTREME_STATE,
    C_EXTREME_PARAM, C_DENORMAL, C_ZERO_INERTIA, C_RANDOM_BITS, C_SEARCH, N_CLASS
};
static const char *const CLASS_NAME[N_CLASS] = {
    "valid random state", "near-singular (just inside the assembly boundary)", "NULL pointer (one argument)",
    "invalid mode (not in the meta's modes, random)", "invalid parameter (one rule broken)",
    "NaN/+-Inf in one input element or phi", "negative gain or phi", "huge angles/velocities (1e17..1e300)",
    "extreme but legal parameters (1e150..1e300, 1e-300)", "denormal inputs/parameters",
    "all masses and inertias zero", "random 64-bit patterns everywhere",
    "boundary search (bisection on q1, start-up)"};
/* class weights (per mille); the start-up search is not drawn */
static const int CLASS_W[N_CLASS] = {250, 100, 70, 50, 110, 110, 60, 70, 40, 40, 30, 70, 0};

/* Base parameter sets: the table's, and variants whose lengths are scaled
 * until the loop does not close everywhere (found at start-up), so that
 * assembly boundaries exist to search. */
#define MAX_BASE (3 * DRV_N_PARAM_SETS)
static double BASE_P[MAX_BASE][DRV_NP];
static int n_base, n_base_valid; /* [0, n_base_valid): the table's sets */

typedef struct {
    double v[DRV_N_BUF][DRV_MAX_BUF];
    int mode;
    double phi;
    int null_arg; /* -1: none; 0..n_in-1: input; n_in + o: output o */
    int extreme;  /* magnitudes that may legitimately overflow */
} Inputs;

/* near-boundary configurations found at start-up: (base set, mode, q) */
#define MAX_NB 512
static struct { int base, mode; double q[DRV_NQ]; } nb[MAX_NB];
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
static int role_nonnegative(int j) { return DRV_PARAM_ROLE[j] == DRV_P_MASS || DRV_PARAM_ROLE[j] == DRV_P_INERTIA; }
static int role_signed(int j) { return DRV_PARAM_ROLE[j] == DRV_P_OFFSET || DRV_PARAM_ROLE[j] == DRV_P_GRAVITY; }

static void valid_inputs(Inputs *in, int f, int base) {
    int b, i;
    double *p;
    memset(in, 0, sizeof *in);
    p = in->v[B_P];
    memcpy(p, BASE_P[base], sizeof BASE_P[base]);
    if (irand(4) == 0) /* random physically valid variation */
        for (i = 0; i < DRV_NP; ++i) switch (DRV_PARAM_ROLE[i]) {
            case DRV_P_LENGTH: p[i] *= uni(0.8, 1.25); break;
            case DRV_P_OFFSET: p[i] *= uni(-1.0, 2.0); break; /* an offset may be negative */
            case DRV_P_GRAVITY: p[i] = uni(-20.0, 20.0); break;
            default: p[i] *= uni(0.5, 2.0); break;
            }
    in->mode = DRV_MODES[irand(DRV_N_MODES)];
    for (b = 0; b < DRV_N_BUF; ++b) {
        if (b == B_P) continue;
        for (i = 0; i < DRV_BUF_LEN[b]; ++i)
            in->v[b][i] = b == B_Q ? uni(-7.0, 7.0) : buf_is_gain(b) ? uni(0.0, 40.0) : uni(-10.0, 10.0);
    }
    {   /* desired coordinates near the state, as a controller sees them */
        int bd = buf_named("q_des");
        if (bd >= 0)
            for (i = 0; i < DRV_BUF_LEN[bd]; ++i) in->v[bd][i] = in->v[B_Q][i] + uni(-0.5, 0.5);
    }
    in->phi = irand(5) == 0 ? 0.0 : uni(0.0, 1.0);
    if (irand(50) == 0) { /* -0.0 is not negative */
        for (b = 0; b < DRV_N_BUF; ++b)
            if (buf_is_gain(b)) {
                in->v[b][irand(DRV_BUF_LEN[b])] = -0.0;
                break;
            }
    }
    if (DRV_FUNCS[f].has_phi && irand(50) == 0) in->phi = -0.0;
    in->null_arg = -1;
}

/* Buffer id of a random non-parameter input of f (gain or state), or -1. */
static int random_vector_input(int f) {
    int k, g[DRV_MAX_IN], n = 0;
    for (k = 0; k < DRV_FUNCS[f].n_in; ++k)
        if (DRV_FUNCS[f].in[k] != B_P) g[n++] = DRV_FUNCS[f].in[k];
    return n ? g[irand(n)] : -1;
}
static int random_gain_input(int f) {
    int k, g[DRV_MAX_IN], n = 0;
    for (k = 0; k < DRV_FUNCS[f].n_in; ++k)
        if (buf_is_gain(DRV_FUNCS[f].in[k])) g[n++] = DRV_FUNCS[f].in[k];
    return n ? g[irand(n)] : -1;
}

static void break_one_parameter(double p[]) {
    int i = irand(DRV_NP);
    if (DRV_PARAM_ROLE[i] == DRV_P_LENGTH) { /* must be > 0 */
        static const double BAD[] = {0.0, -0.0, -1.0, -1e-300, -4.9406564584124654e-324, -1e300};
        p[i] = irand(3) == 0 ? special_nonfinite() : BAD[irand(6)];
    } else if (role_nonnegative(i)) { /* must be >= 0 */
        static const double BAD[] = {-1.0, -1e-300, -4.9406564584124654e-324, -1e300, -0.5};
        p[i] = irand(3) == 0 ? special_nonfinite() : BAD[irand(5)];
    } else { /* offsets, gravity: only finiteness is required */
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
    const drv_func *fn = &DRV_FUNCS[f];
    int b, i, k;
    valid_inputs(in, f, irand(n_base));
    switch (cls) {
    case C_VALID: break;
    case C_NEAR_SINGULAR: {
        if (n_nb == 0) return C_VALID;
        k = irand(n_nb);
        valid_inputs(in, f, nb[k].base);
        memcpy(in->v[B_P], BASE_P[nb[k].base], sizeof BASE_P[0]);
        in->mode = nb[k].mode;
        memcpy(in->v[B_Q], nb[k].q, sizeof nb[k].q);
        /* step a log-uniform number of ulps (up to 2^16) either way */
        {
            int steps = (int)ldexp(1.0, irand(17)) + irand(8);
            double dir = irand(2) ? INFINITY : -INFINITY;
            int j = irand(DRV_NQ);
            for (i = 0; i < steps; ++i) in->v[B_Q][j] = nextafter(in->v[B_Q][j], dir);
        }
        break;
    }
    case C_NULL: in->null_arg = irand(fn->n_in + fn->n_outs); break;
    case C_MODE:
        if (!fn->has_mode) return C_VALID;
        in->mode = irand(4) == 0 ? (int)(uint32_t)next_u64() : DRV_BAD_MODES[irand(DRV_N_BAD_MODES)];
        break;
    case C_BAD_PARAM: break_one_parameter(in->v[B_P]); break;
    case C_NONFINITE:
        b = random_vector_input(f);
        if (b < 0) return C_VALID;
        if (fn->has_phi && irand(8) == 0) in->phi = special_nonfinite();
        else in->v[b][irand(DRV_BUF_LEN[b])] = special_nonfinite();
        break;
    case C_BAD_GAIN: {
        static const double NEG[] = {-1.0, -1e-300, -4.9406564584124654e-324, -1e300, -DBL_MAX};
        b = random_gain_input(f);
        if (b < 0) return C_VALID;
        if (fn->has_phi && irand(3) == 0) in->phi = NEG[irand(5)];
        else in->v[b][irand(DRV_BUF_LEN[b])] = NEG[irand(5)];
        break;
    }
    case C_EXTREME_STATE:
        for (k = 0, i = 1 + irand(3); k < i; ++k) {
            int j;
            b = random_vector_input(f);
            if (b < 0) return C_VALID;
            j = irand(DRV_BUF_LEN[b]);
            in->v[b][j] = buf_is_gain(b) ? fabs(huge_value()) : huge_value();
            /* A huge angle enters only through sin/cos, so it must never
             * overflow - except through e = q - q_des in the controllers,
             * or when the coordinate is a displacement. */
            if (b != B_Q || has_gain[f] || !DRV_Q_IS_ANGLE[j]) in->extreme = 1;
        }
        if (fn->has_phi && irand(4) == 0) in->phi = irand(2) ? DBL_MAX : 1e300;
        break;
    case C_EXTREME_PARAM:
        in->extreme = 1;
        for (k = 0, i = 1 + irand(3); k < i; ++k) {
            int j = irand(DRV_NP);
            double h = irand(2) ? fabs(huge_value()) : 1e-300;
            in->v[B_P][j] = role_signed(j) ? (irand(2) ? h : -h) : h;
        }
        if (irand(3) == 0) /* scale the whole mechanism: it still closes */
            for (i = 0; i < DRV_NP; ++i)
                if (DRV_PARAM_ROLE[i] == DRV_P_LENGTH || DRV_PARAM_ROLE[i] == DRV_P_OFFSET)
                    in->v[B_P][i] *= irand(2) ? 1e150 : 1e-150;
        break;
    case C_DENORMAL:
        in->extreme = 1;
        for (k = 0, i = 1 + irand(4); k < i; ++k) {
            if (irand(2)) {
                int j = irand(DRV_NP);
                double d = denormal();
                if (!role_signed(j)) d = fabs(d);
                in->v[B_P][j] = d;
            } else {
                b = random_vector_input(f);
                if (b >= 0) in->v[b][irand(DRV_BUF_LEN[b])] = buf_is_gain(b) ? fabs(denormal()) : denormal();
            }
        }
        if (fn->has_phi && irand(4) == 0) in->phi = fabs(denormal());
        break;
    case C_ZERO_INERTIA:
        for (i = 0; i < DRV_NP; ++i)
            if (role_nonnegative(i)) in->v[B_P][i] = 0.0;
        break;
    case C_RANDOM_BITS:
        in->extreme = 1;
        for (b = 0; b < DRV_N_BUF; ++b)
            for (i = 0; i < DRV_BUF_LEN[b]; ++i)
                if (irand(3) == 0) in->v[b][i] = bits_to_double(next_u64());
        if (irand(3) == 0) in->phi = bits_to_double(next_u64());
        if (irand(4) == 0) in->mode = (int)(uint32_t)next_u64();
        if (irand(10) == 0) in->null_arg = irand(fn->n_in + fn->n_outs);
        break;
    default: break;
    }
    return cls;
}

/* The statuses the documented rules allow for these inputs. */
static unsigned allowed_statuses(const Inputs *in, int f) {
    const drv_func *fn = &DRV_FUNCS[f];
    unsigned broken = 0;
    int k, i;
    const double *p = in->v[B_P];
    if (in->null_arg >= 0) broken |= BIT(DRV_ERR_NULL_POINTER);
    if (fn->has_mode && !drv_mode_valid(in->mode)) broken |= BIT(DRV_ERR_INVALID_MODE);
    for (i = 0; i < DRV_NP; ++i) {
        if (!is_finite(p[i])) broken |= BIT(DRV_ERR_INVALID_PARAMETERS);
        else if (DRV_PARAM_ROLE[i] == DRV_P_LENGTH && !(p[i] > 0.0)) broken |= BIT(DRV_ERR_INVALID_PARAMETERS);
        else if (role_nonnegative(i) && !(p[i] >= 0.0)) broken |= BIT(DRV_ERR_INVALID_PARAMETERS);
    }
    for (k = 0; k < fn->n_in; ++k) {
        int b = fn->in[k];
        if (b == B_P) continue;
        for (i = 0; i < DRV_BUF_LEN[b]; ++i) {
            if (!is_finite(in->v[b][i])) broken |= BIT(DRV_ERR_NONFINITE_INPUT);
            else if (buf_is_gain(b) && in->v[b][i] < 0.0) broken |= BIT(DRV_ERR_INVALID_GAIN);
        }
    }
    if (fn->has_phi) {
        if (!is_finite(in->phi)) broken |= BIT(DRV_ERR_NONFINITE_INPUT);
        else if (in->phi < 0.0) broken |= BIT(DRV_ERR_INVALID_GAIN);
    }
    if (broken) return broken;
    {   /* valid inputs: OK or a run-time fault this function documents */
        unsigned ok = BIT(DRV_OK);
        ok |= fn->statuses & (BIT(DRV_ERR_NOT_ASSEMBLED) | BIT(DRV_ERR_SINGULAR) | BIT(DRV_ERR_SINGULAR_INERTIA));
#ifdef DRV_ERR_UNREACHABLE
        ok |= fn->statuses & BIT(DRV_ERR_UNREACHABLE); /* inverse kinematics: a target out of reach */
#endif
        if (in->extreme) ok |= BIT(DRV_ERR_NONFINITE_OUTPUT);
        return ok;
    }
}

/* ------------------------------------------------------------------ buffers */
static double *buf[DRV_N_BUF];     /* exact-length heap inputs */
static double *outbuf[DRV_N_FUNC][DRV_MAX_OUTS]; /* exact-length heap outputs */
static uint64_t sentinel(int i) { return 0x7FF4DEAD00000000ULL + (uint64_t)i; } /* NaN payloads */

static long n_calls, n_fail;
static long cnt[N_CLASS][N_STATUS];
static long cnt_fn[DRV_N_FUNC + 1];
static long n_disagree_geom;
static int verbose;

static void dump_inputs(const Inputs *in, int f) {
    int k, i;
    fprintf(stderr, "  %s(mode=%d, phi=%a, null_arg=%d)\n", DRV_FUNCS[f].name, in->mode, in->phi, in->null_arg);
    for (k = 0; k < DRV_FUNCS[f].n_in; ++k) {
        int b = DRV_FUNCS[f].in[k];
        fprintf(stderr, "    %s =", DRV_FUNCS[f].in_name[k]);
        for (i = 0; i < DRV_BUF_LEN[b]; ++i) fprintf(stderr, " %a", in->v[b][i]);
        fprintf(stderr, "\n");
    }
}

static void fail(const char *what, const Inputs *in, int f, int cls, int st) {
    ++n_fail;
    if (n_fail <= 20) {
        fprintf(stderr, "FAIL [%s] %s: status %d (%s)\n", CLASS_NAME[cls], what, st,
                st <= 0 && st > -N_STATUS ? ST_NAME(-st) : "?");
        dump_inputs(in, f);
    }
}

/* Run one checked call; returns the status. */
static int checked_call(const Inputs *in, int f, int cls) {
    const drv_func *fn = &DRV_FUNCS[f];
    const double *a[DRV_MAX_IN];
    static double saved[DRV_N_BUF][DRV_MAX_BUF];
    double *outp[DRV_MAX_OUTS];
    int k, i, o, st;
    unsigned allowed;

    for (k = 0; k < DRV_N_BUF; ++k) {
        memcpy(buf[k], in->v[k], (size_t)DRV_BUF_LEN[k] * sizeof(double));
        memcpy(saved[k], in->v[k], (size_t)DRV_BUF_LEN[k] * sizeof(double));
    }
    for (k = 0; k < fn->n_in; ++k) a[k] = (k == in->null_arg) ? NULL : buf[fn->in[k]];
    for (o = 0; o < fn->n_outs; ++o) {
        for (i = 0; i < fn->out_len[o]; ++i) {
            uint64_t s = sentinel(i);
            memcpy(&outbuf[f][o][i], &s, sizeof s);
        }
        outp[o] = in->null_arg == fn->n_in + o ? NULL : outbuf[f][o];
    }
    st = fn->call(a, in->mode, in->phi, outp);
    ++n_calls;
    ++cnt_fn[f];

    if (st > 0 || st <= -N_STATUS) {
        fail("status outside the enum", in, f, cls, st);
        return st;
    }
    ++cnt[cls][-st];
    allowed = allowed_statuses(in, f);
    if (!(allowed & BIT(st))) fail("status not allowed by the documented rules", in, f, cls, st);
    if (!(DRV_FUNCS[f].statuses & BIT(st))) fail("status not in the function's documented list", in, f, cls, st);
    if (cls == C_ZERO_INERTIA && (DRV_FUNCS[f].statuses & BIT(DRV_ERR_SINGULAR_INERTIA)) && st == DRV_OK)
        fail("D^-1 computed with all masses and inertias zero", in, f, cls, st);
    for (k = 0; k < DRV_N_BUF; ++k)
        if (memcmp(buf[k], saved[k], (size_t)DRV_BUF_LEN[k] * sizeof(double)) != 0)
            fail("an input buffer was modified", in, f, cls, st);
    for (o = 0; o < fn->n_outs; ++o) {
        if (st == DRV_OK) {
            for (i = 0; i < fn->out_len[o]; ++i)
                if (!is_finite(outbuf[f][o][i])) {
                    fail("OK with a non-finite (or unwritten) output", in, f, cls, st);
                    break;
                }
        } else { /* also a NULL output's buffer: it was never passed */
            for (i = 0; i < fn->out_len[o]; ++i) {
                uint64_t s = sentinel(i), b;
                memcpy(&b, &outbuf[f][o][i], sizeof b);
                if (b != s) {
                    fail("output written on failure", in, f, cls, st);
                    break;
                }
            }
        }
    }
    return st;
}

/* Geometry verdicts must not depend on which function is asked. */
static void check_geometry_agrees(const Inputs *in, int f, int cls, int st) {
    Inputs d;
    int sd;
    if (F_DEP < 0 || f == F_DEP || !DRV_FUNCS[f].has_mode || in->null_arg >= 0) return;
    /* The RK4 step and a control step judge the configurations of their
     * stages, and inverse kinematics a target point: no verdict is about q
     * alone. */
    if (strstr(DRV_FUNCS[f].name, "rk4_step") || strstr(DRV_FUNCS[f].name, "control_step") ||
        strstr(DRV_FUNCS[f].name, "inverse_kinematics") ||
        strstr(DRV_FUNCS[f].name, "servo_angle")) return;
    if (!(allowed_statuses(in, f) & BIT(DRV_OK))) return;
    d = *in;
    sd = checked_call(&d, F_DEP, cls);
    if (st == DRV_ERR_NOT_ASSEMBLED || st == DRV_ERR_SINGULAR || sd == DRV_ERR_NOT_ASSEMBLED
        || sd == DRV_ERR_SINGULAR) {
        if (st != sd) {
            ++n_disagree_geom;
            if (verbose || n_disagree_geom <= 5) {
                fprintf(stderr, "NOTE [%s] geometry verdict differs: %s -> %d, dependent_angles -> %d\n",
                        CLASS_NAME[cls], DRV_FUNCS[f].name, st, sd);
                dump_inputs(in, f);
            }
            if (cls != C_NEAR_SINGULAR && cls != C_EXTREME_PARAM && cls != C_DENORMAL && cls != C_RANDOM_BITS)
                fail("geometry verdict differs from dependent_angles", in, f, cls, st);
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
    m = DRV_STATUS_MESSAGE(s);
    ++n_calls;
    ++cnt_fn[DRV_N_FUNC];
    if (!m || strlen(m) == 0) {
        ++n_fail;
        fprintf(stderr, "FAIL %s_status_message(%d) returned NULL or empty\n", DRV_PREFIX, s);
        return;
    }
    if ((s <= 0 && s > -N_STATUS) != (strcmp(m, "unknown status") != 0)) {
        ++n_fail;
        fprintf(stderr, "FAIL %s_status_message(%d) = \"%s\"\n", DRV_PREFIX, s, m);
    }
}

/* Status of dependent_angles for (base, mode, q), through the checked path. */
static int geometry_status(int base, int mode, const double q[DRV_NQ]) {
    Inputs in;
    valid_inputs(&in, F_DEP, base);
    memcpy(in.v[B_P], BASE_P[base], sizeof BASE_P[0]);
    in.mode = mode;
    memcpy(in.v[B_Q], q, DRV_NQ * sizeof(double));
    return checked_call(&in, F_DEP, C_SEARCH);
}

/* Parameter sets whose loop does not close everywhere: each table set with
 * its lengths scaled at random until a sweep of q1 sees both verdicts. */
static void add_boundary_sets(void) {
    int s, t, j, i;
    n_base = n_base_valid = DRV_N_PARAM_SETS;
    memcpy(BASE_P, DRV_PARAM_SETS, sizeof DRV_PARAM_SETS);
    if (F_DEP < 0) return;
    for (s = 0; s < DRV_N_PARAM_SETS; ++s)
        for (t = 0; t < 40 && n_base < MAX_BASE; ++t) {
            int ok = 0, bad = 0;
            double q[DRV_NQ];
            memcpy(BASE_P[n_base], DRV_PARAM_SETS[s], sizeof BASE_P[0]);
            for (i = 0; i < DRV_NP; ++i)
                if (DRV_PARAM_ROLE[i] == DRV_P_LENGTH) BASE_P[n_base][i] *= exp(uni(-1.4, 1.4));
            for (j = 0; j < 48; ++j) {
                for (i = 0; i < DRV_NQ; ++i) q[i] = uni(-FZ_PI, FZ_PI);
                if (geometry_status(n_base, DRV_MODES[j % DRV_N_MODES], q) == DRV_OK) ++ok;
                else ++bad;
            }
            if (ok >= 8 && bad >= 8) ++n_base; /* keep it; else draw again */
        }
}

/* Find configurations just inside the assembly boundary by bisection on q1. */
static void find_near_boundary(void) {
    int base, m, t, j, i;
    if (F_DEP < 0) return;
    for (base = n_base_valid; base < n_base; ++base)
        for (m = 0; m < DRV_N_MODES; ++m)
            for (t = 0; t < 24 && n_nb < MAX_NB; ++t) {
                const int mode = DRV_MODES[m];
                double q[DRV_NQ], prev_q1 = -FZ_PI;
                int prev_st = 99;
                for (i = 1; i < DRV_NQ; ++i) q[i] = uni(-FZ_PI, FZ_PI);
                for (j = 0; j <= 32 && n_nb < MAX_NB; ++j) {
                    double q1 = -FZ_PI + 2.0 * FZ_PI * j / 32;
                    int st;
                    q[0] = q1;
                    st = geometry_status(base, mode, q);
                    if (prev_st != 99 && (st == DRV_OK) != (prev_st == DRV_OK)) {
                        double lo = st == DRV_OK ? q1 : prev_q1, hi = st == DRV_OK ? prev_q1 : q1;
                        int it;
                        for (it = 0; it < 80; ++it) { /* lo: OK, hi: not OK */
                            double mid = 0.5 * (lo + hi);
                            if (mid == lo || mid == hi) break;
                            q[0] = mid;
                            if (geometry_status(base, mode, q) == DRV_OK) lo = mid;
                            else hi = mid;
                        }
                        nb[n_nb].base = base;
                        nb[n_nb].mode = mode;
                        memcpy(nb[n_nb].q, q, sizeof q);
                        nb[n_nb].q[0] = lo;
                        ++n_nb;
                    }
                    prev_st = st;
                    prev_q1 = q1;
                }
            }
}

int main(int argc, char **argv) {
    long ncalls, i;
    int f, c, s, k;
    if (argc >= 2 && strcmp(argv[1], "--list") == 0) {
        for (f = 0; f < DRV_N_FUNC; ++f) printf("%s %s\n", DRV_FUNCS[f].name, DRV_FUNCS[f].signature);
        printf("%s_status_message\n", DRV_PREFIX);
        return 0;
    }
    if (argc < 3) {
        fprintf(stderr, "usage: %s SEED NCALLS [-v] | --list\n", argv[0]);
        return 2;
    }
    rng_s = strtoull(argv[1], NULL, 0);
    ncalls = strtol(argv[2], NULL, 0);
    verbose = argc > 3 && strcmp(argv[3], "-v") == 0;
    B_P = buf_named("p");
    B_Q = buf_named("q");
    F_DEP = drv_find("dependent_angles");
    if (B_P < 0 || B_Q < 0 || DRV_BUF_LEN[B_Q] != DRV_NQ) {
        fprintf(stderr, "%s: the table has no parameter vector p or no q[%d]\n", argv[0], DRV_NQ);
        return 2;
    }
    for (f = 0; f < DRV_N_FUNC; ++f)
        for (k = 0; k < DRV_FUNCS[f].n_in; ++k) has_gain[f] |= buf_is_gain(DRV_FUNCS[f].in[k]);
    for (i = 0; i < DRV_N_BUF; ++i) buf[i] = malloc((size_t)DRV_BUF_LEN[i] * sizeof(double));
    for (f = 0; f < DRV_N_FUNC; ++f)
        for (k = 0; k < DRV_FUNCS[f].n_outs; ++k)
            outbuf[f][k] = malloc((size_t)DRV_FUNCS[f].out_len[k] * sizeof(double));

    add_boundary_sets();
    find_near_boundary();
    while (n_calls < ncalls) {
        Inputs in;
        int cls, st;
        if (irand(50) == 0) {
            fuzz_status_message();
            continue;
        }
        f = irand(DRV_N_FUNC);
        cls = make_inputs(&in, f, draw_class());
        st = checked_call(&in, f, cls);
        if (cls == C_VALID || cls == C_NEAR_SINGULAR || (irand(8) == 0)) check_geometry_agrees(&in, f, cls, st);
    }

    printf("fuzz_api %s seed=%s calls=%ld boundary sets=%d near-boundary seeds=%d\n", DRV_PREFIX, argv[1], n_calls,
           n_base - n_base_valid, n_nb);
    printf("%-52s %9s  %s\n", "input class", "calls", "statuses returned");
    for (c = 0; c < N_CLASS; ++c) {
        long tot = 0;
        for (s = 0; s < N_STATUS; ++s) tot += cnt[c][s];
        printf("%-52s %9ld ", CLASS_NAME[c], tot);
        for (s = 0; s < N_STATUS; ++s)
            if (cnt[c][s]) printf(" %s=%ld", ST_NAME(s), cnt[c][s]);
        printf("\n");
    }
    printf("calls per function:");
    for (f = 0; f <= DRV_N_FUNC; ++f) printf(" %s=%ld", f < DRV_N_FUNC ? DRV_FUNCS[f].short_name : "status_message",
                                             cnt_fn[f]);
    printf("\ngeometry verdict disagreements: %ld\n", n_disagree_geom);
    printf("violations: %ld\n", n_fail);
    for (i = 0; i < DRV_N_BUF; ++i) free(buf[i]);
    for (f = 0; f < DRV_N_FUNC; ++f)
        for (k = 0; k < DRV_FUNCS[f].n_outs; ++k) free(outbuf[f][k]);
    return n_fail ? 1 : 0;
}
