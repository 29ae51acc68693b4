/*
 * A fixed-rate controller as it would run on a motor-control MCU: sliding
 * mode with a boundary layer, eq. (30) with sat(s / phi), sampled at 1 kHz,
 * driving a five-bar simulated with the same library (Table 1 plant, the
 * controller using Table 2's estimate, the paper's desired trajectory).
 *
 * It prints one line per control tick,
 *     TAU <tick> <tau1 bits> <tau2 bits> <tau1 mN m> <tau2 mN m>
 * with the torques as the hex of their IEEE-754 double bits (exact, so runs
 * on different machines compare bit for bit), then
 *     DONE <ticks> <rms e1 [urad]> <rms e2 [urad]>
 * and returns 0; on a library error it prints ERROR <tick> <status> <text>
 * and returns 1.  At start-up it checks the sampled boundary layer's
 * condition dt Ks_i (D^-1)_ii / phi < 2 (fivebar.h, fivebar_sliding_mode)
 * along the path it is about to follow and, where it fails, writes a
 * warning (stderr on a host) and runs on: the layer then chatters like sgn.
 *
 * Only the public API of fivebar.h (and fivebar_f32.h for a float
 * controller, see controller_real.h) is used.  Nothing allocates; the whole
 * state lives in one struct on main's stack.
 */
#include "controller_real.h"
#include "example_io.h"
#include "fivebar.h"

#include <math.h>

#define NQ FIVEBAR_NQ
#define CONTROL_PERIOD 1.0e-3 /* [s] 1 kHz */
#define PLANT_SUBSTEPS 10     /* RK4 steps of the plant per control period */
#define RUN_TICKS 1000        /* 1 s */

/* Table 1 (params/table1.toml): the machine. */
static const double P_PLANT[FIVEBAR_NP] = {
    [FIVEBAR_P_L1] = 0.08, [FIVEBAR_P_L2] = 0.1, [FIVEBAR_P_L3] = 0.25, [FIVEBAR_P_L4] = 0.25,
    [FIVEBAR_P_L5] = 0.25, [FIVEBAR_P_LC1] = 0.006, [FIVEBAR_P_LC2] = 0.028, [FIVEBAR_P_LC3] = 0.125,
    [FIVEBAR_P_LC4] = 0.125, [FIVEBAR_P_M1] = 0.91, [FIVEBAR_P_M2] = 0.28, [FIVEBAR_P_M3] = 0.38,
    [FIVEBAR_P_M4] = 0.38, [FIVEBAR_P_I1] = 0.000847, [FIVEBAR_P_I2] = 0.00063, [FIVEBAR_P_I3] = 0.004002,
    [FIVEBAR_P_I4] = 0.004002, [FIVEBAR_P_G] = 9.81,
};

/* Table 2 (params/table2.toml): what the controller believes. */
static const ctrl_real P_MODEL[FIVEBAR_NP] = {
    [FIVEBAR_P_L1] = CTRL_C(0.08), [FIVEBAR_P_L2] = CTRL_C(0.11), [FIVEBAR_P_L3] = CTRL_C(0.24), [FIVEBAR_P_L4] = CTRL_C(0.26),
    [FIVEBAR_P_L5] = CTRL_C(0.25), [FIVEBAR_P_LC1] = CTRL_C(0.006), [FIVEBAR_P_LC2] = CTRL_C(0.025), [FIVEBAR_P_LC3] = CTRL_C(0.12),
    [FIVEBAR_P_LC4] = CTRL_C(0.13), [FIVEBAR_P_M1] = CTRL_C(0.90), [FIVEBAR_P_M2] = CTRL_C(0.29), [FIVEBAR_P_M3] = CTRL_C(0.39),
    [FIVEBAR_P_M4] = CTRL_C(0.37), [FIVEBAR_P_I1] = CTRL_C(0.0008), [FIVEBAR_P_I2] = CTRL_C(0.0006), [FIVEBAR_P_I3] = CTRL_C(0.004),
    [FIVEBAR_P_I4] = CTRL_C(0.0035), [FIVEBAR_P_G] = CTRL_C(9.81),
};

/* sim/scenarios/paper.toml's sliding-mode gains.  The boundary layer is wider
 * than the paper's 0.2 rad/s because the sample period is 10x longer: inside
 * the layer the law is a gain Ks/phi on s, and sampled at T it settles only
 * if T Ks_i max(D^-1)_ii / phi < 2, i.e. phi above ~0.53 and ~1.64 rad/s
 * with this plant at 1 kHz. */
static const ctrl_real GAIN_P[NQ] = {CTRL_C(100.0), CTRL_C(200.0)}; /* [1/s] */
static const ctrl_real GAIN_KS[NQ] = {CTRL_C(2.0), CTRL_C(8.0)};    /* [N m] */
#ifndef SMC_PHI
#define SMC_PHI 2.0 /* [rad/s]; -DSMC_PHI=... builds the example with another layer */
#endif
static const ctrl_real PHI = (ctrl_real)SMC_PHI; /* [rad/s] */
#define MODE 1

typedef struct {
    double x[2 * NQ];  /* plant state: q1, q2 [rad], dq1, dq2 [rad/s] */
    double tau[NQ];    /* torque held over the current period [N m] */
    double sum_e2[NQ]; /* sum of squared tracking errors [rad^2] */
} loop_state;

/* The paper's desired path (sim/scenarios/paper.toml):
 *   q1 = pi/8 + 1.5 t,  q2 = 0.6 sin(0.5 pi t) + 0.3 sin(1.5 pi t) + 0.1 sin(3 pi t).
 * Evaluated in double in both precisions: the trajectory generator is not
 * the library under test. */
static void desired(double t, double q[NQ], double dq[NQ], double ddq[NQ])
{
    static const double amp[3] = {0.6, 0.3, 0.1};
    static const double omega[3] = {1.5707963267948966, 4.71238898038469, 9.42477796076938};
    int k;
    q[0] = 0.39269908169872414 + 1.5 * t;
    dq[0] = 1.5;
    ddq[0] = 0.0;
    q[1] = dq[1] = ddq[1] = 0.0;
    for (k = 0; k < 3; ++k) {
        const double s = sin(omega[k] * t), c = cos(omega[k] * t);
        q[1] += amp[k] * s;
        dq[1] += amp[k] * omega[k] * c;
        ddq[1] -= amp[k] * omega[k] * omega[k] * s;
    }
}

/* The 1 kHz task: one evaluation of the control law from the sampled state. */
static int control_tick(double t, const double x[2 * NQ], double tau[NQ])
{
    double qd[NQ], dqd[NQ], ddqd[NQ];
    ctrl_real q[NQ], dq[NQ], q_des[NQ], dq_des[NQ], ddq_des[NQ], u[NQ];
    int i, st;
    desired(t, qd, dqd, ddqd);
    for (i = 0; i < NQ; ++i) {
        q[i] = (ctrl_real)x[i];
        dq[i] = (ctrl_real)x[NQ + i];
        q_des[i] = (ctrl_real)qd[i];
        dq_des[i] = (ctrl_real)dqd[i];
        ddq_des[i] = (ctrl_real)ddqd[i];
    }
    st = controller_sliding_mode(P_MODEL, MODE, GAIN_P, GAIN_KS, PHI, q, dq, q_des, dq_des, ddq_des, u);
    if (st != FIVEBAR_OK) return st;
    for (i = 0; i < NQ; ++i) tau[i] = (double)u[i];
    return FIVEBAR_OK;
}

static int plant_rhs(const double x[2 * NQ], const double tau[NQ], double dx[2 * NQ])
{
    dx[0] = x[2];
    dx[1] = x[3];
    return fivebar_forward_dynamics(P_PLANT, MODE, x, x + NQ, tau, dx + NQ);
}

/* One control period of the plant: PLANT_SUBSTEPS classical RK4 steps with
 * the torque held (zero-order hold). */
static int plant_period(double x[2 * NQ], const double tau[NQ])
{
    const double h = CONTROL_PERIOD / PLANT_SUBSTEPS;
    double k1[4], k2[4], k3[4], k4[4], xs[4];
    int i, j, st;
    for (j = 0; j < PLANT_SUBSTEPS; ++j) {
        if ((st = plant_rhs(x, tau, k1)) != FIVEBAR_OK) return st;
        for (i = 0; i < 4; ++i) xs[i] = x[i] + 0.5 * h * k1[i];
        if ((st = plant_rhs(xs, tau, k2)) != FIVEBAR_OK) return st;
        for (i = 0; i < 4; ++i) xs[i] = x[i] + 0.5 * h * k2[i];
        if ((st = plant_rhs(xs, tau, k3)) != FIVEBAR_OK) return st;
        for (i = 0; i < 4; ++i) xs[i] = x[i] + h * k3[i];
        if ((st = plant_rhs(xs, tau, k4)) != FIVEBAR_OK) return st;
        for (i = 0; i < 4; ++i) x[i] += (h / 6.0) * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]);
    }
    return FIVEBAR_OK;
}

/* x >= 0 as <integer>.<3 digits>, rounded down. */
static char *put_fixed3(char *e, double x)
{
    const uint32_t whole = (uint32_t)x, frac = (uint32_t)((x - (double)whole) * 1000.0);
    e = example_put_u32(e, whole);
    e = example_put_str(e, ".");
    if (frac < 100) e = example_put_str(e, "0");
    if (frac < 10) e = example_put_str(e, "0");
    return example_put_u32(e, frac);
}

/* The sampled boundary layer: inside it the law is a gain Ks/phi on s, and
 * the plant makes that ds/dt = -D^-1 Ks s / phi; held for a period dt it is
 * the discrete loop s <- (1 - dt Ks_i (D^-1)_ii / phi) s, stable only while
 * dt Ks_i (D^-1)_ii / phi < 2.  (D^-1)_ii is the plant's, its maximum over
 * the start state and the desired path of the run: column i of D^-1 is
 * ddq(tau = e_i) - ddq(tau = 0) (forward dynamics is affine in tau).
 * Returns the number of joints that break it (a warning each), or a
 * negative status if the library refused a state. */
static int check_boundary_layer(const double x0[2 * NQ])
{
    double dmax[NQ] = {0.0}, q[NQ], dq[NQ], ddq[NQ], zero[NQ] = {0.0}, tau[NQ], a0[NQ], a1[NQ];
    char line[200], *e;
    long k;
    int i, j, st, bad = 0;
    for (k = -1; k < RUN_TICKS; ++k) {
        if (k < 0) {
            for (i = 0; i < NQ; ++i) q[i] = x0[i];
        } else {
            desired((double)k * CONTROL_PERIOD, q, dq, ddq);
        }
        if ((st = fivebar_forward_dynamics(P_PLANT, MODE, q, zero, zero, a0)) != FIVEBAR_OK) return st;
        for (i = 0; i < NQ; ++i) {
            for (j = 0; j < NQ; ++j) tau[j] = (i == j) ? 1.0 : 0.0;
            if ((st = fivebar_forward_dynamics(P_PLANT, MODE, q, zero, tau, a1)) != FIVEBAR_OK) return st;
            if (a1[i] - a0[i] > dmax[i]) dmax[i] = a1[i] - a0[i];
        }
    }
    for (i = 0; i < NQ; ++i) {
        const double r = CONTROL_PERIOD * (double)GAIN_KS[i] * dmax[i] / (double)PHI;
        if (r < 2.0) continue;
        ++bad;
        e = example_put_str(line, "smc_1khz: the boundary layer is unstable when sampled: joint ");
        e = example_put_u32(e, (uint32_t)(i + 1));
        e = example_put_str(e, " has dt Ks (D^-1)_ii / phi = ");
        e = put_fixed3(e, r);
        e = example_put_str(e, " >= 2; phi above ");
        e = put_fixed3(e, (double)PHI * r / 2.0);
        example_put_str(e, " rad/s settles (SMC_PHI)");
        example_write_warning(line);
    }
    return bad;
}

static int report_error(long tick, int status)
{
    char line[160], *e = line;
    e = example_put_str(e, "ERROR ");
    e = example_put_i32(e, (int32_t)tick);
    e = example_put_str(e, " ");
    e = example_put_i32(e, status);
    e = example_put_str(e, " ");
    example_put_str(e, fivebar_status_message(status));
    example_write_line(line);
    return 1;
}

int main(void)
{
    /* Start 20 mrad off the path on both joints so the sliding surface is
     * reached from outside the boundary layer. */
    static const double q_offset[NQ] = {0.02, -0.02};
    loop_state s;
    double qd[NQ], dqd[NQ], ddqd[NQ];
    char line[96], *e;
    long k;
    int i, st;

    example_write_line("EXAMPLE smc_1khz controller=" CONTROLLER_PRECISION);
    desired(0.0, qd, dqd, ddqd);
    for (i = 0; i < NQ; ++i) {
        s.x[i] = qd[i] + q_offset[i];
        s.x[NQ + i] = dqd[i];
        s.sum_e2[i] = 0.0;
    }
    if ((st = check_boundary_layer(s.x)) < 0) return report_error(-1, st);
    for (k = 0; k < RUN_TICKS; ++k) {
        /* Time from the tick count, not by accumulation, so it does not drift. */
        const double t = (double)k * CONTROL_PERIOD;
        desired(t, qd, dqd, ddqd);
        for (i = 0; i < NQ; ++i) s.sum_e2[i] += (s.x[i] - qd[i]) * (s.x[i] - qd[i]);
        if ((st = control_tick(t, s.x, s.tau)) != FIVEBAR_OK) return report_error(k, st);
        e = example_put_str(line, "TAU ");
        e = example_put_u32(e, (uint32_t)k);
        e = example_put_str(e, " ");
        e = example_put_hex64(e, s.tau[0]);
        e = example_put_str(e, " ");
        e = example_put_hex64(e, s.tau[1]);
        e = example_put_str(e, " ");
        e = example_put_milli(e, s.tau[0]);
        e = example_put_str(e, " ");
        example_put_milli(e, s.tau[1]);
        example_write_line(line);
        if ((st = plant_period(s.x, s.tau)) != FIVEBAR_OK) return report_error(k, st);
    }
    e = example_put_str(line, "DONE ");
    e = example_put_u32(e, RUN_TICKS);
    for (i = 0; i < NQ; ++i) {
        e = example_put_str(e, " ");
        /* rms in urad, through example_put_milli's thousandths */
        e = example_put_milli(e, 1000.0 * sqrt(s.sum_e2[i] / RUN_TICKS));
    }
    example_write_line(line);
    return 0;
}
