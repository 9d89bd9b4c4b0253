/* Lifecycle and abuse of one FMI 3.0 FMU, in C, for valgrind and AddressSanitizer: the FMI 3.0
   twin of fmu_lifecycle.c.

   Compiled together with the sources/ of a built FMI 3.0 FMU (it includes the generated
   model_interface.h, so it works for any model of the project) and linked with
   -Wl,--wrap=malloc,--wrap=calloc,--wrap=realloc,--wrap=free: FMI 3.0 passes the FMU no
   memory callbacks, so the FMU's own calls to the C allocator are counted here instead. It
   runs N full lifecycles (instantiate, initialise, step, FMU state get/serialise/deserialise/
   set, reset, free), drives every error path it knows once per cycle, checks that fmi3DoStep
   allocates nothing and that every allocation is freed. Exit status 0 only if every check
   passed. */

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "fmi3Functions.h"
#include "model_interface.h"

static long live_blocks, allocations, failures, checks;

void *__real_malloc(size_t n);
void *__real_calloc(size_t n, size_t size);
void *__real_realloc(void *p, size_t n);
void __real_free(void *p);
void *__wrap_malloc(size_t n);
void *__wrap_calloc(size_t n, size_t size);
void *__wrap_realloc(void *p, size_t n);
void __wrap_free(void *p);

void *__wrap_malloc(size_t n) {
    void *p = __real_malloc(n);
    if (p) live_blocks++, allocations++;
    return p;
}
void *__wrap_calloc(size_t n, size_t size) {
    void *p = __real_calloc(n, size);
    if (p) live_blocks++, allocations++;
    return p;
}
void *__wrap_realloc(void *p, size_t n) {
    void *q = __real_realloc(p, n);
    if (q && !p) live_blocks++;
    if (q) allocations++;
    return q;
}
void __wrap_free(void *p) {
    if (p) live_blocks--;
    __real_free(p);
}

static long messages;
static void logger(fmi3InstanceEnvironment env, fmi3Status status, fmi3String category, fmi3String message) {
    (void)env; (void)status; (void)category;
    if (message && message[0]) messages++;
}

#define CHECK(cond) do { checks++; if (!(cond)) { failures++; \
    fprintf(stderr, "%s:%d: check failed: %s\n", __FILE__, __LINE__, #cond); } } while (0)
/* an error status that came with a log message */
#define REFUSED(call) do { long before = messages; fmi3Status st_ = (call); \
    CHECK(st_ == fmi3Error); CHECK(messages > before); } while (0)

static double step_size(void) {
    for (size_t i = 0; i < MODEL_N_VARIABLES; i++)
        if (strcmp(model_variables[i].name, "h") == 0) return model_variables[i].start;
    return 0.01;
}

static fmi3ValueReference first_of(Causality c, VarType t) {
    for (size_t i = 0; i < MODEL_N_VARIABLES; i++)
        if (model_variables[i].causality == c && model_variables[i].type == t && model_fmi3_size[i] == 1)
            return (fmi3ValueReference)i;
    return (fmi3ValueReference)MODEL_N_VARIABLES;
}

static fmi3Instance instantiate(const char *name) {
    return fmi3InstantiateCoSimulation(name, MODEL_GUID, "", fmi3False, fmi3False, fmi3False, fmi3False, NULL, 0,
                                       NULL, logger, NULL);
}

static fmi3Boolean ev, term, early;
static fmi3Float64 last;
#define STEP(c, t, h) fmi3DoStep(c, t, h, fmi3True, &ev, &term, &early, &last)

/* The models' optional paths, on every other lifecycle: the controller's derivative of -z (a
   second history) and the plant's stern-plane servo (a ninth state). */
static void set_options(fmi3Instance c) {
    for (size_t i = 0; i < MODEL_N_VARIABLES; i++) {
        fmi3ValueReference vr = (fmi3ValueReference)i;
        if (strcmp(model_variables[i].name, "fd_input") == 0) {
            fmi3Int32 value = 1;
            CHECK(fmi3SetInt32(c, &vr, 1, &value, 1) == fmi3OK);
        } else if (strcmp(model_variables[i].name, "servo_tau") == 0) {
            fmi3Float64 value = 0.2;
            CHECK(fmi3SetFloat64(c, &vr, 1, &value, 1) == fmi3OK);
        }
    }
}

static fmi3Instance ready(double stop, int options) {
    fmi3Instance c = instantiate("lifecycle");
    CHECK(c != NULL);
    if (!c) return NULL;
    if (options) set_options(c);
    CHECK(fmi3EnterInitializationMode(c, fmi3False, 0.0, 0.0, fmi3True, stop) == fmi3OK);
    fmi3ValueReference in = first_of(CAUS_INPUT, VT_REAL);
    fmi3Float64 one = 1.0;
    if (in < MODEL_N_VARIABLES) CHECK(fmi3SetFloat64(c, &in, 1, &one, 1) == fmi3OK);
    CHECK(fmi3ExitInitializationMode(c) <= fmi3Warning);
    return c;
}

static void lifecycle(double h, int options) {
    fmi3Instance c = ready(1.0, options);
    if (!c) return;
    for (int i = 0; i < 20; i++) {
        CHECK(STEP(c, i * h, h) == fmi3OK);
        CHECK(!ev && !term && !early && fabs(last - (i + 1) * h) < 1e-12);
    }
    fmi3FMUState state = NULL, copy = NULL;
    size_t size = 0;
    CHECK(fmi3GetFMUState(c, &state) == fmi3OK);
    CHECK(fmi3GetFMUState(c, &state) == fmi3OK); /* overwrites the previous one */
    CHECK(fmi3SerializedFMUStateSize(c, state, &size) == fmi3OK && size > 0);
    fmi3Byte *bytes = malloc(size);
    CHECK(fmi3SerializeFMUState(c, state, bytes, size) == fmi3OK);
    CHECK(fmi3DeserializeFMUState(c, bytes, size, &copy) == fmi3OK);
    CHECK(STEP(c, 20 * h, h) == fmi3OK);
    CHECK(fmi3SetFMUState(c, copy) == fmi3OK);
    CHECK(STEP(c, 20 * h, h) == fmi3OK);
    free(bytes);
    CHECK(fmi3FreeFMUState(c, &state) == fmi3OK && state == NULL);
    CHECK(fmi3FreeFMUState(c, &copy) == fmi3OK);
    CHECK(fmi3Terminate(c) == fmi3OK);
    CHECK(fmi3Reset(c) == fmi3OK);
    fmi3FreeInstance(c);
}

static void abuse(double h) {
    fmi3ValueReference vr = 0, bad_vr = MODEL_N_VARIABLES + 7, time_vr = MODEL_FMI3_TIME_VR;
    fmi3ValueReference out = first_of(CAUS_OUTPUT, VT_REAL);
    fmi3Float64 x = 0.0, xs[2] = { 0.0, 0.0 }, nan_value = NAN;
    fmi3Int32 i = 0;
    fmi3Float32 f = 0.0f;

    CHECK(fmi3InstantiateCoSimulation("x", "{wrong}", "", 0, 0, 0, 0, NULL, 0, NULL, logger, NULL) == NULL);
    CHECK(fmi3InstantiateCoSimulation("", MODEL_GUID, "", 0, 0, 0, 0, NULL, 0, NULL, logger, NULL) == NULL);
    CHECK(fmi3InstantiateCoSimulation(NULL, MODEL_GUID, "", 0, 0, 0, 0, NULL, 0, NULL, logger, NULL) == NULL);
    CHECK(fmi3InstantiateCoSimulation("x", NULL, "", 0, 0, 0, 0, NULL, 0, NULL, logger, NULL) == NULL);
    CHECK(fmi3InstantiateCoSimulation("x", MODEL_GUID, "", 0, 0, 1, 0, NULL, 0, NULL, logger, NULL) == NULL);
    CHECK(fmi3InstantiateCoSimulation("x", MODEL_GUID, "", 0, 0, 0, 0, &vr, 1, NULL, logger, NULL) == NULL);
    CHECK(fmi3InstantiateModelExchange("x", MODEL_GUID, "", 0, 0, NULL, logger) == NULL);
    CHECK(fmi3InstantiateScheduledExecution("x", MODEL_GUID, "", 0, 0, NULL, logger, NULL, NULL, NULL) == NULL);
    fmi3Instance quiet = fmi3InstantiateCoSimulation("x", MODEL_GUID, "", 0, 0, 0, 0, NULL, 0, NULL, NULL, NULL);
    CHECK(quiet != NULL); /* no logger is allowed */
    CHECK(fmi3DoStep(quiet, 0.0, h, fmi3True, &ev, &term, &early, &last) == fmi3Error); /* and silent */
    fmi3FreeInstance(quiet);
    CHECK(STEP(NULL, 0.0, h) == fmi3Error);
    CHECK(fmi3GetFloat64(NULL, &vr, 1, &x, 1) == fmi3Error);
    fmi3FreeInstance(NULL);

    fmi3Instance c = instantiate("abuse");
    CHECK(c != NULL);
    if (!c) return;
#define AGAIN CHECK(fmi3Reset(c) == fmi3OK)
    REFUSED(STEP(c, 0.0, h)); AGAIN;                              /* not initialised */
    REFUSED(fmi3GetFloat64(c, &vr, 1, &x, 1)); AGAIN;             /* getters need initialisation */
    REFUSED(fmi3SetFloat64(c, &bad_vr, 1, &x, 1)); AGAIN;
    REFUSED(fmi3SetFloat64(c, &vr, 1, &nan_value, 1)); AGAIN;
    REFUSED(fmi3SetFloat64(c, &out, 1, &x, 1)); AGAIN;            /* an output */
    REFUSED(fmi3SetFloat64(c, &time_vr, 1, &x, 1)); AGAIN;        /* the independent variable */
    REFUSED(fmi3SetFloat64(c, &vr, 1, xs, 2)); AGAIN;             /* nValues does not match */
    REFUSED(fmi3SetInt32(c, &vr, 1, &i, 1)); AGAIN;               /* type mismatch (vr 0 is a Float64) */
    REFUSED(fmi3SetFloat32(c, &vr, 1, &f, 1)); AGAIN;             /* no Float32 variables */
    REFUSED(fmi3SetFloat64(c, NULL, 1, &x, 1)); AGAIN;
    REFUSED(fmi3SetFloat64(c, &vr, 1, NULL, 1)); AGAIN;
    REFUSED(fmi3SetDebugLogging(c, fmi3True, 1, NULL)); AGAIN;
    const char *unknown[] = { "logNothing" };
    REFUSED(fmi3SetDebugLogging(c, fmi3True, 1, unknown)); AGAIN;
    CHECK(fmi3SetDebugLogging(c, fmi3True, 0, NULL) == fmi3OK);  /* all categories on */
    CHECK(fmi3SetDebugLogging(c, fmi3False, 0, NULL) == fmi3OK);
    REFUSED(fmi3GetFMUState(c, NULL)); AGAIN;
    REFUSED(fmi3SetFMUState(c, NULL)); AGAIN;
    REFUSED(fmi3DeserializeFMUState(c, NULL, 10, NULL)); AGAIN;
    REFUSED(fmi3EnterEventMode(c)); AGAIN;
    REFUSED(fmi3EnterStepMode(c)); AGAIN;
    REFUSED(fmi3EnterConfigurationMode(c)); AGAIN;
    REFUSED(fmi3SetTime(c, 1.0)); AGAIN;                          /* model exchange */
    REFUSED(fmi3GetClock(c, &vr, 1, NULL)); AGAIN;
    REFUSED(fmi3EnterInitializationMode(c, fmi3False, 0.0, NAN, fmi3False, 0.0)); AGAIN;
    REFUSED(fmi3EnterInitializationMode(c, fmi3False, 0.0, 1.0, fmi3True, 0.5)); AGAIN;
    fmi3FreeInstance(c);

    /* a good blob, then every single-byte corruption of its header and some of its payload */
    c = ready(1.0, 0);
    if (!c) return;
    for (int k = 0; k < 5; k++) CHECK(STEP(c, k * h, h) == fmi3OK);
    CHECK(fmi3GetFloat64(c, &time_vr, 1, &x, 1) == fmi3OK && fabs(x - 5 * h) < 1e-12);
    REFUSED(fmi3DoStep(c, 5 * h, h, fmi3True, NULL, &term, &early, &last));
    fmi3FMUState state = NULL, restored = NULL;
    size_t size = 0;
    CHECK(fmi3GetFMUState(c, &state) == fmi3OK); /* of the error state */
    CHECK(fmi3Reset(c) == fmi3OK);
    CHECK(fmi3SetFMUState(c, state) == fmi3OK);   /* back in the error state: steps refused */
    REFUSED(STEP(c, 5 * h, h));
    CHECK(fmi3FreeFMUState(c, &state) == fmi3OK && state == NULL);
    fmi3FreeInstance(c);
    c = ready(1.0, 0);
    if (!c) return;
    for (int k = 0; k < 5; k++) CHECK(STEP(c, k * h, h) == fmi3OK);
    CHECK(fmi3GetFMUState(c, &state) == fmi3OK);
    CHECK(fmi3SerializedFMUStateSize(c, state, &size) == fmi3OK);
    fmi3Byte *good = malloc(size), *bad = malloc(size);
    CHECK(fmi3SerializeFMUState(c, state, good, size) == fmi3OK);
    REFUSED(fmi3SerializeFMUState(c, state, good, size - 1)); /* buffer too small */
    CHECK(fmi3SetFMUState(c, state) == fmi3OK);               /* recovers the error state */
    for (size_t at = 0; at < size; at += (at < 128 ? 1 : 97)) {
        memcpy(bad, good, size);
        bad[at] ^= 0x5a;
        REFUSED(fmi3DeserializeFMUState(c, bad, size, &restored));
        CHECK(restored == NULL);
        CHECK(fmi3SetFMUState(c, state) == fmi3OK);
    }
    for (size_t cut = 0; cut < size; cut += 61) {
        REFUSED(fmi3DeserializeFMUState(c, good, cut, &restored));
        CHECK(fmi3SetFMUState(c, state) == fmi3OK);
    }
    REFUSED(STEP(c, 99.0, h));                                   /* wrong communication point */
    CHECK(last == 5 * h || fabs(last - 5 * h) < 1e-12);           /* lastSuccessfulTime: where it stands */
    CHECK(fmi3SetFMUState(c, state) == fmi3OK);
    REFUSED(STEP(c, 5 * h, -h));
    CHECK(fmi3SetFMUState(c, state) == fmi3OK);
    REFUSED(STEP(c, 5 * h, 2.0));                                 /* past the stop time */
    CHECK(fmi3SetFMUState(c, state) == fmi3OK);
    CHECK(STEP(c, 5 * h, h) == fmi3OK);                           /* and on it goes */

    /* fmi3DoStep allocates nothing */
    long before = allocations;
    for (int k = 6; k < 90; k++) CHECK(STEP(c, k * h, h) == fmi3OK);
    CHECK(allocations == before);

    free(good);
    free(bad);
    CHECK(fmi3FreeFMUState(c, &state) == fmi3OK);
    fmi3FreeInstance(c);
}

int main(int argc, char **argv) {
    int cycles = argc > 1 ? atoi(argv[1]) : 1000;
    double h = step_size();
    abuse(h);
    for (int k = 0; k < cycles; k++) lifecycle(h, k % 2);
    abuse(h);
    CHECK(live_blocks == 0);
    printf("%s (FMI 3.0): %d lifecycles, %ld allocations, %ld blocks still live; %ld checks, %ld failed\n",
           MODEL_IDENTIFIER_STRING, cycles, allocations, live_blocks, checks, failures);
    return failures == 0 ? 0 : 1;
}
