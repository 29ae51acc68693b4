/* hmsim: closed-loop simulation loop over the public fivebar_* API (see hmsim.h). */
#include "hmsim.h"

#include <math.h>
#include <stddef.h>

#define NQ FIVEBAR_NQ

int hmsim_desired(const hmsim_trajectory *traj, double time, double q[NQ], double dq[NQ], double ddq[NQ])
{
    int i, k;
    if (traj == NULL || q == NULL || dq == NULL || ddq == NULL) {
        return HMSIM_ERR_CONFIG;
    }
    for (i = 0; i < NQ; ++i) {
        double a = traj->offset[i] + traj->rate[i] * time;
        double da = traj->rate[i];
        double dda = 0.0;
        if (traj->nsines[i] < 0 || traj->nsines[i] > HMSIM_MAX_SINES) {
            return HMSIM_ERR_CONFIG;
        }
        for (k = 0; k < traj->nsines[i]; ++k) {
            const double A = traj->amplitude[i][k];
            const double w = traj->omega[i][k];
            const double arg = w * time + traj->phase[i][k];
            const double s = sin(arg);
            const double c = cos(arg);
            a += A * s;
            da += A * w * c;
            dda -= A * w * w * s;
        }
        q[i] = a;
        dq[i] = da;
        ddq[i] = dda;
    }
    return HMSIM_OK;
}

/* Torque of the control law at (time, x). */
static int control(const double p_model[], const hmsim_trajectory *traj, const hmsim_controller *ctrl, int mode,
                   double time, const double x[4], double tau[NQ], double des[3 * NQ])
{
    double qd[NQ], dqd[NQ], ddqd[NQ];
    int st = hmsim_desired(traj, time, qd, dqd, ddqd);
    if (st != HMSIM_OK) {
        return st;
    }
    if (des != NULL) {
        des[0] = qd[0]; des[1] = qd[1];
        des[2] = dqd[0]; des[3] = dqd[1];
        des[4] = ddqd[0]; des[5] = ddqd[1];
    }
    if (ctrl->law == HMSIM_COMPUTED_TORQUE) {
        return fivebar_computed_torque(p_model, mode, ctrl->Kp, ctrl->Kv, x, x + NQ, qd, dqd, ddqd, tau);
    }
    return fivebar_sliding_mode(p_model, mode, ctrl->P, ctrl->Ks, ctrl->phi, x, x + NQ, qd, dqd, ddqd, tau);
}

typedef struct {
    const double *p_plant;
    const double *p_model;
    const hmsim_trajectory *traj;
    const hmsim_controller *ctrl;
    int mode;
    int source; /* set on failure */
} loop_ctx;

/* dx/dt at (time, x); tau_hold is used unless the controller is continuous. */
static int rhs(loop_ctx *c, double time, const double x[4], const double tau_hold[NQ], double dx[4])
{
    double tau[NQ];
    const double *u = tau_hold;
    int st;
    if (c->ctrl->continuous) {
        st = control(c->p_model, c->traj, c->ctrl, c->mode, time, x, tau, NULL);
        if (st != HMSIM_OK) {
            c->source = HMSIM_SOURCE_CONTROLLER;
            return st;
        }
        u = tau;
    }
    st = fivebar_forward_dynamics(c->p_plant, c->mode, x, x + NQ, u, dx + NQ);
    if (st != HMSIM_OK) {
        c->source = HMSIM_SOURCE_PLANT;
        return st;
    }
    dx[0] = x[2];
    dx[1] = x[3];
    return HMSIM_OK;
}

/* One classical RK4 step of length h from (time, x) into xn. */
static int rk4(loop_ctx *c, double time, double h, const double x[4], const double tau[NQ], double xn[4])
{
    double k1[4], k2[4], k3[4], k4[4], xs[4];
    int i, st;
    if ((st = rhs(c, time, x, tau, k1)) != HMSIM_OK) return st;
    for (i = 0; i < 4; ++i) xs[i] = x[i] + 0.5 * h * k1[i];
    if ((st = rhs(c, time + 0.5 * h, xs, tau, k2)) != HMSIM_OK) return st;
    for (i = 0; i < 4; ++i) xs[i] = x[i] + 0.5 * h * k2[i];
    if ((st = rhs(c, time + 0.5 * h, xs, tau, k3)) != HMSIM_OK) return st;
    for (i = 0; i < 4; ++i) xs[i] = x[i] + h * k3[i];
    if ((st = rhs(c, time + h, xs, tau, k4)) != HMSIM_OK) return st;
    for (i = 0; i < 4; ++i) {
        xn[i] = x[i] + (h / 6.0) * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]);
        if (!isfinite(xn[i])) {
            c->source = HMSIM_SOURCE_INTEGRATOR;
            return HMSIM_ERR_NONFINITE_STATE;
        }
    }
    return HMSIM_OK;
}

static int fail(hmsim_result *r, int status, int source, long step, long nrows, double time, const double x[4])
{
    int i;
    r->status = status;
    r->source = source;
    r->step = step;
    r->nrows = nrows;
    r->time = time;
    for (i = 0; i < 4; ++i) r->state[i] = x[i];
    return status;
}

int hmsim_run(const double p_plant[FIVEBAR_NP], const double p_model[FIVEBAR_NP],
              const hmsim_trajectory *traj, const hmsim_controller *ctrl, const hmsim_timing *timing,
              const double x0[4], double *t, double *x, double *xdes, double *tau, double *q34,
              hmsim_result *result)
{
    static const double zero[4] = {0.0, 0.0, 0.0, 0.0};
    loop_ctx c;
    double xk[4], xn[4], h;
    long k;
    int i, j, st;

    if (result == NULL) {
        return HMSIM_ERR_CONFIG;
    }
    if (p_plant == NULL || p_model == NULL || traj == NULL || ctrl == NULL || timing == NULL || x0 == NULL ||
        t == NULL || x == NULL || xdes == NULL || tau == NULL || q34 == NULL || !(timing->dt > 0.0) ||
        !isfinite(timing->dt) || timing->substeps < 1 || timing->nsteps < 1 ||
        (ctrl->law != HMSIM_COMPUTED_TORQUE && ctrl->law != HMSIM_SLIDING_MODE)) {
        return fail(result, HMSIM_ERR_CONFIG, HMSIM_SOURCE_CONFIG, 0, 0, 0.0, x0 != NULL ? x0 : zero);
    }
    c.p_plant = p_plant;
    c.p_model = p_model;
    c.traj = traj;
    c.ctrl = ctrl;
    c.mode = timing->mode;
    c.source = HMSIM_SOURCE_NONE;
    h = timing->dt / (double)timing->substeps;
    for (i = 0; i < 4; ++i) xk[i] = x0[i];

    for (k = 0; k <= timing->nsteps; ++k) {
        /* Time from the index, not by accumulation, so long runs do not drift. */
        const double tk = (double)k * timing->dt;
        double uk[NQ], dk[3 * NQ], ak[NQ];
        st = control(p_model, traj, ctrl, c.mode, tk, xk, uk, dk);
        if (st != HMSIM_OK) {
            return fail(result, st, HMSIM_SOURCE_CONTROLLER, k, k, tk, xk);
        }
        st = fivebar_dependent_angles(p_plant, c.mode, xk, ak);
        if (st != HMSIM_OK) {
            return fail(result, st, HMSIM_SOURCE_KINEMATICS, k, k, tk, xk);
        }
        t[k] = tk;
        for (i = 0; i < 4; ++i) x[4 * k + i] = xk[i];
        for (i = 0; i < 3 * NQ; ++i) xdes[3 * NQ * k + i] = dk[i];
        for (i = 0; i < NQ; ++i) {
            tau[NQ * k + i] = uk[i];
            q34[NQ * k + i] = ak[i];
        }
        if (k == timing->nsteps) {
            break;
        }
        for (j = 0; j < timing->substeps; ++j) {
            const double ts = tk + (double)j * h;
            st = rk4(&c, ts, h, xk, uk, xn);
            if (st != HMSIM_OK) {
                /* The sample k was recorded; the step from it failed. */
                return fail(result, st, c.source, k, k + 1, ts, xk);
            }
            for (i = 0; i < 4; ++i) xk[i] = xn[i];
        }
    }
    result->status = HMSIM_OK;
    result->source = HMSIM_SOURCE_NONE;
    result->step = timing->nsteps;
    result->nrows = timing->nsteps + 1;
    result->time = (double)timing->nsteps * timing->dt;
    for (i = 0; i < 4; ++i) result->state[i] = xk[i];
    return HMSIM_OK;
}
