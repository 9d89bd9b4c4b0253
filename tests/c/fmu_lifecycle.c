/* Lifecycle and abuse of one FMU, in C, for valgrind and AddressSanitizer.

   Compiled together with the sources/ of a built FMU (it includes the generated
   model_interface.h, so it works for any model of the project). It runs N full lifecycles
   (instantiate, initialise, step, FMU state get/serialise/deserialise/set, reset, free),
   drives every error path it knows once per cycle, checks that fmi2DoStep allocates nothing,
   and that every allocation is freed. Exit status 0 only if every check passed. */

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "fmi2Functions.h"
#include "model_interface.h"

static long live_blocks, allocations, failures, checks;

static void *counting_calloc(size_t n, size_t size) {
    void *p = calloc(n, size);
    if (p) {
        live_blocks++;
        allocations++;
    }
    return p;
}

static void counting_free(void *p) {
    if (p) live_blocks--;
    free(p);
}

static long messages;
static void logger(fmi2ComponentEnvironment env, fmi2String name, fmi2Status status, fmi2String category,
                   fmi2String message, ...) {
    (void)env; (void)name; (void)status; (void)category;
    if (message && message[0]) messages++;
}

#define CHECK(cond) do { checks++; if (!(cond)) { failures++; \
    fprintf(stderr, "%s:%d: check failed: %s\n", __FILE__, __LINE__, #cond); } } while (0)
/* an error status that came with a log message */
#define REFUSED(call) do { long before = messages; fmi2Status st_ = (call); \
    CHECK(st_ == fmi2Error); CHECK(messages > before); } while (0)

static const fmi2CallbackFunctions callbacks = { logger, counting_calloc, counting_free, NULL, NULL };

static double step_size(void) {
    for (size_t i = 0; i < MODEL_N_VARIABLES; i++)
        if (strcmp(model_variables[i].name, "h") == 0) return model_variables[i].start;
    return 0.01;
}

static fmi2ValueReference first_of(Causality c, VarType t) {
    for (size_t i = 0; i < MODEL_N_VARIABLES; i++)
        if (model_variables[i].causality == c && model_variables[i].type == t) return (fmi2ValueReference)i;
    return (fmi2ValueReference)MODEL_N_VARIABLES;
}

/* The models' optional paths, on every other lifecycle: the controller's derivative of -z (a
   second history) and the plant's stern-plane servo (a ninth state). */
static void set_options(fmi2Component c) {
    for (size_t i = 0; i < MODEL_N_VARIABLES; i++) {
        fmi2ValueReference vr = (fmi2ValueReference)i;
        if (strcmp(model_variables[i].name, "fd_input") == 0) {
            fmi2Integer value = 1;
            CHECK(fmi2SetInteger(c, &vr, 1, &value) == fmi2OK);
        } else if (strcmp(model_variables[i].name, "servo_tau") == 0) {
            fmi2Real value = 0.2;
            CHECK(fmi2SetReal(c, &vr, 1, &value) == fmi2OK);
        }
    }
}

static fmi2Component ready(double stop, int options) {
    fmi2Component c = fmi2Instantiate("lifecycle", fmi2CoSimulation, MODEL_GUID, "", &callbacks, fmi2False, fmi2False);
    CHECK(c != NULL);
    if (!c) return NULL;
    if (options) set_options(c);
    CHECK(fmi2SetupExperiment(c, fmi2False, 0.0, 0.0, fmi2True, stop) == fmi2OK);
    CHECK(fmi2EnterInitializationMode(c) == fmi2OK);
    fmi2ValueReference in = first_of(CAUS_INPUT, VT_REAL);
    fmi2Real one = 1.0;
    if (in < MODEL_N_VARIABLES) CHECK(fmi2SetReal(c, &in, 1, &one) == fmi2OK);
    CHECK(fmi2ExitInitializationMode(c) <= fmi2Warning);
    return c;
}

static void lifecycle(double h, int options) {
    fmi2Component c = ready(1.0, options);
    if (!c) return;
    for (int i = 0; i < 20; i++) CHECK(fmi2DoStep(c, i * h, h, fmi2True) == fmi2OK);
    fmi2FMUstate state = NULL, copy = NULL;
    size_t size = 0;
    CHECK(fmi2GetFMUstate(c, &state) == fmi2OK);
    CHECK(fmi2GetFMUstate(c, &state) == fmi2OK); /* overwrites the previous one */
    CHECK(fmi2SerializedFMUstateSize(c, state, &size) == fmi2OK && size > 0);
    fmi2Byte *bytes = malloc(size);
    CHECK(fmi2SerializeFMUstate(c, state, bytes, size) == fmi2OK);
    CHECK(fmi2DeSerializeFMUstate(c, bytes, size, &copy) == fmi2OK);
    CHECK(fmi2DoStep(c, 20 * h, h, fmi2True) == fmi2OK);
    CHECK(fmi2SetFMUstate(c, copy) == fmi2OK);
    CHECK(fmi2DoStep(c, 20 * h, h, fmi2True) == fmi2OK);
    free(bytes);
    CHECK(fmi2FreeFMUstate(c, &state) == fmi2OK && state == NULL);
    CHECK(fmi2FreeFMUstate(c, &copy) == fmi2OK);
    CHECK(fmi2Terminate(c) == fmi2OK);
    CHECK(fmi2Reset(c) == fmi2OK);
    fmi2FreeInstance(c);
}

static void abuse(double h) {
    fmi2ValueReference vr = 0, bad_vr = MODEL_N_VARIABLES + 7;
    fmi2ValueReference out = first_of(CAUS_OUTPUT, VT_REAL);
    fmi2Real x = 0.0, nan_value = NAN;
    fmi2Integer i = 0;

    CHECK(fmi2Instantiate("x", fmi2CoSimulation, "{wrong}", "", &callbacks, 0, 0) == NULL);
    CHECK(fmi2Instantiate("x", fmi2ModelExchange, MODEL_GUID, "", &callbacks, 0, 0) == NULL);
    CHECK(fmi2Instantiate("", fmi2CoSimulation, MODEL_GUID, "", &callbacks, 0, 0) == NULL);
    CHECK(fmi2Instantiate(NULL, fmi2CoSimulation, MODEL_GUID, "", &callbacks, 0, 0) == NULL);
    CHECK(fmi2Instantiate("x", fmi2CoSimulation, NULL, "", &callbacks, 0, 0) == NULL);
    CHECK(fmi2Instantiate("x", fmi2CoSimulation, MODEL_GUID, "", NULL, 0, 0) == NULL);
    CHECK(fmi2DoStep(NULL, 0.0, h, fmi2True) == fmi2Error);
    CHECK(fmi2GetReal(NULL, &vr, 1, &x) == fmi2Error);
    fmi2FreeInstance(NULL);

    fmi2Component c = fmi2Instantiate("abuse", fmi2CoSimulation, MODEL_GUID, "", &callbacks, 0, 0);
    CHECK(c != NULL);
    if (!c) return;
    REFUSED(fmi2DoStep(c, 0.0, h, fmi2True));                 /* not initialised */
    CHECK(fmi2Reset(c) == fmi2OK);
    REFUSED(fmi2GetReal(c, &vr, 1, &x));                      /* getters need initialisation */
    CHECK(fmi2Reset(c) == fmi2OK);
    REFUSED(fmi2SetReal(c, &bad_vr, 1, &x));
    CHECK(fmi2Reset(c) == fmi2OK);
    REFUSED(fmi2SetReal(c, &vr, 1, &nan_value));
    CHECK(fmi2Reset(c) == fmi2OK);
    REFUSED(fmi2SetReal(c, &out, 1, &x));                     /* an output */
    CHECK(fmi2Reset(c) == fmi2OK);
    REFUSED(fmi2SetInteger(c, &vr, 1, &i));                   /* type mismatch (vr 0 is a Real) */
    CHECK(fmi2Reset(c) == fmi2OK);
    REFUSED(fmi2SetReal(c, NULL, 1, &x));
    CHECK(fmi2Reset(c) == fmi2OK);
    REFUSED(fmi2SetReal(c, &vr, 1, NULL));
    CHECK(fmi2Reset(c) == fmi2OK);
    REFUSED(fmi2SetDebugLogging(c, fmi2True, 1, NULL));
    CHECK(fmi2Reset(c) == fmi2OK);
    const char *unknown[] = { "logNothing" };
    REFUSED(fmi2SetDebugLogging(c, fmi2True, 1, unknown));
    CHECK(fmi2Reset(c) == fmi2OK);
    CHECK(fmi2SetDebugLogging(c, fmi2True, 0, NULL) == fmi2OK); /* all categories on */
    CHECK(fmi2SetDebugLogging(c, fmi2False, 0, NULL) == fmi2OK);
    REFUSED(fmi2GetFMUstate(c, NULL));
    CHECK(fmi2Reset(c) == fmi2OK);
    REFUSED(fmi2SetFMUstate(c, NULL));
    CHECK(fmi2Reset(c) == fmi2OK);
    REFUSED(fmi2DeSerializeFMUstate(c, NULL, 10, NULL));
    CHECK(fmi2Reset(c) == fmi2OK);
    REFUSED(fmi2CancelStep(c));
    CHECK(fmi2Reset(c) == fmi2OK);
    fmi2FreeInstance(c);

    /* a good blob, then every single-byte corruption of its header and some of its payload */
    c = ready(1.0, 0);
    if (!c) return;
    for (int k = 0; k < 5; k++) CHECK(fmi2DoStep(c, k * h, h, fmi2True) == fmi2OK);
    fmi2FMUstate state = NULL, restored = NULL;
    size_t size = 0;
    CHECK(fmi2GetFMUstate(c, &state) == fmi2OK);
    CHECK(fmi2SerializedFMUstateSize(c, state, &size) == fmi2OK);
    fmi2Byte *good = malloc(size), *bad = malloc(size);
    CHECK(fmi2SerializeFMUstate(c, state, good, size) == fmi2OK);
    REFUSED(fmi2SerializeFMUstate(c, state, good, size - 1)); /* buffer too small */
    CHECK(fmi2SetFMUstate(c, state) == fmi2OK);              /* recovers the error state */
    for (size_t at = 0; at < size; at += (at < 128 ? 1 : 97)) {
        memcpy(bad, good, size);
        bad[at] ^= 0x5a;
        REFUSED(fmi2DeSerializeFMUstate(c, bad, size, &restored));
        CHECK(restored == NULL);
        CHECK(fmi2SetFMUstate(c, state) == fmi2OK);
    }
    for (size_t cut = 0; cut < size; cut += 61) {
        REFUSED(fmi2DeSerializeFMUstate(c, good, cut, &restored));
        CHECK(fmi2SetFMUstate(c, state) == fmi2OK);
    }
    REFUSED(fmi2DoStep(c, 99.0, h, fmi2True));               /* wrong communication point */
    CHECK(fmi2SetFMUstate(c, state) == fmi2OK);
    REFUSED(fmi2DoStep(c, 5 * h, -h, fmi2True));
    CHECK(fmi2SetFMUstate(c, state) == fmi2OK);
    CHECK(fmi2DoStep(c, 5 * h, h, fmi2True) == fmi2OK);      /* and on it goes */

    /* fmi2DoStep allocates nothing */
    long before = allocations;
    for (int k = 6; k < 90; k++) CHECK(fmi2DoStep(c, k * h, h, fmi2True) == fmi2OK);
    CHECK(allocations == before);

    free(good);
    free(bad);
    CHECK(fmi2FreeFMUstate(c, &state) == fmi2OK);
    fmi2FreeInstance(c);
}

int main(int argc, char **argv) {
    int cycles = argc > 1 ? atoi(argv[1]) : 1000;
    double h = step_size();
    abuse(h);
    for (int k = 0; k < cycles; k++) lifecycle(h, k % 2);
    abuse(h);
    CHECK(live_blocks == 0);
    printf("%s: %d lifecycles, %ld allocations, %ld blocks still live; %ld checks, %ld failed\n",
           MODEL_IDENTIFIER_STRING, cycles, allocations, live_blocks, checks, failures);
    return failures == 0 ? 0 : 1;
}
