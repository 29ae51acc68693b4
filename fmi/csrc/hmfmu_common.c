/*
 * The slot checks and the logging both FMI layers share (hmfmu.h).
 */
#include "hmfmu.h"

#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <string.h>

void hmfmu_log(const hmfmu *c, int is_error, const char *fmt, ...)
{
    char msg[1024];
    va_list ap;
    if (c == NULL || c->log == NULL || (!is_error && !c->log_on)) return;
    va_start(ap, fmt);
    vsnprintf(msg, sizeof msg, fmt, ap);
    va_end(ap);
    c->log(c->log_env, c->name, is_error, msg);
}

static void invalidate(hmfmu *c)
{
    c->outputs_current = 0;
    c->derivatives_current = 0;
}

int hmfmu_set_real(hmfmu *c, unsigned vr, double value)
{
    int kind;
    if (vr >= HMFMU_NREAL) {
        hmfmu_log(c, 1, "value reference %u is not a Float64 variable of this FMU", vr);
        return -1;
    }
    kind = hmfmu_real_kind[vr];
    /* Refused here rather than inside the library so that the log names the
     * variable; the library would refuse it at the next evaluation anyway. */
    if (!isfinite(value)) {
        hmfmu_log(c, 1, "%s: refused the non-finite value %g", hmfmu_real_names[vr], value);
        return -1;
    }
    if (kind == HMFMU_OUTPUT || kind == HMFMU_DERIVATIVE) {
        hmfmu_log(c, 1, "%s is computed by the FMU and cannot be set", hmfmu_real_names[vr]);
        return -1;
    }
    if (kind == HMFMU_PARAMETER && c->initialised) {
        hmfmu_log(c, 1, "%s is a fixed parameter: set it before initialisation", hmfmu_real_names[vr]);
        return -1;
    }
    c->r[vr] = value;
    if (kind == HMFMU_PARAMETER) c->model_ready = 0;
    invalidate(c);
    return 0;
}

int hmfmu_get_real(hmfmu *c, unsigned vr, double *value)
{
    int kind;
    if (vr >= HMFMU_NREAL) {
        hmfmu_log(c, 1, "value reference %u is not a Float64 variable of this FMU", vr);
        return -1;
    }
    kind = hmfmu_real_kind[vr];
    if (kind == HMFMU_OUTPUT && !c->outputs_current && hmfmu_core_outputs(c) != 0) return -1;
    if (kind == HMFMU_DERIVATIVE && !c->derivatives_current && hmfmu_core_derivatives(c) != 0) return -1;
    *value = c->r[vr];
    return 0;
}

int hmfmu_set_int(hmfmu *c, unsigned vr, int value)
{
    if (vr < HMFMU_NREAL || vr >= HMFMU_NREAL + HMFMU_NINT) {
        hmfmu_log(c, 1, "value reference %u is not an integer variable of this FMU", vr);
        return -1;
    }
    if (c->initialised) {
        hmfmu_log(c, 1, "%s is a fixed parameter: set it before initialisation", hmfmu_int_names[vr - HMFMU_NREAL]);
        return -1;
    }
    c->iv[vr - HMFMU_NREAL] = value;
    c->model_ready = 0;
    invalidate(c);
    return 0;
}

int hmfmu_get_int(hmfmu *c, unsigned vr, int *value)
{
    if (vr < HMFMU_NREAL || vr >= HMFMU_NREAL + HMFMU_NINT) {
        hmfmu_log(c, 1, "value reference %u is not an integer variable of this FMU", vr);
        return -1;
    }
    *value = c->iv[vr - HMFMU_NREAL];
    return 0;
}

int hmfmu_reset(hmfmu *c)
{
    memcpy(c->r, hmfmu_real_start, sizeof c->r);
    memcpy(c->iv, hmfmu_int_start, sizeof c->iv);
    c->time = 0.0;
    c->initialised = 0;
    c->model_ready = 0;
    invalidate(c);
    return 0;
}

int hmfmu_prepare_model(hmfmu *c)
{
    const int mode = c->iv[HMFMU_IV_MODE];
    double trial[HMPLANT_NP];
    int i, st, named = 0;
    if (c->model_ready) return 0;
    st = HMPLANT_MODEL_INIT(&c->model, c->r + HMFMU_VR_P, mode);
    if (st == HMPLANT_OK) {
        c->model_ready = 1;
        return 0;
    }
    if (st == HMPLANT_ERR_INVALID_MODE) {
        hmfmu_log(c, 1, "%s = %d refused: %s", hmfmu_int_names[HMFMU_IV_MODE], mode, HMPLANT_STATUS_MESSAGE(st));
        return -1;
    }
    /* The library says only that some parameter breaks its rules.  The start
     * values pass them (hmgen checked them when it wrote the FMU), so each
     * value tried alone among them shows which ones the library refuses, by
     * the library's own rules. */
    for (i = 0; i < HMPLANT_NP; ++i) {
        HMPLANT_MODEL scratch;
        if (c->r[HMFMU_VR_P + i] == hmfmu_real_start[HMFMU_VR_P + i]) continue;
        memcpy(trial, hmfmu_real_start + HMFMU_VR_P, sizeof trial);
        trial[i] = c->r[HMFMU_VR_P + i];
        if (HMPLANT_MODEL_INIT(&scratch, trial, mode) == HMPLANT_ERR_INVALID_PARAMETERS) {
            hmfmu_log(c, 1, "parameter %s = %g refused: %s", hmfmu_real_names[HMFMU_VR_P + i],
                      c->r[HMFMU_VR_P + i], HMPLANT_STATUS_MESSAGE(st));
            named = 1;
        }
    }
    if (!named) hmfmu_log(c, 1, "parameters refused together: %s", HMPLANT_STATUS_MESSAGE(st));
    return -1;
}
