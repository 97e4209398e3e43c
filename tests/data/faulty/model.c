/* Fails on purpose at t_fault: a NaN output, a crash of the whole process, fmi2Error or fmi2Fatal, or a SIGTERM
   to its own process (what a scheduler sends, landing while the FMU steps); or refuses its parameters when
   initialised (fault 6: what an FMU does with a value it cannot use); or ends the process with exit(3)
   (fault 7: what a library that "handles" an error by exiting does); or sends its process SIGTERM and never
   returns from fmi2DoStep (fault 8: a hung FMU that a stop flag cannot reach). */
#include <math.h>
#include <signal.h>
#include <stdlib.h>
#include <unistd.h>

#include "runtime.h"

const size_t model_state_size = 0;

void model_init(Instance *c) {
    if (INT(fault) == 6) rt_fail(c, "t_fault = %g: the faulty model refuses its parameters as asked", R(t_fault));
}
void model_derivatives(Instance *c) { (void)c; }
bool model_output_derivative(Instance *c, int vr, int order, double *value) {
    (void)c, (void)vr, (void)order, (void)value;
    return false;
}

void model_outputs(Instance *c) { R(y) = INT(fault) == 1 && c->s.time >= R(t_fault) ? NAN : c->s.time; }

void model_event(Instance *c, bool end_of_step) {
    if (!end_of_step || c->s.time < R(t_fault)) return;
    if (INT(fault) == 2) raise(SIGSEGV); /* what a buggy FMU does to its importer */
    if (INT(fault) == 3) rt_fail(c, "the faulty model fails as asked");
    if (INT(fault) == 4) rt_fatal(c, "the faulty model fails fatally as asked");
    if (INT(fault) == 7) exit(3);
    if (INT(fault) == 5 && !R(signalled)) {
        R(signalled) = 1;
        raise(SIGTERM);
    }
    if (INT(fault) == 8) {
        raise(SIGTERM);
        for (;;) pause();
    }
}
