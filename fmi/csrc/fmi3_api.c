/*
 * FMI 3.0 layer over the hmfmu core (Model Exchange and Co-Simulation).
 *
 * Variables are Float64 and Int32 scalars; the independent variable time has
 * the value reference HMFMU_VR_TIME.  No events, clocks, FMU states or
 * directional derivatives: those calls return fmi3Error with a log line.
 */
#include "fmi3Functions.h"
#include "hmfmu.h"

#include <stdio.h>
#include <stdlib.h>
#include <string.h>

typedef struct {
    hmfmu core; /* first: an instance pointer is a core pointer */
    fmi3InstanceEnvironment env;
    fmi3LogMessageCallback logger;
    int cosim;
} instance;

static void logger3(void *env, const char *name, int is_error, const char *message)
{
    const instance *in = env;
    (void)name;
    if (in->logger == NULL) return;
    in->logger(in->env, is_error ? fmi3Error : fmi3OK, is_error ? "logStatusError" : "logAll", message);
}

static fmi3Status status(int core_result)
{
    return core_result == 0 ? fmi3OK : fmi3Error;
}

static fmi3Status unsupported(fmi3Instance c, const char *what)
{
    if (c != NULL) hmfmu_log(c, 1, "%s is not supported by this FMU", what);
    return fmi3Error;
}

const char *fmi3GetVersion(void) { return fmi3Version; }

fmi3Status fmi3SetDebugLogging(fmi3Instance c, fmi3Boolean loggingOn, size_t nCategories,
                               const fmi3String categories[])
{
    (void)nCategories;
    (void)categories;
    if (c == NULL) return fmi3Error;
    ((hmfmu *)c)->log_on = loggingOn ? 1 : 0;
    return fmi3OK;
}

static fmi3Instance instantiate(fmi3String name, fmi3String token, fmi3Boolean loggingOn,
                                fmi3InstanceEnvironment env, fmi3LogMessageCallback logger, int cosim)
{
    instance *in = calloc(1, sizeof *in);
    if (in == NULL) return NULL;
    in->env = env;
    in->logger = logger;
    in->cosim = cosim;
    in->core.log = logger3;
    in->core.log_env = in;
    in->core.log_on = loggingOn ? 1 : 0;
    snprintf(in->core.name, sizeof in->core.name, "%s", name ? name : "?");
    if (token == NULL || strcmp(token, HMFMU_TOKEN) != 0) {
        hmfmu_log(&in->core, 1, "instantiation token %s does not match this binary's %s", token ? token : "(null)",
                  HMFMU_TOKEN);
        free(in);
        return NULL;
    }
    if ((!cosim && !HMFMU_HAS_ME) || (cosim && !HMFMU_HAS_CS)) {
        hmfmu_log(&in->core, 1, "this FMU does not implement %s", cosim ? "Co-Simulation" : "Model Exchange");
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

fmi3Instance fmi3InstantiateModelExchange(fmi3String instanceName, fmi3String instantiationToken,
                                          fmi3String resourcePath, fmi3Boolean visible, fmi3Boolean loggingOn,
                                          fmi3InstanceEnvironment instanceEnvironment,
                                          fmi3LogMessageCallback logMessage)
{
    (void)resourcePath;
    (void)visible;
    return instantiate(instanceName, instantiationToken, loggingOn, instanceEnvironment, logMessage, 0);
}

fmi3Instance fmi3InstantiateCoSimulation(fmi3String instanceName, fmi3String instantiationToken,
                                         fmi3String resourcePath, fmi3Boolean visible, fmi3Boolean loggingOn,
                                         fmi3Boolean eventModeUsed, fmi3Boolean earlyReturnAllowed,
                                         const fmi3ValueReference requiredIntermediateVariables[],
                                         size_t nRequiredIntermediateVariables,
                                         fmi3InstanceEnvironment instanceEnvironment,
                                         fmi3LogMessageCallback logMessage,
                                         fmi3IntermediateUpdateCallback intermediateUpdate)
{
    (void)resourcePath;
    (void)visible;
    (void)eventModeUsed;
    (void)earlyReturnAllowed;
    (void)requiredIntermediateVariables;
    (void)nRequiredIntermediateVariables;
    (void)intermediateUpdate;
    return instantiate(instanceName, instantiationToken, loggingOn, instanceEnvironment, logMessage, 1);
}

fmi3Instance fmi3InstantiateScheduledExecution(fmi3String instanceName, fmi3String instantiationToken,
                                               fmi3String resourcePath, fmi3Boolean visible, fmi3Boolean loggingOn,
                                               fmi3InstanceEnvironment instanceEnvironment,
                                               fmi3LogMessageCallback logMessage,
                                               fmi3ClockUpdateCallback clockUpdate,
                                               fmi3LockPreemptionCallback lockPreemption,
                                               fmi3UnlockPreemptionCallback unlockPreemption)
{
    (void)instanceName;
    (void)instantiationToken;
    (void)resourcePath;
    (void)visible;
    (void)loggingOn;
    (void)clockUpdate;
    (void)lockPreemption;
    (void)unlockPreemption;
    if (logMessage != NULL) {
        logMessage(instanceEnvironment, fmi3Error, "logStatusError", "Scheduled Execution is not supported");
    }
    return NULL;
}

void fmi3FreeInstance(fmi3Instance c)
{
    if (c == NULL) return;
    hmfmu_core_free(c);
    free(c);
}

fmi3Status fmi3EnterInitializationMode(fmi3Instance c, fmi3Boolean toleranceDefined, fmi3Float64 tolerance,
                                       fmi3Float64 startTime, fmi3Boolean stopTimeDefined, fmi3Float64 stopTime)
{
    (void)toleranceDefined;
    (void)tolerance;
    (void)stopTimeDefined;
    (void)stopTime;
    if (c == NULL) return fmi3Error;
    ((hmfmu *)c)->time = startTime;
    return fmi3OK;
}

fmi3Status fmi3ExitInitializationMode(fmi3Instance c)
{
    hmfmu *core = c;
    if (c == NULL) return fmi3Error;
    if (hmfmu_core_initialise(core) != 0) return fmi3Error;
    core->initialised = 1;
    return fmi3OK;
}

fmi3Status fmi3EnterEventMode(fmi3Instance c) { return c == NULL ? fmi3Error : fmi3OK; }
fmi3Status fmi3Terminate(fmi3Instance c) { return c == NULL ? fmi3Error : fmi3OK; }
fmi3Status fmi3Reset(fmi3Instance c) { return c == NULL ? fmi3Error : status(hmfmu_reset(c)); }

/* ------------------------------------------------------------- get / set */
fmi3Status fmi3GetFloat64(fmi3Instance c, const fmi3ValueReference vr[], size_t nvr, fmi3Float64 values[],
                          size_t nValues)
{
    size_t i;
    if (c == NULL || nValues != nvr || (nvr > 0 && (vr == NULL || values == NULL))) return fmi3Error;
    for (i = 0; i < nvr; ++i) {
        if (vr[i] == HMFMU_VR_TIME) {
            values[i] = ((hmfmu *)c)->time;
        } else if (hmfmu_get_real(c, vr[i], &values[i]) != 0) {
            return fmi3Error;
        }
    }
    return fmi3OK;
}

fmi3Status fmi3SetFloat64(fmi3Instance c, const fmi3ValueReference vr[], size_t nvr, const fmi3Float64 values[],
                          size_t nValues)
{
    size_t i;
    if (c == NULL || nValues != nvr || (nvr > 0 && (vr == NULL || values == NULL))) return fmi3Error;
    for (i = 0; i < nvr; ++i) {
        if (hmfmu_set_real(c, vr[i], values[i]) != 0) return fmi3Error;
    }
    return fmi3OK;
}

fmi3Status fmi3GetInt32(fmi3Instance c, const fmi3ValueReference vr[], size_t nvr, fmi3Int32 values[],
                        size_t nValues)
{
    size_t i;
    if (c == NULL || nValues != nvr || (nvr > 0 && (vr == NULL || values == NULL))) return fmi3Error;
    for (i = 0; i < nvr; ++i) {
        int v;
        if (hmfmu_get_int(c, vr[i], &v) != 0) return fmi3Error;
        values[i] = v;
    }
    return fmi3OK;
}

fmi3Status fmi3SetInt32(fmi3Instance c, const fmi3ValueReference vr[], size_t nvr, const fmi3Int32 values[],
                        size_t nValues)
{
    size_t i;
    if (c == NULL || nValues != nvr || (nvr > 0 && (vr == NULL || values == NULL))) return fmi3Error;
    for (i = 0; i < nvr; ++i) {
        if (hmfmu_set_int(c, vr[i], values[i]) != 0) return fmi3Error;
    }
    return fmi3OK;
}

/* The types this FMU has no variables of: an empty request succeeds, any
 * value reference is an error. */
#define HMFMU_NO_VARIABLES(fn, T, CONST)                                                                      \
    fmi3Status fn(fmi3Instance c, const fmi3ValueReference vr[], size_t nvr, CONST T values[], size_t nValues) \
    {                                                                                                          \
        (void)vr;                                                                                              \
        (void)values;                                                                                          \
        (void)nValues;                                                                                         \
        if (c == NULL) return fmi3Error;                                                                       \
        return nvr == 0 ? fmi3OK : unsupported(c, #fn " (no variables of this type)");                         \
    }
#define HMFMU_NOTHING

HMFMU_NO_VARIABLES(fmi3GetFloat32, fmi3Float32, HMFMU_NOTHING)
HMFMU_NO_VARIABLES(fmi3GetInt8, fmi3Int8, HMFMU_NOTHING)
HMFMU_NO_VARIABLES(fmi3GetUInt8, fmi3UInt8, HMFMU_NOTHING)
HMFMU_NO_VARIABLES(fmi3GetInt16, fmi3Int16, HMFMU_NOTHING)
HMFMU_NO_VARIABLES(fmi3GetUInt16, fmi3UInt16, HMFMU_NOTHING)
HMFMU_NO_VARIABLES(fmi3GetUInt32, fmi3UInt32, HMFMU_NOTHING)
HMFMU_NO_VARIABLES(fmi3GetInt64, fmi3Int64, HMFMU_NOTHING)
HMFMU_NO_VARIABLES(fmi3GetUInt64, fmi3UInt64, HMFMU_NOTHING)
HMFMU_NO_VARIABLES(fmi3GetBoolean, fmi3Boolean, HMFMU_NOTHING)
HMFMU_NO_VARIABLES(fmi3GetString, fmi3String, HMFMU_NOTHING)
HMFMU_NO_VARIABLES(fmi3SetFloat32, fmi3Float32, const)
HMFMU_NO_VARIABLES(fmi3SetInt8, fmi3Int8, const)
HMFMU_NO_VARIABLES(fmi3SetUInt8, fmi3UInt8, const)
HMFMU_NO_VARIABLES(fmi3SetInt16, fmi3Int16, const)
HMFMU_NO_VARIABLES(fmi3SetUInt16, fmi3UInt16, const)
HMFMU_NO_VARIABLES(fmi3SetUInt32, fmi3UInt32, const)
HMFMU_NO_VARIABLES(fmi3SetInt64, fmi3Int64, const)
HMFMU_NO_VARIABLES(fmi3SetUInt64, fmi3UInt64, const)
HMFMU_NO_VARIABLES(fmi3SetBoolean, fmi3Boolean, const)
HMFMU_NO_VARIABLES(fmi3SetString, fmi3String, const)

fmi3Status fmi3GetBinary(fmi3Instance c, const fmi3ValueReference vr[], size_t nvr, size_t valueSizes[],
                         fmi3Binary values[], size_t nValues)
{
    (void)vr;
    (void)valueSizes;
    (void)values;
    (void)nValues;
    return c != NULL && nvr == 0 ? fmi3OK : unsupported(c, "fmi3GetBinary");
}

fmi3Status fmi3SetBinary(fmi3Instance c, const fmi3ValueReference vr[], size_t nvr, const size_t valueSizes[],
                         const fmi3Binary values[], size_t nValues)
{
    (void)vr;
    (void)valueSizes;
    (void)values;
    (void)nValues;
    return c != NULL && nvr == 0 ? fmi3OK : unsupported(c, "fmi3SetBinary");
}

fmi3Status fmi3GetClock(fmi3Instance c, const fmi3ValueReference vr[], size_t nvr, fmi3Clock values[])
{
    (void)vr;
    (void)values;
    return c != NULL && nvr == 0 ? fmi3OK : unsupported(c, "fmi3GetClock");
}

fmi3Status fmi3SetClock(fmi3Instance c, const fmi3ValueReference vr[], size_t nvr, const fmi3Clock values[])
{
    (void)vr;
    (void)values;
    return c != NULL && nvr == 0 ? fmi3OK : unsupported(c, "fmi3SetClock");
}

/* ------------------------------------------------------------- unsupported */
fmi3Status fmi3GetNumberOfVariableDependencies(fmi3Instance c, fmi3ValueReference v, size_t *n)
{
    (void)v;
    (void)n;
    return unsupported(c, "fmi3GetNumberOfVariableDependencies");
}

fmi3Status fmi3GetVariableDependencies(fmi3Instance c, fmi3ValueReference dependent, size_t eiDependent[],
                                       fmi3ValueReference independents[], size_t eiIndependents[],
                                       fmi3DependencyKind kinds[], size_t n)
{
    (void)dependent;
    (void)eiDependent;
    (void)independents;
    (void)eiIndependents;
    (void)kinds;
    (void)n;
    return unsupported(c, "fmi3GetVariableDependencies");
}

fmi3Status fmi3GetFMUState(fmi3Instance c, fmi3FMUState *s)
{
    (void)s;
    return unsupported(c, "fmi3GetFMUState");
}
fmi3Status fmi3SetFMUState(fmi3Instance c, fmi3FMUState s)
{
    (void)s;
    return unsupported(c, "fmi3SetFMUState");
}
fmi3Status fmi3FreeFMUState(fmi3Instance c, fmi3FMUState *s)
{
    (void)s;
    return unsupported(c, "fmi3FreeFMUState");
}
fmi3Status fmi3SerializedFMUStateSize(fmi3Instance c, fmi3FMUState s, size_t *size)
{
    (void)s;
    (void)size;
    return unsupported(c, "fmi3SerializedFMUStateSize");
}
fmi3Status fmi3SerializeFMUState(fmi3Instance c, fmi3FMUState s, fmi3Byte b[], size_t size)
{
    (void)s;
    (void)b;
    (void)size;
    return unsupported(c, "fmi3SerializeFMUState");
}
fmi3Status fmi3DeserializeFMUState(fmi3Instance c, const fmi3Byte b[], size_t size, fmi3FMUState *s)
{
    (void)s;
    (void)b;
    (void)size;
    return unsupported(c, "fmi3DeserializeFMUState");
}

fmi3Status fmi3GetDirectionalDerivative(fmi3Instance c, const fmi3ValueReference u[], size_t nu,
                                        const fmi3ValueReference k[], size_t nk, const fmi3Float64 seed[],
                                        size_t nseed, fmi3Float64 sens[], size_t nsens)
{
    (void)u;
    (void)nu;
    (void)k;
    (void)nk;
    (void)seed;
    (void)nseed;
    (void)sens;
    (void)nsens;
    return unsupported(c, "fmi3GetDirectionalDerivative");
}

fmi3Status fmi3GetAdjointDerivative(fmi3Instance c, const fmi3ValueReference u[], size_t nu,
                                    const fmi3ValueReference k[], size_t nk, const fmi3Float64 seed[], size_t nseed,
                                    fmi3Float64 sens[], size_t nsens)
{
    (void)u;
    (void)nu;
    (void)k;
    (void)nk;
    (void)seed;
    (void)nseed;
    (void)sens;
    (void)nsens;
    return unsupported(c, "fmi3GetAdjointDerivative");
}

fmi3Status fmi3EnterConfigurationMode(fmi3Instance c) { return unsupported(c, "fmi3EnterConfigurationMode"); }
fmi3Status fmi3ExitConfigurationMode(fmi3Instance c) { return unsupported(c, "fmi3ExitConfigurationMode"); }

fmi3Status fmi3GetIntervalDecimal(fmi3Instance c, const fmi3ValueReference vr[], size_t n, fmi3Float64 iv[],
                                  fmi3IntervalQualifier q[])
{
    (void)vr;
    (void)n;
    (void)iv;
    (void)q;
    return unsupported(c, "fmi3GetIntervalDecimal");
}
fmi3Status fmi3GetIntervalFraction(fmi3Instance c, const fmi3ValueReference vr[], size_t n, fmi3UInt64 counters[],
                                   fmi3UInt64 resolutions[], fmi3IntervalQualifier q[])
{
    (void)vr;
    (void)n;
    (void)counters;
    (void)resolutions;
    (void)q;
    return unsupported(c, "fmi3GetIntervalFraction");
}
fmi3Status fmi3GetShiftDecimal(fmi3Instance c, const fmi3ValueReference vr[], size_t n, fmi3Float64 shifts[])
{
    (void)vr;
    (void)n;
    (void)shifts;
    return unsupported(c, "fmi3GetShiftDecimal");
}
fmi3Status fmi3GetShiftFraction(fmi3Instance c, const fmi3ValueReference vr[], size_t n, fmi3UInt64 counters[],
                                fmi3UInt64 resolutions[])
{
    (void)vr;
    (void)n;
    (void)counters;
    (void)resolutions;
    return unsupported(c, "fmi3GetShiftFraction");
}
fmi3Status fmi3SetIntervalDecimal(fmi3Instance c, const fmi3ValueReference vr[], size_t n, const fmi3Float64 iv[])
{
    (void)vr;
    (void)n;
    (void)iv;
    return unsupported(c, "fmi3SetIntervalDecimal");
}
fmi3Status fmi3SetIntervalFraction(fmi3Instance c, const fmi3ValueReference vr[], size_t n,
                                   const fmi3UInt64 counters[], const fmi3UInt64 resolutions[])
{
    (void)vr;
    (void)n;
    (void)counters;
    (void)resolutions;
    return unsupported(c, "fmi3SetIntervalFraction");
}
fmi3Status fmi3SetShiftDecimal(fmi3Instance c, const fmi3ValueReference vr[], size_t n, const fmi3Float64 shifts[])
{
    (void)vr;
    (void)n;
    (void)shifts;
    return unsupported(c, "fmi3SetShiftDecimal");
}
fmi3Status fmi3SetShiftFraction(fmi3Instance c, const fmi3ValueReference vr[], size_t n,
                                const fmi3UInt64 counters[], const fmi3UInt64 resolutions[])
{
    (void)vr;
    (void)n;
    (void)counters;
    (void)resolutions;
    return unsupported(c, "fmi3SetShiftFraction");
}

fmi3Status fmi3EvaluateDiscreteStates(fmi3Instance c) { return c == NULL ? fmi3Error : fmi3OK; }

fmi3Status fmi3UpdateDiscreteStates(fmi3Instance c, fmi3Boolean *discreteStatesNeedUpdate,
                                    fmi3Boolean *terminateSimulation, fmi3Boolean *nominalsChanged,
                                    fmi3Boolean *valuesChanged, fmi3Boolean *nextEventTimeDefined,
                                    fmi3Float64 *nextEventTime)
{
    if (c == NULL) return fmi3Error;
    if (discreteStatesNeedUpdate) *discreteStatesNeedUpdate = fmi3False;
    if (terminateSimulation) *terminateSimulation = fmi3False;
    if (nominalsChanged) *nominalsChanged = fmi3False;
    if (valuesChanged) *valuesChanged = fmi3False;
    if (nextEventTimeDefined) *nextEventTimeDefined = fmi3False;
    if (nextEventTime) *nextEventTime = 0.0;
    return fmi3OK;
}

/* ------------------------------------------------------------- Model Exchange */
fmi3Status fmi3EnterContinuousTimeMode(fmi3Instance c) { return c == NULL ? fmi3Error : fmi3OK; }

fmi3Status fmi3CompletedIntegratorStep(fmi3Instance c, fmi3Boolean noSetPrior, fmi3Boolean *enterEventMode,
                                       fmi3Boolean *terminateSimulation)
{
    (void)noSetPrior;
    if (c == NULL) return fmi3Error;
    if (enterEventMode) *enterEventMode = fmi3False;
    if (terminateSimulation) *terminateSimulation = fmi3False;
    return fmi3OK;
}

fmi3Status fmi3SetTime(fmi3Instance c, fmi3Float64 time)
{
    if (c == NULL) return fmi3Error;
    ((hmfmu *)c)->time = time;
    return fmi3OK;
}

fmi3Status fmi3SetContinuousStates(fmi3Instance c, const fmi3Float64 x[], size_t nx)
{
#if HMFMU_NSTATES > 0
    size_t i;
    if (c == NULL || x == NULL || nx != HMFMU_NSTATES) return fmi3Error;
    for (i = 0; i < nx; ++i) {
        if (hmfmu_set_real(c, hmfmu_state_vr[i], x[i]) != 0) return fmi3Error;
    }
    return fmi3OK;
#else
    (void)x;
    return c != NULL && nx == 0 ? fmi3OK : fmi3Error;
#endif
}

fmi3Status fmi3GetContinuousStateDerivatives(fmi3Instance c, fmi3Float64 derivatives[], size_t nx)
{
#if HMFMU_NSTATES > 0
    size_t i;
    if (c == NULL || derivatives == NULL || nx != HMFMU_NSTATES) return fmi3Error;
    for (i = 0; i < nx; ++i) {
        if (hmfmu_get_real(c, hmfmu_derivative_vr[i], &derivatives[i]) != 0) return fmi3Error;
    }
    return fmi3OK;
#else
    (void)derivatives;
    return c != NULL && nx == 0 ? fmi3OK : fmi3Error;
#endif
}

fmi3Status fmi3GetEventIndicators(fmi3Instance c, fmi3Float64 ei[], size_t n)
{
    (void)ei;
    return c != NULL && n == 0 ? fmi3OK : fmi3Error;
}

fmi3Status fmi3GetContinuousStates(fmi3Instance c, fmi3Float64 x[], size_t nx)
{
#if HMFMU_NSTATES > 0
    size_t i;
    if (c == NULL || x == NULL || nx != HMFMU_NSTATES) return fmi3Error;
    for (i = 0; i < nx; ++i) x[i] = ((hmfmu *)c)->r[hmfmu_state_vr[i]];
    return fmi3OK;
#else
    (void)x;
    return c != NULL && nx == 0 ? fmi3OK : fmi3Error;
#endif
}

fmi3Status fmi3GetNominalsOfContinuousStates(fmi3Instance c, fmi3Float64 nominals[], size_t nx)
{
    size_t i;
    if (c == NULL || (nx > 0 && nominals == NULL)) return fmi3Error;
    for (i = 0; i < nx; ++i) nominals[i] = 1.0;
    return fmi3OK;
}

fmi3Status fmi3GetNumberOfEventIndicators(fmi3Instance c, size_t *n)
{
    if (c == NULL || n == NULL) return fmi3Error;
    *n = 0;
    return fmi3OK;
}

fmi3Status fmi3GetNumberOfContinuousStates(fmi3Instance c, size_t *n)
{
    if (c == NULL || n == NULL) return fmi3Error;
    *n = HMFMU_NSTATES;
    return fmi3OK;
}

/* ------------------------------------------------------------- Co-Simulation */
fmi3Status fmi3EnterStepMode(fmi3Instance c) { return c == NULL ? fmi3Error : fmi3OK; }

fmi3Status fmi3GetOutputDerivatives(fmi3Instance c, const fmi3ValueReference vr[], size_t nvr,
                                    const fmi3Int32 orders[], fmi3Float64 values[], size_t nValues)
{
    (void)vr;
    (void)nvr;
    (void)orders;
    (void)values;
    (void)nValues;
    return unsupported(c, "fmi3GetOutputDerivatives");
}

fmi3Status fmi3DoStep(fmi3Instance c, fmi3Float64 t, fmi3Float64 h, fmi3Boolean noSetPrior,
                      fmi3Boolean *eventHandlingNeeded, fmi3Boolean *terminateSimulation, fmi3Boolean *earlyReturn,
                      fmi3Float64 *lastSuccessfulTime)
{
    hmfmu *core = c;
    int r;
    (void)noSetPrior;
    if (c == NULL) return fmi3Error;
    if (eventHandlingNeeded) *eventHandlingNeeded = fmi3False;
    if (terminateSimulation) *terminateSimulation = fmi3False;
    if (earlyReturn) *earlyReturn = fmi3False;
    if (!core->initialised) {
        hmfmu_log(core, 1, "fmi3DoStep before initialisation");
        return fmi3Error;
    }
    core->time = t;
    r = hmfmu_core_step(core, h);
    if (lastSuccessfulTime) *lastSuccessfulTime = core->time;
    return status(r);
}

fmi3Status fmi3ActivateModelPartition(fmi3Instance c, fmi3ValueReference clockReference, fmi3Float64 activationTime)
{
    (void)clockReference;
    (void)activationTime;
    return unsupported(c, "fmi3ActivateModelPartition");
}
