/* Sanitizer driver for any generated library.  Built with
 * -fsanitize=address,undefined -fno-sanitize-recover=all against the
 * library's sources and a function table that tests/drivertable.py writes
 * from its meta.json (-DDRV_TABLE_HEADER='"<p>_drivertable.h"'), so nothing
 * here names a mechanism, a function's arity or a size.
 *
 *   asan_driver            sweep: every exported function at a spread of
 *                          states of every parameter set of the table, every
 *                          assembly mode, plus the documented error paths; prints
 *                          "asan driver: N calls OK" and returns 0 on success.
 *   asan_driver --calls    executor for tests/c/test_every_description_under_asan.py:
 *                          reads call records from stdin and prints, per call,
 *                          "status inputs_unchanged guards_intact" and the
 *                          output's bit patterns, so the checks live in Python.
 *
 * A call record is: function index, mode, phi, the index of the argument to
 * pass as NULL (-1: none; n_in + o: output o), then the values of each
 * pointer input in call order (strtod syntax: hex floats, nan, inf).  The
 * outputs are reported in order as one vector of n_out values.
 *
 * Every input is a heap array of exactly its documented length (reading one
 * past it is an ASan report); each output sits between two runs of guard
 * canaries and is prefilled with NaN sentinels, so writing too many values
 * breaks a guard and writing too few leaves a sentinel.
 */
#include <math.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#ifndef DRV_TABLE_HEADER
#define DRV_TABLE_HEADER "drivertable.h"
#endif
#include DRV_TABLE_HEADER

#define GUARD 4
#define PI 3.14159265358979323846

static uint64_t sentinel_bits(int i) { return 0x7FF4DEAD00000000ULL + (uint64_t)i; }
static uint64_t guard_bits(int i) { return 0x7FF5CA4A00000000ULL + (uint64_t)i; }
static void set_bits(double *x, uint64_t u) { memcpy(x, &u, sizeof u); }
static uint64_t get_bits(const double *x) {
    uint64_t u;
    memcpy(&u, x, sizeof u);
    return u;
}

typedef struct {
    int status, inputs_unchanged, guards_intact, out_is_sentinel, out_finite;
    double out[DRV_MAX_OUT];
} Result;

/* One call of function f with the given input values (v[k] for its k-th
 * pointer input); null_arg as in the call record (n_in + o: output o). */
static Result run(int f, const double *const v[], int mode, double phi, int null_arg) {
    const drv_func *fn = &DRV_FUNCS[f];
    double *in[DRV_MAX_IN] = {0}, *buf[DRV_MAX_OUTS] = {0}, *out[DRV_MAX_OUTS] = {0};
    const double *arg[DRV_MAX_IN] = {0};
    Result r;
    int k, i, o, pos;
    for (o = 0; o < fn->n_outs; ++o) {
        const int n = fn->out_len[o];
        buf[o] = malloc((size_t)(n + 2 * GUARD) * sizeof(double));
        for (i = 0; i < GUARD; ++i) {
            set_bits(&buf[o][i], guard_bits(i));
            set_bits(&buf[o][GUARD + n + i], guard_bits(GUARD + i));
        }
        out[o] = null_arg == fn->n_in + o ? NULL : buf[o] + GUARD;
    }
    for (o = 0, pos = 0; o < fn->n_outs; ++o)
        for (i = 0; i < fn->out_len[o]; ++i, ++pos) set_bits(&buf[o][GUARD + i], sentinel_bits(pos));
    for (k = 0; k < fn->n_in; ++k) {
        int n = DRV_BUF_LEN[fn->in[k]];
        in[k] = malloc((size_t)n * sizeof(double));
        memcpy(in[k], v[k], (size_t)n * sizeof(double));
        arg[k] = (k == null_arg) ? NULL : in[k];
    }
    r.status = fn->call(arg, mode, phi, out);
    r.inputs_unchanged = 1;
    for (k = 0; k < fn->n_in; ++k) {
        if (memcmp(in[k], v[k], (size_t)DRV_BUF_LEN[fn->in[k]] * sizeof(double)) != 0) r.inputs_unchanged = 0;
        free(in[k]);
    }
    r.guards_intact = 1;
    r.out_is_sentinel = r.out_finite = 1;
    for (o = 0, pos = 0; o < fn->n_outs; ++o) {
        const int n = fn->out_len[o];
        for (i = 0; i < GUARD; ++i)
            if (get_bits(&buf[o][i]) != guard_bits(i) || get_bits(&buf[o][GUARD + n + i]) != guard_bits(GUARD + i))
                r.guards_intact = 0;
        for (i = 0; i < n; ++i, ++pos) {
            r.out[pos] = buf[o][GUARD + i];
            if (get_bits(&r.out[pos]) != sentinel_bits(pos)) r.out_is_sentinel = 0;
            if (!isfinite(r.out[pos])) r.out_finite = 0;
        }
        free(buf[o]);
    }
    return r;
}

/* ------------------------------------------------------------------ --calls */
static int executor(void) {
    double vals[DRV_MAX_IN][DRV_MAX_BUF];
    const double *v[DRV_MAX_IN];
    char tok[64];
    long n = 0;
    int f;
    while (scanf("%d", &f) == 1) {
        int mode, null_arg, k, i;
        double phi;
        Result r;
        if (f < 0 || f >= DRV_N_FUNC || scanf("%d %63s %d", &mode, tok, &null_arg) != 3) {
            fprintf(stderr, "asan driver: malformed call record %ld\n", n);
            return 2;
        }
        phi = strtod(tok, NULL);
        for (k = 0; k < DRV_FUNCS[f].n_in; ++k) {
            for (i = 0; i < DRV_BUF_LEN[DRV_FUNCS[f].in[k]]; ++i) {
                if (scanf("%63s", tok) != 1) {
                    fprintf(stderr, "asan driver: call record %ld is short\n", n);
                    return 2;
                }
                vals[k][i] = strtod(tok, NULL);
            }
            v[k] = vals[k];
        }
        r = run(f, v, mode, phi, null_arg);
        printf("%d %d %d", r.status, r.inputs_unchanged, r.guards_intact);
        for (i = 0; i < DRV_FUNCS[f].n_out; ++i) printf(" %016llx", (unsigned long long)get_bits(&r.out[i]));
        printf("\n");
        ++n;
    }
    return 0;
}

/* ------------------------------------------------------------------ sweep */
static long calls = 0;
static int failures = 0;

static void expect(int cond, const char *fn, const char *what, int status) {
    ++calls;
    if (!cond) {
        ++failures;
        if (failures <= 30) fprintf(stderr, "FAIL %s: %s (status %d)\n", fn, what, status);
    }
}

/* Radical inverse in base b: a low-discrepancy sequence over the torus. */
static double halton(long i, int b) {
    double f = 1.0, r = 0.0;
    while (i > 0) {
        f /= b;
        r += f * (double)(i % b);
        i /= b;
    }
    return r;
}

static int buf_named(const char *name) {
    int b;
    for (b = 0; b < DRV_N_BUF; ++b)
        if (strcmp(DRV_BUF_NAME[b], name) == 0) return b;
    return -1;
}

/* Inputs of every buffer at sweep state i: the parameter set, q over two
 * full turns, other states in [-3, 3], gains in [0.5, 50]. */
static void fill_state(double bufs[DRV_N_BUF][DRV_MAX_BUF], const double *p, long i) {
    static const int PRIMES[] = {2, 3, 5, 7, 11, 13, 17, 19, 23, 29, 31, 37, 41, 43, 47, 53};
    int b, j, d = 0;
    for (b = 0; b < DRV_N_BUF; ++b)
        for (j = 0; j < DRV_BUF_LEN[b]; ++j) {
            double u = halton(i + 1, PRIMES[d++ % 16]);
            if (DRV_BUF_ROLE[b] == DRV_ROLE_PARAMS) bufs[b][j] = p[j];
            else if (DRV_BUF_ROLE[b] == DRV_ROLE_GAIN) bufs[b][j] = 0.5 + 49.5 * u;
            else if (strcmp(DRV_BUF_NAME[b], "q") == 0) bufs[b][j] = -2.0 * PI + 4.0 * PI * u;
            else bufs[b][j] = -3.0 + 6.0 * u;
        }
}

static Result call_with(int f, double bufs[DRV_N_BUF][DRV_MAX_BUF], int mode, double phi, int null_arg) {
    const double *v[DRV_MAX_IN];
    int k;
    for (k = 0; k < DRV_FUNCS[f].n_in; ++k) v[k] = bufs[DRV_FUNCS[f].in[k]];
    return run(f, v, mode, phi, null_arg);
}

/* A step judges the configurations of its RK4 stages, not q's alone. */
static int takes_step(int f) {
    int o;
    for (o = 0; o < DRV_FUNCS[f].n_outs; ++o)
        if (strcmp(DRV_FUNCS[f].out_name[o], "x_next") == 0) return 1;
    return 0;
}

/* Every function at one state; returns 1 if the state assembles. */
static int at_state(double bufs[DRV_N_BUF][DRV_MAX_BUF], int mode) {
    const int fdep = drv_find("dependent_angles"), fid = drv_find("inverse_dynamics"),
              ffd = drv_find("forward_dynamics");
    const double phi = 0.05;
    Result dep = call_with(fdep, bufs, mode, phi, -1);
    int f, i;
    expect(dep.guards_intact && dep.inputs_unchanged, DRV_FUNCS[fdep].name, "guards and inputs", dep.status);
    for (f = 0; f < DRV_N_FUNC; ++f) {
        Result r;
        if (!DRV_FUNCS[f].has_mode) continue;
        r = call_with(f, bufs, mode, phi, -1);
        expect(r.guards_intact, DRV_FUNCS[f].name, "a guard canary around the output was overwritten", r.status);
        expect(r.inputs_unchanged, DRV_FUNCS[f].name, "an input buffer was modified", r.status);
        if (dep.status == DRV_OK && takes_step(f) &&
            (r.status == DRV_ERR_NOT_ASSEMBLED || r.status == DRV_ERR_SINGULAR || r.status == DRV_ERR_SINGULAR_INERTIA)) {
            /* a later stage left the workspace (a large torque over h = phi) */
            expect(r.out_is_sentinel, DRV_FUNCS[f].name, "output untouched on failure", r.status);
        } else if (dep.status == DRV_OK) {
            expect(r.status == DRV_OK, DRV_FUNCS[f].name, "status OK where the loop closes", r.status);
            expect(r.status != DRV_OK || r.out_finite, DRV_FUNCS[f].name, "finite output, every value written",
                   r.status);
        } else {
            expect(r.status == dep.status, DRV_FUNCS[f].name, "geometry verdict of dependent_angles", r.status);
            expect(r.out_is_sentinel, DRV_FUNCS[f].name, "output untouched on failure", r.status);
        }
    }
    if (dep.status == DRV_OK && fid >= 0 && ffd >= 0) {
        /* FD(ID(ddq)) = ddq: the two forms of the dynamics invert each other. */
        const int bt = buf_named("tau"), bddq = buf_named("ddq");
        double saved[DRV_MAX_BUF];
        Result tau = call_with(fid, bufs, mode, phi, -1), acc;
        if (bt >= 0 && bddq >= 0 && tau.status == DRV_OK) {
            memcpy(saved, bufs[bt], sizeof saved);
            memcpy(bufs[bt], tau.out, (size_t)DRV_BUF_LEN[bt] * sizeof(double));
            acc = call_with(ffd, bufs, mode, phi, -1);
            for (i = 0; i < DRV_BUF_LEN[bddq]; ++i)
                expect(acc.status == DRV_OK && fabs(acc.out[i] - bufs[bddq][i]) <= 1e-8 * (1.0 + fabs(bufs[bddq][i])),
                       DRV_FUNCS[ffd].name, "FD(ID(ddq)) = ddq", acc.status);
            memcpy(bufs[bt], saved, sizeof saved);
        }
    }
    return dep.status == DRV_OK;
}

static void expect_refused(int f, double bufs[DRV_N_BUF][DRV_MAX_BUF], int mode, double phi, int null_arg,
                           int want, const char *what) {
    Result r = call_with(f, bufs, mode, phi, null_arg);
    expect(r.status == want, DRV_FUNCS[f].name, what, r.status);
    expect(r.out_is_sentinel, DRV_FUNCS[f].name, "output untouched on failure",
           r.status);
    expect(r.guards_intact && r.inputs_unchanged, DRV_FUNCS[f].name, "guards and inputs on failure", r.status);
}

/* One broken rule at a time, at an assembled state. */
static void error_paths(double bufs[DRV_N_BUF][DRV_MAX_BUF], int mode) {
    static const double BAD_LENGTH[] = {0.0, -1.0, NAN}, BAD_MASS[] = {-1.0, INFINITY}, BAD_ANY[] = {NAN};
    int f, k, j, t;
    for (f = 0; f < DRV_N_FUNC; ++f) {
        const drv_func *fn = &DRV_FUNCS[f];
        for (k = 0; k < fn->n_in + fn->n_outs; ++k) expect_refused(f, bufs, mode, 0.05, k, DRV_ERR_NULL_POINTER, "NULL argument");
        if (fn->has_mode) {
            for (t = 0; t < DRV_N_BAD_MODES; ++t)
                expect_refused(f, bufs, DRV_BAD_MODES[t], 0.05, -1, DRV_ERR_INVALID_MODE, "invalid mode");
        }
        if (fn->has_phi) {
            expect_refused(f, bufs, mode, NAN, -1, DRV_ERR_NONFINITE_INPUT, "phi NaN");
            expect_refused(f, bufs, mode, -1.0, -1, DRV_ERR_INVALID_GAIN, "phi < 0");
        }
        for (k = 0; k < fn->n_in; ++k) {
            const int b = fn->in[k];
            double saved[DRV_MAX_BUF];
            memcpy(saved, bufs[b], sizeof saved);
            for (j = 0; j < DRV_BUF_LEN[b]; ++j) {
                if (DRV_BUF_ROLE[b] == DRV_ROLE_PARAMS) {
                    const int role = DRV_PARAM_ROLE[j];
                    const double *bad = role == DRV_P_LENGTH ? BAD_LENGTH
                                        : (role == DRV_P_MASS || role == DRV_P_INERTIA) ? BAD_MASS : BAD_ANY;
                    const int nbad = role == DRV_P_LENGTH ? 3 : (role == DRV_P_MASS || role == DRV_P_INERTIA) ? 2 : 1;
                    for (t = 0; t < nbad; ++t) {
                        bufs[b][j] = bad[t];
                        expect_refused(f, bufs, mode, 0.05, -1, DRV_ERR_INVALID_PARAMETERS, DRV_PARAM_NAME[j]);
                        bufs[b][j] = saved[j];
                    }
                } else {
                    bufs[b][j] = NAN;
                    expect_refused(f, bufs, mode, 0.05, -1, DRV_ERR_NONFINITE_INPUT, "NaN input");
                    bufs[b][j] = -INFINITY;
                    expect_refused(f, bufs, mode, 0.05, -1, DRV_ERR_NONFINITE_INPUT, "-Inf input");
                    if (DRV_BUF_ROLE[b] == DRV_ROLE_GAIN) {
                        bufs[b][j] = -1.0;
                        expect_refused(f, bufs, mode, 0.05, -1, DRV_ERR_INVALID_GAIN, "negative gain");
                    }
                    bufs[b][j] = saved[j];
                }
            }
        }
    }
    expect(DRV_STATUS_MESSAGE(0) != NULL && DRV_STATUS_MESSAGE(-999) != NULL, "status_message", "never NULL", 0);
}

static int sweep(void) {
    static double bufs[DRV_N_BUF][DRV_MAX_BUF];
    const int n_state = DRV_NQ == 1 ? 96 : 288;
    int s, m, errors_done = 0;
    long i, assembled = 0;
    for (s = 0; s < DRV_N_PARAM_SETS; ++s)
        for (m = 0; m < DRV_N_MODES; ++m)
            for (i = 0; i < n_state; ++i) {
                fill_state(bufs, DRV_PARAM_SETS[s], i);
                if (at_state(bufs, DRV_MODES[m])) {
                    ++assembled;
                    if (!errors_done) {
                        error_paths(bufs, DRV_MODES[m]);
                        errors_done = 1;
                    }
                }
            }
    expect(errors_done, DRV_PREFIX, "some state assembles (the error paths need one)", 0);
    if (failures) {
        fprintf(stderr, "asan driver (%s): %d of %ld checks FAILED\n", DRV_PREFIX, failures, calls);
        return 1;
    }
    printf("asan driver (%s): %ld calls OK, %ld assembled states\n", DRV_PREFIX, calls, assembled);
    return 0;
}

int main(int argc, char **argv) {
    if (argc > 1 && strcmp(argv[1], "--calls") == 0) return executor();
    if (argc > 1) {
        fprintf(stderr, "usage: %s [--calls < records]\n", argv[0]);
        return 2;
    }
    return sweep();
}
