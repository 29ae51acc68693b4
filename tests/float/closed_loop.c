/* The paper's closed loop with the controller in either precision and the
 * plant in double: RK4 on fivebar_forward_dynamics, controller sampled at
 * every step with zero-order hold (as sim/csrc/hmsim.c does), the control
 * law from fivebar_<law> or fivebar_<law>_f32.  Both libraries link into
 * one program: every internal symbol of each is static.
 *
 * The float controller sees what a single-precision MCU would be handed:
 * the measured state and the desired path rounded to float, the model's
 * parameters and the gains rounded once.  With reduce_turns set, whole
 * turns are first taken out of each joint angle and its desired value
 * alike (in double, as an encoder's turn counter would), so the float
 * arguments stay within (-pi, pi] + the tracking error instead of growing
 * with q1 = pi/8 + 1.5 t (ulp(15 rad) = 9.5e-7 rad in float).  The laws
 * depend on the angles only through sin/cos and through q - q_des, so the
 * reduction does not change the exact torque. */
#include <math.h>
#include <stddef.h>

#include "fivebar.h"
#include "fivebar_f32.h"

#define NQ FIVEBAR_NQ
#define NX (2 * NQ)
#define MAX_SINES 8
#define TWO_PI 6.283185307179586

#define CL_CT 0
#define CL_SMC 1
#define CL_ERR_CONFIG (-100)

typedef struct {
    double offset[NQ];              /* [rad] */
    double rate[NQ];                /* [rad/s] */
    int nsines[NQ];                 /* 0..MAX_SINES */
    double amplitude[NQ][MAX_SINES]; /* [rad] */
    double omega[NQ][MAX_SINES];    /* [rad/s] */
    double phase[NQ][MAX_SINES];    /* [rad] */
} cl_path;

typedef struct {
    int law;          /* CL_CT or CL_SMC */
    int use_float;    /* 0: fivebar_<law>, 1: fivebar_<law>_f32 */
    int reduce_turns; /* float only: see above */
    double Kp[NQ];    /* [1/s^2] */
    double Kv[NQ];    /* [1/s] */
    double P[NQ];     /* [1/s] */
    double Ks[NQ];    /* [N m] */
    double phi;       /* [rad/s], 0: sgn */
} cl_controller;

static void desired(const cl_path *path, double t, double q[NQ], double dq[NQ], double ddq[NQ])
{
    int i, k;
    for (i = 0; i < NQ; ++i) {
        q[i] = path->offset[i] + path->rate[i] * t;
        dq[i] = path->rate[i];
        ddq[i] = 0.0;
        for (k = 0; k < path->nsines[i]; ++k) {
            const double A = path->amplitude[i][k], w = path->omega[i][k];
            const double s = sin(w * t + path->phase[i][k]), c = cos(w * t + path->phase[i][k]);
            q[i] += A * s;
            dq[i] += A * w * c;
            ddq[i] -= A * w * w * s;
        }
    }
}

static void to_float(const double *x, float *y, int n)
{
    int i;
    for (i = 0; i < n; ++i) y[i] = (float)x[i];
}

static int control(const double p_model[FIVEBAR_NP], const float p_model_f[FIVEBAR_NP], int mode,
                   const cl_controller *c, const double x[NX], const double qd[NQ], const double dqd[NQ],
                   const double ddqd[NQ], double tau[NQ])
{
    if (!c->use_float) {
        if (c->law == CL_CT)
            return fivebar_computed_torque(p_model, mode, c->Kp, c->Kv, x, x + NQ, qd, dqd, ddqd, tau);
        return fivebar_sliding_mode(p_model, mode, c->P, c->Ks, c->phi, x, x + NQ, qd, dqd, ddqd, tau);
    } else {
        float g1[NQ], g2[NQ], qf[NQ], dqf[NQ], qdf[NQ], dqdf[NQ], ddqdf[NQ], tf[NQ];
        double qs[NQ], qds[NQ];
        int i, st;
        for (i = 0; i < NQ; ++i) {
            const double turns = c->reduce_turns ? floor(qd[i] / TWO_PI + 0.5) : 0.0;
            qs[i] = x[i] - TWO_PI * turns;
            qds[i] = qd[i] - TWO_PI * turns;
        }
        to_float(qs, qf, NQ);
        to_float(x + NQ, dqf, NQ);
        to_float(qds, qdf, NQ);
        to_float(dqd, dqdf, NQ);
        to_float(ddqd, ddqdf, NQ);
        if (c->law == CL_CT) {
            to_float(c->Kp, g1, NQ);
            to_float(c->Kv, g2, NQ);
            st = fivebar_computed_torque_f32(p_model_f, mode, g1, g2, qf, dqf, qdf, dqdf, ddqdf, tf);
        } else {
            to_float(c->P, g1, NQ);
            to_float(c->Ks, g2, NQ);
            st = fivebar_sliding_mode_f32(p_model_f, mode, g1, g2, (float)c->phi, qf, dqf, qdf, dqdf, ddqdf, tf);
        }
        if (st == FIVEBAR_OK)
            for (i = 0; i < NQ; ++i) tau[i] = (double)tf[i];
        return st;
    }
}

static int rhs(const double p_plant[FIVEBAR_NP], int mode, const double x[NX], const double tau[NQ], double dx[NX])
{
    int i, st = fivebar_forward_dynamics(p_plant, mode, x, x + NQ, tau, dx + NQ);
    for (i = 0; i < NQ; ++i) dx[i] = x[NQ + i];
    return st;
}

/* Runs nsteps control periods of length dt from x0 = [q, dq].
 * e, tau: (nsteps + 1) x NQ rows, the tracking error q - q_des and the held
 * torque at every sample.  Returns FIVEBAR_OK, a library status (the
 * controller's or the plant's) or CL_ERR_CONFIG; *done = samples written. */
FIVEBAR_API int cl_run(const double p_plant[FIVEBAR_NP], const double p_model[FIVEBAR_NP], int mode,
                       const cl_path *path, const cl_controller *c, double dt, long nsteps, const double x0[NX],
                       double *e, double *tau, long *done)
{
    double x[NX], xs[NX], k1[NX], k2[NX], k3[NX], k4[NX];
    float p_model_f[FIVEBAR_NP];
    long k;
    int i, st;
    *done = 0;
    if (!(dt > 0.0) || nsteps < 1 || (c->law != CL_CT && c->law != CL_SMC)) return CL_ERR_CONFIG;
    for (i = 0; i < NQ; ++i)
        if (path->nsines[i] < 0 || path->nsines[i] > MAX_SINES) return CL_ERR_CONFIG;
    to_float(p_model, p_model_f, FIVEBAR_NP);
    for (i = 0; i < NX; ++i) x[i] = x0[i];
    for (k = 0; k <= nsteps; ++k) {
        const double t = (double)k * dt;
        double qd[NQ], dqd[NQ], ddqd[NQ], u[NQ];
        desired(path, t, qd, dqd, ddqd);
        st = control(p_model, p_model_f, mode, c, x, qd, dqd, ddqd, u);
        if (st != FIVEBAR_OK) return st;
        for (i = 0; i < NQ; ++i) {
            e[NQ * k + i] = x[i] - qd[i];
            tau[NQ * k + i] = u[i];
        }
        *done = k + 1;
        if (k == nsteps) break;
        if ((st = rhs(p_plant, mode, x, u, k1)) != FIVEBAR_OK) return st;
        for (i = 0; i < NX; ++i) xs[i] = x[i] + 0.5 * dt * k1[i];
        if ((st = rhs(p_plant, mode, xs, u, k2)) != FIVEBAR_OK) return st;
        for (i = 0; i < NX; ++i) xs[i] = x[i] + 0.5 * dt * k2[i];
        if ((st = rhs(p_plant, mode, xs, u, k3)) != FIVEBAR_OK) return st;
        for (i = 0; i < NX; ++i) xs[i] = x[i] + dt * k3[i];
        if ((st = rhs(p_plant, mode, xs, u, k4)) != FIVEBAR_OK) return st;
        for (i = 0; i < NX; ++i) x[i] += (dt / 6.0) * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]);
    }
    return FIVEBAR_OK;
}
