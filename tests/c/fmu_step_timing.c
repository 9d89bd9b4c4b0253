/* Time fmi2DoStep of one FMU in a tight C loop (no Python in the way): the FMU's own cost
   per communication step. Compiled with the sources/ of a built FMU, like fmu_lifecycle.c.
   Usage: fmu_step_timing [steps]; prints nanoseconds per step. */

#define _POSIX_C_SOURCE 199309L
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "fmi2Functions.h"
#include "model_interface.h"

static void logger(fmi2ComponentEnvironment e, fmi2String n, fmi2Status s, fmi2String c, fmi2String m, ...) {
    (void)e; (void)n; (void)s; (void)c;
    fprintf(stderr, "%s\n", m);
}

int main(int argc, char **argv) {
    long steps = argc > 1 ? atol(argv[1]) : 144000;
    double h = 0.01;
    for (size_t i = 0; i < MODEL_N_VARIABLES; i++)
        if (strcmp(model_variables[i].name, "h") == 0) h = model_variables[i].start;
    fmi2CallbackFunctions cb = { logger, calloc, free, NULL, NULL };
    fmi2Component c = fmi2Instantiate("timing", fmi2CoSimulation, MODEL_GUID, "", &cb, fmi2False, fmi2False);
    if (!c) return 1;
    fmi2SetupExperiment(c, fmi2False, 0.0, 0.0, fmi2True, (steps + 1) * h);
    fmi2EnterInitializationMode(c);
    if (fmi2ExitInitializationMode(c) > fmi2Warning) return 1;
    fmi2ValueReference in = MODEL_N_VARIABLES;
    for (size_t i = 0; i < MODEL_N_VARIABLES && in == MODEL_N_VARIABLES; i++)
        if (model_variables[i].causality == CAUS_INPUT) in = (fmi2ValueReference)i;
    struct timespec a, b;
    clock_gettime(CLOCK_MONOTONIC, &a);
    for (long i = 0; i < steps; i++) {
        fmi2Real value = 20.0 * (double)i / (double)steps; /* a slowly moving input */
        if (in < MODEL_N_VARIABLES) fmi2SetReal(c, &in, 1, &value);
        if (fmi2DoStep(c, i * h, h, fmi2True) != fmi2OK) return 1;
    }
    clock_gettime(CLOCK_MONOTONIC, &b);
    double ns = ((b.tv_sec - a.tv_sec) * 1e9 + (b.tv_nsec - a.tv_nsec)) / (double)steps;
    printf("%s: %.0f ns per fmi2SetReal + fmi2DoStep (%ld steps of %g s)\n", MODEL_IDENTIFIER_STRING, ns, steps, h);
    fmi2FreeInstance(c);
    return 0;
}
