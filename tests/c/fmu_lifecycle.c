/* Lifecycle and abuse of one FMU of either FMI version, in C, for valgrind and AddressSanitizer.

   Compiled together with the sources/ of a built FMU: it includes the generated
   model_interface.h, so it works for any model of the project, and that header's
   MODEL_FMI_VERSION chooses the FMI 2.0 or the FMI 3.0 calls (the names of the version table
   below stand for either). It runs N full lifecycles (instantiate, initialise, step, FMU state
   get/serialise/deserialise/set, reset, free), drives every error path it knows once per cycle,
   checks that DoStep allocates nothing, and that every allocation is freed. Exit status 0 only
   if every check passed.

   Allocations: FMI 2.0 passes the FMU memory callbacks, which count them here. FMI 3.0 passes
   none, so an FMI 3.0 build is linked with -Wl,--wrap=malloc,--wrap=calloc,--wrap=realloc,--wrap=free
   and the FMU's own calls to the C allocator are counted instead. */

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "model_interface.h" /* first: its MODEL_FMI_VERSION chooses the FMI headers */

static long live_blocks, allocations, failures, checks, messages;

#define CHECK(cond) do { checks++; if (!(cond)) { failures++; \
    fprintf(stderr, "%s:%d: check failed: %s\n", __FILE__, __LINE__, #cond); } } while (0)

/* ---------------------------------------------------------------- the version table */

#if MODEL_FMI_VERSION == 2
#include "fmi2Functions.h"

typedef fmi2Component FmiInstance;
typedef fmi2Status FmiStatus;
typedef fmi2ValueReference FmiVR;
typedef fmi2Real FmiReal;
typedef fmi2Integer FmiInt;
typedef fmi2FMUstate FmiState;
typedef fmi2Byte FmiByte;
#define FMI_OK fmi2OK
#define FMI_WARNING fmi2Warning
#define FMI_ERROR fmi2Error
#define FMI_TRUE fmi2True
#define FMI_FALSE fmi2False
#define VERSION_NOTE ""

#define SET_REAL(c, vr, n, v) fmi2SetReal(c, vr, n, v)
#define GET_REAL(c, vr, n, v) fmi2GetReal(c, vr, n, v)
#define SET_INT(c, vr, n, v) fmi2SetInteger(c, vr, n, v)
#define STEP(c, t, h) fmi2DoStep(c, t, h, fmi2True)
#define GET_STATE fmi2GetFMUstate
#define SET_STATE fmi2SetFMUstate
#define FREE_STATE fmi2FreeFMUstate
#define STATE_SIZE fmi2SerializedFMUstateSize
#define SERIALIZE fmi2SerializeFMUstate
#define DESERIALIZE fmi2DeSerializeFMUstate
#define SET_DEBUG_LOGGING fmi2SetDebugLogging
#define EXIT_INITIALIZATION fmi2ExitInitializationMode
#define TERMINATE fmi2Terminate
#define RESET fmi2Reset
#define FREE_INSTANCE fmi2FreeInstance
#define SCALAR(i) 1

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

static void logger(fmi2ComponentEnvironment env, fmi2String name, fmi2Status status, fmi2String category,
                   fmi2String message, ...) {
    (void)env; (void)name; (void)status; (void)category;
    if (message && message[0]) messages++;
}

static const fmi2CallbackFunctions callbacks = { logger, counting_calloc, counting_free, NULL, NULL };

static FmiInstance instantiate(const char *name) {
    return fmi2Instantiate(name, fmi2CoSimulation, MODEL_GUID, "", &callbacks, fmi2False, fmi2False);
}

#else
#include "fmi3Functions.h"

typedef fmi3Instance FmiInstance;
typedef fmi3Status FmiStatus;
typedef fmi3ValueReference FmiVR;
typedef fmi3Float64 FmiReal;
typedef fmi3Int32 FmiInt;
typedef fmi3FMUState FmiState;
typedef fmi3Byte FmiByte;
#define FMI_OK fmi3OK
#define FMI_WARNING fmi3Warning
#define FMI_ERROR fmi3Error
#define FMI_TRUE fmi3True
#define FMI_FALSE fmi3False
#define VERSION_NOTE " (FMI 3.0)"

static fmi3Boolean ev, term, early;
static fmi3Float64 last;
#define SET_REAL(c, vr, n, v) fmi3SetFloat64(c, vr, n, v, n)
#define GET_REAL(c, vr, n, v) fmi3GetFloat64(c, vr, n, v, n)
#define SET_INT(c, vr, n, v) fmi3SetInt32(c, vr, n, v, n)
#define STEP(c, t, h) fmi3DoStep(c, t, h, fmi3True, &ev, &term, &early, &last)
#define GET_STATE fmi3GetFMUState
#define SET_STATE fmi3SetFMUState
#define FREE_STATE fmi3FreeFMUState
#define STATE_SIZE fmi3SerializedFMUStateSize
#define SERIALIZE fmi3SerializeFMUState
#define DESERIALIZE fmi3DeserializeFMUState
#define SET_DEBUG_LOGGING fmi3SetDebugLogging
#define EXIT_INITIALIZATION fmi3ExitInitializationMode
#define TERMINATE fmi3Terminate
#define RESET fmi3Reset
#define FREE_INSTANCE fmi3FreeInstance
#define SCALAR(i) (model_fmi3_size[i] == 1) /* not an array */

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

static void logger(fmi3InstanceEnvironment env, fmi3Status status, fmi3String category, fmi3String message) {
    (void)env; (void)status; (void)category;
    if (message && message[0]) messages++;
}

static FmiInstance instantiate(const char *name) {
    return fmi3InstantiateCoSimulation(name, MODEL_GUID, "", fmi3False, fmi3False, fmi3False, fmi3False, NULL, 0,
                                       NULL, logger, NULL);
}
#endif

/* an error status that came with a log message */
#define REFUSED(call) do { long before = messages; FmiStatus st_ = (call); \
    CHECK(st_ == FMI_ERROR); CHECK(messages > before); } while (0)

/* ---------------------------------------------------------------- either version */

static double step_size(void) {
    for (size_t i = 0; i < MODEL_N_VARIABLES; i++)
        if (strcmp(model_variables[i].name, "h") == 0) return model_variables[i].start;
    return 0.01;
}

static FmiVR first_of(Causality c, VarType t) {
    for (size_t i = 0; i < MODEL_N_VARIABLES; i++)
        if (model_variables[i].causality == c && model_variables[i].type == t && SCALAR(i)) return (FmiVR)i;
    return (FmiVR)MODEL_N_VARIABLES;
}

/* The models' optional paths, on every other lifecycle: the controller's derivative of -z (a
   second history) and the plant's stern-plane servo (a ninth state). */
static void set_options(FmiInstance c) {
    for (size_t i = 0; i < MODEL_N_VARIABLES; i++) {
        FmiVR vr = (FmiVR)i;
        if (strcmp(model_variables[i].name, "fd_input") == 0) {
            FmiInt value = 1;
            CHECK(SET_INT(c, &vr, 1, &value) == FMI_OK);
        } else if (strcmp(model_variables[i].name, "servo_tau") == 0) {
            FmiReal value = 0.2;
            CHECK(SET_REAL(c, &vr, 1, &value) == FMI_OK);
        }
    }
}

static FmiInstance ready(double stop, int options) {
    FmiInstance c = instantiate("lifecycle");
    CHECK(c != NULL);
    if (!c) return NULL;
    if (options) set_options(c);
#if MODEL_FMI_VERSION == 2
    CHECK(fmi2SetupExperiment(c, fmi2False, 0.0, 0.0, fmi2True, stop) == fmi2OK);
    CHECK(fmi2EnterInitializationMode(c) == fmi2OK);
#else
    CHECK(fmi3EnterInitializationMode(c, fmi3False, 0.0, 0.0, fmi3True, stop) == fmi3OK);
#endif
    FmiVR in = first_of(CAUS_INPUT, VT_REAL);
    FmiReal one = 1.0;
    if (in < MODEL_N_VARIABLES) CHECK(SET_REAL(c, &in, 1, &one) == FMI_OK);
    CHECK(EXIT_INITIALIZATION(c) <= FMI_WARNING);
    return c;
}

static void lifecycle(double h, int options) {
    FmiInstance c = ready(1.0, options);
    if (!c) return;
    for (int i = 0; i < 20; i++) {
        CHECK(STEP(c, i * h, h) == FMI_OK);
#if MODEL_FMI_VERSION == 3
        CHECK(!ev && !term && !early && fabs(last - (i + 1) * h) < 1e-12);
#endif
    }
    FmiState state = NULL, copy = NULL;
    size_t size = 0;
    CHECK(GET_STATE(c, &state) == FMI_OK);
    CHECK(GET_STATE(c, &state) == FMI_OK); /* overwrites the previous one */
    CHECK(STATE_SIZE(c, state, &size) == FMI_OK && size > 0);
    FmiByte *bytes = malloc(size);
    CHECK(SERIALIZE(c, state, bytes, size) == FMI_OK);
    CHECK(DESERIALIZE(c, bytes, size, &copy) == FMI_OK);
    CHECK(STEP(c, 20 * h, h) == FMI_OK);
    CHECK(SET_STATE(c, copy) == FMI_OK);
    CHECK(STEP(c, 20 * h, h) == FMI_OK);
    free(bytes);
    CHECK(FREE_STATE(c, &state) == FMI_OK && state == NULL);
    CHECK(FREE_STATE(c, &copy) == FMI_OK);
    CHECK(TERMINATE(c) == FMI_OK);
    CHECK(RESET(c) == FMI_OK);
    FREE_INSTANCE(c);
}

/* ---------------------------------------------------------------- abuse */

/* instantiation refused, and calls with no instance at all: an error, no crash */
static void abuse_without_an_instance(double h) {
    FmiVR vr = 0;
    FmiReal x = 0.0;
#if MODEL_FMI_VERSION == 2
    CHECK(fmi2Instantiate("x", fmi2CoSimulation, "{wrong}", "", &callbacks, 0, 0) == NULL);
#if MODEL_N_STATES == 0 /* a model without continuous states is co-simulation only */
    CHECK(fmi2Instantiate("x", fmi2ModelExchange, MODEL_GUID, "", &callbacks, 0, 0) == NULL);
#endif
    CHECK(fmi2Instantiate("", fmi2CoSimulation, MODEL_GUID, "", &callbacks, 0, 0) == NULL);
    CHECK(fmi2Instantiate(NULL, fmi2CoSimulation, MODEL_GUID, "", &callbacks, 0, 0) == NULL);
    CHECK(fmi2Instantiate("x", fmi2CoSimulation, NULL, "", &callbacks, 0, 0) == NULL);
    CHECK(fmi2Instantiate("x", fmi2CoSimulation, MODEL_GUID, "", NULL, 0, 0) == NULL);
#else
    CHECK(fmi3InstantiateCoSimulation("x", "{wrong}", "", 0, 0, 0, 0, NULL, 0, NULL, logger, NULL) == NULL);
    CHECK(fmi3InstantiateCoSimulation("", MODEL_GUID, "", 0, 0, 0, 0, NULL, 0, NULL, logger, NULL) == NULL);
    CHECK(fmi3InstantiateCoSimulation(NULL, MODEL_GUID, "", 0, 0, 0, 0, NULL, 0, NULL, logger, NULL) == NULL);
    CHECK(fmi3InstantiateCoSimulation("x", NULL, "", 0, 0, 0, 0, NULL, 0, NULL, logger, NULL) == NULL);
    CHECK(fmi3InstantiateCoSimulation("x", MODEL_GUID, "", 0, 0, 1, 0, NULL, 0, NULL, logger, NULL) == NULL);
    CHECK(fmi3InstantiateCoSimulation("x", MODEL_GUID, "", 0, 0, 0, 0, &vr, 1, NULL, logger, NULL) == NULL);
#if MODEL_N_STATES == 0
    CHECK(fmi3InstantiateModelExchange("x", MODEL_GUID, "", 0, 0, NULL, logger) == NULL);
#endif
    CHECK(fmi3InstantiateScheduledExecution("x", MODEL_GUID, "", 0, 0, NULL, logger, NULL, NULL, NULL) == NULL);
    fmi3Instance quiet = fmi3InstantiateCoSimulation("x", MODEL_GUID, "", 0, 0, 0, 0, NULL, 0, NULL, NULL, NULL);
    CHECK(quiet != NULL); /* no logger is allowed */
    CHECK(fmi3DoStep(quiet, 0.0, h, fmi3True, &ev, &term, &early, &last) == fmi3Error); /* and silent */
    fmi3FreeInstance(quiet);
#endif
    CHECK(STEP(NULL, 0.0, h) == FMI_ERROR);
    CHECK(GET_REAL(NULL, &vr, 1, &x) == FMI_ERROR);
    FREE_INSTANCE(NULL);
}

/* every refusal of a fresh instance, each followed by a reset */
static void abuse_an_instance(double h) {
    FmiVR vr = 0, bad_vr = MODEL_N_VARIABLES + 7;
    FmiVR out = first_of(CAUS_OUTPUT, VT_REAL);
    FmiReal x = 0.0, nan_value = NAN;
    FmiInt i = 0;
    FmiInstance c = instantiate("abuse");
    CHECK(c != NULL);
    if (!c) return;
#define AGAIN CHECK(RESET(c) == FMI_OK)
    REFUSED(STEP(c, 0.0, h)); AGAIN;                              /* not initialised */
    REFUSED(GET_REAL(c, &vr, 1, &x)); AGAIN;                      /* getters need initialisation */
    REFUSED(SET_REAL(c, &bad_vr, 1, &x)); AGAIN;
    REFUSED(SET_REAL(c, &vr, 1, &nan_value)); AGAIN;
    REFUSED(SET_REAL(c, &out, 1, &x)); AGAIN;                     /* an output */
    REFUSED(SET_INT(c, &vr, 1, &i)); AGAIN;                       /* type mismatch (vr 0 is a Real) */
    REFUSED(SET_REAL(c, NULL, 1, &x)); AGAIN;
    REFUSED(SET_REAL(c, &vr, 1, NULL)); AGAIN;
    REFUSED(SET_DEBUG_LOGGING(c, FMI_TRUE, 1, NULL)); AGAIN;
    const char *unknown[] = { "logNothing" };
    REFUSED(SET_DEBUG_LOGGING(c, FMI_TRUE, 1, unknown)); AGAIN;
    CHECK(SET_DEBUG_LOGGING(c, FMI_TRUE, 0, NULL) == FMI_OK);     /* all categories on */
    CHECK(SET_DEBUG_LOGGING(c, FMI_FALSE, 0, NULL) == FMI_OK);
    REFUSED(GET_STATE(c, NULL)); AGAIN;
    REFUSED(SET_STATE(c, NULL)); AGAIN;
    REFUSED(DESERIALIZE(c, NULL, 10, NULL)); AGAIN;
#if MODEL_FMI_VERSION == 2
    REFUSED(fmi2CancelStep(c)); AGAIN;
#else
    FmiVR time_vr = MODEL_FMI3_TIME_VR;
    FmiReal xs[2] = { 0.0, 0.0 };
    fmi3Float32 f = 0.0f;
    REFUSED(fmi3SetFloat64(c, &time_vr, 1, &x, 1)); AGAIN;        /* the independent variable */
    REFUSED(fmi3SetFloat64(c, &vr, 1, xs, 2)); AGAIN;             /* nValues does not match */
    REFUSED(fmi3SetFloat32(c, &vr, 1, &f, 1)); AGAIN;             /* no Float32 variables */
    REFUSED(fmi3EnterEventMode(c)); AGAIN;
    REFUSED(fmi3EnterStepMode(c)); AGAIN;
    REFUSED(fmi3EnterConfigurationMode(c)); AGAIN;
    REFUSED(fmi3SetTime(c, 1.0)); AGAIN;                          /* model exchange */
    REFUSED(fmi3GetClock(c, &vr, 1, NULL)); AGAIN;
    REFUSED(fmi3EnterInitializationMode(c, fmi3False, 0.0, NAN, fmi3False, 0.0)); AGAIN;
    REFUSED(fmi3EnterInitializationMode(c, fmi3False, 0.0, 1.0, fmi3True, 0.5)); AGAIN;
#endif
#undef AGAIN
    FREE_INSTANCE(c);
}

#if MODEL_FMI_VERSION == 3
/* an FMU state taken in the error state holds the error state */
static void abuse_the_error_state(double h) {
    FmiVR time_vr = MODEL_FMI3_TIME_VR;
    FmiReal x = 0.0;
    FmiInstance c = ready(1.0, 0);
    if (!c) return;
    for (int k = 0; k < 5; k++) CHECK(STEP(c, k * h, h) == FMI_OK);
    CHECK(fmi3GetFloat64(c, &time_vr, 1, &x, 1) == fmi3OK && fabs(x - 5 * h) < 1e-12);
    REFUSED(fmi3DoStep(c, 5 * h, h, fmi3True, NULL, &term, &early, &last));
    FmiState state = NULL;
    CHECK(GET_STATE(c, &state) == FMI_OK); /* of the error state */
    CHECK(RESET(c) == FMI_OK);
    CHECK(SET_STATE(c, state) == FMI_OK);   /* back in the error state: steps refused */
    REFUSED(STEP(c, 5 * h, h));
    CHECK(FREE_STATE(c, &state) == FMI_OK && state == NULL);
    FREE_INSTANCE(c);
}
#endif

/* a good blob, then every single-byte corruption of its header and some of its payload; bad
   steps, each undone by setting the state; and no allocation in DoStep */
static void abuse_the_state(double h) {
    FmiInstance c = ready(1.0, 0);
    if (!c) return;
    for (int k = 0; k < 5; k++) CHECK(STEP(c, k * h, h) == FMI_OK);
    FmiState state = NULL, restored = NULL;
    size_t size = 0;
    CHECK(GET_STATE(c, &state) == FMI_OK);
    CHECK(STATE_SIZE(c, state, &size) == FMI_OK);
    FmiByte *good = malloc(size), *bad = malloc(size);
    CHECK(SERIALIZE(c, state, good, size) == FMI_OK);
    REFUSED(SERIALIZE(c, state, good, size - 1)); /* buffer too small */
    CHECK(SET_STATE(c, state) == FMI_OK);         /* recovers the error state */
    for (size_t at = 0; at < size; at += (at < 128 ? 1 : 97)) {
        memcpy(bad, good, size);
        bad[at] ^= 0x5a;
        REFUSED(DESERIALIZE(c, bad, size, &restored));
        CHECK(restored == NULL);
        CHECK(SET_STATE(c, state) == FMI_OK);
    }
    for (size_t cut = 0; cut < size; cut += 61) {
        REFUSED(DESERIALIZE(c, good, cut, &restored));
        CHECK(SET_STATE(c, state) == FMI_OK);
    }
    REFUSED(STEP(c, 99.0, h));                    /* wrong communication point */
#if MODEL_FMI_VERSION == 3
    CHECK(last == 5 * h || fabs(last - 5 * h) < 1e-12); /* lastSuccessfulTime: where it stands */
#endif
    CHECK(SET_STATE(c, state) == FMI_OK);
    REFUSED(STEP(c, 5 * h, -h));
    CHECK(SET_STATE(c, state) == FMI_OK);
#if MODEL_FMI_VERSION == 3
    REFUSED(STEP(c, 5 * h, 2.0));                 /* past the stop time */
    CHECK(SET_STATE(c, state) == FMI_OK);
#endif
    CHECK(STEP(c, 5 * h, h) == FMI_OK);           /* and on it goes */

    long before = allocations;                    /* DoStep allocates nothing */
    for (int k = 6; k < 90; k++) CHECK(STEP(c, k * h, h) == FMI_OK);
    CHECK(allocations == before);

    free(good);
    free(bad);
    CHECK(FREE_STATE(c, &state) == FMI_OK);
    FREE_INSTANCE(c);
}

/* ---------------------------------------------------------------- Model Exchange
   A model with continuous states: explicit Euler over its time events, an FMU state taken and
   restored in continuous-time mode, and every bad argument of the Model Exchange calls. */

#if MODEL_N_STATES > 0
#if MODEL_FMI_VERSION == 2
static FmiInstance instantiate_me(void) {
    FmiInstance c = fmi2Instantiate("me", fmi2ModelExchange, MODEL_GUID, "", &callbacks, fmi2False, fmi2False);
    CHECK(c && fmi2SetupExperiment(c, fmi2False, 0.0, 0.0, fmi2False, 0.0) == fmi2OK);
    CHECK(fmi2EnterInitializationMode(c) == fmi2OK);
    return c;
}
static double next_event(FmiInstance c) {
    fmi2EventInfo info;
    CHECK(fmi2NewDiscreteStates(c, &info) == fmi2OK && info.nextEventTimeDefined);
    return info.nextEventTime;
}
static fmi2Status next_event_in(FmiInstance c) {
    fmi2EventInfo info;
    return fmi2NewDiscreteStates(c, &info);
}
#define ENTER_CONTINUOUS fmi2EnterContinuousTimeMode
#define ENTER_EVENT fmi2EnterEventMode
#define SET_TIME fmi2SetTime
#define SET_STATES fmi2SetContinuousStates
#define GET_STATES fmi2GetContinuousStates
#define GET_DERIVATIVES fmi2GetDerivatives
#define COMPLETED(c) fmi2CompletedIntegratorStep(c, fmi2True, &enter, &stop)
static fmi2Boolean enter, stop;
#else
static FmiInstance instantiate_me(void) {
    FmiInstance c = fmi3InstantiateModelExchange("me", MODEL_GUID, "", fmi3False, fmi3False, NULL, logger);
    CHECK(c && fmi3EnterInitializationMode(c, fmi3False, 0.0, 0.0, fmi3False, 0.0) == fmi3OK);
    return c;
}
static double next_event(FmiInstance c) {
    fmi3Boolean need, terminate, nominals, values, defined;
    fmi3Float64 next;
    CHECK(fmi3UpdateDiscreteStates(c, &need, &terminate, &nominals, &values, &defined, &next) == fmi3OK && defined);
    return next;
}
static fmi3Status next_event_in(FmiInstance c) {
    fmi3Boolean need, terminate, nominals, values, defined;
    fmi3Float64 next;
    return fmi3UpdateDiscreteStates(c, &need, &terminate, &nominals, &values, &defined, &next);
}
#define ENTER_CONTINUOUS fmi3EnterContinuousTimeMode
#define ENTER_EVENT fmi3EnterEventMode
#define SET_TIME fmi3SetTime
#define SET_STATES fmi3SetContinuousStates
#define GET_STATES fmi3GetContinuousStates
#define GET_DERIVATIVES fmi3GetContinuousStateDerivatives
#define COMPLETED(c) fmi3CompletedIntegratorStep(c, fmi3True, &enter, &stop)
static fmi3Boolean enter, stop;
#endif

static void me_lifecycle(void) {
    FmiInstance c = instantiate_me();
    double x[MODEL_N_STATES], dx[MODEL_N_STATES], t = 0.0, dt = 0.001;
    CHECK(EXIT_INITIALIZATION(c) == FMI_OK);
    double event = next_event(c);
    CHECK(ENTER_CONTINUOUS(c) == FMI_OK);
    CHECK(GET_STATES(c, x, MODEL_N_STATES) == FMI_OK);
    FmiState state = NULL;
    for (int k = 0; k < 200; k++) {
        CHECK(GET_DERIVATIVES(c, dx, MODEL_N_STATES) == FMI_OK);
        for (int i = 0; i < MODEL_N_STATES; i++) x[i] += dt * dx[i];
        t += dt;
        CHECK(SET_TIME(c, t) == FMI_OK && SET_STATES(c, x, MODEL_N_STATES) == FMI_OK);
        CHECK(COMPLETED(c) == FMI_OK);
        if (t >= event - 1e-12) {
            CHECK(ENTER_EVENT(c) == FMI_OK);
            event = next_event(c);
            CHECK(ENTER_CONTINUOUS(c) == FMI_OK);
        }
        if (k == 100) CHECK(GET_STATE(c, &state) == FMI_OK);
    }
    double bad[MODEL_N_STATES];
    memcpy(bad, x, sizeof x);
    bad[0] = NAN;
    REFUSED(SET_STATES(c, bad, MODEL_N_STATES));
    CHECK(SET_STATE(c, state) == FMI_OK);
    REFUSED(SET_STATES(c, x, MODEL_N_STATES - 1));
    CHECK(SET_STATE(c, state) == FMI_OK);
    REFUSED(GET_DERIVATIVES(c, NULL, MODEL_N_STATES));
    CHECK(SET_STATE(c, state) == FMI_OK);
    REFUSED(STEP(c, 0.0, 0.01));                  /* co-simulation on a Model Exchange instance */
    CHECK(SET_STATE(c, state) == FMI_OK);
    REFUSED(next_event_in(c));                    /* an event update in continuous-time mode */
    CHECK(SET_STATE(c, state) == FMI_OK);
    CHECK(GET_DERIVATIVES(c, dx, MODEL_N_STATES) == FMI_OK);
    CHECK(FREE_STATE(c, &state) == FMI_OK);
    CHECK(TERMINATE(c) == FMI_OK);
    FREE_INSTANCE(c);
}
#endif

static void abuse(double h) {
    abuse_without_an_instance(h);
    abuse_an_instance(h);
#if MODEL_FMI_VERSION == 3
    abuse_the_error_state(h);
#endif
    abuse_the_state(h);
}

int main(int argc, char **argv) {
    int cycles = argc > 1 ? atoi(argv[1]) : 1000;
    double h = step_size();
    abuse(h);
    for (int k = 0; k < cycles; k++) lifecycle(h, k % 2);
#if MODEL_N_STATES > 0
    for (int k = 0; k < cycles / 10 + 1; k++) me_lifecycle();
#endif
    abuse(h);
    CHECK(live_blocks == 0);
    printf("%s%s: %d lifecycles, %ld allocations, %ld blocks still live; %ld checks, %ld failed\n",
           MODEL_IDENTIFIER_STRING, VERSION_NOTE, cycles, allocations, live_blocks, checks, failures);
    return failures == 0 ? 0 : 1;
}
