/* Cost per call [ns] of the RK4 step, its Jacobian, the inverse kinematics
 * and the functions they build on, in one process (ratios are what a shared
 * machine measures reliably).  Five-bar, Table 1, the paper's start state.
 *
 *   cc -std=c99 -O2 -Igenerated/fivebar -o build/step_cost bench/csrc/step_cost.c -Lbuild -lfivebar \
 *      -Wl,-rpath,build -lm && build/step_cost
 */
#define _POSIX_C_SOURCE 199309L
#include <stdio.h>
#include <time.h>

#include "fivebar.h"

static double now(void) {
    struct timespec t;
    clock_gettime(CLOCK_MONOTONIC, &t);
    return (double)t.tv_sec + 1e-9 * (double)t.tv_nsec;
}

static volatile double sink;

#define TIME(label, call)                                                            \
    do {                                                                             \
        double best = 1e30;                                                          \
        int r, i;                                                                    \
        for (r = 0; r < 7; ++r) {                                                    \
            double t0 = now();                                                       \
            for (i = 0; i < n; ++i) {                                                \
                x[0] += 1e-12; /* defeat hoisting */                                 \
                if ((call) != FIVEBAR_OK) { fprintf(stderr, "%s failed\n", label); return 1; } \
            }                                                                        \
            t0 = (now() - t0) / n * 1e9;                                             \
            if (t0 < best) best = t0;                                                \
        }                                                                            \
        printf("%-34s %9.1f ns\n", label, best);                                     \
    } while (0)

int main(void) {
    static const double p[FIVEBAR_NP] = {0.08, 0.1, 0.25, 0.25, 0.25, 0.006, 0.028, 0.125, 0.125,
                                         0.91, 0.28, 0.38, 0.38, 0.000847, 0.00063, 0.004002, 0.004002, 9.81};
    double x[2 * FIVEBAR_NQ] = {0.39269908169872414, 0.2, 1.5, -0.7};
    double tau[FIVEBAR_NQ] = {0.3, -0.2}, ddq[FIVEBAR_NQ], Jfd[FIVEBAR_NQ * 3 * FIVEBAR_NQ];
    double xn[2 * FIVEBAR_NQ], J[2 * FIVEBAR_NQ * 3 * FIVEBAR_NQ];
    double pos[2], v[2], a[2], Jo[2 * FIVEBAR_NQ], zero[FIVEBAR_NQ] = {0.0, 0.0};
    double br[FIVEBAR_NQ] = {1.0, 1.0}, q[FIVEBAR_NQ], m[1], qs[1], gap[1];
    fivebar_model model;
    const int n = 20000;
    if (fivebar_model_init(&model, p, 1) != FIVEBAR_OK) return 1;
    if (fivebar_output_kinematics(p, 1, x, zero, zero, pos, v, a, Jo) != FIVEBAR_OK) return 1;
    {   /* the branch signs of this state, from its own elbow positions */
        double e1x = p[FIVEBAR_P_L1] * 0.9238795325112867, e1y = p[FIVEBAR_P_L1] * 0.3826834323650898;
        br[0] = (pos[0] * e1y - pos[1] * e1x) > 0 ? 1.0 : -1.0;
        if (fivebar_inverse_kinematics(p, br, pos, q, m) != FIVEBAR_OK) { br[1] = -1.0; }
    }
    TIME("forward_dynamics", fivebar_model_forward_dynamics(&model, x, x + 2, tau, ddq));
    TIME("forward_dynamics_jacobian", fivebar_model_forward_dynamics_jacobian(&model, x, x + 2, tau, Jfd));
    TIME("rk4_step", fivebar_model_rk4_step(&model, x, tau, 1e-3, xn));
    TIME("rk4_step_jacobian (with x_next)", fivebar_model_rk4_step_jacobian(&model, x, tau, 1e-3, xn, J));
    x[0] = 0.39269908169872414;
    TIME("output_kinematics", fivebar_model_output_kinematics(&model, x, x + 2, zero, pos, v, a, Jo));
    TIME("inverse_kinematics", fivebar_model_inverse_kinematics(&model, br, pos, q, m));
    TIME("servo_angle_given_q1", fivebar_model_servo_angle_given_q1(&model, br + 1, x, pos, qs, gap));
    sink = xn[0] + J[0] + q[0] + qs[0] + ddq[0] + Jfd[0];
    return 0;
}
