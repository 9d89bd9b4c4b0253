/* The floor for cosim's speed: the depth loop of the three FMUs (controller, plant, mission)
   stepped Gauss-Seidel in that order by a bare C loop through their fmi2 functions, reading
   and recording what cosim reads and records (tests/benchmarks/bench_master.py), with nothing
   else in the way. Linux only (dlopen).

   usage: loop_floor STEPS H SEED C_LIB C_GUID P_LIB P_GUID M_LIB M_GUID VRS
     VRS: controller z_ref,z,u,alpha,scale; plant u,strong,seed,z,w,q,theta,d; mission
          z_ref,strong (15 value references, commas)
   Prints: steps per second of the stepping loop in this thread's CPU time (what the machine's other
   work does not inflate: bench_master.py compares CPU times), in wall time, and the last depth (a
   check). */

#define _POSIX_C_SOURCE 199309L
#include <dlfcn.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "fmi2Functions.h"

typedef struct {
    fmi2Component c;
    fmi2SetRealTYPE *set;
    fmi2GetRealTYPE *get;
    fmi2DoStepTYPE *step;
} Fmu;

static void logger(fmi2ComponentEnvironment e, fmi2String n, fmi2Status s, fmi2String c, fmi2String m, ...) {
    (void)e; (void)n; (void)c;
    if (s > fmi2Warning) fprintf(stderr, "%s\n", m);
}

static const fmi2CallbackFunctions callbacks = {logger, calloc, free, NULL, NULL};

#define LOAD(lib, name) (name##TYPE *)(void (*)(void))dlsym(lib, #name)

static int open_fmu(Fmu *f, const char *path, const char *guid, double stop, int seed_vr, int seed) {
    void *lib = dlopen(path, RTLD_NOW | RTLD_LOCAL);
    if (!lib) return fprintf(stderr, "%s\n", dlerror()), 0;
    fmi2InstantiateTYPE *instantiate = LOAD(lib, fmi2Instantiate);
    fmi2SetupExperimentTYPE *setup = LOAD(lib, fmi2SetupExperiment);
    fmi2EnterInitializationModeTYPE *enter = LOAD(lib, fmi2EnterInitializationMode);
    fmi2ExitInitializationModeTYPE *exit_init = LOAD(lib, fmi2ExitInitializationMode);
    fmi2SetIntegerTYPE *set_integer = LOAD(lib, fmi2SetInteger);
    f->set = LOAD(lib, fmi2SetReal);
    f->get = LOAD(lib, fmi2GetReal);
    f->step = LOAD(lib, fmi2DoStep);
    f->c = instantiate("floor", fmi2CoSimulation, guid, "", &callbacks, fmi2False, fmi2False);
    if (!f->c) return 0;
    if (setup(f->c, fmi2False, 0.0, 0.0, fmi2True, stop) > fmi2Warning) return 0;
    if (seed_vr >= 0) {
        fmi2ValueReference vr = (fmi2ValueReference)seed_vr;
        fmi2Integer value = seed;
        if (set_integer(f->c, &vr, 1, &value) > fmi2Warning) return 0;
    }
    return enter(f->c) <= fmi2Warning && exit_init(f->c) <= fmi2Warning;
}

int main(int argc, char **argv) {
    if (argc != 11) return fprintf(stderr, "usage: see the head of loop_floor.c\n"), 2;
    long steps = atol(argv[1]);
    double h = atof(argv[2]);
    int seed = atoi(argv[3]);
    unsigned v[15];
    char *p = argv[10];
    for (int i = 0; i < 15; i++) v[i] = (unsigned)strtoul(p, &p, 10), p += *p == ',';
    Fmu c, pl, m;
    double stop = steps * h;
    if (!open_fmu(&c, argv[4], argv[5], stop, -1, 0) || !open_fmu(&pl, argv[6], argv[7], stop, (int)v[7], seed) ||
        !open_fmu(&m, argv[8], argv[9], stop, -1, 0))
        return 1;
    const fmi2ValueReference c_in[2] = {v[0], v[1]}, c_out[3] = {v[2], v[3], v[4]};
    const fmi2ValueReference p_in[2] = {v[5], v[6]}, p_out[5] = {v[8], v[9], v[10], v[11], v[12]};
    const fmi2ValueReference m_out[2] = {v[13], v[14]};
    double *rec = malloc(sizeof(double) * 10 * (size_t)(steps + 1)); /* 3 + 5 + 2 per row, as cosim */
    if (!rec) return 1;
    double *row = rec;
    if (c.get(c.c, c_out, 3, row) > fmi2Warning || pl.get(pl.c, p_out, 5, row + 3) > fmi2Warning ||
        m.get(m.c, m_out, 2, row + 8) > fmi2Warning)
        return 1;
    struct timespec t0, t1, c0, c1;
    clock_gettime(CLOCK_MONOTONIC, &t0);
    clock_gettime(CLOCK_THREAD_CPUTIME_ID, &c0);
    for (long i = 0; i < steps; i++) {
        double t = i * h, *prev = row;
        row += 10;
        double in[2] = {prev[8], prev[3]}; /* z_ref and z of the last communication point */
        if (c.set(c.c, c_in, 2, in) > fmi2Warning || c.step(c.c, t, h, fmi2True) > fmi2Warning ||
            c.get(c.c, c_out, 3, row) > fmi2Warning)
            return 1;
        double pin[2] = {row[0], prev[9]}; /* u of this step (Gauss-Seidel), strong of the last point */
        if (pl.set(pl.c, p_in, 2, pin) > fmi2Warning || pl.step(pl.c, t, h, fmi2True) > fmi2Warning ||
            pl.get(pl.c, p_out, 5, row + 3) > fmi2Warning)
            return 1;
        if (m.step(m.c, t, h, fmi2True) > fmi2Warning || m.get(m.c, m_out, 2, row + 8) > fmi2Warning) return 1;
    }
    clock_gettime(CLOCK_THREAD_CPUTIME_ID, &c1);
    clock_gettime(CLOCK_MONOTONIC, &t1);
    double elapsed = (double)(t1.tv_sec - t0.tv_sec) + 1e-9 * (double)(t1.tv_nsec - t0.tv_nsec);
    double cpu = (double)(c1.tv_sec - c0.tv_sec) + 1e-9 * (double)(c1.tv_nsec - c0.tv_nsec);
    printf("%.1f %.1f %.17g\n", steps / cpu, steps / elapsed, row[3]);
    free(rec);
    return 0;
}
