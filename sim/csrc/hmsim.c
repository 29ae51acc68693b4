/* hmsim: closed-loop simulation loop over the public API of one generated
 * library, named through its plant header (see hmsim.h). */
#include "hmsim.h"

#include <math.h>
#include <stddef.h>
#include <string.h>

#define NQ HMSIM_NQ
#define NX HMSIM_NX
#define NTH HMSIM_NTHETA
/* The integrated state: [q, dq] and, for the continuous adaptive law, theta_hat. */
#define NZ (HMSIM_NX + HMSIM_NTHETA)

#ifdef HMPLANT_MODEL_ADAPTIVE
#define HAS_ADAPTIVE 1
#else
#define HAS_ADAPTIVE 0
#endif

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

void hmsim_dimensions(int dims[4])
{
    if (dims == NULL) {
        return;
    }
    dims[0] = HMPLANT_NQ;
    dims[1] = HMPLANT_NDEP;
    dims[2] = HMPLANT_NP;
    dims[3] = HMSIM_MAX_SINES;
}

void hmsim_adaptive_dimensions(int dims[2])
{
    if (dims == NULL) {
        return;
    }
    dims[0] = HMSIM_NTHETA;
    dims[1] = HAS_ADAPTIVE;
}

int hmsim_base_parameters(const double p[HMPLANT_NP], double theta[NTH])
{
    return HMPLANT_BASE_PARAMETERS(p, theta);
}

const char *hmsim_status_message(int status)
{
    return HMPLANT_STATUS_MESSAGE(status);
}

/* The three validated models of one run and the statuses of their
 * HMPLANT_MODEL_INIT.  A model that failed to initialise is not used: every
 * call that would have taken it returns its init status instead, at the
 * same step and from the same source as the flat call would have (it runs
 * the same checks, mode then parameters, before anything else). */
typedef struct {
    HMPLANT_MODEL plant; /* the plant with the flywheel: forward dynamics, output force */
    HMPLANT_MODEL kin;   /* the plant as given: the q_dep output (the flywheel's inertia is no geometry) */
    HMPLANT_MODEL model; /* the controllers' */
    int plant_st, kin_st, model_st;
} loop_models;

typedef struct {
    const loop_models *m;
    const hmsim_trajectory *traj;
    const hmsim_controller *ctrl;
    const hmsim_load *load; /* NULL: none */
    const hmsim_actuation *act; /* NULL: ideal actuators, no friction */
    const hmsim_cv_motor *cv; /* NULL: every joint driven by the controller */
    int nz;     /* integrated entries: NX, or NZ for the continuous adaptive law */
    int source; /* set on failure */
} loop_ctx;

/* Torque of the control law at (time, x); des (if not NULL) receives
 * [q_des, dq_des, ddq_des].  The adaptive law reads the estimate theta and
 * writes its rate to theta_dot; the other laws touch neither. */
static int control(const loop_ctx *c, const hmsim_trajectory *traj, double time, const double x[NX],
                   const double theta[NTH], double tau[NQ], double theta_dot[NTH], double des[3 * NQ])
{
    const hmsim_controller *ctrl = c->ctrl;
    const HMPLANT_MODEL *model = &c->m->model;
    double qd[NQ], dqd[NQ], ddqd[NQ];
    int i;
    int st = hmsim_desired(traj, time, qd, dqd, ddqd);
    if (st != HMSIM_OK) {
        return st;
    }
    if (des != NULL) {
        for (i = 0; i < NQ; ++i) {
            des[i] = qd[i];
            des[NQ + i] = dqd[i];
            des[2 * NQ + i] = ddqd[i];
        }
    }
    if (c->m->model_st != HMPLANT_OK) {
        return c->m->model_st;
    }
    if (ctrl->law == HMSIM_COMPUTED_TORQUE) {
        return HMPLANT_MODEL_COMPUTED_TORQUE(model, ctrl->Kp, ctrl->Kv, x, x + NQ, qd, dqd, ddqd, tau);
    }
#ifdef HMPLANT_MODEL_ADAPTIVE
    if (ctrl->law == HMSIM_ADAPTIVE) {
        return HMPLANT_MODEL_ADAPTIVE(model, ctrl->P, ctrl->KD, ctrl->Gamma, theta, x, x + NQ, qd, dqd, ddqd, tau,
                                      theta_dot);
    }
#else
    (void)theta;
    (void)theta_dot;
#endif
    return HMPLANT_MODEL_SLIDING_MODE(model, ctrl->P, ctrl->Ks, ctrl->phi, x, x + NQ, qd, dqd, ddqd, tau);
}

#ifdef HMPLANT_MODEL_CONTROL_STEP_COMPUTED_TORQUE
#define HAS_CONTROL_STEP 1
/* One control period in one library call, for a plant that is exactly the
 * controller's model (see HMSIM_RK4_SEPARATE): the law at the sample and one
 * RK4 step with its torque held.  A status other than OK sends the period
 * down the general path, which then reports the failing call itself. */
static int control_step(const loop_ctx *c, const hmsim_trajectory *traj, double time, const double x[NX],
                        const double theta[NTH], double h, double tau[NQ], double theta_dot[NTH],
                        double des[3 * NQ], double xn[NX])
{
    const hmsim_controller *ctrl = c->ctrl;
    const HMPLANT_MODEL *model = &c->m->model;
    /* the desired motion goes straight into the recorded row */
    const double *qd = des, *dqd = des + NQ, *ddqd = des + 2 * NQ;
    int st = hmsim_desired(traj, time, des, des + NQ, des + 2 * NQ);
    if (st != HMSIM_OK) {
        return st;
    }
    if (ctrl->law == HMSIM_COMPUTED_TORQUE) {
        return HMPLANT_MODEL_CONTROL_STEP_COMPUTED_TORQUE(model, ctrl->Kp, ctrl->Kv, x, x + NQ, qd, dqd, ddqd, h, tau,
                                                          xn);
    }
#ifdef HMPLANT_MODEL_CONTROL_STEP_ADAPTIVE
    if (ctrl->law == HMSIM_ADAPTIVE) {
        return HMPLANT_MODEL_CONTROL_STEP_ADAPTIVE(model, ctrl->P, ctrl->KD, ctrl->Gamma, theta, x, x + NQ, qd, dqd,
                                                   ddqd, h, tau, theta_dot, xn);
    }
#else
    (void)theta;
    (void)theta_dot;
#endif
    return HMPLANT_MODEL_CONTROL_STEP_SLIDING_MODE(model, ctrl->P, ctrl->Ks, ctrl->phi, x, x + NQ, qd, dqd, ddqd, h,
                                                   tau, xn);
}
#else
#define HAS_CONTROL_STEP 0
#endif

static double smoothstep(double u)
{
    u = u < 0.0 ? 0.0 : (u > 1.0 ? 1.0 : u);
    return u * u * u * (10.0 + u * (6.0 * u - 15.0));
}

int hmsim_load_force(const hmsim_load *load, double time, double force[2])
{
    double tau, w;
    if (load == NULL || force == NULL) return HMSIM_ERR_CONFIG;
    tau = load->period > 0.0 ? fmod(time, load->period) : time;
    if (tau < 0.0) tau += load->period;
    w = smoothstep((tau - load->start) / load->ramp) * (1.0 - smoothstep((tau - (load->stop - load->ramp)) / load->ramp));
    if (tau < load->start || tau > load->stop) w = 0.0;
    force[0] = w * load->force[0];
    force[1] = w * load->force[1];
    return HMSIM_OK;
}

static int load_ok(const hmsim_load *load)
{
    return isfinite(load->force[0]) && isfinite(load->force[1]) && isfinite(load->period) && load->period >= 0.0 &&
           isfinite(load->start) && isfinite(load->stop) && load->stop > load->start && load->ramp > 0.0 &&
           2.0 * load->ramp <= load->stop - load->start;
}

static int actuation_ok(const hmsim_actuation *a)
{
    int i, coulomb = 0;
    for (i = 0; i < NQ; ++i) {
        if (!(isfinite(a->viscous[i]) && a->viscous[i] >= 0.0 && isfinite(a->coulomb[i]) && a->coulomb[i] >= 0.0 &&
              isfinite(a->tau_max[i]) && a->tau_max[i] >= 0.0)) {
            return 0;
        }
        coulomb |= a->coulomb[i] != 0.0;
    }
    return !coulomb || (isfinite(a->coulomb_eps) && a->coulomb_eps > 0.0);
}

/* The actuators' limits, in place. */
static void saturate(const hmsim_actuation *a, double tau[NQ])
{
    int i;
    if (a == NULL) return;
    for (i = 0; i < NQ; ++i) {
        if (a->tau_max[i] > 0.0) {
            if (tau[i] > a->tau_max[i]) tau[i] = a->tau_max[i];
            if (tau[i] < -a->tau_max[i]) tau[i] = -a->tau_max[i];
        }
    }
}

/* No friction and no torque limit: the plant gets the controller's torque. */
static int actuation_inert(const hmsim_actuation *a)
{
    int i;
    if (a == NULL) return 1;
    for (i = 0; i < NQ; ++i) {
        if (a->viscous[i] != 0.0 || a->coulomb[i] != 0.0 || a->tau_max[i] > 0.0) return 0;
    }
    return 1;
}

double hmsim_cv_torque(const hmsim_cv_motor *cv, double dq_cv)
{
    double tq;
    if (cv == NULL) return 0.0;
    tq = cv->k * (cv->omega_sync - dq_cv);
    if (cv->tau_breakdown > 0.0) {
        if (tq > cv->tau_breakdown) tq = cv->tau_breakdown;
        if (tq < -cv->tau_breakdown) tq = -cv->tau_breakdown;
    }
    return tq;
}

static int cv_ok(const hmsim_cv_motor *cv, const hmsim_trajectory *traj)
{
    if (cv->joint < 0 || cv->joint >= NQ || cv->inertia_index < -1 || cv->inertia_index >= HMPLANT_NP ||
        !(isfinite(cv->J) && cv->J >= 0.0) || (cv->inertia_index < 0 && cv->J != 0.0) ||
        !(isfinite(cv->k) && cv->k > 0.0) || !isfinite(cv->omega_sync) ||
        !(isfinite(cv->tau_breakdown) && cv->tau_breakdown >= 0.0) || (cv->phase_lock != 0 && cv->phase_lock != 1)) {
        return 0;
    }
    return !cv->phase_lock || (traj->rate[cv->joint] != 0.0 && traj->nsines[cv->joint] == 0);
}

/* The reference the controllers read, and the time they read it at.
 * Phase lock (hmsim_cv_motor.phase_lock): the reference is q_d(t') at the CV
 * phase time t' = (q_cv - offset_cv) / rate_cv, with its derivatives taken
 * along the CV joint's actual speed, dq_d = q_d'(t') r and ddq_d = q_d''(t') r^2
 * for r = dq_cv / rate_cv (the CV joint's acceleration is not measured, so
 * its term q_d'(t') ddq_cv / rate_cv is left out).  That is the nominal
 * trajectory with every rate and frequency scaled by r, read at t' / r; the
 * CV joint's own reference is then its measured state. */
static const hmsim_trajectory *reference(const loop_ctx *c, double time, const double x[NX],
                                         hmsim_trajectory *scaled, double *tref)
{
    int i, k;
    double r;
    const int j = c->cv != NULL ? c->cv->joint : 0;
    *tref = time;
    if (c->cv == NULL || !c->cv->phase_lock) return c->traj;
    r = x[NQ + j] / c->traj->rate[j];
    if (r == 0.0) r = 1.0; /* a stalled CV joint: the unscaled reference at t' */
    *scaled = *c->traj;
    for (i = 0; i < NQ; ++i) {
        scaled->rate[i] *= r;
        for (k = 0; k < scaled->nsines[i] && k < HMSIM_MAX_SINES; ++k) scaled->omega[i][k] *= r;
    }
    *tref = (x[j] - c->traj->offset[j]) / c->traj->rate[j] / r;
    return scaled;
}

/* dx/dt at (time, x); tau_hold is used unless the controller is continuous.
 * x and dx hold c->nz entries: for the continuous adaptive law dx's last
 * NTH are theta_hat_dot at the stage's (x, theta_hat). */
static int rhs(loop_ctx *c, double time, const double x[NZ], const double tau_hold[NQ], double dx[NZ])
{
    double tau[NQ];
    const double *u = tau_hold;
    int i, st;
    if (c->ctrl->continuous) {
        hmsim_trajectory scaled;
        double tr;
        const hmsim_trajectory *ref = reference(c, time, x, &scaled, &tr);
        st = control(c, ref, tr, x, x + NX, tau, dx + NX, NULL);
        if (st != HMSIM_OK) {
            c->source = HMSIM_SOURCE_CONTROLLER;
            return st;
        }
        if (c->nz == NZ && c->ctrl->project) {
            for (i = 0; i < NTH; ++i) {
                const double th = x[NX + i], r = dx[NX + i];
                if ((th >= c->ctrl->theta_max[i] && r > 0.0) || (th <= c->ctrl->theta_min[i] && r < 0.0)) {
                    dx[NX + i] = 0.0;
                }
            }
        }
        saturate(c->act, tau);
        u = tau;
    }
    if (c->cv != NULL) {
        for (i = 0; i < NQ; ++i) tau[i] = u[i];
        tau[c->cv->joint] = hmsim_cv_torque(c->cv, x[NQ + c->cv->joint]);
        u = tau;
    }
#ifdef HMPLANT_OUTPUT_FORCE
    if (c->load != NULL) {
        double F[2], tau_ext[NQ];
        hmsim_load_force(c->load, time, F);
        st = c->m->plant_st != HMPLANT_OK ? c->m->plant_st : HMPLANT_MODEL_OUTPUT_FORCE(&c->m->plant, x, F, tau_ext);
        if (st != HMPLANT_OK) {
            c->source = HMSIM_SOURCE_PLANT;
            return st;
        }
        for (i = 0; i < NQ; ++i) tau[i] = u[i] + tau_ext[i];
        u = tau;
    }
#endif
    if (c->act != NULL) {
        const hmsim_actuation *a = c->act;
        for (i = 0; i < NQ; ++i) {
            const double v = x[NQ + i];
            tau[i] = u[i] - a->viscous[i] * v - (a->coulomb[i] != 0.0 ? a->coulomb[i] * tanh(v / a->coulomb_eps) : 0.0);
        }
        u = tau;
    }
    st = c->m->plant_st != HMPLANT_OK ? c->m->plant_st
                                      : HMPLANT_MODEL_FORWARD_DYNAMICS(&c->m->plant, x, x + NQ, u, dx + NQ);
    if (st != HMPLANT_OK) {
        c->source = HMSIM_SOURCE_PLANT;
        return st;
    }
    for (i = 0; i < NQ; ++i) dx[i] = x[NQ + i];
    return HMSIM_OK;
}

/* One explicit midpoint (RK2) step of length h from (time, x) into xn:
 * two plant calls instead of RK4's four, second-order accurate. */
static int midpoint(loop_ctx *c, double time, double h, const double x[NZ], const double tau[NQ], double xn[NZ])
{
    double k1[NZ], k2[NZ], xs[NZ];
    const int n = c->nz;
    int i, st;
    for (i = n; i < NZ; ++i) xs[i] = x[i];
    if ((st = rhs(c, time, x, tau, k1)) != HMSIM_OK) return st;
    for (i = 0; i < n; ++i) xs[i] = x[i] + 0.5 * h * k1[i];
    if ((st = rhs(c, time + 0.5 * h, xs, tau, k2)) != HMSIM_OK) return st;
    for (i = n; i < NZ; ++i) xn[i] = x[i];
    for (i = 0; i < n; ++i) {
        xn[i] = x[i] + h * k2[i];
        if (!isfinite(xn[i])) {
            c->source = HMSIM_SOURCE_INTEGRATOR;
            return HMSIM_ERR_NONFINITE_STATE;
        }
    }
    return HMSIM_OK;
}

/* One classical RK4 step of length h from (time, x) into xn. */
static int rk4(loop_ctx *c, double time, double h, const double x[NZ], const double tau[NQ], double xn[NZ])
{
    double k1[NZ], k2[NZ], k3[NZ], k4[NZ], xs[NZ];
    const int n = c->nz;
    int i, st;
    /* The estimate rides along unchanged when it is not integrated here. */
    for (i = n; i < NZ; ++i) xs[i] = x[i];
    if ((st = rhs(c, time, x, tau, k1)) != HMSIM_OK) return st;
    for (i = 0; i < n; ++i) xs[i] = x[i] + 0.5 * h * k1[i];
    if ((st = rhs(c, time + 0.5 * h, xs, tau, k2)) != HMSIM_OK) return st;
    for (i = 0; i < n; ++i) xs[i] = x[i] + 0.5 * h * k2[i];
    if ((st = rhs(c, time + 0.5 * h, xs, tau, k3)) != HMSIM_OK) return st;
    for (i = 0; i < n; ++i) xs[i] = x[i] + h * k3[i];
    if ((st = rhs(c, time + h, xs, tau, k4)) != HMSIM_OK) return st;
    for (i = n; i < NZ; ++i) xn[i] = x[i];
    for (i = 0; i < n; ++i) {
        xn[i] = x[i] + (h / 6.0) * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]);
        if (!isfinite(xn[i])) {
            c->source = HMSIM_SOURCE_INTEGRATOR;
            return HMSIM_ERR_NONFINITE_STATE;
        }
    }
    return HMSIM_OK;
}

static int fail(hmsim_result *r, int status, int source, long step, long nrows, double time, const double x[NX])
{
    int i;
    r->status = status;
    r->source = source;
    r->step = step;
    r->nrows = nrows;
    r->time = time;
    for (i = 0; i < NX; ++i) r->state[i] = x[i];
    return status;
}

int hmsim_run(const double p_plant[HMPLANT_NP], const double p_model[HMPLANT_NP],
              const hmsim_trajectory *traj, const hmsim_controller *ctrl, const hmsim_timing *timing,
              const double x0[NX], double *t, double *x, double *xdes, double *tau, double *qdep,
              hmsim_result *result)
{
    return hmsim_run_loaded(p_plant, p_model, traj, ctrl, timing, NULL, x0, t, x, xdes, tau, qdep, result);
}

int hmsim_run_loaded(const double p_plant[HMPLANT_NP], const double p_model[HMPLANT_NP],
                     const hmsim_trajectory *traj, const hmsim_controller *ctrl, const hmsim_timing *timing,
                     const hmsim_load *load, const double x0[NX], double *t, double *x, double *xdes, double *tau,
                     double *qdep, hmsim_result *result)
{
    return hmsim_run_actuated(p_plant, p_model, traj, ctrl, timing, load, NULL, x0, t, x, xdes, tau, qdep, result);
}

int hmsim_run_actuated(const double p_plant[HMPLANT_NP], const double p_model[HMPLANT_NP],
                       const hmsim_trajectory *traj, const hmsim_controller *ctrl, const hmsim_timing *timing,
                       const hmsim_load *load, const hmsim_actuation *act, const double x0[NX], double *t,
                       double *x, double *xdes, double *tau, double *qdep, hmsim_result *result)
{
    return hmsim_run_cv(p_plant, p_model, traj, ctrl, timing, load, act, NULL, x0, t, x, xdes, tau, qdep, NULL,
                        result);
}

static int adaptive_ok(const hmsim_controller *ctrl)
{
    int i;
    if (!HAS_ADAPTIVE) return 0;
    for (i = 0; i < NTH; ++i) {
        if (!isfinite(ctrl->theta_hat0[i])) return 0;
        if (ctrl->project && !(isfinite(ctrl->theta_min[i]) && isfinite(ctrl->theta_max[i]) &&
                               ctrl->theta_min[i] <= ctrl->theta_hat0[i] && ctrl->theta_hat0[i] <= ctrl->theta_max[i])) {
            return 0;
        }
    }
    return 1;
}

/* The estimate clipped onto the projection box, in place. */
static void clip_estimate(const hmsim_controller *ctrl, double theta[NTH])
{
    int i;
    if (!ctrl->project) return;
    for (i = 0; i < NTH; ++i) {
        if (theta[i] > ctrl->theta_max[i]) theta[i] = ctrl->theta_max[i];
        if (theta[i] < ctrl->theta_min[i]) theta[i] = ctrl->theta_min[i];
    }
}

int hmsim_run_adaptive(const double p_plant[HMPLANT_NP], const double p_model[HMPLANT_NP],
                       const hmsim_trajectory *traj, const hmsim_controller *ctrl, const hmsim_timing *timing,
                       const hmsim_load *load, const hmsim_actuation *act, const double x0[NX], double *t,
                       double *x, double *xdes, double *tau, double *qdep, double *theta_hat, hmsim_result *result)
{
    return hmsim_run_cv(p_plant, p_model, traj, ctrl, timing, load, act, NULL, x0, t, x, xdes, tau, qdep, theta_hat,
                        result);
}

int hmsim_run_cv(const double p_plant[HMPLANT_NP], const double p_model[HMPLANT_NP],
                 const hmsim_trajectory *traj, const hmsim_controller *ctrl, const hmsim_timing *timing,
                 const hmsim_load *load, const hmsim_actuation *act, const hmsim_cv_motor *cv, const double x0[NX],
                 double *t, double *x, double *xdes, double *tau, double *qdep, double *theta_hat,
                 hmsim_result *result)
{
    static const double zero[NX] = {0.0};
    loop_ctx c;
    loop_models models;
    /* xk[NX..NZ) is theta_hat for the adaptive law (unused by the others). */
    double xk[NZ], xn[NZ], h;
    long qdep_due = 0; /* samples until the next recorded q_dep (a counter, not k % qdep_every) */
    double p_fly[HMPLANT_NP]; /* the plant with the flywheel */
    long k;
    int i, j, st, adaptive, fused;

    if (result == NULL) {
        return HMSIM_ERR_CONFIG;
    }
    if (p_plant == NULL || p_model == NULL || traj == NULL || ctrl == NULL || timing == NULL || x0 == NULL ||
        t == NULL || x == NULL || xdes == NULL || tau == NULL || qdep == NULL || !(timing->dt > 0.0) ||
        !isfinite(timing->dt) || timing->substeps < 1 || timing->nsteps < 1 || timing->qdep_every < 1 ||
        (timing->integrator != HMSIM_RK4 && timing->integrator != HMSIM_RK2 &&
         timing->integrator != HMSIM_RK4_SEPARATE) ||
        (ctrl->law != HMSIM_COMPUTED_TORQUE && ctrl->law != HMSIM_SLIDING_MODE && ctrl->law != HMSIM_ADAPTIVE) ||
        (ctrl->law == HMSIM_ADAPTIVE && !adaptive_ok(ctrl))
#ifndef HMPLANT_OUTPUT_FORCE
        || load != NULL
#endif
        || (load != NULL && !load_ok(load)) || (act != NULL && !actuation_ok(act)) ||
        (cv != NULL && !cv_ok(cv, traj))) {
        return fail(result, HMSIM_ERR_CONFIG, HMSIM_SOURCE_CONFIG, 0, 0, 0.0, x0 != NULL ? x0 : zero);
    }
    for (i = 0; i < HMPLANT_NP; ++i) p_fly[i] = p_plant[i];
    if (cv != NULL && cv->inertia_index >= 0) p_fly[cv->inertia_index] += cv->J;
    /* Each model is checked here, once per run, instead of at every call. */
    models.plant_st = HMPLANT_MODEL_INIT(&models.plant, p_fly, timing->mode);
    models.kin_st = HMPLANT_MODEL_INIT(&models.kin, p_plant, timing->mode);
    models.model_st = HMPLANT_MODEL_INIT(&models.model, p_model, timing->mode);
    c.m = &models;
    c.traj = traj;
    c.ctrl = ctrl;
    c.load = load;
    c.act = act;
    c.cv = cv;
    c.source = HMSIM_SOURCE_NONE;
    adaptive = ctrl->law == HMSIM_ADAPTIVE;
    c.nz = adaptive && ctrl->continuous ? NZ : NX;
    h = timing->dt / (double)timing->substeps;
    /* the fused period: bitwise the same parameters, nothing added to the plant */
    fused = HAS_CONTROL_STEP && timing->integrator == HMSIM_RK4 && timing->substeps == 1 && !ctrl->continuous &&
            load == NULL && actuation_inert(act) && cv == NULL && models.plant_st == HMPLANT_OK &&
            models.model_st == HMPLANT_OK && memcmp(p_fly, p_model, sizeof p_fly) == 0;
    (void)fused; /* without the control steps in the plant header, read nowhere */
    for (i = 0; i < NX; ++i) xk[i] = x0[i];
    for (i = 0; i < NTH; ++i) xk[NX + i] = adaptive ? ctrl->theta_hat0[i] : 0.0;

    for (k = 0; k <= timing->nsteps; ++k) {
        /* Time from the index, not by accumulation, so long runs do not drift. */
        const double tk = (double)k * timing->dt;
        double uk[NQ], dk[3 * NQ], rk[NTH], tr;
        hmsim_trajectory scaled;
        const hmsim_trajectory *ref = reference(&c, tk, xk, &scaled, &tr);
        int stepped = 0;
#if HAS_CONTROL_STEP
        stepped = fused && k < timing->nsteps &&
                  control_step(&c, ref, tr, xk, xk + NX, h, uk, rk, dk, xn) == HMSIM_OK;
#endif
        if (!stepped) {
            st = control(&c, ref, tr, xk, xk + NX, uk, rk, dk);
            if (st != HMSIM_OK) {
                return fail(result, st, HMSIM_SOURCE_CONTROLLER, k, k, tk, xk);
            }
        }
        saturate(act, uk);
        if (cv != NULL) uk[cv->joint] = hmsim_cv_torque(cv, xk[NQ + cv->joint]);
        /* The dependent coordinates feed no later step, only the output, so
         * they are computed at the samples that are kept; the plant's
         * forward dynamics checks the configuration at every step anyway. */
        if (qdep_due == 0 || k == timing->nsteps) {
            double ak[HMPLANT_NDEP];
            st = models.kin_st != HMPLANT_OK ? models.kin_st : HMPLANT_MODEL_DEPENDENT_ANGLES(&models.kin, xk, ak);
            if (st != HMPLANT_OK) {
                return fail(result, st, HMSIM_SOURCE_KINEMATICS, k, k, tk, xk);
            }
            for (i = 0; i < HMPLANT_NDEP; ++i) qdep[HMPLANT_NDEP * k + i] = ak[i];
            qdep_due = timing->qdep_every;
        }
        --qdep_due;
        t[k] = tk;
        for (i = 0; i < NX; ++i) x[NX * k + i] = xk[i];
        for (i = 0; i < 3 * NQ; ++i) xdes[3 * NQ * k + i] = dk[i];
        for (i = 0; i < NQ; ++i) tau[NQ * k + i] = uk[i];
        if (adaptive && theta_hat != NULL) {
            for (i = 0; i < NTH; ++i) theta_hat[NTH * k + i] = xk[NX + i];
        }
        if (k == timing->nsteps) {
            break;
        }
        for (j = 0; j < (stepped ? 0 : timing->substeps); ++j) {
            const double ts = tk + (double)j * h;
            st = timing->integrator == HMSIM_RK2 ? midpoint(&c, ts, h, xk, uk, xn) : rk4(&c, ts, h, xk, uk, xn);
            if (st != HMSIM_OK) {
                /* The sample k was recorded; the step from it failed. */
                return fail(result, st, c.source, k, k + 1, ts, xk);
            }
            for (i = 0; i < c.nz; ++i) xk[i] = xn[i];
            if (c.nz == NZ) clip_estimate(ctrl, xk + NX);
        }
        if (stepped) {
            for (i = 0; i < NX; ++i) xk[i] = xn[i];
        }
        if (adaptive && !ctrl->continuous) {
            /* The digital controller's own update, from the sample at t_k alone. */
            for (i = 0; i < NTH; ++i) {
                xk[NX + i] += timing->dt * rk[i];
                if (!isfinite(xk[NX + i])) {
                    return fail(result, HMSIM_ERR_NONFINITE_STATE, HMSIM_SOURCE_INTEGRATOR, k, k + 1, tk, xk);
                }
            }
            clip_estimate(ctrl, xk + NX);
        }
    }
    result->status = HMSIM_OK;
    result->source = HMSIM_SOURCE_NONE;
    result->step = timing->nsteps;
    result->nrows = timing->nsteps + 1;
    result->time = (double)timing->nsteps * timing->dt;
    for (i = 0; i < NX; ++i) result->state[i] = xk[i];
    return HMSIM_OK;
}
