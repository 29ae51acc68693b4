/*
 * Thread-safety check for any generated library (the function table comes
 * from tests/drivertable.py: -DDRV_TABLE_HEADER='"<p>_drivertable.h"').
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
#ifndef DRV_TABLE_HEADER
#define DRV_TABLE_HEADER "drivertable.h"
#endif
#include DRV_TABLE_HEADER

#include <pthread.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#define N_STATE 96

typedef struct {
    double v[DRV_N_BUF][DRV_MAX_BUF];
    int mode;
    double phi;
} State;

static State states[N_STATE];
static int ref_status[DRV_N_FUNC][N_STATE];
static double ref_out[DRV_N_FUNC][N_STATE][DRV_MAX_OUT];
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

/* The outputs of f land one after the other in out[]. */
static int eval(int f, const State *s, double *out) {
    const double *a[DRV_MAX_IN];
    double *o[DRV_MAX_OUTS];
    int k, pos = 0;
    for (k = 0; k < DRV_FUNCS[f].n_in; ++k) a[k] = s->v[DRV_FUNCS[f].in[k]];
    for (k = 0; k < DRV_FUNCS[f].n_outs; ++k) {
        o[k] = out + pos;
        pos += DRV_FUNCS[f].out_len[k];
    }
    return DRV_FUNCS[f].call(a, s->mode, s->phi, o);
}

static void *worker(void *arg) {
    long id = (long)(intptr_t)arg, bad = 0;
    int r, k;
    for (r = 0; r < n_repeat; ++r)
        for (k = 0; k < DRV_N_FUNC * N_STATE; ++k) {
            int idx = (int)((k * 7 + id * 131 + r * 17) % (DRV_N_FUNC * N_STATE));
            int f = idx % DRV_N_FUNC, i = idx / DRV_N_FUNC;
            double out[DRV_MAX_OUT];
            int st;
            memset(out, 0, sizeof out);
            st = eval(f, &states[i], out);
            if (st != ref_status[f][i] || memcmp(out, ref_out[f][i], sizeof out) != 0) ++bad;
        }
    return (void *)(intptr_t)bad;
}

int main(int argc, char **argv) {
    pthread_t th[64];
    int nthreads, i, f, b, j, n_ok = 0;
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
        for (b = 0; b < DRV_N_BUF; ++b)
            for (j = 0; j < DRV_BUF_LEN[b]; ++j) {
                if (DRV_BUF_ROLE[b] == DRV_ROLE_PARAMS) {
                    s->v[b][j] = DRV_PARAM_SETS[i % DRV_N_PARAM_SETS][j];
                    /* shorter links: the loop does not close everywhere */
                    if (i % 3 == 1 && DRV_PARAM_ROLE[j] == DRV_P_LENGTH && j % 2) s->v[b][j] *= 0.3;
                    /* massless: forward dynamics refuses */
                    if (i % 16 == 5 && (DRV_PARAM_ROLE[j] == DRV_P_MASS || DRV_PARAM_ROLE[j] == DRV_P_INERTIA))
                        s->v[b][j] = 0.0;
                } else if (DRV_BUF_ROLE[b] == DRV_ROLE_GAIN) {
                    s->v[b][j] = uni(0.0, 400.0);
                } else {
                    s->v[b][j] = uni(-3.2, 3.2) * (strcmp(DRV_BUF_NAME[b], "q") == 0 ? 1.0 : 5.0);
                }
            }
        s->mode = DRV_MODES[i % DRV_N_MODES];
        if (i % 24 == 7) s->mode = DRV_BAD_MODES[0]; /* an error path too */
        s->phi = (i % 4 == 0) ? 0.0 : uni(0.0, 0.5);
    }
    for (f = 0; f < DRV_N_FUNC; ++f)
        for (i = 0; i < N_STATE; ++i) {
            memset(ref_out[f][i], 0, sizeof ref_out[f][i]);
            ref_status[f][i] = eval(f, &states[i], ref_out[f][i]);
            n_ok += ref_status[f][i] == DRV_OK;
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
    printf("threads (%s): %d threads, %ld calls (%d of %d serial results OK), %ld mismatches\n", DRV_PREFIX,
           nthreads, (long)nthreads * n_repeat * DRV_N_FUNC * N_STATE, n_ok, DRV_N_FUNC * N_STATE, bad);
    return bad ? 1 : 0;
}
