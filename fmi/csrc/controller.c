/*
 * The controller core: one of the library's control laws, sampled.
 *
 * Inputs q, dq (measured) and q_des, dq_des, ddq_des; output the torque.
 * The torque is the law at the inputs as they are now (direct feedthrough):
 * a master that sets the inputs at t_k, reads tau and steps the plant over
 * [t_k, t_k + h] holds it, which is the sampled, zero-order-hold controller
 * of hmgen's C loop with its sample period equal to the FMU's step.  The
 * adaptive law's estimate is the controller's state: doStep(t_k, h) applies
 * theta_hat_{k+1} = theta_hat_k + h theta_hat_dot_k with the rate of the
 * sample at t_k (explicit Euler, as the C loop and firmware do); with a
 * projection box (HMFMU_PROJECT: parameters theta_min_*, theta_max_*) the
 * rate is zeroed where the estimate sits on a bound and points out, and the
 * update is clipped onto the box, as hmsim.c does.
 *
 * HMFMU_LAW (hmfmu_config.h) picks the law at compile time.
 */
#include "hmfmu.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

#define NQ HMPLANT_NQ

#define HMFMU_COMPUTED_TORQUE 0
#define HMFMU_SLIDING_MODE 1
#define HMFMU_ADAPTIVE 2

#if HMFMU_LAW == HMFMU_ADAPTIVE
#define NTH HMPLANT_NTHETA
#endif

int hmfmu_core_create(hmfmu *c)
{
#if HMFMU_LAW == HMFMU_ADAPTIVE
    /* theta_hat_dot of the last sample, per instance (no static state). */
    c->work = calloc(NTH, sizeof(double));
    if (c->work == NULL) return -1;
#endif
    return hmfmu_reset(c);
}

void hmfmu_core_free(hmfmu *c)
{
    free(c->work);
    c->work = NULL;
}

static int refused(const hmfmu *c, int st, const char *what)
{
    hmfmu_log(c, 1, "%s at t = %.17g s refused (status %d): %s", what, c->time, st, HMPLANT_STATUS_MESSAGE(st));
    return -1;
}

int hmfmu_core_outputs(hmfmu *c)
{
    const double *r = c->r;
    double tau[NQ];
    int st;
    if (hmfmu_prepare_model(c) != 0) return -1;
#if HMFMU_LAW == HMFMU_COMPUTED_TORQUE
    st = HMPLANT_MODEL_COMPUTED_TORQUE(&c->model, r + HMFMU_VR_GAIN1, r + HMFMU_VR_GAIN2, r + HMFMU_VR_Q,
                                       r + HMFMU_VR_DQ, r + HMFMU_VR_QD, r + HMFMU_VR_DQD, r + HMFMU_VR_DDQD, tau);
    if (st != HMPLANT_OK) return refused(c, st, "computed torque (" HMPLANT_PREFIX "_computed_torque)");
#elif HMFMU_LAW == HMFMU_SLIDING_MODE
    st = HMPLANT_MODEL_SLIDING_MODE(&c->model, r + HMFMU_VR_GAIN1, r + HMFMU_VR_GAIN2, r[HMFMU_VR_PHI],
                                    r + HMFMU_VR_Q, r + HMFMU_VR_DQ, r + HMFMU_VR_QD, r + HMFMU_VR_DQD,
                                    r + HMFMU_VR_DDQD, tau);
    if (st != HMPLANT_OK) return refused(c, st, "sliding mode (" HMPLANT_PREFIX "_sliding_mode)");
#elif HMFMU_LAW == HMFMU_ADAPTIVE
    {
        double rate[NTH];
        st = HMPLANT_MODEL_ADAPTIVE(&c->model, r + HMFMU_VR_GAIN1, r + HMFMU_VR_GAIN2, r + HMFMU_VR_GAMMA,
                                    r + HMFMU_VR_THETA, r + HMFMU_VR_Q, r + HMFMU_VR_DQ, r + HMFMU_VR_QD,
                                    r + HMFMU_VR_DQD, r + HMFMU_VR_DDQD, tau, rate);
        if (st != HMPLANT_OK) return refused(c, st, "the adaptive law (" HMPLANT_PREFIX "_adaptive)");
        memcpy(c->work, rate, sizeof rate);
    }
#else
#error "HMFMU_LAW must be HMFMU_COMPUTED_TORQUE, HMFMU_SLIDING_MODE or HMFMU_ADAPTIVE"
#endif
    memcpy(c->r + HMFMU_VR_TAU, tau, sizeof tau);
    c->outputs_current = 1;
    return 0;
}

int hmfmu_core_derivatives(hmfmu *c)
{
    hmfmu_log(c, 1, "a controller FMU has no continuous states (Co-Simulation only)");
    return -1;
}

int hmfmu_core_initialise(hmfmu *c)
{
    unsigned vr;
    if (hmfmu_prepare_model(c) != 0) return -1;
    /* The library refuses a negative gain at every call with one status for
     * all of them; checked here once so that the log names the gain before
     * the first sample (the library's rule: ERR_INVALID_GAIN). */
    for (vr = HMFMU_VR_GAINS_BEGIN; vr < HMFMU_VR_GAINS_END; ++vr) {
        if (c->r[vr] < 0.0) {
            hmfmu_log(c, 1, "parameter %s = %g refused: a gain must not be negative", hmfmu_real_names[vr], c->r[vr]);
            return -1;
        }
    }
#if HMFMU_LAW == HMFMU_ADAPTIVE
#if HMFMU_PROJECT
    {
        /* The projection box: the rules of hmgen's C loop (adaptive_ok). */
        int i;
        for (i = 0; i < NTH; ++i) {
            const unsigned lo = HMFMU_VR_THETA_MIN + i, hi = HMFMU_VR_THETA_MAX + i, v0 = HMFMU_VR_THETA0 + i;
            if (!(c->r[lo] <= c->r[hi])) {
                hmfmu_log(c, 1, "parameter %s = %.17g refused: it is below %s = %.17g (the projection box is empty)",
                          hmfmu_real_names[hi], c->r[hi], hmfmu_real_names[lo], c->r[lo]);
                return -1;
            }
            if (!(c->r[lo] <= c->r[v0] && c->r[v0] <= c->r[hi])) {
                hmfmu_log(c, 1, "parameter %s = %.17g refused: it lies outside the projection box [%s, %s] = "
                          "[%.17g, %.17g]", hmfmu_real_names[v0], c->r[v0], hmfmu_real_names[lo],
                          hmfmu_real_names[hi], c->r[lo], c->r[hi]);
                return -1;
            }
        }
    }
#endif
    memcpy(c->r + HMFMU_VR_THETA, c->r + HMFMU_VR_THETA0, sizeof(double) * NTH);
#endif
    c->outputs_current = 0;
    return 0;
}

int hmfmu_core_step(hmfmu *c, double h)
{
    if (!(h > 0.0) || !isfinite(h)) {
        hmfmu_log(c, 1, "communication step %g refused: it must be positive and finite", h);
        return -1;
    }
    /* The law at the sample that opens this step (the master has set its
     * inputs), so a sample the library refuses fails the step. */
    if (!c->outputs_current && hmfmu_core_outputs(c) != 0) return -1;
#if HMFMU_LAW == HMFMU_ADAPTIVE
    {
        const double *rate = c->work;
        double next[NTH];
        int i;
        for (i = 0; i < NTH; ++i) {
            const double th = c->r[HMFMU_VR_THETA + i];
            double r = rate[i];
#if HMFMU_PROJECT
            /* Projection (hmsim.c): no rate out of the box where the
             * estimate sits on a bound ... */
            if ((th >= c->r[HMFMU_VR_THETA_MAX + i] && r > 0.0) || (th <= c->r[HMFMU_VR_THETA_MIN + i] && r < 0.0)) {
                r = 0.0;
            }
#endif
            next[i] = th + h * r;
            if (!isfinite(next[i])) {
                hmfmu_log(c, 1, "the estimate's update at t = %.17g s is not finite", c->time);
                return -1;
            }
#if HMFMU_PROJECT
            /* ... and the update clipped onto it (hmsim.c's clip_estimate). */
            if (next[i] > c->r[HMFMU_VR_THETA_MAX + i]) next[i] = c->r[HMFMU_VR_THETA_MAX + i];
            if (next[i] < c->r[HMFMU_VR_THETA_MIN + i]) next[i] = c->r[HMFMU_VR_THETA_MIN + i];
#endif
        }
        memcpy(c->r + HMFMU_VR_THETA, next, sizeof next);
        c->outputs_current = 0;
    }
#endif
    c->time += h;
    return 0;
}
