/*
 * mj_inverse / mj_forward timings in C, so the MuJoCo rows carry no Python
 * overhead (python -m hmgen.bench compiles this against the libmujoco.so shipped in
 * the mujoco wheel; see bench/baselines.py).
 *
 * Usage: bench_mujoco MODEL.xml STATES_FILE REPEATS CALLS
 *   STATES_FILE: raw doubles: n, nq, nv, nu, then n rows of
 *   qpos[nq] qvel[nv] qacc[nv] ctrl[nu] (consistent states of the loop).
 * Prints {"mj_inverse": [ns per call ...], "mj_forward": [...]}.
 */
#define _POSIX_C_SOURCE 199309L
#include <mujoco/mujoco.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

static double now_ns(void) {
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (double)ts.tv_sec * 1e9 + (double)ts.tv_nsec;
}

int main(int argc, char **argv) {
    char err[1000];
    mjModel *m;
    mjData *d;
    FILE *f;
    double hdr[4], *rows, sink = 0.0;
    long n, row, repeats, calls, r, c, i;
    int nq, nv, nu, which;
    if (argc != 5) {
        fprintf(stderr, "usage: %s MODEL.xml STATES_FILE REPEATS CALLS\n", argv[0]);
        return 2;
    }
    m = mj_loadXML(argv[1], NULL, err, sizeof err);
    if (!m) {
        fprintf(stderr, "mj_loadXML: %s\n", err);
        return 2;
    }
    d = mj_makeData(m);
    f = fopen(argv[2], "rb");
    if (!f || fread(hdr, sizeof(double), 4, f) != 4) return 2;
    n = (long)hdr[0];
    nq = (int)hdr[1];
    nv = (int)hdr[2];
    nu = (int)hdr[3];
    if (nq != m->nq || nv != m->nv || nu != m->nu || n < 1) return 2;
    row = nq + 2 * nv + nu;
    rows = (double *)malloc(sizeof(double) * (size_t)(n * row));
    if (!rows || fread(rows, sizeof(double) * (size_t)row, (size_t)n, f) != (size_t)n) return 2;
    fclose(f);
    repeats = strtol(argv[3], NULL, 10);
    calls = strtol(argv[4], NULL, 10);
    printf("{");
    for (which = 0; which < 2; ++which) {
        printf("%s\"%s\": [", which ? ", " : "", which ? "mj_forward" : "mj_inverse");
        for (r = -1; r < repeats; ++r) {
            double t0 = now_ns(), t1;
            for (c = 0, i = 0; c < calls; ++c) {
                const double *s = rows + i * row;
                memcpy(d->qpos, s, sizeof(double) * (size_t)nq);
                memcpy(d->qvel, s + nq, sizeof(double) * (size_t)nv);
                if (which == 0) {
                    memcpy(d->qacc, s + nq + nv, sizeof(double) * (size_t)nv);
                    mj_inverse(m, d);
                    sink += d->qfrc_inverse[0];
                } else {
                    memcpy(d->ctrl, s + nq + 2 * nv, sizeof(double) * (size_t)nu);
                    mj_forward(m, d);
                    sink += d->qacc[0];
                }
                if (++i == n) i = 0;
            }
            t1 = now_ns();
            if (r >= 0) printf("%s%.4f", r ? ", " : "", (t1 - t0) / (double)calls);
        }
        printf("]");
    }
    printf(", \"sink_finite\": %d}\n", sink == sink);
    free(rows);
    mj_deleteData(d);
    mj_deleteModel(m);
    return 0;
}
