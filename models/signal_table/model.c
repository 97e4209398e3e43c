/* Plays resources/signal.csv: a header line, then rows "t,value,slope" on a uniform time grid. Between rows
 * y = value_k + slope_k (t - t_k), dy/dt = slope_k: a record's linear interpolation or a chirp's samples with
 * their exact slopes, exactly as the master feeds an excitation itself. */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>

#include "runtime.h"

typedef struct {
    double *value, *slope;
    long n;
    double t0, dt;
} Table;
const size_t model_state_size = sizeof(Table);

void model_free(Instance *c) {
    Table *table = MODEL(Table);
    free(table->value);
    free(table->slope);
    table->value = table->slope = NULL;
    table->n = 0;
}

void model_init(Instance *c) {
    Table *table = MODEL(Table);
    model_free(c);
    char path[2100];
    snprintf(path, sizeof path, "%s/signal.csv", c->resources);
    FILE *f = fopen(path, "r");
    if (!f) {
        rt_fail(c, "cannot open the signal table %s", path);
        return;
    }
    long capacity = 1024;
    table->value = malloc(capacity * sizeof(double));
    table->slope = malloc(capacity * sizeof(double));
    char line[256];
    double t, v, s, t_first = 0.0, t_second = 0.0;
    if (!fgets(line, sizeof line, f)) line[0] = '\0'; /* the header */
    while (table->value && table->slope && fgets(line, sizeof line, f) && sscanf(line, "%lf,%lf,%lf", &t, &v, &s) == 3) {
        if (table->n == capacity) {
            capacity *= 2;
            double *nv = realloc(table->value, capacity * sizeof(double));
            if (nv) table->value = nv;
            double *ns = realloc(table->slope, capacity * sizeof(double));
            if (ns) table->slope = ns;
            if (!nv || !ns) break;
        }
        if (table->n == 0) t_first = t;
        if (table->n == 1) t_second = t;
        table->value[table->n] = v;
        table->slope[table->n] = s;
        table->n++;
    }
    fclose(f);
    if (table->n < 2) {
        rt_fail(c, "the signal table %s needs at least two rows t,value,slope", path);
        return;
    }
    table->t0 = t_first;
    table->dt = t_second - t_first;
    INT(rows) = (int)table->n;
}

static long row(const Table *table, double t) {
    long k = (long)floor((t - table->t0) / table->dt + 1e-9);
    return k < 0 ? 0 : k >= table->n ? table->n - 1 : k;
}

void model_outputs(Instance *c) {
    const Table *table = MODEL(Table);
    if (table->n == 0) {
        R(y) = 0.0;
        return;
    }
    long k = row(table, c->s.time);
    R(y) = table->value[k] + table->slope[k] * (c->s.time - (table->t0 + k * table->dt));
}

void model_derivatives(Instance *c) { (void)c; }
void model_event(Instance *c, bool end_of_step) { (void)c, (void)end_of_step; }

bool model_output_derivative(Instance *c, int vr, int order, double *value) {
    const Table *table = MODEL(Table);
    if (vr != VR_y || order != 1 || table->n == 0) return false;
    *value = table->slope[row(table, c->s.time)];
    return true;
}
