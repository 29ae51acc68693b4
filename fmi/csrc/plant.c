/*
 * The plant core: a generated mechanism as a continuous-time model.
 *
 * States [q, dq] of the independent coordinates; inputs the joint torques
 * tau and the force F on the output point; the right-hand side is the
 * library's forward dynamics with tau + J^T F (HMPLANT_MODEL_OUTPUT_FORCE).
 * Co-Simulation steps with the library's RK4 (HMPLANT_MODEL_RK4_STEP).
 * Every number comes from a library call in its validated-model form; a
 * refused call is logged with the library's message and nothing is written.
 */
#include "hmfmu.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

#define NQ HMPLANT_NQ

/* The singularity measure is the last entry of the guard vector the
 * library checks before it writes anything; the C API keeps it internal, so
 * the CasADi unit of the same bodies (generated/<p>/casadi/) evaluates it.
 * casadi_int is long long there (meta.json "casadi"). */
typedef long long cg_int;
extern int HMFMU_CG_FN(const double **arg, double **res, cg_int *iw, double *w, int mem);
extern const cg_int *HMFMU_CG_SPARSITY_OUT(cg_int i);
extern int HMFMU_CG_WORK(cg_int *sz_arg, cg_int *sz_res, cg_int *sz_iw, cg_int *sz_w);

typedef struct {
    const double **arg;
    double **res;
    cg_int *iw;
    double *w;
    double *qdep;
    double *guard;
    cg_int nguard;
} cg_work;

static cg_int dense_length(const cg_int *sp)
{
    /* CasADi's compressed column form is nrow, ncol, colind[ncol + 1],
     * row[nnz]; colind[0] is always 0 there, so a 1 in its place marks the
     * short form CasADi writes for a dense matrix: nrow, ncol, 1. */
    return sp[2] == 1 ? sp[0] * sp[1] : sp[2 + sp[1]];
}

int hmfmu_core_create(hmfmu *c)
{
    cg_int n_arg, n_res, n_iw, n_w;
    cg_work *g = calloc(1, sizeof *g);
    if (g == NULL) return -1;
    HMFMU_CG_WORK(&n_arg, &n_res, &n_iw, &n_w);
    g->nguard = dense_length(HMFMU_CG_SPARSITY_OUT(1));
    g->arg = calloc((size_t)n_arg + 1, sizeof *g->arg);
    g->res = calloc((size_t)n_res + 1, sizeof *g->res);
    g->iw = calloc((size_t)n_iw + 1, sizeof *g->iw);
    g->w = calloc((size_t)n_w + 1, sizeof *g->w);
    g->qdep = calloc((size_t)dense_length(HMFMU_CG_SPARSITY_OUT(0)) + 1, sizeof *g->qdep);
    g->guard = calloc((size_t)g->nguard + 1, sizeof *g->guard);
    c->work = g;
    if (!g->arg || !g->res || !g->iw || !g->w || !g->qdep || !g->guard) return -1;
    return hmfmu_reset(c);
}

void hmfmu_core_free(hmfmu *c)
{
    cg_work *g = c->work;
    if (g == NULL) return;
    free((void *)g->arg);
    free(g->res);
    free(g->iw);
    free(g->w);
    free(g->qdep);
    free(g->guard);
    free(g);
    c->work = NULL;
}

static int refused(const hmfmu *c, int st, const char *what)
{
    hmfmu_log(c, 1, "%s at t = %.17g s refused (status %d): %s", what, c->time, st, HMPLANT_STATUS_MESSAGE(st));
    return -1;
}

/* Generalised input tau + J^T F at configuration q. */
static int generalised_force(hmfmu *c, const double q[NQ], double u[NQ])
{
    const double *tau = c->r + HMFMU_VR_TAU, *F = c->r + HMFMU_VR_FORCE;
    double tau_ext[NQ];
    int i, st;
    if (F[0] == 0.0 && F[1] == 0.0) {
        memcpy(u, tau, sizeof(double) * NQ);
        return 0;
    }
    st = HMPLANT_MODEL_OUTPUT_FORCE(&c->model, q, F, tau_ext);
    if (st != HMPLANT_OK) return refused(c, st, "the output point's force (" HMPLANT_PREFIX "_output_force)");
    for (i = 0; i < NQ; ++i) u[i] = tau[i] + tau_ext[i];
    return 0;
}

int hmfmu_core_outputs(hmfmu *c)
{
    cg_work *g = c->work;
    const double *q = c->r + HMFMU_VR_Q, *dq = c->r + HMFMU_VR_DQ;
    double qdep[HMPLANT_NDEP], x[2], v[2], a[2], J[2 * NQ], ddq0[NQ] = {0}, e[2];
    int st;
    if (hmfmu_prepare_model(c) != 0) return -1;
    st = HMPLANT_MODEL_DEPENDENT_ANGLES(&c->model, q, qdep);
    if (st != HMPLANT_OK) return refused(c, st, "the dependent coordinates (" HMPLANT_PREFIX "_dependent_angles)");
    /* The acceleration output is not an FMU output, so ddq = 0 is only a
     * placeholder: position and velocity do not depend on it. */
    st = HMPLANT_MODEL_OUTPUT_KINEMATICS(&c->model, q, dq, ddq0, x, v, a, J);
    if (st != HMPLANT_OK) return refused(c, st, "the output point (" HMPLANT_PREFIX "_output_kinematics)");
    st = HMPLANT_MODEL_ENERGY(&c->model, q, dq, e);
    if (st != HMPLANT_OK) return refused(c, st, "the energy (" HMPLANT_PREFIX "_energy)");
    g->arg[0] = c->model.p;
    g->arg[1] = c->model.sigma;
    g->arg[2] = q;
    g->res[0] = g->qdep;
    g->res[1] = g->guard;
    if (HMFMU_CG_FN(g->arg, g->res, g->iw, g->w, 0) != 0 || !isfinite(g->guard[g->nguard - 1])) {
        hmfmu_log(c, 1, "the singularity measure at t = %.17g s could not be evaluated", c->time);
        return -1;
    }
    memcpy(c->r + HMFMU_VR_QDEP, qdep, sizeof qdep);
    c->r[HMFMU_VR_POINT + 0] = x[0];
    c->r[HMFMU_VR_POINT + 1] = x[1];
    c->r[HMFMU_VR_POINT + 2] = v[0];
    c->r[HMFMU_VR_POINT + 3] = v[1];
    c->r[HMFMU_VR_ENERGY + 0] = e[0];
    c->r[HMFMU_VR_ENERGY + 1] = e[1];
    c->r[HMFMU_VR_MEASURE] = fabs(g->guard[g->nguard - 1]);
    c->outputs_current = 1;
    return 0;
}

int hmfmu_core_derivatives(hmfmu *c)
{
    const double *q = c->r + HMFMU_VR_Q, *dq = c->r + HMFMU_VR_DQ;
    double u[NQ], ddq[NQ];
    int st;
    if (hmfmu_prepare_model(c) != 0 || generalised_force(c, q, u) != 0) return -1;
    st = HMPLANT_MODEL_FORWARD_DYNAMICS(&c->model, q, dq, u, ddq);
    if (st != HMPLANT_OK) return refused(c, st, "forward dynamics (" HMPLANT_PREFIX "_forward_dynamics)");
    memcpy(c->r + HMFMU_VR_DER_Q, dq, sizeof(double) * NQ);
    memcpy(c->r + HMFMU_VR_DER_DQ, ddq, sizeof ddq);
    c->derivatives_current = 1;
    return 0;
}

int hmfmu_core_initialise(hmfmu *c)
{
    if (!(c->r[HMFMU_VR_STEP] > 0.0)) {
        hmfmu_log(c, 1, "parameter %s = %g refused: the internal step must be positive",
                  hmfmu_real_names[HMFMU_VR_STEP], c->r[HMFMU_VR_STEP]);
        return -1;
    }
    if (hmfmu_prepare_model(c) != 0) return -1;
    /* A start state the loop cannot close on is refused here, not at the
     * first step, so the importer learns it before it simulates. */
    if (hmfmu_core_outputs(c) != 0 || hmfmu_core_derivatives(c) != 0) {
        hmfmu_log(c, 1, "the start state is refused (see the message above)");
        return -1;
    }
    return 0;
}

/* One RK4 step of length h over forward dynamics with tau + J(q)^T F at
 * every stage: the library's RK4 holds tau constant over the step, which a
 * force on the output point, turned by J(q), is not. */
static int rk4_with_force(hmfmu *c, const double x[2 * NQ], double h, double xn[2 * NQ])
{
    double k[4][2 * NQ], xs[2 * NQ], u[NQ];
    static const double a[4] = {0.0, 0.5, 0.5, 1.0};
    int s, i, st;
    for (s = 0; s < 4; ++s) {
        for (i = 0; i < 2 * NQ; ++i) xs[i] = s == 0 ? x[i] : x[i] + a[s] * h * k[s - 1][i];
        if (generalised_force(c, xs, u) != 0) return -1;
        st = HMPLANT_MODEL_FORWARD_DYNAMICS(&c->model, xs, xs + NQ, u, k[s] + NQ);
        if (st != HMPLANT_OK) return refused(c, st, "forward dynamics in an RK4 stage");
        memcpy(k[s], xs + NQ, sizeof(double) * NQ);
    }
    for (i = 0; i < 2 * NQ; ++i) {
        xn[i] = x[i] + (h / 6.0) * (k[0][i] + 2.0 * k[1][i] + 2.0 * k[2][i] + k[3][i]);
        if (!isfinite(xn[i])) {
            hmfmu_log(c, 1, "the RK4 step from t = %.17g s produced a non-finite state", c->time);
            return -1;
        }
    }
    return 0;
}

int hmfmu_core_step(hmfmu *c, double h)
{
    const double hint = c->r[HMFMU_VR_STEP];
    const double *F = c->r + HMFMU_VR_FORCE;
    double x[2 * NQ], xn[2 * NQ], hs;
    long n, k;
    int st;
    if (!(h > 0.0) || !isfinite(h)) {
        hmfmu_log(c, 1, "communication step %g refused: it must be positive and finite", h);
        return -1;
    }
    if (hmfmu_prepare_model(c) != 0) return -1;
    /* Whole internal steps no longer than the parameter, ending exactly on
     * the communication point (a step that is a multiple takes exactly it). */
    n = (long)ceil(h / hint - 1e-9);
    if (n < 1) n = 1;
    hs = h / (double)n;
    memcpy(x, c->r + HMFMU_VR_Q, sizeof(double) * NQ);
    memcpy(x + NQ, c->r + HMFMU_VR_DQ, sizeof(double) * NQ);
    for (k = 0; k < n; ++k) {
        if (F[0] == 0.0 && F[1] == 0.0) {
            st = HMPLANT_MODEL_RK4_STEP(&c->model, x, c->r + HMFMU_VR_TAU, hs, xn);
            if (st != HMPLANT_OK) return refused(c, st, "the RK4 step (" HMPLANT_PREFIX "_rk4_step)");
        } else if (rk4_with_force(c, x, hs, xn) != 0) {
            return -1;
        }
        memcpy(x, xn, sizeof x);
    }
    /* The step is taken whole or not at all: the state moves only now, and
     * only to a state whose outputs the library gives (a step that ends
     * singular is refused by this step, not by the next read). */
    {
        double old[2 * NQ];
        const double t_old = c->time;
        memcpy(old, c->r + HMFMU_VR_Q, sizeof(double) * NQ);
        memcpy(old + NQ, c->r + HMFMU_VR_DQ, sizeof(double) * NQ);
        memcpy(c->r + HMFMU_VR_Q, x, sizeof(double) * NQ);
        memcpy(c->r + HMFMU_VR_DQ, x + NQ, sizeof(double) * NQ);
        c->time += h;
        c->outputs_current = 0;
        c->derivatives_current = 0;
        if (hmfmu_core_outputs(c) != 0) {
            memcpy(c->r + HMFMU_VR_Q, old, sizeof(double) * NQ);
            memcpy(c->r + HMFMU_VR_DQ, old + NQ, sizeof(double) * NQ);
            c->time = t_old;
            return -1;
        }
    }
    return 0;
}
