/* Sanitizer driver: calls every exported function of the fivebar library at
 * a spread of Table 1 states (both modes, q1 over two full turns) and on the
 * documented error paths.  Built with -fsanitize=address,undefined
 * -fno-sanitize-recover=all by tests/test_c_hygiene.py and `make verify-asan`;
 * any out-of-bounds access, use of uninitialised stack through UB, or
 * undefined arithmetic aborts the run.  Also checks a few identities cheaply
 * (status OK, finite outputs, FD(ID(ddq)) = ddq) so the run does real work.
 * Prints "asan driver: N calls OK" and returns 0 on success.
 */
#include <math.h>
#include <stdio.h>
#include <string.h>

#include "fivebar.h"

#define PI 3.14159265358979323846

static const double TABLE1[FIVEBAR_NP] = {
    0.08, 0.1, 0.25, 0.25, 0.25, 0.006, 0.028, 0.125, 0.125,
    0.91, 0.28, 0.38, 0.38, 0.000847, 0.00063, 0.004002, 0.004002, 9.81};

static long calls = 0;
static int failures = 0;

#define EXPECT(cond, what)                                                        \
    do {                                                                          \
        ++calls;                                                                  \
        if (!(cond)) {                                                            \
            ++failures;                                                           \
            fprintf(stderr, "FAIL %s at %s:%d\n", what, __FILE__, __LINE__);      \
        }                                                                         \
    } while (0)

static int finite_all(const double *x, int n) {
    int i;
    for (i = 0; i < n; ++i)
        if (!isfinite(x[i])) return 0;
    return 1;
}

static void at_state(const double p[], int mode, const double q[2], const double dq[2]) {
    const double ddq[2] = {1.5, -2.5}, tau_in[2] = {0.2, -0.1};
    const double Kp[2] = {100.0, 80.0}, Kv[2] = {20.0, 15.0}, P[2] = {5.0, 4.0}, Ks[2] = {0.3, 0.2};
    double q_des[2], dq_des[2], ddq_des[2] = {0.5, -0.5};
    double q34[2], D[4], C[4], G[2], Dd[4], tau[2], acc[2], E[2];
    double theta[FIVEBAR_NTHETA], Y[2 * FIVEBAR_NTHETA];
    int i;
    q_des[0] = q[0] + 0.01; q_des[1] = q[1] - 0.02;
    dq_des[0] = dq[0] - 0.1; dq_des[1] = dq[1] + 0.1;

    EXPECT(fivebar_dependent_angles(p, mode, q, q34) == 0 && finite_all(q34, 2), "dependent_angles");
    EXPECT(fivebar_mass_matrix(p, mode, q, D) == 0 && finite_all(D, 4), "mass_matrix");
    EXPECT(fivebar_coriolis_matrix(p, mode, q, dq, C) == 0 && finite_all(C, 4), "coriolis_matrix");
    EXPECT(fivebar_gravity_vector(p, mode, q, G) == 0 && finite_all(G, 2), "gravity_vector");
    EXPECT(fivebar_mass_matrix_dot(p, mode, q, dq, Dd) == 0 && finite_all(Dd, 4), "mass_matrix_dot");
    EXPECT(fivebar_inverse_dynamics(p, mode, q, dq, ddq, tau) == 0 && finite_all(tau, 2), "inverse_dynamics");
    EXPECT(fivebar_forward_dynamics(p, mode, q, dq, tau, acc) == 0 && finite_all(acc, 2), "forward_dynamics");
    for (i = 0; i < 2; ++i)
        EXPECT(fabs(acc[i] - ddq[i]) <= 1e-8 * (1.0 + fabs(ddq[i])), "FD(ID(ddq)) = ddq");
    EXPECT(fivebar_forward_dynamics(p, mode, q, dq, tau_in, acc) == 0 && finite_all(acc, 2), "forward_dynamics");
    EXPECT(fivebar_energy(p, mode, q, dq, E) == 0 && finite_all(E, 2), "energy");
    EXPECT(fivebar_base_parameters(p, theta) == 0 && finite_all(theta, FIVEBAR_NTHETA), "base_parameters");
    EXPECT(fivebar_regressor(p, mode, q, dq, ddq, Y) == 0 && finite_all(Y, 2 * FIVEBAR_NTHETA), "regressor");
    EXPECT(fivebar_computed_torque(p, mode, Kp, Kv, q, dq, q_des, dq_des, ddq_des, tau) == 0 &&
               finite_all(tau, 2), "computed_torque");
    EXPECT(fivebar_sliding_mode(p, mode, P, Ks, 0.0, q, dq, q_des, dq_des, ddq_des, tau) == 0 &&
               finite_all(tau, 2), "sliding_mode phi=0");
    EXPECT(fivebar_sliding_mode(p, mode, P, Ks, 0.05, q, dq, q_des, dq_des, ddq_des, tau) == 0 &&
               finite_all(tau, 2), "sliding_mode phi>0");
}

static void error_paths(void) {
    const double q[2] = {0.3926990816987241, 0.0}, dq[2] = {1.0, -1.0};
    double p[FIVEBAR_NP], out[2 * FIVEBAR_NTHETA], bad_q[2];
    memcpy(p, TABLE1, sizeof p);
    EXPECT(fivebar_mass_matrix(NULL, 1, q, out) == FIVEBAR_ERR_NULL_POINTER, "NULL p");
    EXPECT(fivebar_mass_matrix(p, 1, NULL, out) == FIVEBAR_ERR_NULL_POINTER, "NULL q");
    EXPECT(fivebar_coriolis_matrix(p, 1, q, dq, NULL) == FIVEBAR_ERR_NULL_POINTER, "NULL out");
    EXPECT(fivebar_regressor(p, 1, q, dq, NULL, out) == FIVEBAR_ERR_NULL_POINTER, "NULL ddq");
    EXPECT(fivebar_mass_matrix(p, 0, q, out) == FIVEBAR_ERR_INVALID_MODE, "mode 0");
    EXPECT(fivebar_energy(p, 7, q, dq, out) == FIVEBAR_ERR_INVALID_MODE, "mode 7");
    bad_q[0] = NAN; bad_q[1] = 0.0;
    EXPECT(fivebar_gravity_vector(p, 1, bad_q, out) == FIVEBAR_ERR_NONFINITE_INPUT, "NaN q");
    bad_q[0] = INFINITY;
    EXPECT(fivebar_dependent_angles(p, -1, bad_q, out) == FIVEBAR_ERR_NONFINITE_INPUT, "inf q");
    p[FIVEBAR_P_L3] = -0.25;
    EXPECT(fivebar_mass_matrix(p, 1, q, out) == FIVEBAR_ERR_INVALID_PARAMETERS, "negative L3");
    memcpy(p, TABLE1, sizeof p);
    p[FIVEBAR_P_L3] = 0.05; p[FIVEBAR_P_L4] = 0.05; /* L3 + L4 < min |P1P2| = 0.07 */
    EXPECT(fivebar_mass_matrix(p, 1, q, out) == FIVEBAR_ERR_NOT_ASSEMBLED, "not assembled");
    EXPECT(fivebar_forward_dynamics(p, 1, q, dq, dq, out) == FIVEBAR_ERR_NOT_ASSEMBLED, "not assembled FD");
    EXPECT(fivebar_status_message(0) != NULL && fivebar_status_message(-999) != NULL, "status message");
}

int main(void) {
    int mode, i, j;
    double q[2], dq[2];
    for (mode = -1; mode <= 1; mode += 2)
        for (i = 0; i < 24; ++i)
            for (j = 0; j < 12; ++j) {
                q[0] = -2.0 * PI + 4.0 * PI * i / 24.0;
                q[1] = -PI + 2.0 * PI * j / 12.0;
                dq[0] = 3.0 - 0.25 * i; dq[1] = -2.0 + 0.3 * j;
                at_state(TABLE1, mode, q, dq);
            }
    error_paths();
    if (failures) {
        fprintf(stderr, "asan driver: %d of %ld checks FAILED\n", failures, calls);
        return 1;
    }
    printf("asan driver: %ld calls OK\n", calls);
    return 0;
}
