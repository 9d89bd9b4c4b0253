/* One FMI 3.0 co-simulation FMU binary, loaded at run time as an importer loads it, stepped on a
   fixed step from 0 with its start values; after every step the Float64 variables named by value
   reference are printed as the hex bit patterns of the doubles (every bit compared, no printf
   rounding between). Built for the machine and for aarch64-linux (run under qemu-user), so that
   the two binaries of one FMU can be compared on the same run.

   usage: one_fmu LIB TOKEN VRS STOP STEP
     VRS: comma-separated value references of Float64 variables
   Exit 0 if every call returned OK or Warning. */

#define _POSIX_C_SOURCE 200809L
#include <dlfcn.h>
#include <inttypes.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "fmi3Functions.h"

#define MAX_VRS 16

static void *symbol(void *lib, const char *name) {
    void *f = dlsym(lib, name);
    if (!f) {
        fprintf(stderr, "missing %s\n", name);
        exit(2);
    }
    return f;
}

static void logger(fmi3InstanceEnvironment env, fmi3Status status, fmi3String category, fmi3String message) {
    (void)env;
    if (status > fmi3Warning) fprintf(stderr, "[%s] %s\n", category, message);
}

int main(int argc, char **argv) {
    if (argc != 6) {
        fprintf(stderr, "usage: one_fmu LIB TOKEN VRS STOP STEP\n");
        return 2;
    }
    void *lib = dlopen(argv[1], RTLD_NOW | RTLD_LOCAL);
    if (!lib) {
        fprintf(stderr, "%s\n", dlerror());
        return 2;
    }
    fmi3ValueReference vrs[MAX_VRS];
    size_t n = 0;
    for (char *tok = strtok(argv[3], ","); tok && n < MAX_VRS; tok = strtok(NULL, ",")) vrs[n++] = (fmi3ValueReference)atol(tok);
    double stop = atof(argv[4]), h = atof(argv[5]);
    fmi3InstantiateCoSimulationTYPE *instantiate = (fmi3InstantiateCoSimulationTYPE *)symbol(lib, "fmi3InstantiateCoSimulation");
    fmi3EnterInitializationModeTYPE *enter = (fmi3EnterInitializationModeTYPE *)symbol(lib, "fmi3EnterInitializationMode");
    fmi3ExitInitializationModeTYPE *exit_init = (fmi3ExitInitializationModeTYPE *)symbol(lib, "fmi3ExitInitializationMode");
    fmi3DoStepTYPE *do_step = (fmi3DoStepTYPE *)symbol(lib, "fmi3DoStep");
    fmi3GetFloat64TYPE *get = (fmi3GetFloat64TYPE *)symbol(lib, "fmi3GetFloat64");
    fmi3FreeInstanceTYPE *free_instance = (fmi3FreeInstanceTYPE *)symbol(lib, "fmi3FreeInstance");
    fmi3Instance c = instantiate("one", argv[2], "", fmi3False, fmi3False, fmi3False, fmi3False, NULL, 0, NULL,
                                 logger, NULL);
    if (!c || enter(c, fmi3False, 0.0, 0.0, fmi3True, stop) > fmi3Warning || exit_init(c) > fmi3Warning) return 1;
    long steps = (long)(stop / h + 0.5);
    double values[MAX_VRS];
    for (long i = 0; i < steps; i++) {
        fmi3Boolean event, terminate, early;
        fmi3Float64 last;
        if (do_step(c, (double)i * h, h, fmi3True, &event, &terminate, &early, &last) > fmi3Warning) return 1;
        if (get(c, vrs, n, values, n) > fmi3Warning) return 1;
        for (size_t k = 0; k < n; k++) {
            uint64_t bits;
            memcpy(&bits, &values[k], sizeof bits);
            printf("%016" PRIx64 "%c", bits, k + 1 < n ? ' ' : '\n');
        }
    }
    free_instance(c);
    dlclose(lib);
    return 0;
}
