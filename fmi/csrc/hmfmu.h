/*
 * hmfmu: the FMI-independent core of an hmgen FMU.
 *
 * An FMU is one core (plant.c: the mechanism's dynamics; controller.c: one
 * of the library's control laws) behind one API layer (fmi2_api.c or
 * fmi3_api.c).  The core sees every variable as a slot of r[] (Float64) or
 * iv[] (integers), indexed by value reference; the layout, names, start
 * values and kinds come from hmfmu_config.h, which hmgen renders from the
 * mechanism's meta.json for each FMU, so nothing here knows a mechanism.
 *
 * Every core function returns 0 on success or -1 after logging why (the
 * library's own status message where the library refused); on failure it
 * leaves every variable as it was, so an importer never reads a NaN.
 */
#ifndef HMFMU_H
#define HMFMU_H

/* What a Float64 slot is (hmfmu_real_kind[]): decides when it may be set
 * and whether reading it needs a fresh evaluation. */
#define HMFMU_PARAMETER 0  /* fixed: settable before initialisation only */
#define HMFMU_STATE 1      /* continuous state / exact start: settable before init, by the solver (ME) */
#define HMFMU_INPUT 2      /* settable at any time */
#define HMFMU_OUTPUT 3     /* computed from states, inputs and parameters */
#define HMFMU_DERIVATIVE 4 /* computed: the states' time derivatives */

#include "hmfmu_config.h"
#include HM_PLANT_HEADER

#include <stddef.h>

/* The importer's logger, reduced to what both FMI versions share. */
typedef void (*hmfmu_log_fn)(void *env, const char *instance, int is_error, const char *message);

typedef struct {
    double r[HMFMU_NREAL];       /* every Float64 variable, by value reference */
    int iv[HMFMU_NINT];          /* every integer variable, by value reference - HMFMU_NREAL */
    double time;                 /* [s] */
    int initialised;             /* exit-initialisation passed */
    int model_ready;             /* model holds the current parameters and mode */
    int outputs_current;         /* HMFMU_OUTPUT slots match the states and inputs */
    int derivatives_current;     /* HMFMU_DERIVATIVE slots match them */
    HMPLANT_MODEL model;         /* the library's validated model, set at initialisation */
    hmfmu_log_fn log;
    void *log_env;
    int log_on;
    char name[128];              /* instance name, for the log */
    void *work;                  /* core scratch (plant: the singularity measure's CasADi work) */
} hmfmu;

/* Fill in the start values and the core's scratch; 0 or -1 (out of memory). */
int hmfmu_core_create(hmfmu *c);
void hmfmu_core_free(hmfmu *c);
/* Parameters and start state, checked with the library; the error names the parameter. */
int hmfmu_core_initialise(hmfmu *c);
/* Bring the HMFMU_OUTPUT / HMFMU_DERIVATIVE slots up to date. */
int hmfmu_core_outputs(hmfmu *c);
int hmfmu_core_derivatives(hmfmu *c);
/* Co-Simulation: advance from c->time by h (the plant integrates, the
 * controller updates its sampled state). */
int hmfmu_core_step(hmfmu *c, double h);

/* Check the library's parameters (the slots HMFMU_VR_P ..) and the mode
 * with HMPLANT_MODEL_INIT into c->model; on refusal, log which parameter the
 * library refuses (each one tried alone against the start values). */
int hmfmu_prepare_model(hmfmu *c);

/* Logging with printf-style formatting; errors are always passed on, the
 * rest only with debug logging on. */
void hmfmu_log(const hmfmu *c, int is_error, const char *fmt, ...)
#if defined(__GNUC__)
    __attribute__((format(printf, 3, 4)))
#endif
    ;

/* Setting and reading one slot, with the checks both API layers share. */
int hmfmu_set_real(hmfmu *c, unsigned vr, double value);
int hmfmu_get_real(hmfmu *c, unsigned vr, double *value);
int hmfmu_set_int(hmfmu *c, unsigned vr, int value);
int hmfmu_get_int(hmfmu *c, unsigned vr, int *value);
/* Back to the start values (fmiReset). */
int hmfmu_reset(hmfmu *c);

#endif /* HMFMU_H */
