/* The one FMI 2.0 co-simulation implementation that every model of this project plugs into.
 *
 * State machine (FMI 2.0 §4.2.4, co-simulation): instantiated -> initialization -> step -> terminated,
 * with error and fatal sinks. doStep integrates the model's continuous states with classical RK4,
 * sub-stepping so that no sub-step exceeds the hMax parameter; real inputs are evaluated at every RK
 * stage as the polynomial given by fmi2SetRealInputDerivatives around the communication point.
 */
#define RT_TABLES
#include "runtime.h"

#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

enum { MODE_INSTANTIATED, MODE_INITIALIZATION, MODE_STEP, MODE_TERMINATED, MODE_ERROR, MODE_FATAL };
static const char *const MODE_NAMES[] = {"instantiated", "initialization", "step", "terminated", "error",
                                         "fatal"};

enum { LOG_EVENTS = 1, LOG_WARNING = 2, LOG_ERROR = 4, LOG_FATAL = 8, LOG_ALL = 16 };
static const char *const LOG_CATEGORIES[] = {"logEvents", "logStatusWarning", "logStatusError",
                                             "logStatusFatal", "logAll"};
#define N_LOG_CATEGORIES 5

#define TIME_TOLERANCE 1e-9 /* relative tolerance on communication points */

/* ---- logging ----------------------------------------------------------------------------------- */

static unsigned category_bit(const char *category) {
    for (int k = 0; k < N_LOG_CATEGORIES; k++)
        if (strcmp(category, LOG_CATEGORIES[k]) == 0) return 1u << k;
    return LOG_ALL;
}

void rt_log(const Instance *c, fmi2Status status, const char *category, const char *fmt, ...) {
    if (!c || !c->cb || !c->cb->logger) return;
    /* Errors always reach the importer: a silent failure is the worst kind. */
    bool is_error = status == fmi2Error || status == fmi2Fatal;
    if (!is_error && !(c->logging_on && (c->log_categories & (category_bit(category) | LOG_ALL)))) return;
    char message[1024];
    va_list args;
    va_start(args, fmt);
    vsnprintf(message, sizeof message, fmt, args);
    va_end(args);
    c->cb->logger(c->cb->componentEnvironment, c->name, status, category, "%s", message);
}

static fmi2Status fail(Instance *c, const char *fmt, ...) {
    char message[1024];
    va_list args;
    va_start(args, fmt);
    vsnprintf(message, sizeof message, fmt, args);
    va_end(args);
    rt_log(c, fmi2Error, "logStatusError", "%s", message);
    return fmi2Error;
}

static void model_failed(Instance *c, bool fatal, const char *fmt, va_list args) {
    char message[1024];
    vsnprintf(message, sizeof message, fmt, args);
    rt_log(c, fatal ? fmi2Fatal : fmi2Error, "logStatusError", "%s at t = %.9g s", message, c->s.time);
    c->s.mode = fatal ? MODE_FATAL : MODE_ERROR;
}

void rt_fail(Instance *c, const char *fmt, ...) {
    va_list args;
    va_start(args, fmt);
    model_failed(c, false, fmt, args);
    va_end(args);
}

void rt_fatal(Instance *c, const char *fmt, ...) {
    va_list args;
    va_start(args, fmt);
    model_failed(c, true, fmt, args);
    va_end(args);
}

static fmi2Status fail_mode(Instance *c, const char *function) {
    return fail(c, "%s is not allowed in mode '%s'", function, MODE_NAMES[c->s.mode]);
}

/* ---- variables --------------------------------------------------------------------------------- */

double rt_input(const Instance *c, int vr) {
    double dt = c->s.time - c->s.input_time;
    const double *d = c->s.input_der[vr];
    return c->s.r[vr] + dt * (d[0] + 0.5 * dt * d[1]);
}

double rt_input_derivative(const Instance *c, int vr, int order) {
    const double *d = c->s.input_der[vr];
    return order == 1 ? d[0] + (c->s.time - c->s.input_time) * d[1] : order == 2 ? d[1] : 0.0;
}

static void update_outputs(Instance *c) {
    if (c->s.outputs_valid) return;
    if (!c->s.initialized) {
        model_init(c);
        c->s.initialized = true;
    }
    model_outputs(c);
    c->s.outputs_valid = true;
}

static fmi2Status check_finite_outputs(Instance *c) {
    for (int k = 0; k < N_REAL; k++)
        if (REAL_CAUSALITY[k] == 'o' && !isfinite(c->s.r[k]))
            return fail(c, "output %s is %g at t = %.9g s", REAL_NAMES[k], c->s.r[k], c->s.time);
    return fmi2OK;
}

static bool in_range(unsigned vr, unsigned offset, unsigned count) { return vr >= offset && vr - offset < count; }

/* Which modes allow setting a variable of this causality (FMI 2.0 table in §4.2.4). */
static bool may_set(const Instance *c, char causality) {
    int m = c->s.mode;
    if (causality == 'i') return m == MODE_INSTANTIATED || m == MODE_INITIALIZATION || m == MODE_STEP;
    if (causality == 'p') return m == MODE_INSTANTIATED || m == MODE_INITIALIZATION;
    return false;
}

static const char *causality_name(char code) {
    switch (code) {
        case 'p': return "parameter";
        case 'c': return "calculatedParameter";
        case 'i': return "input";
        case 'o': return "output";
        default: return "local";
    }
}

/* The checks shared by all setters: vr range, causality, mode. Returns the index or -1. */
static int settable_index(Instance *c, fmi2ValueReference vr, int offset, int count,
                          const char *const *names, const char *causalities, const char *type) {
    int k = (int)vr - offset;
    if (!in_range(vr, (unsigned)offset, (unsigned)count)) {
        fail(c, "unknown %s value reference %u", type, vr);
        return -1;
    }
    char cz = causalities[k];
    if (cz != 'i' && cz != 'p') {
        fail(c, "%s is a %s and cannot be set", names[k], causality_name(cz));
        return -1;
    }
    if (!may_set(c, cz)) {
        fail(c, "%s (%s) cannot be set in mode '%s'", names[k], causality_name(cz), MODE_NAMES[c->s.mode]);
        return -1;
    }
    return k;
}

static void values_changed(Instance *c, char causality) {
    c->s.outputs_valid = false;
    if (causality == 'p') c->s.initialized = false;
}

/* ---- inquire and instantiate ------------------------------------------------------------------- */

const char *fmi2GetTypesPlatform(void) { return fmi2TypesPlatform; }
const char *fmi2GetVersion(void) { return fmi2Version; }

fmi2Status fmi2SetDebugLogging(fmi2Component comp, fmi2Boolean on, size_t n, const fmi2String categories[]) {
    Instance *c = comp;
    if (!c) return fmi2Error;
    c->logging_on = on;
    if (n == 0) {
        c->log_categories = ~0u;
        return fmi2OK;
    }
    c->log_categories = 0;
    for (size_t k = 0; k < n; k++) {
        unsigned bit = category_bit(categories[k]);
        if (bit == LOG_ALL && strcmp(categories[k], "logAll") != 0)
            return fail(c, "unknown log category '%s'", categories[k]);
        c->log_categories |= bit;
    }
    return fmi2OK;
}

static void load_start_values(Instance *c) {
    memset(&c->s, 0, sizeof c->s);
    for (int k = 0; k < N_REAL; k++) c->s.r[k] = REAL_START[k];
    for (int k = 0; k < N_INTEGER; k++) c->s.i[k] = INTEGER_START[k];
    for (int k = 0; k < N_BOOLEAN; k++) c->s.b[k] = BOOLEAN_START[k];
    if (model_state_size) memset(c->model, 0, model_state_size);
    c->s.mode = MODE_INSTANTIATED;
}

/* file:///a%20b/resources/ -> /a b/resources (FMI 2.0 §2.1.7: the resource location is a URI) */
static void resource_path(const char *uri, char *path, size_t size) {
    size_t n = 0;
    if (!uri) uri = "";
    if (strncmp(uri, "file://", 7) == 0) uri += 7;
    if (strncmp(uri, "localhost/", 10) == 0) uri += 9;
    for (; *uri && n + 1 < size; uri++) {
        unsigned code;
        if (uri[0] == '%' && uri[1] && uri[2] && sscanf(uri + 1, "%2x", &code) == 1) {
            path[n++] = (char)code;
            uri += 2;
        } else {
            path[n++] = *uri;
        }
    }
    while (n > 1 && path[n - 1] == '/') n--;
    path[n] = '\0';
}

fmi2Component fmi2Instantiate(fmi2String name, fmi2Type type, fmi2String guid, fmi2String resources,
                              const fmi2CallbackFunctions *cb, fmi2Boolean visible, fmi2Boolean logging_on) {
    (void)visible;
    Instance probe = {.name = (char *)(name ? name : MODEL_IDENTIFIER_STR), .cb = cb};
    if (!cb || !cb->logger) return NULL;
    if (type != fmi2CoSimulation) {
        fail(&probe, "%s supports co-simulation only", MODEL_IDENTIFIER_STR);
        return NULL;
    }
    if (!guid || strcmp(guid, MODEL_GUID) != 0) {
        fail(&probe, "GUID mismatch: expected %s, got %s (modelDescription.xml and binary disagree)",
             MODEL_GUID, guid ? guid : "(null)");
        return NULL;
    }
    Instance *c = calloc(1, sizeof *c);
    if (!c) return NULL;
    c->model = model_state_size ? calloc(1, model_state_size) : NULL;
    c->name = malloc(strlen(probe.name) + 1);
    if ((model_state_size && !c->model) || !c->name) {
        free(c->model);
        free(c->name);
        free(c);
        return NULL;
    }
    strcpy(c->name, probe.name);
    c->cb = cb;
    c->logging_on = logging_on;
    c->log_categories = ~0u;
    resource_path(resources, c->resources, sizeof c->resources);
    load_start_values(c);
    return c;
}

/* The default hook; a model that holds outside resources defines its own (GCC/Clang weak symbol). */
__attribute__((weak)) void model_free(Instance *c) { (void)c; }

void fmi2FreeInstance(fmi2Component comp) {
    Instance *c = comp;
    if (!c) return;
    model_free(c);
    free(c->model);
    free(c->name);
    free(c);
}

fmi2Status fmi2SetupExperiment(fmi2Component comp, fmi2Boolean tolerance_defined, fmi2Real tolerance,
                               fmi2Real start_time, fmi2Boolean stop_defined, fmi2Real stop_time) {
    Instance *c = comp;
    (void)tolerance_defined;
    (void)tolerance;
    if (c->s.mode != MODE_INSTANTIATED) return fail_mode(c, "fmi2SetupExperiment");
    if (stop_defined && stop_time < start_time)
        return fail(c, "stop time %g is before start time %g", stop_time, start_time);
    c->s.time = c->s.input_time = start_time;
    return fmi2OK;
}

fmi2Status fmi2EnterInitializationMode(fmi2Component comp) {
    Instance *c = comp;
    if (c->s.mode != MODE_INSTANTIATED) return fail_mode(c, "fmi2EnterInitializationMode");
    c->s.mode = MODE_INITIALIZATION;
    return fmi2OK;
}

fmi2Status fmi2ExitInitializationMode(fmi2Component comp) {
    Instance *c = comp;
    if (c->s.mode != MODE_INITIALIZATION) return fail_mode(c, "fmi2ExitInitializationMode");
    c->s.initialized = false;
    c->s.outputs_valid = false;
    update_outputs(c);
    if (c->s.mode != MODE_INITIALIZATION) return fmi2Error; /* model_init refused the parameters (rt_fail) */
    if (check_finite_outputs(c) != fmi2OK) {
        c->s.mode = MODE_ERROR;
        return fmi2Error;
    }
    c->s.mode = MODE_STEP;
    return fmi2OK;
}

fmi2Status fmi2Terminate(fmi2Component comp) {
    Instance *c = comp;
    if (c->s.mode != MODE_STEP && c->s.mode != MODE_ERROR && c->s.mode != MODE_INITIALIZATION)
        return fail_mode(c, "fmi2Terminate");
    c->s.mode = MODE_TERMINATED;
    return fmi2OK;
}

fmi2Status fmi2Reset(fmi2Component comp) {
    Instance *c = comp;
    if (c->s.mode == MODE_FATAL) return fail_mode(c, "fmi2Reset");
    load_start_values(c);
    return fmi2OK;
}

/* ---- get and set ------------------------------------------------------------------------------- */

static fmi2Status before_get(Instance *c, const char *function) {
    if (c->s.mode == MODE_FATAL) return fail_mode(c, function);
    if (c->s.mode == MODE_INITIALIZATION || c->s.mode == MODE_STEP) {
        update_outputs(c);
        if (c->s.mode == MODE_ERROR || c->s.mode == MODE_FATAL) return fmi2Error; /* the model failed (rt_fail) */
    }
    return fmi2OK;
}

fmi2Status fmi2GetReal(fmi2Component comp, const fmi2ValueReference vr[], size_t n, fmi2Real value[]) {
    Instance *c = comp;
    if (before_get(c, "fmi2GetReal") != fmi2OK) return fmi2Error;
    for (size_t k = 0; k < n; k++) {
        if (vr[k] >= N_REAL) return fail(c, "unknown Real value reference %u", vr[k]);
        value[k] = c->s.r[vr[k]];
        if (REAL_CAUSALITY[vr[k]] == 'o' && !isfinite(value[k]))
            return fail(c, "output %s is %g at t = %.9g s", REAL_NAMES[vr[k]], value[k], c->s.time);
    }
    return fmi2OK;
}

fmi2Status fmi2GetInteger(fmi2Component comp, const fmi2ValueReference vr[], size_t n, fmi2Integer value[]) {
    Instance *c = comp;
    if (before_get(c, "fmi2GetInteger") != fmi2OK) return fmi2Error;
    for (size_t k = 0; k < n; k++) {
        if (!in_range(vr[k], INTEGER_VR_OFFSET, N_INTEGER)) return fail(c, "unknown Integer value reference %u", vr[k]);
        value[k] = c->s.i[vr[k] - INTEGER_VR_OFFSET];
    }
    return fmi2OK;
}

fmi2Status fmi2GetBoolean(fmi2Component comp, const fmi2ValueReference vr[], size_t n, fmi2Boolean value[]) {
    Instance *c = comp;
    if (before_get(c, "fmi2GetBoolean") != fmi2OK) return fmi2Error;
    for (size_t k = 0; k < n; k++) {
        if (!in_range(vr[k], BOOLEAN_VR_OFFSET, N_BOOLEAN)) return fail(c, "unknown Boolean value reference %u", vr[k]);
        value[k] = c->s.b[vr[k] - BOOLEAN_VR_OFFSET];
    }
    return fmi2OK;
}

fmi2Status fmi2GetString(fmi2Component comp, const fmi2ValueReference vr[], size_t n, fmi2String value[]) {
    (void)value;
    return n == 0 ? fmi2OK : fail(comp, "unknown String value reference %u (this FMU has no strings)", vr[0]);
}

fmi2Status fmi2SetReal(fmi2Component comp, const fmi2ValueReference vr[], size_t n, const fmi2Real value[]) {
    Instance *c = comp;
    for (size_t k = 0; k < n; k++) {
        int j = settable_index(c, vr[k], 0, N_REAL, REAL_NAMES, REAL_CAUSALITY, "Real");
        if (j < 0) return fmi2Error;
        if (!isfinite(value[k])) return fail(c, "%s set to %g at t = %.9g s", REAL_NAMES[j], value[k], c->s.time);
        if (value[k] < REAL_MIN[j] || value[k] > REAL_MAX[j])
            return fail(c, "%s = %g is outside [%g, %g]", REAL_NAMES[j], value[k], REAL_MIN[j], REAL_MAX[j]);
        c->s.r[j] = value[k];
        if (REAL_CAUSALITY[j] == 'i') {
            /* A newly set input is held until derivatives are given for it. */
            c->s.input_der[j][0] = c->s.input_der[j][1] = 0.0;
            c->s.input_time = c->s.time;
        }
        values_changed(c, REAL_CAUSALITY[j]);
    }
    return fmi2OK;
}

fmi2Status fmi2SetInteger(fmi2Component comp, const fmi2ValueReference vr[], size_t n, const fmi2Integer value[]) {
    Instance *c = comp;
    for (size_t k = 0; k < n; k++) {
        int j = settable_index(c, vr[k], INTEGER_VR_OFFSET, N_INTEGER, INTEGER_NAMES, INTEGER_CAUSALITY, "Integer");
        if (j < 0) return fmi2Error;
        if (value[k] < INTEGER_MIN[j] || value[k] > INTEGER_MAX[j])
            return fail(c, "%s = %d is outside [%d, %d]", INTEGER_NAMES[j], value[k], INTEGER_MIN[j], INTEGER_MAX[j]);
        c->s.i[j] = value[k];
        values_changed(c, INTEGER_CAUSALITY[j]);
    }
    return fmi2OK;
}

fmi2Status fmi2SetBoolean(fmi2Component comp, const fmi2ValueReference vr[], size_t n, const fmi2Boolean value[]) {
    Instance *c = comp;
    for (size_t k = 0; k < n; k++) {
        int j = settable_index(c, vr[k], BOOLEAN_VR_OFFSET, N_BOOLEAN, BOOLEAN_NAMES, BOOLEAN_CAUSALITY, "Boolean");
        if (j < 0) return fmi2Error;
        c->s.b[j] = value[k] != fmi2False;
        values_changed(c, BOOLEAN_CAUSALITY[j]);
    }
    return fmi2OK;
}

fmi2Status fmi2SetString(fmi2Component comp, const fmi2ValueReference vr[], size_t n, const fmi2String value[]) {
    (void)value;
    return n == 0 ? fmi2OK : fail(comp, "unknown String value reference %u (this FMU has no strings)", vr[0]);
}

/* ---- input and output derivatives -------------------------------------------------------------- */

fmi2Status fmi2SetRealInputDerivatives(fmi2Component comp, const fmi2ValueReference vr[], size_t n,
                                       const fmi2Integer order[], const fmi2Real value[]) {
    Instance *c = comp;
    if (c->s.mode != MODE_INSTANTIATED && c->s.mode != MODE_INITIALIZATION && c->s.mode != MODE_STEP)
        return fail_mode(c, "fmi2SetRealInputDerivatives");
    for (size_t k = 0; k < n; k++) {
        if (vr[k] >= N_REAL || REAL_CAUSALITY[vr[k]] != 'i')
            return fail(c, "value reference %u is not a Real input", vr[k]);
        if (order[k] < 1 || order[k] > RT_MAX_INPUT_ORDER)
            return fail(c, "input derivative order %d of %s is not in 1..%d", order[k], REAL_NAMES[vr[k]],
                        RT_MAX_INPUT_ORDER);
        if (!isfinite(value[k]))
            return fail(c, "derivative %d of %s set to %g at t = %.9g s", order[k], REAL_NAMES[vr[k]], value[k],
                        c->s.time);
        c->s.input_der[vr[k]][order[k] - 1] = value[k];
        c->s.input_time = c->s.time;
    }
    return fmi2OK;
}

fmi2Status fmi2GetRealOutputDerivatives(fmi2Component comp, const fmi2ValueReference vr[], size_t n,
                                        const fmi2Integer order[], fmi2Real value[]) {
    Instance *c = comp;
    if (c->s.mode != MODE_INITIALIZATION && c->s.mode != MODE_STEP) return fail_mode(c, "fmi2GetRealOutputDerivatives");
    update_outputs(c);
    for (size_t k = 0; k < n; k++) {
        if (vr[k] >= N_REAL || REAL_CAUSALITY[vr[k]] != 'o')
            return fail(c, "value reference %u is not a Real output", vr[k]);
        if (order[k] < 1 || order[k] > MAX_OUTPUT_DERIVATIVE_ORDER ||
            !model_output_derivative(c, (int)vr[k], order[k], &value[k]))
            return fail(c, "derivative of order %d of %s is not provided (maxOutputDerivativeOrder = %d)", order[k],
                        REAL_NAMES[vr[k]], MAX_OUTPUT_DERIVATIVE_ORDER);
    }
    return fmi2OK;
}

/* ---- stepping ---------------------------------------------------------------------------------- */

static void rk4(Instance *c, double t0, double h) {
#if N_STATES > 0
    double x0[N_STATES], k1[N_STATES], k2[N_STATES], k3[N_STATES];
    double *r = c->s.r;
    for (int j = 0; j < N_STATES; j++) x0[j] = r[STATE_VR[j]];
    c->s.time = t0;
    model_derivatives(c);
    for (int j = 0; j < N_STATES; j++) {
        k1[j] = r[DERIVATIVE_VR[j]];
        r[STATE_VR[j]] = x0[j] + 0.5 * h * k1[j];
    }
    c->s.time = t0 + 0.5 * h;
    model_derivatives(c);
    for (int j = 0; j < N_STATES; j++) {
        k2[j] = r[DERIVATIVE_VR[j]];
        r[STATE_VR[j]] = x0[j] + 0.5 * h * k2[j];
    }
    model_derivatives(c);
    for (int j = 0; j < N_STATES; j++) {
        k3[j] = r[DERIVATIVE_VR[j]];
        r[STATE_VR[j]] = x0[j] + h * k3[j];
    }
    c->s.time = t0 + h;
    model_derivatives(c);
    for (int j = 0; j < N_STATES; j++)
        r[STATE_VR[j]] = x0[j] + h / 6.0 * (k1[j] + 2.0 * k2[j] + 2.0 * k3[j] + r[DERIVATIVE_VR[j]]);
#else
    (void)c;
    (void)t0;
    (void)h;
#endif
}

fmi2Status fmi2DoStep(fmi2Component comp, fmi2Real t, fmi2Real h, fmi2Boolean no_set_prior) {
    Instance *c = comp;
    (void)no_set_prior;
    if (c->s.mode != MODE_STEP) return fail_mode(c, "fmi2DoStep");
    if (!(h > 0)) return fail(c, "communication step size %g is not positive", h);
    if (fabs(t - c->s.time) > TIME_TOLERANCE * fmax(1.0, fabs(t)))
        return fail(c, "fmi2DoStep at t = %.12g s, but the FMU is at t = %.12g s", t, c->s.time);
    double h_max = c->s.r[VR_hMax];
    int n = (int)ceil(h / h_max - 1e-9);
    if (n < 1) n = 1;
    update_outputs(c); /* so that algebraic values of the step start are current */
    c->s.step_start = t;
    for (int k = 0; k < n; k++) {
        double t0 = t + h * k / n;
        rk4(c, t0, h / n);
        c->s.time = k == n - 1 ? t + h : t + h * (k + 1) / n;
        model_event(c, k == n - 1);
        if (c->s.mode == MODE_ERROR) return fmi2Error; /* the model called rt_fail */
        if (c->s.mode == MODE_FATAL) return fmi2Fatal; /* ... or rt_fatal */
        for (int j = 0; j < N_STATES; j++) {
            double x = c->s.r[STATE_VR[j]];
            if (!isfinite(x)) {
                c->s.mode = MODE_ERROR;
                return fail(c, "state %s became %g at t = %.9g s", REAL_NAMES[STATE_VR[j]], x, c->s.time);
            }
        }
    }
    c->s.outputs_valid = false;
    update_outputs(c);
    if (check_finite_outputs(c) != fmi2OK) {
        c->s.mode = MODE_ERROR;
        return fmi2Error;
    }
    return fmi2OK;
}

fmi2Status fmi2CancelStep(fmi2Component comp) { return fail(comp, "fmi2CancelStep: doStep never runs asynchronously"); }

static fmi2Status no_status(fmi2Component comp) { return fail(comp, "doStep never returns fmi2Pending"); }
fmi2Status fmi2GetStatus(fmi2Component comp, const fmi2StatusKind s, fmi2Status *value) {
    (void)s, (void)value;
    return no_status(comp);
}
fmi2Status fmi2GetRealStatus(fmi2Component comp, const fmi2StatusKind s, fmi2Real *value) {
    Instance *c = comp;
    if (s == fmi2LastSuccessfulTime) {
        *value = c->s.time;
        return fmi2OK;
    }
    return no_status(comp);
}
fmi2Status fmi2GetIntegerStatus(fmi2Component comp, const fmi2StatusKind s, fmi2Integer *value) {
    (void)s, (void)value;
    return no_status(comp);
}
fmi2Status fmi2GetBooleanStatus(fmi2Component comp, const fmi2StatusKind s, fmi2Boolean *value) {
    (void)s, (void)value;
    return no_status(comp);
}
fmi2Status fmi2GetStringStatus(fmi2Component comp, const fmi2StatusKind s, fmi2String *value) {
    (void)s, (void)value;
    return no_status(comp);
}

fmi2Status fmi2GetDirectionalDerivative(fmi2Component comp, const fmi2ValueReference u[], size_t nu,
                                        const fmi2ValueReference z[], size_t nz, const fmi2Real dv[], fmi2Real dz[]) {
    (void)u, (void)nu, (void)z, (void)nz, (void)dv, (void)dz;
    return fail(comp, "directional derivatives are not provided");
}

/* ---- FMU state --------------------------------------------------------------------------------- */

/* Serialised layout: magic, GUID (fixed 64 bytes), RuntimeState, model block. */
#define STATE_MAGIC 0x52544853u /* "RTHS" */
typedef struct {
    uint32_t magic;
    char guid[64];
} StateHeader;
#define STATE_BYTES (sizeof(StateHeader) + sizeof(RuntimeState) + model_state_size)

static void write_state(const Instance *c, unsigned char *out) {
    StateHeader h = {.magic = STATE_MAGIC};
    strncpy(h.guid, MODEL_GUID, sizeof h.guid - 1);
    memcpy(out, &h, sizeof h);
    memcpy(out + sizeof h, &c->s, sizeof c->s);
    if (model_state_size) memcpy(out + sizeof h + sizeof c->s, c->model, model_state_size);
}

static fmi2Status read_state(Instance *c, const unsigned char *in, size_t size) {
    StateHeader h;
    if (size != STATE_BYTES) return fail(c, "FMU state has %zu bytes, expected %zu", size, STATE_BYTES);
    memcpy(&h, in, sizeof h);
    if (h.magic != STATE_MAGIC || strncmp(h.guid, MODEL_GUID, sizeof h.guid - 1) != 0)
        return fail(c, "FMU state belongs to another model");
    memcpy(&c->s, in + sizeof h, sizeof c->s);
    if (model_state_size) memcpy(c->model, in + sizeof h + sizeof c->s, model_state_size);
    return fmi2OK;
}

fmi2Status fmi2GetFMUstate(fmi2Component comp, fmi2FMUstate *state) {
    Instance *c = comp;
    unsigned char *buffer = *state ? *state : malloc(STATE_BYTES);
    if (!buffer) return fail(c, "out of memory saving the FMU state");
    write_state(c, buffer);
    *state = buffer;
    return fmi2OK;
}

fmi2Status fmi2SetFMUstate(fmi2Component comp, fmi2FMUstate state) {
    if (!state) return fail(comp, "fmi2SetFMUstate with a null state");
    return read_state(comp, state, STATE_BYTES);
}

fmi2Status fmi2FreeFMUstate(fmi2Component comp, fmi2FMUstate *state) {
    (void)comp;
    if (state) {
        free(*state);
        *state = NULL;
    }
    return fmi2OK;
}

fmi2Status fmi2SerializedFMUstateSize(fmi2Component comp, fmi2FMUstate state, size_t *size) {
    (void)comp, (void)state;
    *size = STATE_BYTES;
    return fmi2OK;
}

fmi2Status fmi2SerializeFMUstate(fmi2Component comp, fmi2FMUstate state, fmi2Byte bytes[], size_t size) {
    if (size < STATE_BYTES) return fail(comp, "buffer of %zu bytes is too small for the FMU state", size);
    memcpy(bytes, state, STATE_BYTES);
    return fmi2OK;
}

fmi2Status fmi2DeSerializeFMUstate(fmi2Component comp, const fmi2Byte bytes[], size_t size, fmi2FMUstate *state) {
    Instance *c = comp;
    unsigned char *buffer = malloc(STATE_BYTES);
    if (!buffer) return fail(c, "out of memory restoring the FMU state");
    /* validate through a scratch copy so that a bad buffer leaves the instance untouched */
    Instance scratch = *c;
    scratch.model = model_state_size ? malloc(model_state_size) : NULL;
    fmi2Status status = read_state(&scratch, (const unsigned char *)bytes, size);
    free(scratch.model);
    if (status != fmi2OK) {
        free(buffer);
        return status;
    }
    memcpy(buffer, bytes, STATE_BYTES);
    *state = buffer;
    return fmi2OK;
}

/* ---- random numbers ---------------------------------------------------------------------------- */

static uint64_t splitmix64(uint64_t *x) {
    uint64_t z = (*x += 0x9E3779B97F4A7C15ull);
    z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
    z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
    return z ^ (z >> 31);
}

void rt_random_seed(RtRandom *g, uint64_t seed) {
    for (int k = 0; k < 4; k++) g->s[k] = splitmix64(&seed);
}

static uint64_t rotl(uint64_t x, int k) { return (x << k) | (x >> (64 - k)); }

static double random_uniform(RtRandom *g) { /* xoshiro256**, 53-bit uniform in [0, 1) */
    uint64_t *s = g->s;
    uint64_t result = rotl(s[1] * 5, 7) * 9, t = s[1] << 17;
    s[2] ^= s[0], s[3] ^= s[1], s[1] ^= s[2], s[0] ^= s[3], s[2] ^= t, s[3] = rotl(s[3], 45);
    return (double)(result >> 11) * 0x1.0p-53;
}

double rt_random_normal(RtRandom *g) {
    double v1, v2, rho;
    do {
        v1 = 2.0 * random_uniform(g) - 1.0;
        v2 = 2.0 * random_uniform(g) - 1.0;
        rho = v1 * v1 + v2 * v2;
    } while (rho >= 1.0 || rho == 0.0);
    return v1 * sqrt(-2.0 * log(rho) / rho);
}

uint32_t rt_simulink_seed(double seed) {
    uint32_t s = (uint32_t)fmod(floor(seed), 4294967296.0);
    uint32_t r = s >> 16, t = s & 32768u;
    s = ((s - (r << 16) + t) << 16) + t + r;
    if (s < 1) s = 1144108930u;
    if (s > 2147483646u) s = 2147483646u;
    return s;
}

static double simulink_uniform(uint32_t *state) {
    uint32_t s = *state;
    uint32_t lo = (s % 127773u) * 16807u, hi = (s / 127773u) * 2836u;
    s = lo < hi ? 2147483647u - (hi - lo) : lo - hi;
    *state = s;
    return s * 4.6566128752457969e-10;
}

double rt_simulink_normal(uint32_t *state) {
    double v1, v2, rho;
    do {
        v1 = 2.0 * simulink_uniform(state) - 1.0;
        v2 = 2.0 * simulink_uniform(state) - 1.0;
        rho = v1 * v1 + v2 * v2;
    } while (rho > 1.0);
    return v1 * sqrt(-2.0 * log(rho) / rho);
}
