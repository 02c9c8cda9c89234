/* FMI 2.0 co-simulation over the loop that emr generates for a graph (emr/fmu.py).
 *
 * The model header (model.h, written by emr/fmu.py) defines the sizes of the arrays of
 * the generated loop, the tables of value references and the two calls into the
 * translation unit of the C emitter: EMR_LOOP (the time loop from step k_start to
 * k_end) and EMR_EVAL (one evaluation at the current state).  Nothing here allocates
 * but the instance itself, through the importer's callbacks.
 *
 * fmi2DoStep integrates a communication step of a whole number of internal steps
 * (within 1e-9 of a step) and refuses any other one with fmi2Error and a logged
 * message.  Over a communication step the inputs hold the values last set: each input
 * is a table of one sample, which the loop holds for all time.
 */
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <string.h>

#include "fmi2Functions.h"
#include "model.h"

/* the sizes as variables: a loop up to a size of 0 is no comparison with a constant 0
   (-Wtype-limits) */
static const size_t N_X = EMR_NX, N_V = EMR_NV, N_I = EMR_NI, N_B = EMR_NB, N_P = EMR_NP, N_TAB = EMR_NTAB;

typedef enum { ST_INSTANTIATED, ST_INIT, ST_STEP, ST_TERMINATED, ST_ERROR } Phase;

typedef struct {
    fmi2CallbackFunctions cb;
    char name[128];
    int logging;
    Phase phase;
    double t0;          /* time of step 0 [s] */
    int64_t k;          /* the current step: the FMU's time is t0 + k dt */
    int stale;          /* an input or a parameter changed since the last evaluation */
    double x[EMR_NT > 0 ? EMR_NT : 1];
    double dx[EMR_NT > 0 ? EMR_NT : 1];
    double v[EMR_NV > 0 ? EMR_NV : 1];
    double work[6 * EMR_NW];
    double log[2 * EMR_NCOL];
    double input_times[EMR_NTAB];
    double input_values[EMR_NTAB];
    int64_t input_offsets[EMR_NI > 0 ? EMR_NI : 1];
    int64_t input_counts[EMR_NI > 0 ? EMR_NI : 1];
    int64_t input_cursors[EMR_NI > 0 ? EMR_NI : 1];
    int64_t sample_steps[EMR_NB > 0 ? EMR_NB : 1];
    EMR_DUE_T due[EMR_NB > 0 ? EMR_NB : 1];
    EMR_PARAMS_T params;
    double pvalues[EMR_NP > 0 ? EMR_NP : 1];   /* the scalar parameters, by their index in EMR_PARAM_VR */
} Instance;

static void say(Instance *c, fmi2Status status, const char *category, const char *fmt, ...) {
    char msg[512], text[1024];
    size_t i, j = 0;
    va_list ap;
    if (!c->cb.logger || (status == fmi2OK && !c->logging)) return;
    va_start(ap, fmt);
    vsnprintf(msg, sizeof msg, fmt, ap);
    va_end(ap);
    /* the message is the format itself (an importer may read it without its arguments):
       a percent sign is doubled */
    for (i = 0; msg[i] && j + 2 < sizeof text; ++i) {
        if (msg[i] == '%') text[j++] = '%';
        text[j++] = msg[i];
    }
    text[j] = '\0';
    c->cb.logger(c->cb.componentEnvironment, c->name, status, category, text);
}

/* where a value reference lives: 0 x, 1 v, 2 a parameter; -1 unknown */
static int locate(fmi2ValueReference vr, size_t *index) {
    if (vr < (fmi2ValueReference)EMR_NT) { *index = vr; return 0; }
    if (vr < (fmi2ValueReference)(EMR_NT + EMR_NV)) { *index = vr - EMR_NT; return 1; }
    {
        size_t p;
        for (p = 0; p < N_P; ++p)
            if (EMR_PARAM_VR[p] == vr) { *index = p; return 2; }
    }
    return -1;
}

static void load_params(Instance *c) {
    size_t p;
    for (p = 0; p < N_P; ++p) EMR_SET_PARAM(&c->params, p, c->pvalues[p]);
}

static void start(Instance *c) {
    size_t i;
    memset(c->x, 0, sizeof c->x);
    memset(c->v, 0, sizeof c->v);
    memset(c->dx, 0, sizeof c->dx);
    memset(c->work, 0, sizeof c->work);
    for (i = 0; i < N_X; ++i) c->x[i] = EMR_X0[i];
    for (i = 0; i < N_V; ++i) c->v[i] = EMR_V0[i];
    /* every input follows its default table (a constant: one sample) until it is set */
    for (i = 0; i < N_TAB; ++i) {
        c->input_times[i] = EMR_TABLE_T[i];
        c->input_values[i] = EMR_TABLE_V[i];
    }
    for (i = 0; i < N_I; ++i) {
        c->input_offsets[i] = EMR_TABLE_OFF[i];
        c->input_counts[i] = EMR_TABLE_CNT[i];
        c->input_cursors[i] = 0;
        c->v[EMR_INPUT_V[i]] = EMR_INPUT_START[i];
    }
    for (i = 0; i < N_B; ++i) { c->sample_steps[i] = EMR_SAMPLE_STEPS[i]; c->due[i] = 0; }
    if (EMR_NB == 0) { c->sample_steps[0] = 1; c->due[0] = 0; }
    EMR_PARAMS_DEFAULT(&c->params);
    for (i = 0; i < N_P; ++i) c->pvalues[i] = EMR_PARAM_START[i];
    c->k = 0;
    c->t0 = 0.0;
    c->stale = 1;
}

static void evaluate(Instance *c) {
    if (!c->stale) return;
    load_params(c);
    EMR_EVAL(c, c->t0 + (double)c->k * EMR_DT);
    c->stale = 0;
}

fmi2Component fmi2Instantiate(fmi2String instanceName, fmi2Type fmuType, fmi2String fmuGUID,
                              fmi2String fmuResourceLocation, const fmi2CallbackFunctions *functions,
                              fmi2Boolean visible, fmi2Boolean loggingOn) {
    Instance *c;
    (void)fmuResourceLocation;
    (void)visible;
    if (!functions || !functions->allocateMemory) return NULL;
    if (fmuType != fmi2CoSimulation) {
        if (functions->logger)
            functions->logger(functions->componentEnvironment, instanceName, fmi2Error, "error",
                              "this FMU is a co-simulation FMU only");
        return NULL;
    }
    if (!fmuGUID || strcmp(fmuGUID, EMR_GUID) != 0) {
        if (functions->logger)
            functions->logger(functions->componentEnvironment, instanceName, fmi2Error, "error",
                              "GUID %s is not this FMU's %s", fmuGUID ? fmuGUID : "(none)", EMR_GUID);
        return NULL;
    }
    c = (Instance *)functions->allocateMemory(1, sizeof(Instance));
    if (!c) return NULL;
    c->cb = *functions;
    strncpy(c->name, instanceName ? instanceName : "emr", sizeof c->name - 1);
    c->name[sizeof c->name - 1] = '\0';
    c->logging = loggingOn ? 1 : 0;
    c->phase = ST_INSTANTIATED;
    start(c);
    return c;
}

void fmi2FreeInstance(fmi2Component comp) {
    Instance *c = (Instance *)comp;
    if (c) c->cb.freeMemory(c);
}

const char *fmi2GetTypesPlatform(void) { return fmi2TypesPlatform; }
const char *fmi2GetVersion(void) { return fmi2Version; }

fmi2Status fmi2SetDebugLogging(fmi2Component comp, fmi2Boolean loggingOn, size_t n, const fmi2String cats[]) {
    (void)n;
    (void)cats;
    ((Instance *)comp)->logging = loggingOn ? 1 : 0;
    return fmi2OK;
}

fmi2Status fmi2SetupExperiment(fmi2Component comp, fmi2Boolean toleranceDefined, fmi2Real tolerance,
                               fmi2Real startTime, fmi2Boolean stopTimeDefined, fmi2Real stopTime) {
    Instance *c = (Instance *)comp;
    (void)toleranceDefined;
    (void)tolerance;
    (void)stopTimeDefined;
    (void)stopTime;
    if (c->phase != ST_INSTANTIATED) {
        say(c, fmi2Error, "error", "fmi2SetupExperiment is called after the initialization");
        return fmi2Error;
    }
    c->t0 = startTime;
    return fmi2OK;
}

fmi2Status fmi2EnterInitializationMode(fmi2Component comp) {
    Instance *c = (Instance *)comp;
    if (c->phase != ST_INSTANTIATED) {
        say(c, fmi2Error, "error", "fmi2EnterInitializationMode: the instance is not just instantiated or reset");
        return fmi2Error;
    }
    c->phase = ST_INIT;
    return fmi2OK;
}

fmi2Status fmi2ExitInitializationMode(fmi2Component comp) {
    Instance *c = (Instance *)comp;
    size_t p;
    if (c->phase != ST_INIT) {
        say(c, fmi2Error, "error", "fmi2ExitInitializationMode outside the initialization mode");
        return fmi2Error;
    }
    /* the parameters that set an initial state (an inductor's initial current) */
    for (p = 0; p < N_P; ++p)
        if (EMR_PARAM_STATE[p] >= 0) c->x[EMR_PARAM_STATE[p]] = c->pvalues[p];
    c->phase = ST_STEP;
    c->stale = 1;
    evaluate(c);
    return fmi2OK;
}

fmi2Status fmi2Terminate(fmi2Component comp) {
    ((Instance *)comp)->phase = ST_TERMINATED;
    return fmi2OK;
}

fmi2Status fmi2Reset(fmi2Component comp) {
    Instance *c = (Instance *)comp;
    start(c);
    c->phase = ST_INSTANTIATED;
    return fmi2OK;
}

fmi2Status fmi2GetReal(fmi2Component comp, const fmi2ValueReference vr[], size_t nvr, fmi2Real value[]) {
    Instance *c = (Instance *)comp;
    size_t i, at;
    if (c->phase == ST_STEP) evaluate(c);
    for (i = 0; i < nvr; ++i) {
        switch (locate(vr[i], &at)) {
        case 0: value[i] = c->x[at]; break;
        case 1: value[i] = c->v[at]; break;
        case 2: value[i] = c->pvalues[at]; break;
        default:
            say(c, fmi2Error, "error", "fmi2GetReal: no variable has value reference %u", (unsigned)vr[i]);
            return fmi2Error;
        }
    }
    return fmi2OK;
}

fmi2Status fmi2SetReal(fmi2Component comp, const fmi2ValueReference vr[], size_t nvr, const fmi2Real value[]) {
    Instance *c = (Instance *)comp;
    size_t i, at, j;
    for (i = 0; i < nvr; ++i) {
        int where = locate(vr[i], &at);
        int input = -1;
        if (where == 1)
            for (j = 0; j < N_I; ++j)
                if ((size_t)EMR_INPUT_V[j] == at) input = (int)j;
        if (where == 1 && input >= 0) {
            /* from now on the input is the value set: a table of one sample */
            c->input_values[c->input_offsets[input]] = value[i];
            c->input_counts[input] = 1;
            c->input_cursors[input] = 0;
            c->v[at] = value[i];
        } else if (where == 2 && EMR_PARAM_SETTABLE[at]
                   && (EMR_PARAM_STATE[at] < 0 || c->phase == ST_INSTANTIATED || c->phase == ST_INIT)) {
            c->pvalues[at] = value[i];
        } else {
            say(c, fmi2Error, "error", "fmi2SetReal: value reference %u is not an input or a parameter that "
                "can be set now", (unsigned)vr[i]);
            return fmi2Error;
        }
        c->stale = 1;
    }
    return fmi2OK;
}

fmi2Status fmi2DoStep(fmi2Component comp, fmi2Real currentCommunicationPoint, fmi2Real communicationStepSize,
                      fmi2Boolean noSetFMUStatePriorToCurrentPoint) {
    Instance *c = (Instance *)comp;
    double now = c->t0 + (double)c->k * EMR_DT, steps;
    int64_t n, k_end, k_out = 0;
    int status = 0;
    (void)noSetFMUStatePriorToCurrentPoint;
    if (c->phase != ST_STEP) {
        say(c, fmi2Error, "error", "fmi2DoStep outside the step mode (initialize first)");
        return fmi2Error;
    }
    steps = communicationStepSize / EMR_DT;
    n = (int64_t)floor(steps + 0.5);
    if (!(communicationStepSize > 0.0) || n < 1 || fabs(steps - (double)n) > 1e-9 * (steps > 1.0 ? steps : 1.0)) {
        say(c, fmi2Error, "error", "fmi2DoStep: communication step %.17g s is not a whole number of the "
            "internal step %.17g s (%.17g steps)", communicationStepSize, EMR_DT, steps);
        return fmi2Error;
    }
    if (fabs(currentCommunicationPoint - now) > 1e-9 * (fabs(now) > EMR_DT ? fabs(now) : EMR_DT)) {
        say(c, fmi2Error, "error", "fmi2DoStep: communication point %.17g s is not the FMU's time %.17g s",
            currentCommunicationPoint, now);
        return fmi2Error;
    }
    load_params(c);
    k_end = c->k + n;
    EMR_LOOP(c, c->k, k_end, status, k_out);
    c->k = k_out;
    c->stale = 0;
    if (status) {
        size_t i;
        for (i = 0; i < N_X; ++i)
            if (!isfinite(c->x[i])) break;
        say(c, fmi2Error, "error", "the state %s is not finite at t = %.17g s",
            i < N_X ? EMR_STATE_NAMES[i] : "(none)", c->t0 + (double)k_out * EMR_DT);
        c->phase = ST_ERROR;
        return fmi2Error;
    }
    return fmi2OK;
}

/* ---- what a co-simulation FMU of reals does not have ------------------------------------ */

static fmi2Status refuse(fmi2Component comp, const char *what) {
    say((Instance *)comp, fmi2Error, "error", "%s is not supported by this FMU", what);
    return fmi2Error;
}

fmi2Status fmi2GetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2Integer v[]) {
    (void)vr; (void)v; return n ? refuse(c, "fmi2GetInteger") : fmi2OK;
}
fmi2Status fmi2GetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2Boolean v[]) {
    (void)vr; (void)v; return n ? refuse(c, "fmi2GetBoolean") : fmi2OK;
}
fmi2Status fmi2GetString(fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2String v[]) {
    (void)vr; (void)v; return n ? refuse(c, "fmi2GetString") : fmi2OK;
}
fmi2Status fmi2SetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2Integer v[]) {
    (void)vr; (void)v; return n ? refuse(c, "fmi2SetInteger") : fmi2OK;
}
fmi2Status fmi2SetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2Boolean v[]) {
    (void)vr; (void)v; return n ? refuse(c, "fmi2SetBoolean") : fmi2OK;
}
fmi2Status fmi2SetString(fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2String v[]) {
    (void)vr; (void)v; return n ? refuse(c, "fmi2SetString") : fmi2OK;
}
fmi2Status fmi2GetFMUstate(fmi2Component c, fmi2FMUstate *s) { (void)s; return refuse(c, "fmi2GetFMUstate"); }
fmi2Status fmi2SetFMUstate(fmi2Component c, fmi2FMUstate s) { (void)s; return refuse(c, "fmi2SetFMUstate"); }
fmi2Status fmi2FreeFMUstate(fmi2Component c, fmi2FMUstate *s) { (void)s; return refuse(c, "fmi2FreeFMUstate"); }
fmi2Status fmi2SerializedFMUstateSize(fmi2Component c, fmi2FMUstate s, size_t *n) {
    (void)s; (void)n; return refuse(c, "fmi2SerializedFMUstateSize");
}
fmi2Status fmi2SerializeFMUstate(fmi2Component c, fmi2FMUstate s, fmi2Byte b[], size_t n) {
    (void)s; (void)b; (void)n; return refuse(c, "fmi2SerializeFMUstate");
}
fmi2Status fmi2DeSerializeFMUstate(fmi2Component c, const fmi2Byte b[], size_t n, fmi2FMUstate *s) {
    (void)b; (void)n; (void)s; return refuse(c, "fmi2DeSerializeFMUstate");
}
fmi2Status fmi2GetDirectionalDerivative(fmi2Component c, const fmi2ValueReference u[], size_t nu,
                                        const fmi2ValueReference z[], size_t nz, const fmi2Real dv[],
                                        fmi2Real dz[]) {
    (void)u; (void)nu; (void)z; (void)nz; (void)dv; (void)dz;
    return refuse(c, "fmi2GetDirectionalDerivative");
}
fmi2Status fmi2SetRealInputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t n,
                                       const fmi2Integer order[], const fmi2Real value[]) {
    (void)vr; (void)n; (void)order; (void)value; return refuse(c, "fmi2SetRealInputDerivatives");
}
fmi2Status fmi2GetRealOutputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t n,
                                        const fmi2Integer order[], fmi2Real value[]) {
    (void)vr; (void)n; (void)order; (void)value; return refuse(c, "fmi2GetRealOutputDerivatives");
}
fmi2Status fmi2CancelStep(fmi2Component c) { return refuse(c, "fmi2CancelStep"); }
fmi2Status fmi2GetStatus(fmi2Component c, const fmi2StatusKind s, fmi2Status *v) {
    (void)s; (void)v; return refuse(c, "fmi2GetStatus");
}
fmi2Status fmi2GetRealStatus(fmi2Component c, const fmi2StatusKind s, fmi2Real *v) {
    (void)s; (void)v; return refuse(c, "fmi2GetRealStatus");
}
fmi2Status fmi2GetIntegerStatus(fmi2Component c, const fmi2StatusKind s, fmi2Integer *v) {
    (void)s; (void)v; return refuse(c, "fmi2GetIntegerStatus");
}
fmi2Status fmi2GetBooleanStatus(fmi2Component c, const fmi2StatusKind s, fmi2Boolean *v) {
    (void)s; (void)v; return refuse(c, "fmi2GetBooleanStatus");
}
fmi2Status fmi2GetStringStatus(fmi2Component c, const fmi2StatusKind s, fmi2String *v) {
    (void)s; (void)v; return refuse(c, "fmi2GetStringStatus");
}
