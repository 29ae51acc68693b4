/*
 * Pinocchio as a peer, in C++ against the libpinocchio of the `pin` wheel,
 * timed next to our library in one process with interleaved repeats
 * (python -m hmgen.bench writes the input file from generated/<p>_meta.json and
 * the parameters; see bench/pinocchio_fivebar.py).
 *
 * Usage: bench_pinocchio MODEL_FILE STATES_FILE REPEATS CALLS MU MAX_ITER
 *   MODEL_FILE: raw doubles: nbodies, gx, gy, then per body in insertion
 *     order (7 each): parent (-1 = ground, else an earlier body), joint x, y in the
 *     parent's frame, mass centre x, y in its own frame, mass, inertia about
 *     the mass centre; then the loop: body a, x, y, body b, x, y (the two
 *     points the CONTACT_3D constraint joins, each in its body's frame).
 *   STATES_FILE: raw doubles: n, np, p[np], then n rows of ours (q dq ddq
 *     tau, HMPLANT_NQ each) and Pinocchio's assembled configuration (nv
 *     joint angles relative to the parent): the same consistent states.
 *     The full velocity (null-space basis times dq) and the joint torques
 *     (tau on the independent joints) are formed here, outside the timing.
 *   MU, MAX_ITER: ProximalSettings of constraintDynamics (accuracy 1e-14).
 *   CALLS = 0: check the agreement only, no timing.
 * The independent coordinates are the joints with a ground parent, in
 * order (the five-bar's q1, q2).
 * Prints one JSON object: agreement (largest relative difference to our
 * library over all states, NaN count) and ns per call of each side.
 */
#include "peer_ours.h"

#include <pinocchio/algorithm/constrained-dynamics.hpp>
#include <pinocchio/algorithm/frames.hpp>
#include <pinocchio/algorithm/jacobian.hpp>
#include <pinocchio/algorithm/kinematics.hpp>
#include <pinocchio/algorithm/rnea.hpp>
#include <pinocchio/multibody.hpp>

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <string>
#include <vector>

namespace pin = pinocchio;

namespace {

constexpr int kMaxRepeats = 101;

std::vector<double> read_doubles(const char *path) {
    std::ifstream f(path, std::ios::binary | std::ios::ate);
    if (!f) return {};
    std::streamsize bytes = f.tellg();
    std::vector<double> v(static_cast<size_t>(bytes) / sizeof(double));
    f.seekg(0);
    f.read(reinterpret_cast<char *>(v.data()), static_cast<std::streamsize>(v.size() * sizeof(double)));
    return v;
}

struct Peer {
    pin::Model model;
    pin::Data data;
    std::vector<pin::RigidConstraintModel> cmodels;
    std::vector<pin::RigidConstraintData> cdatas;
    pin::ProximalSettings prox;
    std::vector<int> ind;   // velocity index of each independent joint
    std::vector<int> dep;   // velocity index of each dependent joint
    // Work arrays, sized once in build() so that no timed call allocates.
    Eigen::Matrix<double, 6, Eigen::Dynamic> Ja, Jb;
    Eigen::Matrix2Xd J, Ji, S;  // in-plane loop Jacobian, its independent columns, -Jd^-1 Ji
    Eigen::MatrixXd W;          // nv x nind null-space basis of the loop constraint
    Eigen::VectorXd v, a, zero;
};

bool build(Peer &P, const std::vector<double> &m) {
    size_t k = 0;
    if (m.size() < 3) return false;
    const int nb = static_cast<int>(m[k++]);
    P.model.gravity.linear() << m[k], m[k + 1], 0.0;
    k += 2;
    if (nb < 1 || m.size() != 3 + 7 * static_cast<size_t>(nb) + 6) return false;
    std::vector<pin::JointIndex> jid(static_cast<size_t>(nb));
    for (int b = 0; b < nb; ++b, k += 7) {
        const int parent = static_cast<int>(m[k]);
        if (parent >= b) return false;
        const pin::JointIndex pj = parent < 0 ? 0 : jid[static_cast<size_t>(parent)];
        pin::SE3 place(Eigen::Matrix3d::Identity(), Eigen::Vector3d(m[k + 1], m[k + 2], 0.0));
        jid[static_cast<size_t>(b)] =
            P.model.addJoint(pj, pin::JointModelRZ(), place, "joint" + std::to_string(b + 1));
        // The in-plane entries never act in planar motion; equal to Izz so
        // the inertia is physical.
        const double I = m[k + 6];
        P.model.appendBodyToJoint(jid[static_cast<size_t>(b)],
                                  pin::Inertia(m[k + 5], Eigen::Vector3d(m[k + 3], m[k + 4], 0.0),
                                               Eigen::Matrix3d::Identity() * I));
        (parent < 0 ? P.ind : P.dep).push_back(P.model.joints[jid[static_cast<size_t>(b)]].idx_v());
    }
    const int ba = static_cast<int>(m[k]), bb = static_cast<int>(m[k + 3]);
    if (ba < 0 || ba >= nb || bb < 0 || bb >= nb) return false;
    pin::SE3 pa(Eigen::Matrix3d::Identity(), Eigen::Vector3d(m[k + 1], m[k + 2], 0.0));
    pin::SE3 pb(Eigen::Matrix3d::Identity(), Eigen::Vector3d(m[k + 4], m[k + 5], 0.0));
    P.data = pin::Data(P.model);
    P.cmodels.emplace_back(pin::CONTACT_3D, P.model, jid[static_cast<size_t>(ba)], pa, jid[static_cast<size_t>(bb)], pb);
    P.cdatas.emplace_back(P.cmodels.back());
    pin::initConstraintDynamics(P.model, P.data, P.cmodels, P.cdatas);
    const int nv = P.model.nv;
    P.Ja.setZero(6, nv);
    P.Jb.setZero(6, nv);
    const Eigen::Index ni = static_cast<Eigen::Index>(P.ind.size());
    P.J.setZero(2, nv);
    P.Ji.setZero(2, ni);
    P.S.setZero(2, ni);
    P.W.setZero(nv, ni);
    P.v.setZero(nv);
    P.a.setZero(nv);
    P.zero.setZero(nv);
    return static_cast<int>(P.ind.size() + P.dep.size()) == nv;
}

// In-plane rows (x, y) of the loop constraint's Jacobian difference: the
// z row is identically zero for a planar chain, which is why CONTACT_3D is
// rank-deficient here.
void loop_jacobian(Peer &P, const Eigen::VectorXd &q) {
    const auto &c = P.cmodels[0];
    pin::computeJointJacobians(P.model, P.data, q);
    P.Ja.setZero();
    P.Jb.setZero();
    pin::getFrameJacobian(P.model, P.data, c.joint1_id, c.joint1_placement, pin::LOCAL_WORLD_ALIGNED, P.Ja);
    pin::getFrameJacobian(P.model, P.data, c.joint2_id, c.joint2_placement, pin::LOCAL_WORLD_ALIGNED, P.Jb);
    P.J = P.Ja.topRows<2>() - P.Jb.topRows<2>();
}

/* The inverse-dynamics route a Pinocchio user writes for a closed chain:
 * kinematics and the loop Jacobian give the null-space basis W (the
 * dependent joints' velocities from the independent ones), second-order
 * kinematics at zero acceleration gives the loop's drift, RNEA the joint
 * torques of the open tree, and W^T projects them onto the independent
 * joints (the constraint force drops out).  The assembled configuration q
 * is an input, as for mj_inverse. */
void inverse(Peer &P, const Eigen::VectorXd &q, const double *dq, const double *ddq, double *tau) {
    loop_jacobian(P, q);
    const size_t ni = P.ind.size();
    Eigen::Matrix2d Jd;
    for (size_t j = 0; j < 2; ++j) Jd.col(static_cast<Eigen::Index>(j)) = P.J.col(P.dep[j]);
    for (size_t j = 0; j < ni; ++j) P.Ji.col(static_cast<Eigen::Index>(j)) = P.J.col(P.ind[j]);
    const Eigen::PartialPivLU<Eigen::Matrix2d> lu(Jd);
    P.S = lu.solve(P.Ji);
    P.W.setZero();
    for (size_t j = 0; j < ni; ++j) {
        const Eigen::Index jj = static_cast<Eigen::Index>(j);
        P.W(P.ind[j], jj) = 1.0;
        for (size_t r = 0; r < 2; ++r) P.W(P.dep[r], jj) = -P.S(static_cast<Eigen::Index>(r), jj);
    }
    const Eigen::Map<const Eigen::VectorXd> dqi(dq, static_cast<Eigen::Index>(ni)),
        ddqi(ddq, static_cast<Eigen::Index>(ni));
    P.v.noalias() = P.W * dqi;
    const auto &c = P.cmodels[0];
    pin::forwardKinematics(P.model, P.data, q, P.v, P.zero);
    const Eigen::Vector2d drift =
        (pin::getFrameClassicalAcceleration(P.model, P.data, c.joint1_id, c.joint1_placement, pin::LOCAL_WORLD_ALIGNED)
             .linear() -
         pin::getFrameClassicalAcceleration(P.model, P.data, c.joint2_id, c.joint2_placement, pin::LOCAL_WORLD_ALIGNED)
             .linear())
            .head<2>();
    const Eigen::Vector2d adep = -lu.solve(drift);
    P.a.noalias() = P.W * ddqi;
    for (size_t r = 0; r < 2; ++r) P.a(P.dep[r]) += adep(static_cast<Eigen::Index>(r));
    const Eigen::VectorXd &tf = pin::rnea(P.model, P.data, q, P.v, P.a);
    Eigen::Map<Eigen::VectorXd>(tau, static_cast<Eigen::Index>(ni)).noalias() = P.W.transpose() * tf;
}

/* constraintDynamics with the full (q, v, tau) of a consistent state, as
 * mj_forward gets it; returns the accelerations of the independent joints. */
void forward(Peer &P, const Eigen::VectorXd &q, const Eigen::VectorXd &v, const Eigen::VectorXd &tau_full,
             double *ddq) {
    const Eigen::VectorXd &a = pin::constraintDynamics(P.model, P.data, q, v, tau_full, P.cmodels, P.cdatas, P.prox);
    for (size_t j = 0; j < P.ind.size(); ++j) ddq[j] = a(P.ind[j]);
}

double rel_diff(const double *ours, const double *theirs, int n, double scale_floor) {
    double num = 0.0, den = scale_floor;
    for (int j = 0; j < n; ++j) {
        if (!std::isfinite(theirs[j])) return NAN;
        num = std::fmax(num, std::fabs(ours[j] - theirs[j]));
        den = std::fmax(den, std::fabs(ours[j]));
    }
    return num / den;
}

void print_list(const char *name, const double *v, long n) {
    std::printf(", \"%s\": [", name);
    for (long r = 0; r < n; ++r) std::printf("%s%.4f", r ? ", " : "", v[r]);
    std::printf("]");
}

}  // namespace

int main(int argc, char **argv) {
    static double t_pin[2][kMaxRepeats], t_ours[OURS_NCALLS][kMaxRepeats];
    if (argc != 7) {
        std::fprintf(stderr, "usage: %s MODEL_FILE STATES_FILE REPEATS CALLS MU MAX_ITER\n", argv[0]);
        return 2;
    }
    Peer P;
    const std::vector<double> mfile = read_doubles(argv[1]), sfile = read_doubles(argv[2]);
    if (!build(P, mfile)) {
        std::fprintf(stderr, "%s: %s is not a valid model file\n", argv[0], argv[1]);
        return 2;
    }
    if (static_cast<int>(P.ind.size()) != OURS_NQ || P.dep.size() != 2 || P.model.nq != P.model.nv) {
        std::fprintf(stderr, "%s: the model has %zu independent and %zu dependent joints, the library %d and 2\n",
                     argv[0], P.ind.size(), P.dep.size(), OURS_NQ);
        return 2;
    }
    const int nv = P.model.nv;
    const long stride = OURS_ROW + nv;
    if (sfile.size() < 2 + HMPLANT_NP || static_cast<int>(sfile[1]) != HMPLANT_NP) {
        std::fprintf(stderr, "%s: %s must start with n, np = %d, p\n", argv[0], argv[2], HMPLANT_NP);
        return 2;
    }
    const long n = static_cast<long>(sfile[0]);
    const double *p = sfile.data() + 2;
    const double *rows = p + HMPLANT_NP;
    if (n < 1 || static_cast<long>(sfile.size()) != 2 + HMPLANT_NP + n * stride) {
        std::fprintf(stderr, "%s: %s does not hold n rows of %ld doubles\n", argv[0], argv[2], stride);
        return 2;
    }
    const long repeats = std::strtol(argv[3], nullptr, 10), calls = std::strtol(argv[4], nullptr, 10);
    // Accuracy far below round-off, so MAX_ITER decides how many proximal
    // iterations run.
    P.prox = pin::ProximalSettings(1e-14, std::strtod(argv[5], nullptr),
                                   static_cast<int>(std::strtol(argv[6], nullptr, 10)));
    HMPLANT_MODEL model;
    if (repeats < 1 || repeats > kMaxRepeats || calls < 0 || HMPLANT_MODEL_INIT(&model, p, 1) != HMPLANT_OK) {
        std::fprintf(stderr, "%s: need 1 <= REPEATS <= %d, CALLS >= 0 and parameters the library accepts\n",
                     argv[0], kMaxRepeats);
        return 2;
    }
    std::vector<Eigen::VectorXd> qs, vs, taus;
    for (long i = 0; i < n; ++i) {
        const double *r = rows + i * stride;
        double scratch[OURS_NQ];
        qs.emplace_back(Eigen::Map<const Eigen::VectorXd>(r + OURS_ROW, nv));
        inverse(P, qs.back(), r + OURS_NQ, r + 2 * OURS_NQ, scratch);  // sets P.v = W dq
        vs.push_back(P.v);
        taus.emplace_back(Eigen::VectorXd::Zero(nv));
        for (size_t j = 0; j < P.ind.size(); ++j) taus.back()(P.ind[j]) = r[3 * OURS_NQ + j];
    }
    // Agreement over every state before any timing: inverse dynamics
    // relative to max(|tau|, 1e-3), forward to max(|ddq|, 1), as the other
    // baselines are checked.
    double inv_err = 0.0, fwd_err = 0.0, iters = 0.0;
    long nan_inv = 0, nan_fwd = 0;
    for (long i = 0; i < n; ++i) {
        const double *r = rows + i * stride;
        double ours[OURS_NQ], theirs[OURS_NQ];
        if (HMPLANT_INVERSE_DYNAMICS(p, 1, r, r + OURS_NQ, r + 2 * OURS_NQ, ours) != HMPLANT_OK) return 1;
        inverse(P, qs[static_cast<size_t>(i)], r + OURS_NQ, r + 2 * OURS_NQ, theirs);
        const double ei = rel_diff(ours, theirs, OURS_NQ, 1e-3);
        if (std::isnan(ei)) ++nan_inv; else inv_err = std::fmax(inv_err, ei);
        if (HMPLANT_FORWARD_DYNAMICS(p, 1, r, r + OURS_NQ, r + 3 * OURS_NQ, ours) != HMPLANT_OK) return 1;
        forward(P, qs[static_cast<size_t>(i)], vs[static_cast<size_t>(i)], taus[static_cast<size_t>(i)], theirs);
        iters += P.prox.iter;
        const double ef = rel_diff(ours, theirs, OURS_NQ, 1.0);
        if (std::isnan(ef)) ++nan_fwd; else fwd_err = std::fmax(fwd_err, ef);
    }
    std::printf("{\"pinocchio_version\": \"%s\", \"nv\": %d, \"mu\": %g, \"max_iter\": %d, \"n_states\": %ld",
                PINOCCHIO_VERSION, nv, P.prox.mu, P.prox.max_iter, n);
    std::printf(", \"inverse_max_rel\": %.3e, \"forward_max_rel\": %.3e, \"inverse_nan\": %ld, \"forward_nan\": %ld"
                ", \"forward_mean_iterations\": %.3f",
                inv_err, fwd_err, nan_inv, nan_fwd, iters / static_cast<double>(n));
    if (calls > 0) {
        volatile double sink = 0.0;
        for (long rep = -1; rep < repeats; ++rep) {  // rep = -1 warms up
            for (int which = 0; which < 2; ++which) {
                double acc = 0.0, out[OURS_NQ];
                long i = 0;
                const double t0 = peer_now_ns();
                for (long c = 0; c < calls; ++c) {
                    const double *r = rows + i * stride;
                    const size_t si = static_cast<size_t>(i);
                    if (which == 0) inverse(P, qs[si], r + OURS_NQ, r + 2 * OURS_NQ, out);
                    else forward(P, qs[si], vs[si], taus[si], out);
                    acc += out[0];
                    if (++i == n) i = 0;
                }
                const double t = (peer_now_ns() - t0) / static_cast<double>(calls);
                sink = acc;
                if (rep >= 0) t_pin[which][rep] = t;
            }
            for (int k = 0; k < OURS_NCALLS; ++k) {
                const double t = ours_time(k, p, &model, rows, n, stride, 0, calls, &sink);
                if (t < 0) {
                    std::fprintf(stderr, "%s: %s returned a non-OK status\n", argv[0], OURS_NAMES[k]);
                    return 1;
                }
                if (rep >= 0) t_ours[k][rep] = t;
            }
        }
        print_list("pin_inverse", t_pin[0], repeats);
        print_list("pin_forward", t_pin[1], repeats);
        for (int k = 0; k < OURS_NCALLS; ++k) print_list(OURS_NAMES[k], t_ours[k], repeats);
        std::printf(", \"sink_finite\": %d", sink == sink);
    }
    std::printf("}\n");
    return 0;
}
