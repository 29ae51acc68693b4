// The C headers from C++: both precisions in one translation unit, and the
// validated-model API, built with g++ -std=c++11 -Wall -Wextra -Werror -pedantic.
#include "fivebar.h"
#include "fivebar_f32.h"

#include <array>
#include <cstdio>

int main()
{
    // Table 1 (params/table1.toml), in FIVEBAR_P_* order.
    const std::array<double, FIVEBAR_NP> p = {{0.08, 0.1, 0.25, 0.25, 0.25, 0.006, 0.028, 0.125, 0.125,
                                               0.91, 0.28, 0.38, 0.38, 0.000847, 0.00063, 0.004002, 0.004002, 9.81}};
    std::array<float, FIVEBAR_NP> pf;
    for (std::size_t i = 0; i < p.size(); ++i) pf[i] = static_cast<float>(p[i]);
    const double q[FIVEBAR_NQ] = {0.39, 0.0}, dq[FIVEBAR_NQ] = {1.5, 0.0}, ddq[FIVEBAR_NQ] = {0.0, 0.0};
    const float qf[FIVEBAR_NQ] = {0.39f, 0.0f}, dqf[FIVEBAR_NQ] = {1.5f, 0.0f}, ddqf[FIVEBAR_NQ] = {0.0f, 0.0f};
    double tau[FIVEBAR_NQ];
    float tauf[FIVEBAR_NQ];

    fivebar_model model;
    int st = fivebar_model_init(&model, p.data(), 1);
    if (st == FIVEBAR_OK) st = fivebar_model_inverse_dynamics(&model, q, dq, ddq, tau);
    if (st == FIVEBAR_OK) st = fivebar_inverse_dynamics_f32(pf.data(), 1, qf, dqf, ddqf, tauf);
    if (st != FIVEBAR_OK) {
        std::fprintf(stderr, "%s\n", fivebar_status_message(st));
        return 1;
    }
    std::printf("tau %.17g %.17g\ntau_f32 %.9g %.9g\n", tau[0], tau[1], static_cast<double>(tauf[0]),
                static_cast<double>(tauf[1]));
    return 0;
}
