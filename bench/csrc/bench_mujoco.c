/*
 * mj_inverse / mj_forward timed in C next to our library's inverse and
 * forward dynamics, in one process with interleaved repeats (python -m hmgen.bench
 * compiles this against the libmujoco.so shipped in the mujoco wheel and
 * against build/lib<p>.so; see bench/baselines.py).
 *
 * Usage: bench_mujoco MODEL.xml STATES_FILE REPEATS CALLS [cycle|fixed]
 *   STATES_FILE: raw doubles: n, nq, nv, nu, np, p[np], then n rows of
 *     qpos[nq] qvel[nv] qacc[nv] ctrl[nu] (MuJoCo's coordinates) and
 *     q dq ddq tau (ours, HMPLANT_NQ each): the same consistent states.
 *   cycle (default): every MuJoCo call takes the next state, as our calls do.
 *   fixed: every MuJoCo call repeats state 0, as a minimal harness does
 *     (mj_forward's warm start is then the exact answer;
 *     forward_solver_iterations shows whether the solver gains from it).
 * Prints {"mj_inverse": [ns per call ...], "mj_forward": [...],
 *         "ours_inverse": [...], ... (bench/csrc/peer_ours.h),
 *         "forward_solver_iterations": mean solver iterations per mj_forward}.
 */
#include "peer_ours.h"

#include <mujoco/mujoco.h>
#include <stdlib.h>
#include <string.h>

#define MAX_REPEATS 101

/* ns per call of mj_inverse (which = 0) or mj_forward (which = 1). */
static double mj_time(const mjModel *m, mjData *d, int which, const double *rows, long n, long stride, long calls,
                      int fixed, long *niter, volatile double *sink) {
    const int nq = (int)m->nq, nv = (int)m->nv, nu = (int)m->nu;
    double acc = 0.0, t0, t1;
    long c, i = 0;
    t0 = peer_now_ns();
    for (c = 0; c < calls; ++c) {
        const double *s = rows + i * stride;
        memcpy(d->qpos, s, sizeof(double) * (size_t)nq);
        memcpy(d->qvel, s + nq, sizeof(double) * (size_t)nv);
        if (which == 0) {
            memcpy(d->qacc, s + nq + nv, sizeof(double) * (size_t)nv);
            mj_inverse(m, d);
            acc += d->qfrc_inverse[0];
        } else {
            memcpy(d->ctrl, s + nq + 2 * nv, sizeof(double) * (size_t)nu);
            mj_forward(m, d);
            acc += d->qacc[0];
            *niter += d->solver_niter[0];
        }
        if (!fixed && ++i == n) i = 0;
    }
    t1 = peer_now_ns();
    *sink = acc;
    return (t1 - t0) / (double)calls;
}

static void print_list(const char *name, const double *v, long n) {
    long r;
    printf(", \"%s\": [", name);
    for (r = 0; r < n; ++r) printf("%s%.4f", r ? ", " : "", v[r]);
    printf("]");
}

int main(int argc, char **argv) {
    static double t_mj[2][MAX_REPEATS], t_ours[OURS_NCALLS][MAX_REPEATS];
    char err[1000];
    mjModel *m;
    mjData *d;
    FILE *f;
    double hdr[5], p[HMPLANT_NP], *rows;
    volatile double sink = 0.0;
    HMPLANT_MODEL model;
    long n, stride, repeats, calls, r, niter = 0;
    int nq, nv, nu, which, fixed = 0;
    if (argc != 5 && argc != 6) {
        fprintf(stderr, "usage: %s MODEL.xml STATES_FILE REPEATS CALLS [cycle|fixed]\n", argv[0]);
        return 2;
    }
    if (argc == 6) {
        if (strcmp(argv[5], "fixed") == 0) {
            fixed = 1;
        } else if (strcmp(argv[5], "cycle") != 0) {
            fprintf(stderr, "%s: the fifth argument must be cycle or fixed, got %s\n", argv[0], argv[5]);
            return 2;
        }
    }
    m = mj_loadXML(argv[1], NULL, err, sizeof err);
    if (!m) {
        fprintf(stderr, "mj_loadXML: %s\n", err);
        return 2;
    }
    d = mj_makeData(m);
    f = fopen(argv[2], "rb");
    if (!f || fread(hdr, sizeof(double), 5, f) != 5) {
        fprintf(stderr, "%s: cannot read the header of %s\n", argv[0], argv[2]);
        return 2;
    }
    n = (long)hdr[0];
    nq = (int)hdr[1];
    nv = (int)hdr[2];
    nu = (int)hdr[3];
    if (nq != m->nq || nv != m->nv || nu != m->nu || n < 1 || (int)hdr[4] != HMPLANT_NP) {
        fprintf(stderr, "%s: states file sizes (n %ld, nq %d, nv %d, nu %d, np %d) do not match the model "
                "(nq %d, nv %d, nu %d) and the library (np %d)\n", argv[0], n, nq, nv, nu, (int)hdr[4], (int)m->nq,
                (int)m->nv, (int)m->nu, HMPLANT_NP);
        return 2;
    }
    stride = nq + 2 * nv + nu + OURS_ROW;
    rows = (double *)malloc(sizeof(double) * (size_t)(n * stride));
    if (!rows || fread(p, sizeof(double), HMPLANT_NP, f) != HMPLANT_NP
        || fread(rows, sizeof(double) * (size_t)stride, (size_t)n, f) != (size_t)n) {
        fprintf(stderr, "%s: %s is shorter than its header says\n", argv[0], argv[2]);
        return 2;
    }
    fclose(f);
    if (HMPLANT_MODEL_INIT(&model, p, 1) != HMPLANT_OK) {
        fprintf(stderr, "%s: the parameters in %s are rejected by the library\n", argv[0], argv[2]);
        return 2;
    }
    repeats = strtol(argv[3], NULL, 10);
    calls = strtol(argv[4], NULL, 10);
    if (repeats < 1 || repeats > MAX_REPEATS || calls < 1) {
        fprintf(stderr, "%s: need 1 <= REPEATS <= %d and CALLS >= 1\n", argv[0], MAX_REPEATS);
        return 2;
    }
    /* r = -1 warms up (caches, MuJoCo's warm start) and is not reported. */
    for (r = -1; r < repeats; ++r) {
        int k;
        long it = 0;
        for (which = 0; which < 2; ++which) {
            double t = mj_time(m, d, which, rows, n, stride, calls, fixed, &it, &sink);
            if (r >= 0) t_mj[which][r] = t;
        }
        if (r >= 0) niter += it;
        for (k = 0; k < OURS_NCALLS; ++k) {
            double t = ours_time(k, p, &model, rows, n, stride, nq + 2 * nv + nu, calls, &sink);
            if (t < 0) {
                fprintf(stderr, "%s: %s returned a non-OK status\n", argv[0], OURS_NAMES[k]);
                return 1;
            }
            if (r >= 0) t_ours[k][r] = t;
        }
    }
    printf("{\"mode\": \"%s\", \"mujoco_version\": \"%s\"", fixed ? "fixed" : "cycle", mj_versionString());
    print_list("mj_inverse", t_mj[0], repeats);
    print_list("mj_forward", t_mj[1], repeats);
    for (which = 0; which < OURS_NCALLS; ++which) print_list(OURS_NAMES[which], t_ours[which], repeats);
    printf(", \"forward_solver_iterations\": %.4f, \"nefc\": %d, \"sink_finite\": %d}\n",
           (double)niter / (double)(repeats * calls), (int)d->nefc, sink == sink);
    free(rows);
    mj_deleteData(d);
    mj_deleteModel(m);
    return 0;
}
