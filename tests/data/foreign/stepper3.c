/* A foreign-style FMI 3.0 co-simulation FMU written directly against the standard's headers (no rths runtime),
 * built at test time by tests/test_fmi3.py with its modelDescription.xml (stepper3.xml): a first-order lag with
 * a fixed internal step, Float64, Int32 and Boolean inputs and outputs, parameters of each type (Float64,
 * Int32 through the input mode, UInt8, Boolean, String), an output that turns NaN at `nan_at`, output
 * derivatives, and an end by terminateSimulation at `stop_at` (the step that asks is not done).
 *   x' = enable ? (u - x + mode) : 0 (explicit Euler, step 1/4096 s), y = gain x + feed u + shift,
 *   dy/dt = gain x', count = steps done, rising = u > x, bad = t (NaN from nan_at on), label_length = |label|.
 * Only the functions a co-simulation without event mode calls are implemented; the rest return fmi3Error. */
#include <math.h>
#include <stdbool.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include "fmi3FunctionTypes.h"

#define TOKEN "{3f0c6a52-7d1e-4b8a-9e61-0a5c2f3b7d01}"
#define INTERNAL_STEP (1.0 / 4096)
enum { TIME, U, Y, BAD, NAN_AT, STOP_AT, GAIN, FEED, COUNT, MODE, RISING, ENABLE, LABEL, LABEL_LENGTH, SHIFT, N_VR };

typedef struct {
    double r[N_VR], x, t;
    int32_t i[N_VR];
    bool b[N_VR];
    uint8_t shift;
    char label[256];
    fmi3InstanceEnvironment env;
    fmi3LogMessageCallback log;
} Model;

static void outputs(Model *m) {
    m->r[TIME] = m->t;
    m->r[Y] = m->r[GAIN] * m->x + m->r[FEED] * m->r[U] + m->shift;
    m->r[BAD] = m->t >= m->r[NAN_AT] ? NAN : m->t;
    m->b[RISING] = m->r[U] > m->x;
    m->i[LABEL_LENGTH] = (int32_t)strlen(m->label);
}

static fmi3Status error(Model *m, const char *text) {
    if (m->log) m->log(m->env, fmi3Error, "error", text);
    return fmi3Error;
}

static double slope(const Model *m) { return m->b[ENABLE] ? m->r[U] - m->x + m->i[MODE] : 0.0; }

const char *fmi3GetVersion(void) { return "3.0"; }
fmi3Status fmi3SetDebugLogging(fmi3Instance c, fmi3Boolean on, size_t n, const fmi3String cat[]) { return fmi3OK; }

fmi3Instance fmi3InstantiateCoSimulation(fmi3String name, fmi3String token, fmi3String resources, fmi3Boolean visible,
                                         fmi3Boolean logging, fmi3Boolean eventModeUsed, fmi3Boolean earlyReturn,
                                         const fmi3ValueReference required[], size_t nRequired,
                                         fmi3InstanceEnvironment env, fmi3LogMessageCallback log,
                                         fmi3IntermediateUpdateCallback update) {
    if (strcmp(token, TOKEN) != 0 || eventModeUsed) return NULL;
    Model *m = calloc(1, sizeof(Model));
    m->env = env;
    m->log = log;
    m->r[NAN_AT] = m->r[STOP_AT] = 1e9;
    m->r[GAIN] = 1.0;
    m->b[ENABLE] = true;
    snprintf(m->label, sizeof m->label, "none");
    return m;
}
fmi3Instance fmi3InstantiateModelExchange(fmi3String n, fmi3String t, fmi3String r, fmi3Boolean v, fmi3Boolean l,
                                          fmi3InstanceEnvironment e, fmi3LogMessageCallback log) { return NULL; }
fmi3Instance fmi3InstantiateScheduledExecution(fmi3String n, fmi3String t, fmi3String r, fmi3Boolean v,
                                               fmi3Boolean l, fmi3InstanceEnvironment e, fmi3LogMessageCallback log,
                                               fmi3ClockUpdateCallback c, fmi3LockPreemptionCallback lp,
                                               fmi3UnlockPreemptionCallback up) { return NULL; }

void fmi3FreeInstance(fmi3Instance c) { free(c); }
fmi3Status fmi3EnterInitializationMode(fmi3Instance c, fmi3Boolean tol_defined, fmi3Float64 tol, fmi3Float64 start,
                                       fmi3Boolean stop_defined, fmi3Float64 stop) {
    ((Model *)c)->t = start;
    return fmi3OK;
}
fmi3Status fmi3ExitInitializationMode(fmi3Instance c) { outputs(c); return fmi3OK; }
fmi3Status fmi3Terminate(fmi3Instance c) { return fmi3OK; }

/* the value reference names the variable; a variable of another type under it is an error */
static const int TYPE_OF[N_VR] = {'r', 'r', 'r', 'r', 'r', 'r', 'r', 'r', 'i', 'i', 'b', 'b', 's', 'i', 'u'};

#define ACCESS(Name, Type, field, tag)                                                                         \
    fmi3Status fmi3Get##Name(fmi3Instance c, const fmi3ValueReference vr[], size_t n, Type v[], size_t nv) {  \
        Model *m = c;                                                                                          \
        outputs(m);                                                                                            \
        for (size_t k = 0; k < n; k++) {                                                                       \
            if (vr[k] >= N_VR || TYPE_OF[vr[k]] != tag) return error(m, "unknown value reference");            \
            v[k] = m->field[vr[k]];                                                                            \
        }                                                                                                      \
        return fmi3OK;                                                                                         \
    }                                                                                                          \
    fmi3Status fmi3Set##Name(fmi3Instance c, const fmi3ValueReference vr[], size_t n, const Type v[], size_t nv) { \
        Model *m = c;                                                                                          \
        for (size_t k = 0; k < n; k++) {                                                                       \
            if (vr[k] >= N_VR || TYPE_OF[vr[k]] != tag) return error(m, "unknown value reference");            \
            m->field[vr[k]] = v[k];                                                                            \
        }                                                                                                      \
        return fmi3OK;                                                                                         \
    }
ACCESS(Float64, fmi3Float64, r, 'r')
ACCESS(Int32, fmi3Int32, i, 'i')
ACCESS(Boolean, fmi3Boolean, b, 'b')

fmi3Status fmi3SetUInt8(fmi3Instance c, const fmi3ValueReference vr[], size_t n, const fmi3UInt8 v[], size_t nv) {
    if (n != 1 || vr[0] != SHIFT) return error(c, "unknown value reference");
    ((Model *)c)->shift = v[0];
    return fmi3OK;
}
fmi3Status fmi3GetUInt8(fmi3Instance c, const fmi3ValueReference vr[], size_t n, fmi3UInt8 v[], size_t nv) {
    if (n != 1 || vr[0] != SHIFT) return error(c, "unknown value reference");
    v[0] = ((Model *)c)->shift;
    return fmi3OK;
}
fmi3Status fmi3SetString(fmi3Instance c, const fmi3ValueReference vr[], size_t n, const fmi3String v[], size_t nv) {
    if (n != 1 || vr[0] != LABEL) return error(c, "unknown value reference");
    snprintf(((Model *)c)->label, sizeof ((Model *)c)->label, "%s", v[0]);
    return fmi3OK;
}
fmi3Status fmi3GetString(fmi3Instance c, const fmi3ValueReference vr[], size_t n, fmi3String v[], size_t nv) {
    if (n != 1 || vr[0] != LABEL) return error(c, "unknown value reference");
    v[0] = ((Model *)c)->label;
    return fmi3OK;
}

fmi3Status fmi3GetOutputDerivatives(fmi3Instance c, const fmi3ValueReference vr[], size_t n, const fmi3Int32 order[],
                                    fmi3Float64 v[], size_t nv) {
    Model *m = c;
    for (size_t k = 0; k < n; k++) {
        if (vr[k] != Y || order[k] != 1) return error(m, "only dy/dt is provided");
        v[k] = m->r[GAIN] * slope(m);
    }
    return fmi3OK;
}

fmi3Status fmi3DoStep(fmi3Instance c, fmi3Float64 t, fmi3Float64 h, fmi3Boolean no_set_prior, fmi3Boolean *event,
                      fmi3Boolean *terminate, fmi3Boolean *early, fmi3Float64 *last) {
    Model *m = c;
    *event = *early = false;
    *terminate = false;
    *last = t;
    if (t + h > m->r[STOP_AT] + 1e-12) {
        *terminate = true;  /* asks to end: this step is not done */
        return fmi3OK;
    }
    double n = floor(h / INTERNAL_STEP + 0.5);
    if (n < 1 || fabs(n * INTERNAL_STEP - h) > 1e-12 * h) return error(m, "the step is not a multiple of 1/4096 s");
    for (int k = 0; k < (int)n; k++) m->x += INTERNAL_STEP * slope(m);
    m->t = *last = t + h;
    m->i[COUNT] += 1;
    return fmi3OK;
}

/* everything else: not used by a co-simulation without event mode */
static fmi3Status unsupported(void) { return fmi3Error; }
#define UNSUPPORTED(name) fmi3Status name(void) __attribute__((alias("unsupported")));
UNSUPPORTED(fmi3EnterEventMode) UNSUPPORTED(fmi3Reset) UNSUPPORTED(fmi3GetFloat32) UNSUPPORTED(fmi3GetInt8)
UNSUPPORTED(fmi3GetInt16) UNSUPPORTED(fmi3GetUInt16) UNSUPPORTED(fmi3GetUInt32) UNSUPPORTED(fmi3GetInt64)
UNSUPPORTED(fmi3GetUInt64) UNSUPPORTED(fmi3GetBinary) UNSUPPORTED(fmi3GetClock) UNSUPPORTED(fmi3SetFloat32)
UNSUPPORTED(fmi3SetInt8) UNSUPPORTED(fmi3SetInt16) UNSUPPORTED(fmi3SetUInt16) UNSUPPORTED(fmi3SetUInt32)
UNSUPPORTED(fmi3SetInt64) UNSUPPORTED(fmi3SetUInt64) UNSUPPORTED(fmi3SetBinary) UNSUPPORTED(fmi3SetClock)
UNSUPPORTED(fmi3GetNumberOfVariableDependencies) UNSUPPORTED(fmi3GetVariableDependencies)
UNSUPPORTED(fmi3GetFMUState) UNSUPPORTED(fmi3SetFMUState) UNSUPPORTED(fmi3FreeFMUState)
UNSUPPORTED(fmi3SerializedFMUStateSize) UNSUPPORTED(fmi3SerializeFMUState) UNSUPPORTED(fmi3DeserializeFMUState)
UNSUPPORTED(fmi3GetDirectionalDerivative) UNSUPPORTED(fmi3GetAdjointDerivative)
UNSUPPORTED(fmi3EnterConfigurationMode) UNSUPPORTED(fmi3ExitConfigurationMode) UNSUPPORTED(fmi3GetIntervalDecimal)
UNSUPPORTED(fmi3GetIntervalFraction) UNSUPPORTED(fmi3GetShiftDecimal) UNSUPPORTED(fmi3GetShiftFraction)
UNSUPPORTED(fmi3SetIntervalDecimal) UNSUPPORTED(fmi3SetIntervalFraction) UNSUPPORTED(fmi3SetShiftDecimal)
UNSUPPORTED(fmi3SetShiftFraction) UNSUPPORTED(fmi3EvaluateDiscreteStates) UNSUPPORTED(fmi3UpdateDiscreteStates)
UNSUPPORTED(fmi3EnterContinuousTimeMode) UNSUPPORTED(fmi3CompletedIntegratorStep) UNSUPPORTED(fmi3SetTime)
UNSUPPORTED(fmi3SetContinuousStates) UNSUPPORTED(fmi3GetContinuousStateDerivatives)
UNSUPPORTED(fmi3GetEventIndicators) UNSUPPORTED(fmi3GetContinuousStates)
UNSUPPORTED(fmi3GetNominalsOfContinuousStates) UNSUPPORTED(fmi3GetNumberOfEventIndicators)
UNSUPPORTED(fmi3GetNumberOfContinuousStates) UNSUPPORTED(fmi3EnterStepMode) UNSUPPORTED(fmi3ActivateModelPartition)
