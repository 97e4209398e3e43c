/* The per-step functions of an FMI 3.0 co-simulation FMU behind the FMI 2.0 signatures the master's loop calls
 * (orchestrator/fmi3.py compiles this once into the FMU cache and fills an Adapter per instance; the loop's
 * "component" is the Adapter). Real is Float64, Integer is Int32, Boolean is converted between the loop's int
 * and fmi3Boolean (one byte). fmi3DoStep's terminateSimulation is answered the FMI 2.0 way: the step returns
 * fmi2Discard and fmi2GetBooleanStatus(fmi2Terminated) is true. FMI 3.0 co-simulation has no input
 * derivatives: the wiring gives an FMI 3.0 target held inputs only, and the function below refuses. */
#include <stddef.h>
#include "fmi3FunctionTypes.h"

typedef struct {
    fmi3Instance instance;
    fmi3SetFloat64TYPE *setFloat64;
    fmi3GetFloat64TYPE *getFloat64;
    fmi3SetInt32TYPE *setInt32;
    fmi3GetInt32TYPE *getInt32;
    fmi3SetBooleanTYPE *setBoolean;
    fmi3GetBooleanTYPE *getBoolean;
    fmi3DoStepTYPE *doStep;
    fmi3GetOutputDerivativesTYPE *getOutputDerivatives;
    int terminated;
} Adapter;

enum { OK = 0, DISCARD = 2, ERROR = 3, TERMINATED = 3 /* fmi2Terminated */ };
#define CHUNK 64 /* Booleans converted per call of the FMU */

int adapter_fmi2SetReal(Adapter *a, const fmi3ValueReference vr[], size_t n, const double v[]) {
    return a->setFloat64(a->instance, vr, n, v, n);
}

int adapter_fmi2GetReal(Adapter *a, const fmi3ValueReference vr[], size_t n, double v[]) {
    return a->getFloat64(a->instance, vr, n, v, n);
}

int adapter_fmi2DoStep(Adapter *a, double t, double h, int no_set_prior) {
    fmi3Boolean event = fmi3False, terminate = fmi3False, early = fmi3False;
    fmi3Float64 last = t;
    fmi3Status status = a->doStep(a->instance, t, h, no_set_prior != 0, &event, &terminate, &early, &last);
    if (terminate && status <= fmi3Discard) {
        a->terminated = 1;
        return DISCARD;
    }
    return status;
}

int adapter_fmi2SetRealInputDerivatives(Adapter *a, const fmi3ValueReference vr[], size_t n, const int order[],
                                        const double v[]) {
    (void)a, (void)vr, (void)n, (void)order, (void)v;
    return ERROR;
}

int adapter_fmi2GetRealOutputDerivatives(Adapter *a, const fmi3ValueReference vr[], size_t n, const int order[],
                                         double v[]) {
    return a->getOutputDerivatives(a->instance, vr, n, order, v, n);
}

int adapter_fmi2SetInteger(Adapter *a, const fmi3ValueReference vr[], size_t n, const int v[]) {
    return a->setInt32(a->instance, vr, n, v, n);
}

int adapter_fmi2GetInteger(Adapter *a, const fmi3ValueReference vr[], size_t n, int v[]) {
    return a->getInt32(a->instance, vr, n, v, n);
}

int adapter_fmi2SetBoolean(Adapter *a, const fmi3ValueReference vr[], size_t n, const int v[]) {
    fmi3Boolean b[CHUNK];
    int worst = OK;
    for (size_t first = 0; first < n; first += CHUNK) {
        size_t m = n - first < CHUNK ? n - first : CHUNK;
        for (size_t k = 0; k < m; k++) b[k] = v[first + k] != 0;
        int status = a->setBoolean(a->instance, vr + first, m, b, m);
        if (status > fmi3Warning) return status;
        worst = status > worst ? status : worst;
    }
    return worst;
}

int adapter_fmi2GetBoolean(Adapter *a, const fmi3ValueReference vr[], size_t n, int v[]) {
    fmi3Boolean b[CHUNK];
    int worst = OK;
    for (size_t first = 0; first < n; first += CHUNK) {
        size_t m = n - first < CHUNK ? n - first : CHUNK;
        int status = a->getBoolean(a->instance, vr + first, m, b, m);
        if (status > fmi3Warning) return status;
        worst = status > worst ? status : worst;
        for (size_t k = 0; k < m; k++) v[first + k] = b[k] ? 1 : 0;
    }
    return worst;
}

int adapter_fmi2GetBooleanStatus(Adapter *a, int kind, int *value) {
    if (kind != TERMINATED) return DISCARD;
    *value = a->terminated;
    return OK;
}
