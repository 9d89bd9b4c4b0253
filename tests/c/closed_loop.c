/* The depth loop in C: the controller and plant FMUs' binaries loaded at run time and stepped
   Gauss-Seidel (controller first) through their fmi2 functions, as an importer would; built
   with -DFMI_VERSION=3, through their fmi3 functions instead (the same loop, the same output).

   The same source builds for Linux (dlopen) and for Windows (LoadLibrary, with mingw-w64),
   so the linux64 .so and the win64 .dll of the same FMU can be run on the same loop (the
   .exe under Wine) and their outputs compared. Every recorded value is printed as the hex
   bit pattern of the double: the comparison sees every bit, with no printf rounding between.

   usage: closed_loop CONTROLLER_LIB CONTROLLER_GUID PLANT_LIB PLANT_GUID VRS STOP STEP PRECISION
                      [CONTROLLER_PREFIX PLANT_PREFIX]
     VRS: controller z_ref,z,u then plant u,strong,z,q,theta,d (value references, commas)
     PRECISION: 53 or 64 sets the x87 precision control before anything runs (Windows only:
                mingw-w64's math library is x87 code that depends on it), "default" leaves it.
     PREFIXES: the FMI function prefixes of source-code FMUs linked into one library
               (FMI2_FUNCTION_PREFIX / FMI3_FUNCTION_PREFIX: vdsiflc_plant_fmi2DoStep).
   Output: one line per step: t u z q theta d, each as 16 hex digits. Exit 0 if every call
   returned OK or Warning. */

#include <stdarg.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#ifndef FMI_VERSION
#define FMI_VERSION 2
#endif

#if FMI_VERSION == 3
#include "fmi3Functions.h"
typedef fmi3Instance Instance;
typedef fmi3ValueReference ValueReference;
typedef fmi3Status Status;
#define STATUS_WARNING fmi3Warning
#else
#include "fmi2Functions.h"
typedef fmi2Component Instance;
typedef fmi2ValueReference ValueReference;
typedef fmi2Status Status;
#define STATUS_WARNING fmi2Warning
#endif

#ifdef _WIN32
#include <windows.h>
typedef HMODULE Library;
static Library open_library(const char *path) { return LoadLibraryA(path); }
static void *raw_symbol(Library lib, const char *name) { return (void *)(intptr_t)GetProcAddress(lib, name); }
#else
#include <dlfcn.h>
typedef void *Library;
static Library open_library(const char *path) { return dlopen(path, RTLD_NOW | RTLD_LOCAL); }
static void *raw_symbol(Library lib, const char *name) { return dlsym(lib, name); }
#endif

static void die(const char *what) {
    fprintf(stderr, "closed_loop: %s\n", what);
    exit(2);
}

static const char *prefix = ""; /* of the library being loaded */

static void *symbol(Library lib, const char *name) {
    char full[256];
    snprintf(full, sizeof full, "%s%s", prefix, name);
    return raw_symbol(lib, full);
}

#define GET(api, lib, field, name) \
    do { if (!((api)->field = (void *)symbol(lib, name))) die("missing symbol " name); } while (0)

/* Per FMI version: the functions the loop calls, and the same five operations over them. */
#if FMI_VERSION == 3
typedef struct {
    fmi3InstantiateCoSimulationTYPE *instantiate;
    fmi3EnterInitializationModeTYPE *enter_init;
    fmi3ExitInitializationModeTYPE *exit_init;
    fmi3SetFloat64TYPE *set_real;
    fmi3GetFloat64TYPE *get_real;
    fmi3DoStepTYPE *do_step;
    fmi3TerminateTYPE *terminate;
    fmi3FreeInstanceTYPE *free_instance;
} Api;

static void logger(fmi3InstanceEnvironment env, fmi3Status status, fmi3String category, fmi3String message) {
    (void)env;
    if (status >= fmi3Warning) fprintf(stderr, "%s: %s\n", category, message);
}

static Api load(const char *path) {
    Library lib = open_library(path);
    if (!lib) die(path);
    Api a;
    GET(&a, lib, instantiate, "fmi3InstantiateCoSimulation");
    GET(&a, lib, enter_init, "fmi3EnterInitializationMode");
    GET(&a, lib, exit_init, "fmi3ExitInitializationMode");
    GET(&a, lib, set_real, "fmi3SetFloat64");
    GET(&a, lib, get_real, "fmi3GetFloat64");
    GET(&a, lib, do_step, "fmi3DoStep");
    GET(&a, lib, terminate, "fmi3Terminate");
    GET(&a, lib, free_instance, "fmi3FreeInstance");
    return a;
}

static Instance instantiate(const Api *a, const char *name, const char *token) {
    return a->instantiate(name, token, "", fmi3False, fmi3False, fmi3False, fmi3False, NULL, 0, NULL, logger, NULL);
}
static Status initialise(const Api *a, Instance c, double stop) {
    return a->enter_init(c, fmi3False, 0.0, 0.0, fmi3True, stop);
}
static Status set_reals(const Api *a, Instance c, const ValueReference *vr, size_t n, const double *x) {
    return a->set_real(c, vr, n, x, n);
}
static Status get_reals(const Api *a, Instance c, const ValueReference *vr, size_t n, double *x) {
    return a->get_real(c, vr, n, x, n);
}
static Status do_step(const Api *a, Instance c, double t, double h) {
    fmi3Boolean event, terminate, early;
    fmi3Float64 last;
    Status st = a->do_step(c, t, h, fmi3True, &event, &terminate, &early, &last);
    if (st <= fmi3Warning && (event || terminate || early || last != t + h)) die("fmi3DoStep's out-arguments");
    return st;
}
#else
typedef struct {
    fmi2InstantiateTYPE *instantiate;
    fmi2SetupExperimentTYPE *setup;
    fmi2EnterInitializationModeTYPE *enter_init;
    fmi2ExitInitializationModeTYPE *exit_init;
    fmi2SetRealTYPE *set_real;
    fmi2GetRealTYPE *get_real;
    fmi2DoStepTYPE *do_step;
    fmi2TerminateTYPE *terminate;
    fmi2FreeInstanceTYPE *free_instance;
} Api;

static void logger(fmi2ComponentEnvironment env, fmi2String name, fmi2Status status, fmi2String category,
                   fmi2String message, ...) {
    (void)env;
    if (status >= fmi2Warning) fprintf(stderr, "[%s] %s: %s\n", name, category, message);
}

static const fmi2CallbackFunctions callbacks = { logger, calloc, free, NULL, NULL };

static Api load(const char *path) {
    Library lib = open_library(path);
    if (!lib) die(path);
    Api a;
    GET(&a, lib, instantiate, "fmi2Instantiate");
    GET(&a, lib, setup, "fmi2SetupExperiment");
    GET(&a, lib, enter_init, "fmi2EnterInitializationMode");
    GET(&a, lib, exit_init, "fmi2ExitInitializationMode");
    GET(&a, lib, set_real, "fmi2SetReal");
    GET(&a, lib, get_real, "fmi2GetReal");
    GET(&a, lib, do_step, "fmi2DoStep");
    GET(&a, lib, terminate, "fmi2Terminate");
    GET(&a, lib, free_instance, "fmi2FreeInstance");
    return a;
}

static Instance instantiate(const Api *a, const char *name, const char *guid) {
    return a->instantiate(name, fmi2CoSimulation, guid, "", &callbacks, fmi2False, fmi2False);
}
static Status initialise(const Api *a, Instance c, double stop) {
    Status st = a->setup(c, fmi2False, 0.0, 0.0, fmi2True, stop);
    return st > fmi2Warning ? st : a->enter_init(c);
}
static Status set_reals(const Api *a, Instance c, const ValueReference *vr, size_t n, const double *x) {
    return a->set_real(c, vr, n, x);
}
static Status get_reals(const Api *a, Instance c, const ValueReference *vr, size_t n, double *x) {
    return a->get_real(c, vr, n, x);
}
static Status do_step(const Api *a, Instance c, double t, double h) {
    return a->do_step(c, t, h, fmi2True);
}
#endif

static void ok(Status st, const char *what) {
    if (st > STATUS_WARNING) die(what);
}

static void print_bits(double x) {
    uint64_t bits;
    memcpy(&bits, &x, sizeof bits);
    printf(" %016llx", (unsigned long long)bits);
}

int main(int argc, char **argv) {
    if (argc != 9 && argc != 11)
        die("usage: CONTROLLER_LIB CONTROLLER_GUID PLANT_LIB PLANT_GUID VRS STOP STEP PRECISION [PREFIXES]");
#if defined(_WIN32) && defined(__x86_64__)
    /* the precision-control bits 8-9 of the x87 control word, set directly: the CRT's
       _controlfp ignores _MCW_PC on x64 */
    if (strcmp(argv[8], "53") == 0 || strcmp(argv[8], "64") == 0) {
        unsigned short cw;
        __asm__ __volatile__("fnstcw %0" : "=m"(cw));
        cw = (unsigned short)((cw & ~0x300u) | (strcmp(argv[8], "53") == 0 ? 0x200u : 0x300u));
        __asm__ __volatile__("fldcw %0" : : "m"(cw));
        __asm__ __volatile__("fnstcw %0" : "=m"(cw));
        fprintf(stderr, "x87 control word 0x%04x\n", cw);
    }
#endif
    unsigned vr[9];
    if (sscanf(argv[5], "%u,%u,%u,%u,%u,%u,%u,%u,%u", &vr[0], &vr[1], &vr[2], &vr[3], &vr[4], &vr[5], &vr[6],
               &vr[7], &vr[8]) != 9)
        die("VRS must be nine value references");
    const ValueReference c_in[2] = { vr[0], vr[1] }, c_u = vr[2];
    const ValueReference p_u = vr[3], p_strong = vr[4], p_out[4] = { vr[5], vr[6], vr[7], vr[8] };
    const double stop = atof(argv[6]), step = atof(argv[7]);
    if (!(stop > 0.0 && step > 0.0)) die("STOP and STEP must be > 0");

    prefix = argc == 11 ? argv[9] : "";
    Api ca = load(argv[1]);
    prefix = argc == 11 ? argv[10] : "";
    Api pa = load(argv[3]);
    Instance c = instantiate(&ca, "controller", argv[2]);
    Instance p = instantiate(&pa, "plant", argv[4]);
    if (!c || !p) die("instantiation failed");
    ok(initialise(&ca, c, stop), "controller enter init");
    ok(initialise(&pa, p, stop), "plant enter init");
    ok(ca.exit_init(c), "controller exit init");
    ok(pa.exit_init(p), "plant exit init");

    const long n = (long)(stop / step + 0.5);
    double out[4] = { 0.0, 0.0, 0.0, 0.0 };
    ok(get_reals(&pa, p, p_out, 4, out), "plant get");
    for (long i = 0; i < n; i++) {
        double t = (double)i * step;
        /* a dive to 20 m, then 30 m at 60 s; the internal wave on over [40, 70) s */
        double in[2] = { t < 60.0 ? 20.0 : 30.0, out[0] }, gate = (t >= 40.0 && t < 70.0) ? 1.0 : 0.0, u;
        ok(set_reals(&ca, c, c_in, 2, in), "controller set");
        ok(do_step(&ca, c, t, step), "controller step");
        ok(get_reals(&ca, c, &c_u, 1, &u), "controller get");
        ok(set_reals(&pa, p, &p_u, 1, &u), "plant set u");
        ok(set_reals(&pa, p, &p_strong, 1, &gate), "plant set strong");
        ok(do_step(&pa, p, t, step), "plant step");
        ok(get_reals(&pa, p, p_out, 4, out), "plant get");
        print_bits(t + step);
        print_bits(u);
        for (int k = 0; k < 4; k++) print_bits(out[k]);
        printf("\n");
    }
    ok(ca.terminate(c), "controller terminate");
    ok(pa.terminate(p), "plant terminate");
    ca.free_instance(c);
    pa.free_instance(p);
    return 0;
}
