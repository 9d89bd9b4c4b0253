/* Time fmi2DoStep of a shipped FMU binary, loaded with dlopen as an importer loads it (no
   project code compiled in): the FMU's own cost per communication step, process wall time of
   the stepping loop. Several binaries can be timed in one process, in turn, so that they are
   compared under the same machine load.

   Usage: fmu_binary_timing STEPS H ROUNDS FMU_DIR GUID INPUTS [NAME=VALUE ...] [-- FMU_DIR GUID INPUTS ...]
     FMU_DIR  an extracted FMU (its binaries/linux64/<id>.so and resources/);
     INPUTS   comma-separated value references of the Real inputs, ramped 0 -> 20 over the run
              (as a depth would move), or '-' for none;
     VR=VALUE start values of Real parameters, set before initialisation.
   Prints, per FMU and round, nanoseconds per fmi2SetReal + fmi2DoStep. */

#define _POSIX_C_SOURCE 200809L
#include <dlfcn.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "fmi2Functions.h"

typedef struct {
    const char *dir, *guid;
    fmi2ValueReference inputs[8];
    size_t n_inputs;
    fmi2ValueReference set_vr[16];
    double set_value[16];
    size_t n_set;
    fmi2InstantiateTYPE *instantiate;
    fmi2SetupExperimentTYPE *setup;
    fmi2EnterInitializationModeTYPE *enter;
    fmi2ExitInitializationModeTYPE *exit_init;
    fmi2SetRealTYPE *set_real;
    fmi2DoStepTYPE *do_step;
    fmi2FreeInstanceTYPE *free_instance;
} Fmu;

static void logger(fmi2ComponentEnvironment e, fmi2String n, fmi2Status s, fmi2String c, fmi2String m, ...) {
    (void)e; (void)n; (void)c;
    if (s > fmi2Warning) fprintf(stderr, "%s\n", m);
}

static void *symbol(void *lib, const char *name) {
    void *f = dlsym(lib, name);
    if (!f) {
        fprintf(stderr, "no %s in the binary\n", name);
        exit(2);
    }
    return f;
}

static int load(Fmu *f) {
    char path[4096], id[256];
    const char *slash = strrchr(f->dir, '/');
    snprintf(id, sizeof id, "%s", slash ? slash + 1 : f->dir);
    char *dot = strstr(id, ".fmu");
    if (dot) *dot = '\0';
    snprintf(path, sizeof path, "%s/binaries/linux64/%s.so", f->dir, id);
    void *lib = dlopen(path, RTLD_NOW | RTLD_LOCAL);
    if (!lib) {
        fprintf(stderr, "%s\n", dlerror());
        return 0;
    }
    f->instantiate = (fmi2InstantiateTYPE *)symbol(lib, "fmi2Instantiate");
    f->setup = (fmi2SetupExperimentTYPE *)symbol(lib, "fmi2SetupExperiment");
    f->enter = (fmi2EnterInitializationModeTYPE *)symbol(lib, "fmi2EnterInitializationMode");
    f->exit_init = (fmi2ExitInitializationModeTYPE *)symbol(lib, "fmi2ExitInitializationMode");
    f->set_real = (fmi2SetRealTYPE *)symbol(lib, "fmi2SetReal");
    f->do_step = (fmi2DoStepTYPE *)symbol(lib, "fmi2DoStep");
    f->free_instance = (fmi2FreeInstanceTYPE *)symbol(lib, "fmi2FreeInstance");
    return 1;
}

static double now_ns(void) {
    struct timespec t;
    clock_gettime(CLOCK_MONOTONIC, &t);
    return t.tv_sec * 1e9 + t.tv_nsec;
}

static double run(const Fmu *f, long steps, double h) {
    fmi2CallbackFunctions cb = { logger, calloc, free, NULL, NULL };
    fmi2Component c = f->instantiate("timing", fmi2CoSimulation, f->guid, "", &cb, fmi2False, fmi2False);
    if (!c) return -1.0;
    for (size_t i = 0; i < f->n_set; i++) f->set_real(c, &f->set_vr[i], 1, &f->set_value[i]);
    f->setup(c, fmi2False, 0.0, 0.0, fmi2True, (double)(steps + 1) * h);
    f->enter(c);
    if (f->exit_init(c) > fmi2Warning) return -1.0;
    double a = now_ns();
    for (long i = 0; i < steps; i++) {
        fmi2Real value = 20.0 * (double)i / (double)steps;
        if (f->n_inputs) f->set_real(c, f->inputs, 1, &value); /* the first input moves */
        if (f->do_step(c, (double)i * h, h, fmi2True) != fmi2OK) return -1.0;
    }
    double ns = (now_ns() - a) / (double)steps;
    f->free_instance(c);
    return ns;
}

int main(int argc, char **argv) {
    if (argc < 7) {
        fprintf(stderr, "usage: fmu_binary_timing STEPS H ROUNDS FMU_DIR GUID INPUTS [VR=VALUE ...] [-- ...]\n");
        return 2;
    }
    long steps = atol(argv[1]);
    double h = atof(argv[2]);
    int rounds = atoi(argv[3]);
    Fmu fmus[8];
    size_t n = 0;
    for (int i = 4; i < argc && n < 8;) {
        Fmu *f = &fmus[n++];
        memset(f, 0, sizeof *f);
        f->dir = argv[i++];
        f->guid = argv[i++];
        if (strcmp(argv[i], "-") != 0)
            for (char *tok = strtok(argv[i], ","); tok && f->n_inputs < 8; tok = strtok(NULL, ","))
                f->inputs[f->n_inputs++] = (fmi2ValueReference)atol(tok);
        i++;
        while (i < argc && strcmp(argv[i], "--") != 0 && f->n_set < 16) {
            char *eq = strchr(argv[i], '=');
            if (!eq) return 2;
            f->set_vr[f->n_set] = (fmi2ValueReference)atol(argv[i]);
            f->set_value[f->n_set++] = atof(eq + 1);
            i++;
        }
        if (i < argc) i++; /* the -- */
        if (!load(f)) return 1;
    }
    for (int r = 0; r < rounds; r++)
        for (size_t k = 0; k < n; k++) {
            double ns = run(&fmus[k], steps, h);
            if (ns < 0) return 1;
            printf("%zu %.1f\n", k, ns);
        }
    return 0;
}
