/* The plant FMU alone, stepped as a master that accumulates its time would step it (t += h),
   through its fmi2 functions loaded at run time: the communication steps come from a file, one
   per line, and may vary. u = 0.3 rad and the internal-wave gate on throughout, the sea's seed
   given. Every output is printed as the hex bit pattern of the double (no printf rounding).

   usage: plant_steps PLANT_LIB GUID VRS SEED STEPS_FILE
     VRS: u,strong,seed,z,q,d_wave,d_strong (value references, commas)
   Output: one line per step end: t z q d_wave d_strong, each as 16 hex digits. */

#include <dlfcn.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "fmi2Functions.h"

static void die(const char *what) {
    fprintf(stderr, "plant_steps: %s\n", what);
    exit(2);
}

static void logger(fmi2ComponentEnvironment env, fmi2String name, fmi2Status status, fmi2String category,
                   fmi2String message, ...) {
    (void)env;
    if (status >= fmi2Warning) fprintf(stderr, "[%s] %s: %s\n", name, category, message);
}

static void *symbol(void *lib, const char *name) {
    void *f = dlsym(lib, name);
    if (!f) die(name);
    return f;
}

static void ok(fmi2Status st, const char *what) {
    if (st > fmi2Warning) die(what);
}

static void print_bits(double x) {
    uint64_t bits;
    memcpy(&bits, &x, sizeof bits);
    printf(" %016llx", (unsigned long long)bits);
}

int main(int argc, char **argv) {
    if (argc != 6) die("usage: PLANT_LIB GUID VRS SEED STEPS_FILE");
    void *lib = dlopen(argv[1], RTLD_NOW | RTLD_LOCAL);
    if (!lib) die(argv[1]);
    fmi2InstantiateTYPE *instantiate = (fmi2InstantiateTYPE *)(intptr_t)symbol(lib, "fmi2Instantiate");
    fmi2SetupExperimentTYPE *setup = (fmi2SetupExperimentTYPE *)(intptr_t)symbol(lib, "fmi2SetupExperiment");
    fmi2EnterInitializationModeTYPE *enter =
        (fmi2EnterInitializationModeTYPE *)(intptr_t)symbol(lib, "fmi2EnterInitializationMode");
    fmi2ExitInitializationModeTYPE *exit_init =
        (fmi2ExitInitializationModeTYPE *)(intptr_t)symbol(lib, "fmi2ExitInitializationMode");
    fmi2SetRealTYPE *set_real = (fmi2SetRealTYPE *)(intptr_t)symbol(lib, "fmi2SetReal");
    fmi2SetIntegerTYPE *set_integer = (fmi2SetIntegerTYPE *)(intptr_t)symbol(lib, "fmi2SetInteger");
    fmi2GetRealTYPE *get_real = (fmi2GetRealTYPE *)(intptr_t)symbol(lib, "fmi2GetReal");
    fmi2DoStepTYPE *do_step = (fmi2DoStepTYPE *)(intptr_t)symbol(lib, "fmi2DoStep");
    fmi2FreeInstanceTYPE *free_instance = (fmi2FreeInstanceTYPE *)(intptr_t)symbol(lib, "fmi2FreeInstance");

    unsigned vr[7];
    if (sscanf(argv[3], "%u,%u,%u,%u,%u,%u,%u", &vr[0], &vr[1], &vr[2], &vr[3], &vr[4], &vr[5], &vr[6]) != 7)
        die("VRS must be seven value references");
    const fmi2ValueReference in[2] = { vr[0], vr[1] }, seed_vr = vr[2], out[4] = { vr[3], vr[4], vr[5], vr[6] };
    const fmi2Integer seed = atoi(argv[4]);
    FILE *steps = fopen(argv[5], "r");
    if (!steps) die(argv[5]);

    static const fmi2CallbackFunctions callbacks = { logger, calloc, free, NULL, NULL };
    fmi2Component c = instantiate("plant", fmi2CoSimulation, argv[2], "", &callbacks, fmi2False, fmi2False);
    if (!c) die("instantiation failed");
    const double held[2] = { 0.3, 1.0 };
    ok(setup(c, fmi2False, 0.0, 0.0, fmi2False, 0.0), "setup");
    ok(set_integer(c, &seed_vr, 1, &seed), "seed");
    ok(enter(c), "enter init");
    ok(set_real(c, in, 2, held), "inputs");
    ok(exit_init(c), "exit init");
    double t = 0.0, h, x[4];
    while (fscanf(steps, "%lf", &h) == 1) {
        ok(do_step(c, t, h, fmi2True), "step");
        t += h;
        ok(get_real(c, out, 4, x), "get");
        print_bits(t);
        for (int k = 0; k < 4; k++) print_bits(x[k]);
        printf("\n");
    }
    fclose(steps);
    free_instance(c);
    return 0;
}
