/*
 * The smallest program using the installed library: inverse dynamics at one
 * state, printed with 17 significant digits.  Built by embedded/ci.sh with
 * pkg-config, with find_package(fivebar) and with add_subdirectory.
 */
#include "fivebar.h"

#include <stdio.h>

int main(void)
{
    /* Table 1 (params/table1.toml), in FIVEBAR_P_* order. */
    const double p[FIVEBAR_NP] = {0.08, 0.1, 0.25, 0.25, 0.25, 0.006, 0.028, 0.125, 0.125,
                                  0.91, 0.28, 0.38, 0.38, 0.000847, 0.00063, 0.004002, 0.004002, 9.81};
    const double q[FIVEBAR_NQ] = {0.39, 0.0}, dq[FIVEBAR_NQ] = {1.5, 0.0}, ddq[FIVEBAR_NQ] = {0.0, 0.0};
    double tau[FIVEBAR_NQ];
    int st = fivebar_inverse_dynamics(p, 1, q, dq, ddq, tau);
    if (st != FIVEBAR_OK) {
        fprintf(stderr, "fivebar_inverse_dynamics: %s\n", fivebar_status_message(st));
        return 1;
    }
    printf("tau %.17g %.17g\n", tau[0], tau[1]);
    return 0;
}
