/*
 * hmsim: closed-loop simulation of the five-bar hybrid machine.
 *
 * One call of hmsim_run simulates one case (one controller, one model) over
 * the whole horizon, calling only the public fivebar_* functions of the
 * verified library.  The caller preallocates every output array; nothing here
 * allocates memory.
 *
 * Time discretisation
 *   The controller is sampled every dt seconds and its torque is held
 *   constant over the period (zero-order hold).  The plant is integrated with
 *   classical fixed-step RK4, `substeps` steps of dt/substeps per period.
 *   With `continuous` set, the control law is instead re-evaluated at every
 *   RK4 stage (a continuous-time controller, for comparison).
 *
 * Storage: every output is row-major, one row per sample k = 0..nsteps,
 *   at time t_k = k*dt.  tau[k] is the torque the controller computes at t_k
 *   (applied over [t_k, t_k+dt) in sampled mode; tau[nsteps] is evaluated
 *   but not applied).
 */
#ifndef HMSIM_H
#define HMSIM_H

#include "fivebar.h"

#define HMSIM_MAX_SINES 8 /* sine terms per joint in the desired trajectory */

/* Laws (hmsim_controller.law). */
#define HMSIM_COMPUTED_TORQUE 0
#define HMSIM_SLIDING_MODE 1

/* Statuses of hmsim itself; library statuses are passed through unchanged. */
#define HMSIM_OK 0
#define HMSIM_ERR_CONFIG (-100) /* bad hmsim_* argument (null, count, dt) */
#define HMSIM_ERR_NONFINITE_STATE (-101) /* RK4 step produced inf/nan */

/* Which call stopped the run (hmsim_result.source). */
#define HMSIM_SOURCE_NONE 0
#define HMSIM_SOURCE_CONTROLLER 1 /* fivebar_computed_torque / fivebar_sliding_mode */
#define HMSIM_SOURCE_PLANT 2      /* fivebar_forward_dynamics */
#define HMSIM_SOURCE_KINEMATICS 3 /* fivebar_dependent_angles (q3, q4 output) */
#define HMSIM_SOURCE_INTEGRATOR 4 /* non-finite state after a step */
#define HMSIM_SOURCE_CONFIG 5

/* Desired joint i (0, 1):
 *   q_i(t) = offset[i] + rate[i] t + sum_k amplitude[i][k] sin(omega[i][k] t + phase[i][k])
 * differentiated analytically for dq_des and ddq_des. */
typedef struct {
    double offset[FIVEBAR_NQ];                     /* [rad] */
    double rate[FIVEBAR_NQ];                       /* [rad/s] */
    int nsines[FIVEBAR_NQ];                        /* terms used, 0..HMSIM_MAX_SINES */
    double amplitude[FIVEBAR_NQ][HMSIM_MAX_SINES]; /* [rad] */
    double omega[FIVEBAR_NQ][HMSIM_MAX_SINES];     /* [rad/s] */
    double phase[FIVEBAR_NQ][HMSIM_MAX_SINES];     /* [rad] */
} hmsim_trajectory;

typedef struct {
    int law;              /* HMSIM_COMPUTED_TORQUE or HMSIM_SLIDING_MODE */
    int continuous;       /* 0: sampled + ZOH, 1: law at every RK4 stage */
    double Kp[FIVEBAR_NQ]; /* computed torque, diagonal [1/s^2] */
    double Kv[FIVEBAR_NQ]; /* computed torque, diagonal [1/s] */
    double P[FIVEBAR_NQ];  /* sliding surface, diagonal [1/s] */
    double Ks[FIVEBAR_NQ]; /* switching gain, diagonal [N m] */
    double phi;           /* boundary layer [rad/s]; 0 -> sgn(s) */
} hmsim_controller;

typedef struct {
    double dt;    /* control period [s], > 0 */
    int substeps; /* RK4 steps per control period, >= 1 */
    long nsteps;  /* control periods; outputs hold nsteps + 1 rows */
    int mode;     /* assembly mode of the plant and the model (+1 / -1) */
} hmsim_timing;

typedef struct {
    int status;       /* HMSIM_OK, a FIVEBAR_ERR_* or HMSIM_ERR_* code */
    int source;       /* HMSIM_SOURCE_* */
    long step;        /* index k of the failing sample/step (nsteps on success) */
    long nrows;       /* output rows written: 0..nrows-1 are valid (nsteps + 1 on success) */
    double time;      /* time of the failing sample [s] */
    double state[4];  /* [q1 q2 dq1 dq2] at the start of the failing step */
} hmsim_result;

/*
 * Outputs (row-major, (nsteps + 1) rows): t[n], x[n][4] = q1 q2 dq1 dq2,
 * xdes[n][6] = q_des dq_des ddq_des, tau[n][2], q34[n][2] (plant's dependent
 * angles).  On a fault, rows 0..result->nrows-1 are valid and the rest are
 * untouched.  Returns result->status.
 */
int hmsim_run(const double p_plant[FIVEBAR_NP], const double p_model[FIVEBAR_NP],
              const hmsim_trajectory *traj, const hmsim_controller *ctrl, const hmsim_timing *timing,
              const double x0[4], double *t, double *x, double *xdes, double *tau, double *q34,
              hmsim_result *result);

/* Desired trajectory at one instant (for tests and plotting). */
int hmsim_desired(const hmsim_trajectory *traj, double time, double q[FIVEBAR_NQ], double dq[FIVEBAR_NQ],
                  double ddq[FIVEBAR_NQ]);

#endif /* HMSIM_H */
