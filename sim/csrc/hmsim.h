/*
 * hmsim: closed-loop simulation of any generated mechanism.
 *
 * The loop is compiled once per mechanism against its plant header, which
 * maps the generic HMPLANT_* names to the library's <p>_* functions and sizes
 * (docs/contract.md):
 *
 *     cc -DHM_PLANT_HEADER='"fivebar_plant.h"' -Igenerated/fivebar -c sim/csrc/hmsim.c
 *
 * One call of hmsim_run simulates one case (one controller, one model) over
 * the whole horizon, calling only the public functions of the verified
 * library, in their validated-model form (HMPLANT_MODEL_*): the plant's and
 * the controllers' parameters are checked once per run by HMPLANT_MODEL_INIT,
 * not at every call, with the same results bit for bit and the same faults
 * at the same step.  The caller preallocates every output array; nothing
 * here allocates memory.
 *
 * Time discretisation
 *   The controller is sampled every dt seconds and its torque is held
 *   constant over the period (zero-order hold).  The plant is integrated with
 *   classical fixed-step RK4, `substeps` steps of dt/substeps per period
 *   (or, as an option, the explicit midpoint rule: HMSIM_RK2).
 *   With `continuous` set, the control law is instead re-evaluated at every
 *   RK4 stage (a continuous-time controller, for comparison).
 *
 * Adaptive control (HMSIM_ADAPTIVE, Slotine-Li, HMPLANT_ADAPTIVE)
 *   The estimate theta_hat of the base parameters is part of the loop state.
 *   Sampled: the controller is a digital one; at t_k it computes tau_k and
 *   the rate theta_hat_dot_k from the sample alone and updates
 *   theta_hat_{k+1} = theta_hat_k + dt theta_hat_dot_k (explicit Euler, as
 *   firmware would), so the estimate, like the torque, changes only at the
 *   samples.  Continuous: theta_hat is integrated with the plant by the same
 *   RK4 stages, so the law's Lyapunov function
 *   V = s^T D s / 2 + theta~^T Gamma^-1 theta~ / 2 decreases as in continuous
 *   time, up to the RK4 truncation error.
 *   With `project` set the estimate is kept in the box [theta_min, theta_max]:
 *   sampled, each update is clipped to it; continuous, a rate that would push
 *   a component out through its bound is zeroed (the projection operator,
 *   which keeps dV/dt <= -s^T KD s when the plant's theta is in the box) and
 *   each RK4 step is clipped back onto it.  The library's law has no bounds;
 *   the loop applies them.
 *
 * Storage: every output is row-major, one row per sample k = 0..nsteps,
 *   at time t_k = k*dt.  tau[k] is the torque the controller computes at t_k
 *   (applied over [t_k, t_k+dt) in sampled mode; tau[nsteps] is evaluated
 *   but not applied).
 */
#ifndef HMSIM_H
#define HMSIM_H

#ifndef HM_PLANT_HEADER
#error "compile with -DHM_PLANT_HEADER='\"<p>_plant.h\"' (the generated plant header, docs/contract.md)"
#endif
#include HM_PLANT_HEADER

#if defined(__GNUC__)
#define HMSIM_API __attribute__((visibility("default")))
#else
#define HMSIM_API
#endif

#define HMSIM_NQ HMPLANT_NQ         /* independent coordinates */
#define HMSIM_NX (2 * HMPLANT_NQ)   /* state [q, dq] */
#define HMSIM_NTHETA HMPLANT_NTHETA /* base parameters (the adaptive law's estimate) */
#define HMSIM_MAX_SINES 32 /* sine terms per joint in the desired trajectory (a designed cam motion needs ~30) */

/* Laws (hmsim_controller.law). */
#define HMSIM_COMPUTED_TORQUE 0
#define HMSIM_SLIDING_MODE 1
#define HMSIM_ADAPTIVE 2 /* Slotine-Li; needs HMPLANT_ADAPTIVE in the plant header */

/* Integrators (hmsim_timing.integrator).  RK2 is the explicit midpoint
 * rule: half RK4's plant calls per step, error O(h^2) instead of O(h^4);
 * an option for studies that accept it (bench/closedloop.py measures its
 * error against RK4), never the default. */
#define HMSIM_RK4 0
#define HMSIM_RK2 1
/* RK4 as HMSIM_RK4, but never through the library's fused control step.
 * HMSIM_RK4 takes one call per control period (<p>_control_step_<law>: the
 * law and the step's first stage share D, C and G) wherever the plant is
 * exactly the controller's model: the same parameters (no flywheel added),
 * one substep, a sampled law, and no load, CV motor, friction or torque
 * limit (an actuation struct of zeros counts as none).  The two agree to round-off (tests/sim/test_fused_control_step.py);
 * this one is the separate calls, for comparing them. */
#define HMSIM_RK4_SEPARATE 2

/* Statuses of hmsim itself; library statuses are passed through unchanged. */
#define HMSIM_OK 0
#define HMSIM_ERR_CONFIG (-100) /* bad hmsim_* argument (null, count, dt) */
#define HMSIM_ERR_NONFINITE_STATE (-101) /* RK4 step produced inf/nan */

/* Which call stopped the run (hmsim_result.source). */
#define HMSIM_SOURCE_NONE 0
#define HMSIM_SOURCE_CONTROLLER 1 /* HMPLANT_COMPUTED_TORQUE / HMPLANT_SLIDING_MODE / HMPLANT_ADAPTIVE */
#define HMSIM_SOURCE_PLANT 2      /* HMPLANT_FORWARD_DYNAMICS */
#define HMSIM_SOURCE_KINEMATICS 3 /* HMPLANT_DEPENDENT_ANGLES (q_dep output) */
#define HMSIM_SOURCE_INTEGRATOR 4 /* non-finite state after a step */
#define HMSIM_SOURCE_CONFIG 5

/* Desired coordinate i (0 .. HMSIM_NQ - 1):
 *   q_i(t) = offset[i] + rate[i] t + sum_k amplitude[i][k] sin(omega[i][k] t + phase[i][k])
 * differentiated analytically for dq_des and ddq_des. */
typedef struct {
    double offset[HMSIM_NQ];                     /* [rad] */
    double rate[HMSIM_NQ];                       /* [rad/s] */
    int nsines[HMSIM_NQ];                        /* terms used, 0..HMSIM_MAX_SINES */
    double amplitude[HMSIM_NQ][HMSIM_MAX_SINES]; /* [rad] */
    double omega[HMSIM_NQ][HMSIM_MAX_SINES];     /* [rad/s] */
    double phase[HMSIM_NQ][HMSIM_MAX_SINES];     /* [rad] */
} hmsim_trajectory;

typedef struct {
    int law;               /* HMSIM_COMPUTED_TORQUE, HMSIM_SLIDING_MODE or HMSIM_ADAPTIVE */
    int continuous;        /* 0: sampled + ZOH, 1: law at every RK4 stage */
    double Kp[HMSIM_NQ];   /* computed torque, diagonal [1/s^2] */
    double Kv[HMSIM_NQ];   /* computed torque, diagonal [1/s] */
    double P[HMSIM_NQ];    /* sliding surface (sliding mode and adaptive), diagonal [1/s] */
    double Ks[HMSIM_NQ];   /* switching gain, diagonal [N m] */
    double phi;            /* boundary layer [rad/s]; 0 -> sgn(s) */
    /* Adaptive only (after the others, so their offsets do not move): */
    double KD[HMSIM_NQ];              /* damping on s, diagonal [N m s/rad] */
    double Gamma[HMSIM_NTHETA];       /* adaptation gain, diagonal [theta_i^2 / J], >= 0 */
    double theta_hat0[HMSIM_NTHETA];  /* estimate at t = 0 (units of each base parameter) */
    int project;                      /* 1: keep theta_hat in [theta_min, theta_max] (projection) */
    double theta_min[HMSIM_NTHETA];   /* lower bounds, <= theta_hat0 */
    double theta_max[HMSIM_NTHETA];   /* upper bounds, >= theta_hat0 */
} hmsim_controller;

typedef struct {
    double dt;         /* control period [s], > 0 */
    int substeps;      /* RK4 steps per control period, >= 1 */
    long nsteps;       /* control periods; outputs hold nsteps + 1 rows */
    int mode;          /* assembly mode of the plant and the model (+1 / -1) */
    long qdep_every;   /* q_dep is recorded at samples k = 0, e, 2e, ... and k = nsteps; >= 1 */
    int integrator;    /* HMSIM_RK4 (0, the default of a zeroed struct), HMSIM_RK2 or HMSIM_RK4_SEPARATE */
} hmsim_timing;

/* A process load on the output point (a stamping or cutting force): the
 * force vector `force` [N] times a window w(tau), tau = t mod period
 * (period 0: tau = t), w rising from 0 to 1 over [start, start + ramp],
 * falling back to 0 over [stop - ramp, stop] (C2 smoothstep ramps), zero
 * outside [start, stop].  It acts on the plant only, through the output
 * Jacobian (HMPLANT_OUTPUT_FORCE: tau_ext = J^T F); the controllers do not
 * know it. */
typedef struct {
    double force[2]; /* [N], in the frame (x, y) */
    double period;   /* [s], >= 0 */
    double start;    /* [s] */
    double stop;     /* [s], > start */
    double ramp;     /* [s], > 0 and <= (stop - start) / 2 */
} hmsim_load;

/* Friction of the plant's independent (actuated) joints and the actuators'
 * torque limits.  Friction acts on the plant only:
 *   tau_f,i = viscous[i] dq_i + coulomb[i] tanh(dq_i / coulomb_eps)
 * (a smooth Coulomb model; coulomb_eps [rad/s] > 0 when any coulomb[i] != 0).
 * The controller's torque is clipped to [-tau_max[i], tau_max[i]] before it
 * is applied and recorded (tau_max[i] = 0: no limit). */
typedef struct {
    double viscous[HMSIM_NQ]; /* [N m s/rad], >= 0 */
    double coulomb[HMSIM_NQ]; /* [N m], >= 0 */
    double coulomb_eps;       /* [rad/s] */
    double tau_max[HMSIM_NQ]; /* [N m], >= 0, 0 = unlimited */
} hmsim_actuation;

/* The CV joint's drive (hmsim_run_cv): an induction motor with a flywheel.
 * The flywheel turns with the CV joint about the joint's ground pivot, so to
 * the plant it is pure added rotational inertia about that axis: the caller
 * names the plant parameter that carries it (inertia_index: the inertia of
 * the CV joint's link about its mass centre, which adds to the inertia about
 * the pivot unchanged, by the parallel-axis theorem) and the loop adds J to
 * that parameter of the plant only (the controllers' models are the
 * caller's).  The motor's torque is a linear slip law clipped at the
 * breakdown torque,
 *   tau_cv = clip(k (omega_sync - dq_cv), -tau_breakdown, tau_breakdown)
 * (tau_breakdown 0: not clipped), evaluated at every RK4 stage (a motor is
 * not sampled).  It replaces the controller's torque on the CV joint, and is
 * what tau[k][joint] records; the controller drives the other joints.
 * With phase_lock the controllers' reference is read at the CV joint's phase
 * time t' = (q_cv - offset_cv) / rate_cv instead of t, its derivatives along
 * the CV joint's measured speed (an electronic cam, as a hybrid machine's
 * servo follows its CV crank), so the CV angle's drift and fluctuation that
 * slip causes are not tracking errors of the servo, and xdes records that
 * reference; it needs rate_cv != 0 and no sine terms on the CV joint. */
typedef struct {
    int joint;            /* the CV joint's index in q, 0 .. HMSIM_NQ - 1 */
    int inertia_index;    /* index in p[] the flywheel adds to; -1: none (then J must be 0) */
    double J;             /* flywheel inertia [kg m^2], >= 0 */
    double k;             /* slip slope [N m s/rad], > 0 */
    double omega_sync;    /* synchronous speed [rad/s] */
    double tau_breakdown; /* [N m], >= 0, 0 = unlimited */
    int phase_lock;       /* 0 or 1, see above */
} hmsim_cv_motor;

typedef struct {
    int status;               /* HMSIM_OK, a library HMPLANT_ERR_* or HMSIM_ERR_* code */
    int source;               /* HMSIM_SOURCE_* */
    long step;                /* index k of the failing sample/step (nsteps on success) */
    long nrows;               /* output rows written: 0..nrows-1 are valid (nsteps + 1 on success) */
    double time;              /* time of the failing sample [s] */
    double state[HMSIM_NX];   /* [q, dq] at the start of the failing step */
} hmsim_result;

/*
 * Outputs (row-major, (nsteps + 1) rows): t[n], x[n][HMSIM_NX] = q dq,
 * xdes[n][3 HMSIM_NQ] = q_des dq_des ddq_des, tau[n][HMSIM_NQ],
 * qdep[n][HMPLANT_NDEP] (plant's dependent coordinates; rows not recorded,
 * see qdep_every, are untouched).  On a fault, rows 0..result->nrows-1 are
 * valid and the rest are untouched.  Returns result->status.
 */
HMSIM_API int hmsim_run(const double p_plant[HMPLANT_NP], const double p_model[HMPLANT_NP],
                        const hmsim_trajectory *traj, const hmsim_controller *ctrl, const hmsim_timing *timing,
                        const double x0[HMSIM_NX], double *t, double *x, double *xdes, double *tau, double *qdep,
                        hmsim_result *result);

/* hmsim_run with a process load on the output point (load may be NULL: no
 * load, exactly hmsim_run).  Fails with HMSIM_ERR_CONFIG when the library
 * has no output point or the load's window is malformed. */
HMSIM_API int hmsim_run_loaded(const double p_plant[HMPLANT_NP], const double p_model[HMPLANT_NP],
                               const hmsim_trajectory *traj, const hmsim_controller *ctrl,
                               const hmsim_timing *timing, const hmsim_load *load, const double x0[HMSIM_NX],
                               double *t, double *x, double *xdes, double *tau, double *qdep,
                               hmsim_result *result);

/* hmsim_run_loaded with joint friction and torque limits (act may be NULL:
 * ideal actuators, exactly hmsim_run_loaded).  Fails with HMSIM_ERR_CONFIG
 * on a negative or non-finite coefficient, or coulomb without coulomb_eps. */
HMSIM_API int hmsim_run_actuated(const double p_plant[HMPLANT_NP], const double p_model[HMPLANT_NP],
                                 const hmsim_trajectory *traj, const hmsim_controller *ctrl,
                                 const hmsim_timing *timing, const hmsim_load *load, const hmsim_actuation *act,
                                 const double x0[HMSIM_NX], double *t, double *x, double *xdes, double *tau,
                                 double *qdep, hmsim_result *result);

/* hmsim_run_actuated that also records the adaptive law's estimate:
 * theta_hat[n][HMSIM_NTHETA] (row-major, (nsteps + 1) rows), theta_hat[k]
 * the estimate the controller used at t_k; may be NULL (not recorded), and
 * is untouched for the other laws.  With the adaptive law, p_model supplies
 * only the geometry and g (HMPLANT_ADAPTIVE's p) and ctrl->theta_hat0 the
 * inertial model.  Fails with HMSIM_ERR_CONFIG for the adaptive law when
 * the plant header has no HMPLANT_ADAPTIVE, theta_hat0 is not finite, or
 * (project) the bounds are not finite or do not hold theta_hat0. */
HMSIM_API int hmsim_run_adaptive(const double p_plant[HMPLANT_NP], const double p_model[HMPLANT_NP],
                                 const hmsim_trajectory *traj, const hmsim_controller *ctrl,
                                 const hmsim_timing *timing, const hmsim_load *load, const hmsim_actuation *act,
                                 const double x0[HMSIM_NX], double *t, double *x, double *xdes, double *tau,
                                 double *qdep, double *theta_hat, hmsim_result *result);

/* The base parameters of p (HMPLANT_BASE_PARAMETERS), so that a caller of
 * the loop alone can start theta_hat0 from a parameter file and compare the
 * estimate with the plant's; returns the library's status. */
HMSIM_API int hmsim_base_parameters(const double p[HMPLANT_NP], double theta[HMSIM_NTHETA]);

/* hmsim_run_adaptive with the CV joint driven by an induction motor and a
 * flywheel (cv may be NULL: exactly hmsim_run_adaptive; theta_hat as there).  Fails with
 * HMSIM_ERR_CONFIG on a joint or parameter index out of range, a negative
 * or non-finite J, k <= 0, a negative tau_breakdown, or phase_lock on a CV
 * joint whose desired motion is not offset + rate t with rate != 0. */
HMSIM_API int hmsim_run_cv(const double p_plant[HMPLANT_NP], const double p_model[HMPLANT_NP],
                           const hmsim_trajectory *traj, const hmsim_controller *ctrl, const hmsim_timing *timing,
                           const hmsim_load *load, const hmsim_actuation *act, const hmsim_cv_motor *cv,
                           const double x0[HMSIM_NX], double *t, double *x, double *xdes, double *tau, double *qdep,
                           double *theta_hat, hmsim_result *result);

/* The CV motor's torque at speed dq_cv [N m] (for tests and plotting). */
HMSIM_API double hmsim_cv_torque(const hmsim_cv_motor *cv, double dq_cv);

/* The load's force at time t [N] (for tests and plotting); 0 on success. */
HMSIM_API int hmsim_load_force(const hmsim_load *load, double time, double force[2]);

/* Desired trajectory at one instant (for tests and plotting). */
HMSIM_API int hmsim_desired(const hmsim_trajectory *traj, double time, double q[HMSIM_NQ], double dq[HMSIM_NQ],
                            double ddq[HMSIM_NQ]);

/* The sizes this loop was compiled with, so a caller can check them against
 * the meta.json it sizes its arrays from: nq, ndep, np, max sines. */
HMSIM_API void hmsim_dimensions(int dims[4]);

/* HMSIM_NTHETA, and whether the adaptive law is available (1) or not (0). */
HMSIM_API void hmsim_adaptive_dimensions(int dims[2]);

/* The embedded library's status message (HMPLANT_STATUS_MESSAGE). */
HMSIM_API const char *hmsim_status_message(int status);

#endif /* HMSIM_H */
