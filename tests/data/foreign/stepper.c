/* A foreign-style FMI 2.0 co-simulation FMU written directly against the standard's headers (no rths runtime):
 * a first-order lag with a fixed internal step, Integer and Boolean inputs and outputs, no input interpolation,
 * no state get/set, an output that turns NaN at `nan_at`, and an end by fmi2Discard + fmi2Terminated at
 * `stop_at`; fmi2DoStep returns fmi2Warning from `warn_at` on. Built at test time by tests/test_any_fmu.py with its modelDescription.xml (stepper.xml).
 *   x' = enable ? (u - x + mode) : 0 (explicit Euler, step internal_step), y = 1000 x (mm), count = steps done,
 *   rising = u > x, bad = t (NaN from nan_at on). */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include "fmi2Functions.h"

enum { U, Y, BAD, NAN_AT, STOP_AT, INTERNAL_STEP, WARN_AT, N_REAL };
enum { COUNT, MODE, N_INT };
enum { RISING, ENABLE, N_BOOL };

typedef struct {
    double r[N_REAL], x, t;
    int i[N_INT], b[N_BOOL], terminated;
    fmi2CallbackFunctions cb;
    char name[64];
} Model;

static void outputs(Model *m) {
    m->r[Y] = 1000.0 * m->x;
    m->r[BAD] = m->t >= m->r[NAN_AT] ? NAN : m->t;
    m->b[RISING] = m->r[U] > m->x;
}

static fmi2Status error(Model *m, const char *text) {
    if (m->cb.logger) m->cb.logger(m->cb.componentEnvironment, m->name, fmi2Error, "error", "%s", text);
    return fmi2Error;
}

const char *fmi2GetTypesPlatform(void) { return fmi2TypesPlatform; }
const char *fmi2GetVersion(void) { return fmi2Version; }
fmi2Status fmi2SetDebugLogging(fmi2Component c, fmi2Boolean on, size_t n, const fmi2String cat[]) { return fmi2OK; }

fmi2Component fmi2Instantiate(fmi2String name, fmi2Type type, fmi2String guid, fmi2String resources,
                              const fmi2CallbackFunctions *cb, fmi2Boolean visible, fmi2Boolean logging) {
    if (strcmp(guid, "{8c4e810f-3df3-4a00-8276-176fa3c9f000}") != 0) return NULL;
    Model *m = calloc(1, sizeof(Model));
    m->cb = *cb;
    snprintf(m->name, sizeof m->name, "%s", name);
    m->r[NAN_AT] = m->r[STOP_AT] = m->r[WARN_AT] = 1e9;
    m->r[INTERNAL_STEP] = 1.0 / 4096;
    m->i[MODE] = 0;
    m->b[ENABLE] = 1;
    return m;
}

void fmi2FreeInstance(fmi2Component c) { free(c); }
fmi2Status fmi2SetupExperiment(fmi2Component c, fmi2Boolean tol_defined, fmi2Real tol, fmi2Real start,
                               fmi2Boolean stop_defined, fmi2Real stop) { ((Model *)c)->t = start; return fmi2OK; }
fmi2Status fmi2EnterInitializationMode(fmi2Component c) { return fmi2OK; }
#ifdef CHATTY /* built so by tests/test_any_fmu.py: an error logged at initialisation (status OK, category
                  logStatusError), a warning at every step,
                  every call returning fmi2OK (as an FMU that cannot open its resource file and carries on) */
#define SAY(m, status, category, text) \
    if ((m)->cb.logger) (m)->cb.logger((m)->cb.componentEnvironment, (m)->name, status, category, "%s", text)
#else
#define SAY(m, status, category, text)
#endif

fmi2Status fmi2ExitInitializationMode(fmi2Component c) {
    SAY((Model *)c, fmi2OK, "logStatusError", "Failed to open resource file"); /* an error by its category */
    outputs(c);
    return fmi2OK;
}
fmi2Status fmi2Terminate(fmi2Component c) { return fmi2OK; }
fmi2Status fmi2Reset(fmi2Component c) { return fmi2Error; }

#define ACCESS(Name, Type, field, count)                                                                    \
    fmi2Status fmi2Get##Name(fmi2Component c, const fmi2ValueReference vr[], size_t n, Type value[]) {     \
        Model *m = c;                                                                                       \
        outputs(m);                                                                                         \
        for (size_t k = 0; k < n; k++) {                                                                    \
            if (vr[k] >= count) return error(m, "unknown value reference");                                \
            value[k] = m->field[vr[k]];                                                                     \
        }                                                                                                   \
        return fmi2OK;                                                                                      \
    }                                                                                                       \
    fmi2Status fmi2Set##Name(fmi2Component c, const fmi2ValueReference vr[], size_t n, const Type value[]) { \
        Model *m = c;                                                                                       \
        for (size_t k = 0; k < n; k++) {                                                                    \
            if (vr[k] >= count) return error(m, "unknown value reference");                                \
            m->field[vr[k]] = value[k];                                                                     \
        }                                                                                                   \
        return fmi2OK;                                                                                      \
    }
ACCESS(Real, fmi2Real, r, N_REAL)
ACCESS(Integer, fmi2Integer, i, N_INT)
ACCESS(Boolean, fmi2Boolean, b, N_BOOL)

fmi2Status fmi2GetString(fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2String v[]) {
    return error(c, "no String variables");
}
fmi2Status fmi2SetString(fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2String v[]) {
    return error(c, "no String variables");
}
fmi2Status fmi2GetFMUstate(fmi2Component c, fmi2FMUstate *s) { return error(c, "no state get/set"); }
fmi2Status fmi2SetFMUstate(fmi2Component c, fmi2FMUstate s) { return error(c, "no state get/set"); }
fmi2Status fmi2FreeFMUstate(fmi2Component c, fmi2FMUstate *s) { return error(c, "no state get/set"); }
fmi2Status fmi2SerializedFMUstateSize(fmi2Component c, fmi2FMUstate s, size_t *n) { return error(c, "no state"); }
fmi2Status fmi2SerializeFMUstate(fmi2Component c, fmi2FMUstate s, fmi2Byte b[], size_t n) { return error(c, "no"); }
fmi2Status fmi2DeSerializeFMUstate(fmi2Component c, const fmi2Byte b[], size_t n, fmi2FMUstate *s) {
    return error(c, "no state get/set");
}
fmi2Status fmi2GetDirectionalDerivative(fmi2Component c, const fmi2ValueReference u[], size_t nu,
                                        const fmi2ValueReference z[], size_t nz, const fmi2Real du[],
                                        fmi2Real dz[]) { return error(c, "no directional derivatives"); }
fmi2Status fmi2SetRealInputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t n,
                                       const fmi2Integer order[], const fmi2Real value[]) {
    return error(c, "cannot interpolate inputs");
}
fmi2Status fmi2GetRealOutputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t n,
                                        const fmi2Integer order[], fmi2Real value[]) {
    return error(c, "no output derivatives");
}

fmi2Status fmi2DoStep(fmi2Component c, fmi2Real t, fmi2Real h, fmi2Boolean no_set_prior) {
    Model *m = c;
    if (t + h > m->r[STOP_AT] + 1e-12) {
        m->terminated = 1;
        return fmi2Discard;
    }
    double dt = m->r[INTERNAL_STEP], n = floor(h / dt + 0.5);
    if (n < 1 || fabs(n * dt - h) > 1e-12 * h) return error(m, "the step is not a multiple of internal_step");
    for (int k = 0; k < (int)n; k++)
        if (m->b[ENABLE]) m->x += dt * (m->r[U] - m->x + m->i[MODE]);
    m->t = t + h;
    m->i[COUNT] += 1;
    SAY(m, fmi2Warning, "logStatusWarning", "still no resource file");
    return t >= m->r[WARN_AT] ? fmi2Warning : fmi2OK;
}

fmi2Status fmi2CancelStep(fmi2Component c) { return fmi2Error; }
fmi2Status fmi2GetStatus(fmi2Component c, const fmi2StatusKind s, fmi2Status *v) { return fmi2Discard; }
fmi2Status fmi2GetRealStatus(fmi2Component c, const fmi2StatusKind s, fmi2Real *v) {
    if (s != fmi2LastSuccessfulTime) return fmi2Discard;
    *v = ((Model *)c)->t;
    return fmi2OK;
}
fmi2Status fmi2GetIntegerStatus(fmi2Component c, const fmi2StatusKind s, fmi2Integer *v) { return fmi2Discard; }
fmi2Status fmi2GetBooleanStatus(fmi2Component c, const fmi2StatusKind s, fmi2Boolean *v) {
    if (s != fmi2Terminated) return fmi2Discard;
    *v = ((Model *)c)->terminated;
    return fmi2OK;
}
fmi2Status fmi2GetStringStatus(fmi2Component c, const fmi2StatusKind s, fmi2String *v) { return fmi2Discard; }
