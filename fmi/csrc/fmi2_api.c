/*
 * FMI 2.0 layer over the hmfmu core (Model Exchange and Co-Simulation).
 *
 * Only what the core decides is forwarded; everything else is refused with
 * fmi2Error and a log line.  No events (the models are smooth: no event
 * indicators, no time events), no FMU state saving (canGetAndSetFMUstate
 * is false in modelDescription.xml).
 */
#include "fmi2Functions.h"
#include "hmfmu.h"

#include <stdio.h>
#include <stdlib.h>
#include <string.h>

typedef struct {
    hmfmu core; /* first: an instance pointer is a core pointer */
    fmi2CallbackFunctions cb;
    fmi2Type type;
} instance;

static void logger2(void *env, const char *name, int is_error, const char *message)
{
    const instance *in = env;
    if (in->cb.logger == NULL) return;
    /* The logger formats like printf; the message goes in as an argument
     * so that a '%' in it is printed, not interpreted. */
    in->cb.logger(in->cb.componentEnvironment, name, is_error ? fmi2Error : fmi2OK,
                  is_error ? "logStatusError" : "logAll", "%s", message);
}

static fmi2Status status(int core_result)
{
    return core_result == 0 ? fmi2OK : fmi2Error;
}

const char *fmi2GetTypesPlatform(void) { return fmi2TypesPlatform; }
const char *fmi2GetVersion(void) { return fmi2Version; }

fmi2Status fmi2SetDebugLogging(fmi2Component c, fmi2Boolean loggingOn, size_t nCategories,
                               const fmi2String categories[])
{
    (void)nCategories;
    (void)categories;
    if (c == NULL) return fmi2Error;
    ((instance *)c)->core.log_on = loggingOn != fmi2False;
    return fmi2OK;
}

fmi2Component fmi2Instantiate(fmi2String instanceName, fmi2Type fmuType, fmi2String fmuGUID,
                              fmi2String fmuResourceLocation, const fmi2CallbackFunctions *functions,
                              fmi2Boolean visible, fmi2Boolean loggingOn)
{
    instance *in;
    (void)fmuResourceLocation;
    (void)visible;
    if (functions == NULL) return NULL;
    /* calloc, not functions->allocateMemory: the core also frees its own
     * scratch, and a tool's allocator is optional in practice. */
    in = calloc(1, sizeof *in);
    if (in == NULL) return NULL;
    in->cb = *functions;
    in->type = fmuType;
    in->core.log = logger2;
    in->core.log_env = in;
    in->core.log_on = loggingOn != fmi2False;
    snprintf(in->core.name, sizeof in->core.name, "%s", instanceName ? instanceName : "?");
    if (fmuGUID == NULL || strcmp(fmuGUID, HMFMU_TOKEN) != 0) {
        hmfmu_log(&in->core, 1, "GUID %s does not match this binary's %s", fmuGUID ? fmuGUID : "(null)", HMFMU_TOKEN);
        free(in);
        return NULL;
    }
    if ((fmuType == fmi2ModelExchange && !HMFMU_HAS_ME) || (fmuType == fmi2CoSimulation && !HMFMU_HAS_CS)) {
        hmfmu_log(&in->core, 1, "this FMU does not implement %s",
                  fmuType == fmi2ModelExchange ? "Model Exchange" : "Co-Simulation");
        free(in);
        return NULL;
    }
    if (hmfmu_core_create(&in->core) != 0) {
        hmfmu_log(&in->core, 1, "out of memory");
        hmfmu_core_free(&in->core);
        free(in);
        return NULL;
    }
    return in;
}

void fmi2FreeInstance(fmi2Component c)
{
    if (c == NULL) return;
    hmfmu_core_free(&((instance *)c)->core);
    free(c);
}

fmi2Status fmi2SetupExperiment(fmi2Component c, fmi2Boolean toleranceDefined, fmi2Real tolerance,
                               fmi2Real startTime, fmi2Boolean stopTimeDefined, fmi2Real stopTime)
{
    (void)toleranceDefined;
    (void)tolerance;
    (void)stopTimeDefined;
    (void)stopTime;
    if (c == NULL) return fmi2Error;
    ((instance *)c)->core.time = startTime;
    return fmi2OK;
}

fmi2Status fmi2EnterInitializationMode(fmi2Component c) { return c == NULL ? fmi2Error : fmi2OK; }

fmi2Status fmi2ExitInitializationMode(fmi2Component c)
{
    hmfmu *core = c;
    if (c == NULL) return fmi2Error;
    if (hmfmu_core_initialise(core) != 0) return fmi2Error;
    core->initialised = 1;
    return fmi2OK;
}

fmi2Status fmi2Terminate(fmi2Component c) { return c == NULL ? fmi2Error : fmi2OK; }

fmi2Status fmi2Reset(fmi2Component c)
{
    if (c == NULL) return fmi2Error;
    return status(hmfmu_reset(c));
}

fmi2Status fmi2GetReal(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2Real value[])
{
    size_t i;
    if (c == NULL || (nvr > 0 && (vr == NULL || value == NULL))) return fmi2Error;
    for (i = 0; i < nvr; ++i) {
        if (hmfmu_get_real(c, vr[i], &value[i]) != 0) return fmi2Error;
    }
    return fmi2OK;
}

fmi2Status fmi2GetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2Integer value[])
{
    size_t i;
    if (c == NULL || (nvr > 0 && (vr == NULL || value == NULL))) return fmi2Error;
    for (i = 0; i < nvr; ++i) {
        int v;
        if (hmfmu_get_int(c, vr[i], &v) != 0) return fmi2Error;
        value[i] = v;
    }
    return fmi2OK;
}

fmi2Status fmi2GetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2Boolean value[])
{
    (void)vr;
    (void)value;
    if (c == NULL) return fmi2Error;
    if (nvr == 0) return fmi2OK;
    hmfmu_log(c, 1, "this FMU has no Boolean variables");
    return fmi2Error;
}

fmi2Status fmi2GetString(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2String value[])
{
    (void)vr;
    (void)value;
    if (c == NULL) return fmi2Error;
    if (nvr == 0) return fmi2OK;
    hmfmu_log(c, 1, "this FMU has no String variables");
    return fmi2Error;
}

fmi2Status fmi2SetReal(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const fmi2Real value[])
{
    size_t i;
    if (c == NULL || (nvr > 0 && (vr == NULL || value == NULL))) return fmi2Error;
    for (i = 0; i < nvr; ++i) {
        if (hmfmu_set_real(c, vr[i], value[i]) != 0) return fmi2Error;
    }
    return fmi2OK;
}

fmi2Status fmi2SetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const fmi2Integer value[])
{
    size_t i;
    if (c == NULL || (nvr > 0 && (vr == NULL || value == NULL))) return fmi2Error;
    for (i = 0; i < nvr; ++i) {
        if (hmfmu_set_int(c, vr[i], value[i]) != 0) return fmi2Error;
    }
    return fmi2OK;
}

fmi2Status fmi2SetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const fmi2Boolean value[])
{
    return fmi2GetBoolean(c, vr, nvr, (fmi2Boolean *)value);
}

fmi2Status fmi2SetString(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const fmi2String value[])
{
    return fmi2GetString(c, vr, nvr, (fmi2String *)value);
}

static fmi2Status unsupported(fmi2Component c, const char *what)
{
    if (c != NULL) hmfmu_log(c, 1, "%s is not supported by this FMU", what);
    return fmi2Error;
}

fmi2Status fmi2GetFMUstate(fmi2Component c, fmi2FMUstate *s)
{
    (void)s;
    return unsupported(c, "fmi2GetFMUstate");
}
fmi2Status fmi2SetFMUstate(fmi2Component c, fmi2FMUstate s)
{
    (void)s;
    return unsupported(c, "fmi2SetFMUstate");
}
fmi2Status fmi2FreeFMUstate(fmi2Component c, fmi2FMUstate *s)
{
    (void)s;
    return unsupported(c, "fmi2FreeFMUstate");
}
fmi2Status fmi2SerializedFMUstateSize(fmi2Component c, fmi2FMUstate s, size_t *size)
{
    (void)s;
    (void)size;
    return unsupported(c, "fmi2SerializedFMUstateSize");
}
fmi2Status fmi2SerializeFMUstate(fmi2Component c, fmi2FMUstate s, fmi2Byte b[], size_t size)
{
    (void)s;
    (void)b;
    (void)size;
    return unsupported(c, "fmi2SerializeFMUstate");
}
fmi2Status fmi2DeSerializeFMUstate(fmi2Component c, const fmi2Byte b[], size_t size, fmi2FMUstate *s)
{
    (void)s;
    (void)b;
    (void)size;
    return unsupported(c, "fmi2DeSerializeFMUstate");
}
fmi2Status fmi2GetDirectionalDerivative(fmi2Component c, const fmi2ValueReference u[], size_t nu,
                                        const fmi2ValueReference k[], size_t nk, const fmi2Real dk[],
                                        fmi2Real du[])
{
    (void)u;
    (void)nu;
    (void)k;
    (void)nk;
    (void)dk;
    (void)du;
    return unsupported(c, "fmi2GetDirectionalDerivative");
}

/* ---------------------------------------------------------------- Model Exchange */
fmi2Status fmi2EnterEventMode(fmi2Component c) { return c == NULL ? fmi2Error : fmi2OK; }

fmi2Status fmi2NewDiscreteStates(fmi2Component c, fmi2EventInfo *info)
{
    if (c == NULL || info == NULL) return fmi2Error;
    info->newDiscreteStatesNeeded = fmi2False;
    info->terminateSimulation = fmi2False;
    info->nominalsOfContinuousStatesChanged = fmi2False;
    info->valuesOfContinuousStatesChanged = fmi2False;
    info->nextEventTimeDefined = fmi2False;
    info->nextEventTime = 0.0;
    return fmi2OK;
}

fmi2Status fmi2EnterContinuousTimeMode(fmi2Component c) { return c == NULL ? fmi2Error : fmi2OK; }

fmi2Status fmi2CompletedIntegratorStep(fmi2Component c, fmi2Boolean noSetPrior, fmi2Boolean *enterEventMode,
                                       fmi2Boolean *terminateSimulation)
{
    (void)noSetPrior;
    if (c == NULL || enterEventMode == NULL || terminateSimulation == NULL) return fmi2Error;
    *enterEventMode = fmi2False;
    *terminateSimulation = fmi2False;
    return fmi2OK;
}

fmi2Status fmi2SetTime(fmi2Component c, fmi2Real time)
{
    if (c == NULL) return fmi2Error;
    ((hmfmu *)c)->time = time;
    return fmi2OK;
}

fmi2Status fmi2SetContinuousStates(fmi2Component c, const fmi2Real x[], size_t nx)
{
#if HMFMU_NSTATES > 0
    size_t i;
    if (c == NULL || x == NULL || nx != HMFMU_NSTATES) return fmi2Error;
    for (i = 0; i < nx; ++i) {
        if (hmfmu_set_real(c, hmfmu_state_vr[i], x[i]) != 0) return fmi2Error;
    }
    return fmi2OK;
#else
    (void)x;
    return nx == 0 && c != NULL ? fmi2OK : fmi2Error;
#endif
}

fmi2Status fmi2GetContinuousStates(fmi2Component c, fmi2Real x[], size_t nx)
{
#if HMFMU_NSTATES > 0
    size_t i;
    if (c == NULL || x == NULL || nx != HMFMU_NSTATES) return fmi2Error;
    for (i = 0; i < nx; ++i) x[i] = ((hmfmu *)c)->r[hmfmu_state_vr[i]];
    return fmi2OK;
#else
    (void)x;
    return nx == 0 && c != NULL ? fmi2OK : fmi2Error;
#endif
}

fmi2Status fmi2GetDerivatives(fmi2Component c, fmi2Real derivatives[], size_t nx)
{
#if HMFMU_NSTATES > 0
    size_t i;
    if (c == NULL || derivatives == NULL || nx != HMFMU_NSTATES) return fmi2Error;
    for (i = 0; i < nx; ++i) {
        if (hmfmu_get_real(c, hmfmu_derivative_vr[i], &derivatives[i]) != 0) return fmi2Error;
    }
    return fmi2OK;
#else
    (void)derivatives;
    return nx == 0 && c != NULL ? fmi2OK : fmi2Error;
#endif
}

fmi2Status fmi2GetEventIndicators(fmi2Component c, fmi2Real ei[], size_t ni)
{
    (void)ei;
    return c != NULL && ni == 0 ? fmi2OK : fmi2Error;
}

fmi2Status fmi2GetNominalsOfContinuousStates(fmi2Component c, fmi2Real nominal[], size_t nx)
{
    size_t i;
    if (c == NULL || (nx > 0 && nominal == NULL)) return fmi2Error;
    for (i = 0; i < nx; ++i) nominal[i] = 1.0;
    return fmi2OK;
}

/* ---------------------------------------------------------------- Co-Simulation */
fmi2Status fmi2SetRealInputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                                       const fmi2Integer order[], const fmi2Real value[])
{
    (void)vr;
    (void)nvr;
    (void)order;
    (void)value;
    return unsupported(c, "fmi2SetRealInputDerivatives");
}

fmi2Status fmi2GetRealOutputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                                        const fmi2Integer order[], fmi2Real value[])
{
    (void)vr;
    (void)nvr;
    (void)order;
    (void)value;
    return unsupported(c, "fmi2GetRealOutputDerivatives");
}

fmi2Status fmi2DoStep(fmi2Component c, fmi2Real t, fmi2Real h, fmi2Boolean noSetPrior)
{
    hmfmu *core = c;
    (void)noSetPrior;
    if (c == NULL) return fmi2Error;
    if (!core->initialised) {
        hmfmu_log(core, 1, "fmi2DoStep before initialisation");
        return fmi2Error;
    }
    /* The master's clock is the truth; the core's only follows it. */
    core->time = t;
    return status(hmfmu_core_step(core, h));
}

fmi2Status fmi2CancelStep(fmi2Component c) { return unsupported(c, "fmi2CancelStep"); }

fmi2Status fmi2GetStatus(fmi2Component c, const fmi2StatusKind s, fmi2Status *value)
{
    (void)s;
    (void)value;
    return unsupported(c, "fmi2GetStatus");
}

fmi2Status fmi2GetRealStatus(fmi2Component c, const fmi2StatusKind s, fmi2Real *value)
{
    if (c == NULL || value == NULL) return fmi2Error;
    if (s == fmi2LastSuccessfulTime) {
        *value = ((hmfmu *)c)->time;
        return fmi2OK;
    }
    return unsupported(c, "this fmi2GetRealStatus kind");
}

fmi2Status fmi2GetIntegerStatus(fmi2Component c, const fmi2StatusKind s, fmi2Integer *value)
{
    (void)s;
    (void)value;
    return unsupported(c, "fmi2GetIntegerStatus");
}

fmi2Status fmi2GetBooleanStatus(fmi2Component c, const fmi2StatusKind s, fmi2Boolean *value)
{
    (void)s;
    (void)value;
    return unsupported(c, "fmi2GetBooleanStatus");
}

fmi2Status fmi2GetStringStatus(fmi2Component c, const fmi2StatusKind s, fmi2String *value)
{
    (void)s;
    (void)value;
    return unsupported(c, "fmi2GetStringStatus");
}
