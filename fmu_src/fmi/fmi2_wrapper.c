/* FMI 2.0 wrapper, shared by every model of the project: co-simulation, and Model Exchange for
   a model with continuous states (MODEL_N_STATES > 0, the plant).

   It turns the model API (model.h) into the fmi2 functions, and it is where the FMI 2.0 rules
   live: the call sequence (each function has a mask of the states that allow it), argument
   checks, write permissions by causality and variability, and the importer's callbacks. What
   it shares with fmi3_wrapper.c is written once in wrapper_core.c: start values, the NaN and
   range checks from the generated variable table, what is logged, the move to the error
   state, the experiment and step checks, and the FMU-state functions with their blob (magic,
   format version, GUID, checksum).
   Any fmi2Error moves the instance to the error state, as the standard says; from there
   fmi2Reset, fmi2SetFMUstate, the getters and fmi2FreeInstance are allowed. No global mutable
   state: everything is in Instance. */

#include <math.h>
#include <stdarg.h>
#include <stdint.h>
#include <stdio.h>
#include <string.h>

#include "fmi2Functions.h"
#include "fmi2_prefix.h" /* FMI2_FUNCTION_PREFIX, whatever the header set */
#include "wrapper_core.h"

#if MODEL_FMI_VERSION != 2
#error "model_interface.h was generated for another FMI version"
#endif

typedef enum {
    ST_INSTANTIATED = 1 << 0,
    ST_INIT = 1 << 1,
    ST_STEP_COMPLETE = 1 << 2,
    ST_STEP_FAILED = 1 << 3,
    ST_STEP_CANCELED = 1 << 4,
    ST_TERMINATED = 1 << 5,
    ST_ERROR = 1 << 6,
    ST_FATAL = 1 << 7,
    ST_EVENT = 1 << 8,     /* Model Exchange: event mode */
    ST_CONTINUOUS = 1 << 9 /* Model Exchange: continuous-time mode */
} FmiState;

/* The states in which each function may be called (FMI 2.0, section 4.2.4). */
#define ME_MODES (ST_EVENT | ST_CONTINUOUS)
#define CS_MODES (ST_STEP_COMPLETE | ST_STEP_FAILED | ST_STEP_CANCELED)
#define ALL_BUT_FATAL (ST_INSTANTIATED | ST_INIT | CS_MODES | ME_MODES | ST_TERMINATED | ST_ERROR)
#define AFTER_INIT (ST_INIT | CS_MODES | ME_MODES | ST_TERMINATED | ST_ERROR)
#define MASK_SetDebugLogging ALL_BUT_FATAL
#define MASK_SetupExperiment ST_INSTANTIATED
#define MASK_EnterInitializationMode ST_INSTANTIATED
#define MASK_ExitInitializationMode ST_INIT
#define MASK_Terminate (ST_STEP_COMPLETE | ST_STEP_FAILED | ME_MODES)
#define MASK_Reset ALL_BUT_FATAL
#define MASK_Get AFTER_INIT
#define MASK_Set (ST_INSTANTIATED | ST_INIT | ST_STEP_COMPLETE | ME_MODES)
#define MASK_FMUstate ALL_BUT_FATAL
#define MASK_GetDirectionalDerivative AFTER_INIT
#define MASK_SetRealInputDerivatives (ST_INSTANTIATED | ST_INIT | ST_STEP_COMPLETE)
#define MASK_GetRealOutputDerivatives (ST_STEP_COMPLETE | ST_STEP_FAILED | ST_STEP_CANCELED | \
                                       ST_TERMINATED | ST_ERROR)
#define MASK_DoStep ST_STEP_COMPLETE
#define MASK_CancelStep 0 /* no asynchronous steps: never in progress */
#define MASK_GetStatus (ST_STEP_COMPLETE | ST_STEP_FAILED | ST_STEP_CANCELED | ST_TERMINATED)
/* Model Exchange (FMI 2.0, section 3.2.3) */
#define MASK_EnterEventMode ST_CONTINUOUS
#define MASK_NewDiscreteStates ST_EVENT
#define MASK_EnterContinuousTimeMode ST_EVENT
#define MASK_CompletedIntegratorStep ST_CONTINUOUS
#define MASK_SetTime ME_MODES
#define MASK_SetContinuousStates ST_CONTINUOUS
#define MASK_GetStates (ME_MODES | ST_TERMINATED | ST_ERROR) /* derivatives, states, indicators, nominals */

#define INSTANCE_MAGIC 0x56445349u  /* marks a live Instance; cleared when freed */
#define MSG_LEN CORE_MSG_LEN

/* The importer's callbacks, copied member by member: FMI 2.0.0's fmi2CallbackFunctions has
   const members (2.0.1 dropped them), so the struct itself cannot be assigned. */
typedef struct {
    fmi2CallbackLogger logger;
    fmi2CallbackAllocateMemory allocateMemory;
    fmi2CallbackFreeMemory freeMemory;
    fmi2ComponentEnvironment componentEnvironment;
} Callbacks;

typedef struct {
    uint32_t magic;
    Callbacks cb;
    char *name;
    int model_exchange; /* instantiated as fmi2ModelExchange */
    Core core; /* state (an FmiState), experiment, time, variables, model, log categories */
} Instance;

static const char *state_name(FmiState s) {
    switch (s) {
    case ST_INSTANTIATED: return "instantiated";
    case ST_INIT: return "initialization mode";
    case ST_STEP_COMPLETE: return "step complete";
    case ST_STEP_FAILED: return "step failed";
    case ST_STEP_CANCELED: return "step canceled";
    case ST_TERMINATED: return "terminated";
    case ST_ERROR: return "error";
    case ST_FATAL: return "fatal";
    case ST_EVENT: return "event mode";
    case ST_CONTINUOUS: return "continuous-time mode";
    }
    return "unknown";
}

/* ---------------------------------------------------------------- logging */

/* Hand the logger the finished text with every '%' doubled: the logger's message is a printf
   format, and some importers format it, others print it. */
static void emit_text(const Callbacks *cb, const char *name, fmi2Status status, const char *category,
                      const char *msg) {
    char esc[2 * MSG_LEN];
    if (!cb->logger) return;
    size_t j = 0;
    for (size_t i = 0; msg[i] && j + 2 < sizeof esc; i++) {
        if (msg[i] == '%') esc[j++] = '%';
        esc[j++] = msg[i];
    }
    esc[j] = '\0';
    cb->logger(cb->componentEnvironment, name, status, category, esc);
}

/* The Core's way out to the importer (wrapper_core.h decides what is logged). */
static void emit(void *owner, int status, const char *category, const char *message) {
    Instance *s = (Instance *)owner;
    emit_text(&s->cb, s->name, (fmi2Status)status, category, message);
}

/* Before an instance exists: an error to the callbacks the importer passed. */
static void emitf(const Callbacks *cb, const char *name, const char *fmt, ...) MODEL_PRINTF(3, 4);
static void emitf(const Callbacks *cb, const char *name, const char *fmt, ...) {
    char msg[MSG_LEN];
    va_list ap;
    va_start(ap, fmt);
    vsnprintf(msg, sizeof msg, fmt, ap);
    va_end(ap);
    emit_text(cb, name, fmi2Error, "logStatusError", msg);
}

/* The error exit of every function (core_fail): log the cause, move to the error state. */
#define fail(s, ...) ((fmi2Status)core_fail(&(s)->core, __VA_ARGS__))

/* The memory of the model and of FMU states: the importer's callbacks (ctx: the Core). */
static void *host_alloc(void *ctx, size_t n, size_t size) {
    Instance *s = (Instance *)((Core *)ctx)->owner;
    return s->cb.allocateMemory(n, size);
}

static void host_dealloc(void *ctx, void *p) {
    Instance *s = (Instance *)((Core *)ctx)->owner;
    if (p) s->cb.freeMemory(p);
}

/* ---------------------------------------------------------------- checks */

/* Every function that takes an instance starts here: a live instance, a state that allows
   the call. On failure the function returns the status this yields. */
#define ENTER(fn, mask)                                                                 \
    Instance *s = (Instance *)c;                                                        \
    if (!s || s->magic != INSTANCE_MAGIC) return fmi2Error;                             \
    if (s->core.category_on[LOG_CATEGORY_logCalls])                                     \
        core_log(&s->core, fmi2OK, LOG_CATEGORY_logCalls, "%s (state: %s)", fn, state_name((FmiState)s->core.state)); \
    if (!((mask) & s->core.state))                                                           \
        return fail(s, fn, "not allowed in state '%s'", state_name((FmiState)s->core.state))

static const char *type_name(VarType t) {
    return t == VT_REAL ? "Real" : t == VT_INTEGER ? "Integer" : "Boolean";
}

/* The row of vr if it is a variable of type t, else log why not and return NULL. */
static const VariableInfo *lookup(Instance *s, const char *fn, fmi2ValueReference vr, VarType t) {
    if (vr >= MODEL_N_VARIABLES) {
        fail(s, fn, "unknown value reference %u", (unsigned)vr);
        return NULL;
    }
    const VariableInfo *info = &model_variables[vr];
    if (info->type != t) {
        fail(s, fn, "value reference %u is '%s', a %s, not a %s", (unsigned)vr, info->name,
             type_name(info->type), type_name(t));
        return NULL;
    }
    return info;
}

/* The states in which a Real of each write class (model_fast, variable_info.h) may be written
   without further checks: fmi2SetReal's fast path, a table lookup and a mask test per value in
   place of lookup's and check_write's checks of the VariableInfo row (check_write's rules:
   fixed parameters until initialisation ends, in continuous-time mode only inputs). A value that
   fails it takes lookup and check_write, for the refusal and its reason. */
static const uint64_t fast_write_states[FAST_N_CLASSES] = {
    [FAST_OTHER] = 0,
    [FAST_READ] = 0,
    [FAST_FIXED] = ST_INSTANTIATED | ST_INIT,
    [FAST_TUNABLE] = MASK_Set & ~ST_CONTINUOUS,
    [FAST_INPUT] = MASK_Set,
};

/* May the importer write this variable now, and is the value valid? */
static fmi2Status check_write(Instance *s, const char *fn, const VariableInfo *info, double x) {
    int fixed_settable = (s->core.state & (ST_INSTANTIATED | ST_INIT)) != 0;
    if (s->core.state == ST_CONTINUOUS && info->causality != CAUS_INPUT)
        return fail(s, fn, "'%s' cannot be set in continuous-time mode: only inputs can (a tunable parameter in "
                    "event mode)", info->name);
    if (core_write_allowed(info, x, fixed_settable)) return fmi2OK; /* the reason is only made for a refusal */
    char why[MSG_LEN];
    if (!core_check_write(info, x, fixed_settable, state_name((FmiState)s->core.state), "fmi2Reset", why, sizeof why))
        return fail(s, fn, "%s", why);
    return fmi2OK;
}

/* ---------------------------------------------------------------- model glue */


/* ---------------------------------------------------------------- creation */

const char *fmi2GetTypesPlatform(void) { return fmi2TypesPlatform; }
const char *fmi2GetVersion(void) { return fmi2Version; }

fmi2Component fmi2Instantiate(fmi2String instanceName, fmi2Type fmuType, fmi2String fmuGUID,
                              fmi2String fmuResourceLocation, const fmi2CallbackFunctions *functions,
                              fmi2Boolean visible, fmi2Boolean loggingOn) {
    (void)fmuResourceLocation;
    (void)visible;
    if (!functions) return NULL;
    const Callbacks cb = { functions->logger, functions->allocateMemory, functions->freeMemory,
                           functions->componentEnvironment };
    const char *who = instanceName ? instanceName : "?";
#define REFUSE(...) do { emitf(&cb, who, __VA_ARGS__); return NULL; } while (0)
    if (!functions->allocateMemory || !functions->freeMemory)
        REFUSE("fmi2Instantiate: allocateMemory and freeMemory callbacks are required");
    if (!instanceName || !instanceName[0]) REFUSE("fmi2Instantiate: instanceName is missing or empty");
    if (fmuType != fmi2CoSimulation && (fmuType != fmi2ModelExchange || MODEL_N_STATES == 0))
        REFUSE("fmi2Instantiate: %s supports %s only (fmuType = %d)", MODEL_IDENTIFIER_STRING,
               MODEL_N_STATES ? "co-simulation and model exchange" : "co-simulation", (int)fmuType);
    if (!fmuGUID || strcmp(fmuGUID, MODEL_GUID) != 0)
        REFUSE("fmi2Instantiate: GUID %s does not match this FMU's %s", fmuGUID ? fmuGUID : "(null)", MODEL_GUID);

    Instance *s = (Instance *)functions->allocateMemory(1, sizeof(Instance));
    if (!s) REFUSE("fmi2Instantiate: out of memory");
    size_t n = strlen(instanceName) + 1;
    s->name = (char *)functions->allocateMemory(n, 1);
    if (!s->name) {
        functions->freeMemory(s);
        REFUSE("fmi2Instantiate: out of memory");
    }
#undef REFUSE
    memcpy(s->name, instanceName, n);
    s->cb = cb;
    s->magic = INSTANCE_MAGIC;
    s->model_exchange = fmuType == fmi2ModelExchange;
    /* an FMU state holds its instance's modes only: a co-simulation state never lands in model exchange */
    const CoreStates states = { ST_INSTANTIATED, ST_INIT, ST_ERROR, ST_FATAL,
                                ALL_BUT_FATAL & ~(s->model_exchange ? CS_MODES : ME_MODES) };
    if (!core_init(&s->core, emit, s, states, loggingOn, host_alloc, host_dealloc)) {
        core_log(&s->core, fmi2Error, LOG_CATEGORY_logStatusError, "fmi2Instantiate: out of memory");
        functions->freeMemory(s->name);
        s->magic = 0;
        functions->freeMemory(s);
        return NULL;
    }
    return s;
}

void fmi2FreeInstance(fmi2Component c) {
    Instance *s = (Instance *)c;
    if (!s || s->magic != INSTANCE_MAGIC) return;
    model_free(s->core.model);
    s->magic = 0;
    fmi2CallbackFreeMemory release = s->cb.freeMemory;
    release(s->name);
    release(s);
}

fmi2Status fmi2SetDebugLogging(fmi2Component c, fmi2Boolean loggingOn, size_t nCategories,
                               const fmi2String categories[]) {
    ENTER(__func__, MASK_SetDebugLogging);
    if (nCategories > 0 && !categories) return fail(s, __func__, "categories is NULL");
    char why[MSG_LEN];
    if (!core_set_log_categories(&s->core, loggingOn, nCategories, categories, why, sizeof why))
        return fail(s, __func__, "%s", why);
    return fmi2OK;
}

/* ---------------------------------------------------------------- initialisation */

fmi2Status fmi2SetupExperiment(fmi2Component c, fmi2Boolean toleranceDefined, fmi2Real tolerance,
                               fmi2Real startTime, fmi2Boolean stopTimeDefined, fmi2Real stopTime) {
    ENTER(__func__, MASK_SetupExperiment);
    (void)toleranceDefined;
    (void)tolerance; /* fixed-step model: no tolerance to honour */
    return (fmi2Status)core_set_experiment(&s->core, __func__, startTime, stopTimeDefined, stopTime);
}

fmi2Status fmi2EnterInitializationMode(fmi2Component c) {
    ENTER(__func__, MASK_EnterInitializationMode);
    s->core.state = ST_INIT;
    s->core.time = s->core.x.start_time;
    s->core.outputs_stale = 1;
    return fmi2OK;
}

fmi2Status fmi2ExitInitializationMode(fmi2Component c) {
    ENTER(__func__, MASK_ExitInitializationMode);
    fmi2Status st = (fmi2Status)core_model_status(&s->core, __func__,
                                 model_initialize(s->core.model, &s->core.v, &s->core.x));
    if (st > fmi2Warning) return st;
    s->core.outputs_stale = 0;
    s->core.state = s->model_exchange ? ST_EVENT : ST_STEP_COMPLETE;
    return st;
}

fmi2Status fmi2Terminate(fmi2Component c) {
    ENTER(__func__, MASK_Terminate);
    s->core.state = ST_TERMINATED;
    return fmi2OK;
}

fmi2Status fmi2Reset(fmi2Component c) {
    ENTER(__func__, MASK_Reset);
    model_reset(s->core.model);
    core_reset(&s->core);
    s->core.state = ST_INSTANTIATED;
    return fmi2OK;
}

/* ---------------------------------------------------------------- get and set */

/* What a getter reads is up to date: in initialisation mode the outputs follow the inputs and
   parameters (wrapper_core), in Model Exchange also the time and the states. */
static fmi2Status refresh(Instance *s, const char *fn) {
#if MODEL_N_STATES > 0
    if ((s->core.state & ME_MODES) && s->core.outputs_stale) {
        fmi2Status st = (fmi2Status)core_model_status(&s->core, fn,
                                                      model_me_update(s->core.model, &s->core.v, s->core.time));
        if (st <= fmi2Warning) s->core.outputs_stale = 0;
        return st;
    }
#endif
    return (fmi2Status)core_refresh_initial_outputs(&s->core, fn);
}

#define CHECK_ARRAYS(fn)                                                  \
    if (nvr > 0 && !vr) return fail(s, fn, "vr is NULL with nvr = %zu", nvr); \
    if (nvr > 0 && !value) return fail(s, fn, "value is NULL with nvr = %zu", nvr)

/* fmi2GetReal's and fmi2SetReal's fast path. The co-simulation step's calls are decided
   without a call or a saved register: a live instance, logCalls off, a state that allows the
   call, the arrays there, every value reference a Real (model_fast) and, for a setter, every
   value accepted by fast_write_states and its finite bounds; for a getter no outputs to refresh.
   Anything else goes to the general function from its start (get_real, set_real: ENTER, every
   check in its order, each refusal with its message), which the fast path only ever agrees
   with. The general functions stay out of line (CORE_NOINLINE): inlined, their calls would
   make the fast path save and restore registers again. */
static inline int fast_entry(const Instance *s, uint64_t mask, size_t nvr, const void *vr, const void *value) {
    return s && s->magic == INSTANCE_MAGIC && !s->core.category_on[LOG_CATEGORY_logCalls] &&
           (mask & s->core.state) && (nvr == 0 || (vr && value));
}

static CORE_NOINLINE fmi2Status get_real(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                                         fmi2Real value[]) {
    const char *fn = "fmi2GetReal";
    ENTER(fn, MASK_Get);
    CHECK_ARRAYS(fn);
    for (size_t i = 0; i < nvr; i++)
        if ((vr[i] >= MODEL_N_VARIABLES || model_fast[vr[i]].cls == FAST_OTHER) && !lookup(s, fn, vr[i], VT_REAL))
            return fmi2Error; /* lookup only for the message */
    fmi2Status st = refresh(s, fn);
    if (st > fmi2Warning) return st;
    for (size_t i = 0; i < nvr; i++)
        value[i] = *core_real_field(&s->core, vr[i]);
    return st;
}

fmi2Status fmi2GetReal(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2Real value[]) {
    Instance *s = (Instance *)c;
    if (!fast_entry(s, MASK_Get, nvr, vr, value) ||
        (s->core.outputs_stale && (s->core.state & (ST_INIT | ME_MODES)))) /* refresh would act */
        return get_real(c, vr, nvr, value);
    for (size_t i = 0; i < nvr; i++)
        if (vr[i] >= MODEL_N_VARIABLES || model_fast[vr[i]].cls == FAST_OTHER) return get_real(c, vr, nvr, value);
    for (size_t i = 0; i < nvr; i++)
        value[i] = *core_real_field(&s->core, vr[i]);
    return fmi2OK;
}

static fmi2Status get_int32(Instance *s, const char *fn, VarType t, const fmi2ValueReference vr[],
                            size_t nvr, int value[]) {
    for (size_t i = 0; i < nvr; i++)
        if (!lookup(s, fn, vr[i], t)) return fmi2Error;
    fmi2Status st = refresh(s, fn);
    if (st > fmi2Warning) return st;
    for (size_t i = 0; i < nvr; i++)
        value[i] = *(const int32_t *)core_field(&s->core, vr[i]);
    return st;
}

fmi2Status fmi2GetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2Integer value[]) {
    ENTER(__func__, MASK_Get);
    CHECK_ARRAYS(__func__);
    return get_int32(s, __func__, VT_INTEGER, vr, nvr, value);
}

fmi2Status fmi2GetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2Boolean value[]) {
    ENTER(__func__, MASK_Get);
    CHECK_ARRAYS(__func__);
    return get_int32(s, __func__, VT_BOOLEAN, vr, nvr, value);
}

fmi2Status fmi2GetString(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2String value[]) {
    ENTER(__func__, MASK_Get);
    CHECK_ARRAYS(__func__);
    if (nvr > 0) return fail(s, __func__, "unknown value reference %u: this FMU has no String variables",
                             (unsigned)vr[0]);
    return fmi2OK;
}

/* Check every value first, then write them all: a refused call changes nothing. */
static CORE_NOINLINE fmi2Status set_real(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                                         const fmi2Real value[]) {
    const char *fn = "fmi2SetReal";
    ENTER(fn, MASK_Set);
    CHECK_ARRAYS(fn);
    for (size_t i = 0; i < nvr; i++) {
        const VariableInfo *info = lookup(s, fn, vr[i], VT_REAL);
        if (!info || check_write(s, fn, info, value[i]) != fmi2OK) return fmi2Error;
    }
    for (size_t i = 0; i < nvr; i++)
        *core_real_field(&s->core, vr[i]) = value[i];
    if (nvr) s->core.outputs_stale = 1;
    return fmi2OK;
}

fmi2Status fmi2SetReal(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const fmi2Real value[]) {
    Instance *s = (Instance *)c;
    if (!fast_entry(s, MASK_Set, nvr, vr, value)) return set_real(c, vr, nvr, value);
    const uint64_t state = s->core.state;
    for (size_t i = 0; i < nvr; i++) {
        if (vr[i] >= MODEL_N_VARIABLES) return set_real(c, vr, nvr, value);
        const FastRow *f = &model_fast[vr[i]];
        if (!(fast_write_states[f->cls] & state) || !(value[i] >= f->lo && value[i] <= f->hi))
            return set_real(c, vr, nvr, value);
    }
    for (size_t i = 0; i < nvr; i++)
        *core_real_field(&s->core, vr[i]) = value[i];
    if (nvr) s->core.outputs_stale = 1;
    return fmi2OK;
}

static fmi2Status set_int32(Instance *s, const char *fn, VarType t, const fmi2ValueReference vr[],
                            size_t nvr, const int value[]) {
    for (size_t i = 0; i < nvr; i++) {
        const VariableInfo *info = lookup(s, fn, vr[i], t);
        double x = t == VT_BOOLEAN ? (value[i] != 0) : (double)value[i];
        if (!info || check_write(s, fn, info, x) != fmi2OK) return fmi2Error;
    }
    for (size_t i = 0; i < nvr; i++)
        *(int32_t *)core_field(&s->core, vr[i]) =
            t == VT_BOOLEAN ? (value[i] != 0) : (int32_t)value[i];
    if (nvr) s->core.outputs_stale = 1;
    return fmi2OK;
}

fmi2Status fmi2SetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const fmi2Integer value[]) {
    ENTER(__func__, MASK_Set);
    CHECK_ARRAYS(__func__);
    return set_int32(s, __func__, VT_INTEGER, vr, nvr, value);
}

fmi2Status fmi2SetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const fmi2Boolean value[]) {
    ENTER(__func__, MASK_Set);
    CHECK_ARRAYS(__func__);
    return set_int32(s, __func__, VT_BOOLEAN, vr, nvr, value);
}

fmi2Status fmi2SetString(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const fmi2String value[]) {
    ENTER(__func__, MASK_Set);
    CHECK_ARRAYS(__func__);
    if (nvr > 0) return fail(s, __func__, "unknown value reference %u: this FMU has no String variables",
                             (unsigned)vr[0]);
    return fmi2OK;
}

/* ---------------------------------------------------------------- FMU state
   The handle is a blob of wrapper_core.c, allocated with the importer's callbacks. */

fmi2Status fmi2GetFMUstate(fmi2Component c, fmi2FMUstate *FMUstate) {
    ENTER(__func__, MASK_FMUstate);
    return (fmi2Status)core_get_state(&s->core, __func__, FMUstate);
}

fmi2Status fmi2SetFMUstate(fmi2Component c, fmi2FMUstate FMUstate) {
    ENTER(__func__, MASK_FMUstate);
    fmi2Status st = (fmi2Status)core_set_state(&s->core, __func__, FMUstate);
    /* Model Exchange: a state saved after fmi2SetContinuousStates holds the derivatives of before */
    if (st <= fmi2Warning && s->model_exchange) s->core.outputs_stale = 1;
    return st;
}

fmi2Status fmi2FreeFMUstate(fmi2Component c, fmi2FMUstate *FMUstate) {
    ENTER(__func__, MASK_FMUstate);
    return (fmi2Status)core_free_state(&s->core, __func__, FMUstate);
}

fmi2Status fmi2SerializedFMUstateSize(fmi2Component c, fmi2FMUstate FMUstate, size_t *size) {
    ENTER(__func__, MASK_FMUstate);
    return (fmi2Status)core_state_size(&s->core, __func__, FMUstate, size);
}

fmi2Status fmi2SerializeFMUstate(fmi2Component c, fmi2FMUstate FMUstate, fmi2Byte serializedState[],
                                 size_t size) {
    ENTER(__func__, MASK_FMUstate);
    return (fmi2Status)core_serialize_state(&s->core, __func__, FMUstate,
                                             (unsigned char *)serializedState, size);
}

fmi2Status fmi2DeSerializeFMUstate(fmi2Component c, const fmi2Byte serializedState[], size_t size,
                                   fmi2FMUstate *FMUstate) {
    ENTER(__func__, MASK_FMUstate);
    return (fmi2Status)core_deserialize_state(&s->core, __func__,
                                             (const unsigned char *)serializedState, size, FMUstate);
}

/* ---------------------------------------------------------------- not provided */

fmi2Status fmi2GetDirectionalDerivative(fmi2Component c, const fmi2ValueReference vUnknown_ref[], size_t nUnknown,
                                        const fmi2ValueReference vKnown_ref[], size_t nKnown,
                                        const fmi2Real dvKnown[], fmi2Real dvUnknown[]) {
    ENTER(__func__, MASK_GetDirectionalDerivative);
    (void)vUnknown_ref; (void)nUnknown; (void)vKnown_ref; (void)nKnown; (void)dvKnown; (void)dvUnknown;
    return fail(s, __func__, "not provided (providesDirectionalDerivative = false)");
}

fmi2Status fmi2SetRealInputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                                       const fmi2Integer order[], const fmi2Real value[]) {
    ENTER(__func__, MASK_SetRealInputDerivatives);
    (void)vr; (void)nvr; (void)order; (void)value;
    return fail(s, __func__, "not supported (canInterpolateInputs = false)");
}

fmi2Status fmi2GetRealOutputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                                        const fmi2Integer order[], fmi2Real value[]) {
    ENTER(__func__, MASK_GetRealOutputDerivatives);
    (void)vr; (void)nvr; (void)order; (void)value;
    return fail(s, __func__, "not supported (maxOutputDerivativeOrder = 0)");
}

/* ---------------------------------------------------------------- stepping */

fmi2Status fmi2DoStep(fmi2Component c, fmi2Real currentCommunicationPoint, fmi2Real communicationStepSize,
                      fmi2Boolean noSetFMUStatePriorToCurrentPoint) {
    ENTER(__func__, MASK_DoStep);
    (void)noSetFMUStatePriorToCurrentPoint;
    return (fmi2Status)core_do_step(&s->core, __func__, currentCommunicationPoint, communicationStepSize);
}

fmi2Status fmi2CancelStep(fmi2Component c) {
    ENTER(__func__, MASK_CancelStep);
    return fmi2Error; /* unreachable: MASK_CancelStep allows no state */
}

fmi2Status fmi2GetStatus(fmi2Component c, const fmi2StatusKind kind, fmi2Status *value) {
    ENTER(__func__, MASK_GetStatus);
    (void)kind;
    if (!value) return fail(s, __func__, "value is NULL");
    return fmi2Discard; /* only fmi2DoStepStatus is defined, and steps never pend */
}

fmi2Status fmi2GetRealStatus(fmi2Component c, const fmi2StatusKind kind, fmi2Real *value) {
    ENTER(__func__, MASK_GetStatus);
    if (!value) return fail(s, __func__, "value is NULL");
    if (kind != fmi2LastSuccessfulTime) return fmi2Discard;
    *value = s->core.time;
    return fmi2OK;
}

fmi2Status fmi2GetIntegerStatus(fmi2Component c, const fmi2StatusKind kind, fmi2Integer *value) {
    ENTER(__func__, MASK_GetStatus);
    (void)kind;
    if (!value) return fail(s, __func__, "value is NULL");
    return fmi2Discard;
}

fmi2Status fmi2GetBooleanStatus(fmi2Component c, const fmi2StatusKind kind, fmi2Boolean *value) {
    ENTER(__func__, MASK_GetStatus);
    if (!value) return fail(s, __func__, "value is NULL");
    if (kind != fmi2Terminated) return fmi2Discard;
    *value = fmi2False; /* the model never asks to end the simulation */
    return fmi2OK;
}

fmi2Status fmi2GetStringStatus(fmi2Component c, const fmi2StatusKind kind, fmi2String *value) {
    ENTER(__func__, MASK_GetStatus);
    (void)kind;
    if (!value) return fail(s, __func__, "value is NULL");
    return fmi2Discard;
}

/* ---------------------------------------------------------------- Model Exchange
   Only for a model with continuous states; a co-simulation-only FMU exports none of these. The
   states are variables (model_state_vr), so an FMU state, a getter and the integrator see the
   same numbers; the derivatives are computed when read after a change (refresh). */

#if MODEL_N_STATES > 0

fmi2Status fmi2EnterEventMode(fmi2Component c) {
    ENTER(__func__, MASK_EnterEventMode);
    s->core.state = ST_EVENT;
    return fmi2OK;
}

fmi2Status fmi2NewDiscreteStates(fmi2Component c, fmi2EventInfo *eventInfo) {
    ENTER(__func__, MASK_NewDiscreteStates);
    if (!eventInfo) return fail(s, __func__, "eventInfo is NULL");
    double next = 0.0;
    fmi2Status st = (fmi2Status)core_model_status(&s->core, __func__,
                                                  model_me_event(s->core.model, &s->core.v, s->core.time, &next));
    if (st > fmi2Warning) return st;
    s->core.outputs_stale = 0;
    eventInfo->newDiscreteStatesNeeded = fmi2False;
    eventInfo->terminateSimulation = fmi2False;
    eventInfo->nominalsOfContinuousStatesChanged = fmi2False;
    /* the right-hand side jumps at every event (a new noise cell): an integrator must restart there,
       and fmusim, for one, restarts only when told that the states changed */
    eventInfo->valuesOfContinuousStatesChanged = fmi2True;
    eventInfo->nextEventTimeDefined = isfinite(next) ? fmi2True : fmi2False;
    eventInfo->nextEventTime = isfinite(next) ? next : 0.0;
    return st;
}

fmi2Status fmi2EnterContinuousTimeMode(fmi2Component c) {
    ENTER(__func__, MASK_EnterContinuousTimeMode);
    s->core.state = ST_CONTINUOUS;
    return fmi2OK;
}

fmi2Status fmi2CompletedIntegratorStep(fmi2Component c, fmi2Boolean noSetFMUStatePriorToCurrentPoint,
                                       fmi2Boolean *enterEventMode, fmi2Boolean *terminateSimulation) {
    ENTER(__func__, MASK_CompletedIntegratorStep);
    (void)noSetFMUStatePriorToCurrentPoint;
    if (!enterEventMode || !terminateSimulation) return fail(s, __func__, "an out-argument is NULL");
    *enterEventMode = fmi2False; /* no step events: the model's events are time events */
    *terminateSimulation = fmi2False;
    return fmi2OK;
}

fmi2Status fmi2SetTime(fmi2Component c, fmi2Real time) {
    ENTER(__func__, MASK_SetTime);
    if (!isfinite(time)) return fail(s, __func__, "time = %g is not a finite number", time);
    if (time < s->core.x.start_time) return fail(s, __func__, "time = %.17g is before the start time %.17g", time,
                                                 s->core.x.start_time);
    s->core.time = time;
    s->core.outputs_stale = 1;
    return fmi2OK;
}

/* nx must be the model's number of states: an importer that disagrees has another model. */
static int states_count_ok(Instance *s, const char *fn, const void *array, size_t nx) {
    if (nx != MODEL_N_STATES) {
        fail(s, fn, "nx = %zu, but this model has %d continuous states", nx, MODEL_N_STATES);
        return 0;
    }
    if (!array) {
        fail(s, fn, "the array is NULL with nx = %zu", nx);
        return 0;
    }
    return 1;
}

fmi2Status fmi2SetContinuousStates(fmi2Component c, const fmi2Real x[], size_t nx) {
    ENTER(__func__, MASK_SetContinuousStates);
    if (!states_count_ok(s, __func__, x, nx)) return fmi2Error;
    for (size_t i = 0; i < nx; i++)
        if (!isfinite(x[i]))
            return fail(s, __func__, "x[%zu] ('%s') = %g is not a finite number", i,
                        model_variables[model_state_vr[i]].name, x[i]);
    for (size_t i = 0; i < nx; i++) *(double *)core_field(&s->core, model_state_vr[i]) = x[i];
    s->core.outputs_stale = 1;
    return fmi2OK;
}

static fmi2Status get_by_vr(Instance *s, const char *fn, const uint32_t vrs[], fmi2Real out[], size_t n) {
    if (!states_count_ok(s, fn, out, n)) return fmi2Error;
    fmi2Status st = refresh(s, fn);
    if (st > fmi2Warning) return st;
    for (size_t i = 0; i < n; i++) out[i] = *(const double *)core_field(&s->core, vrs[i]);
    return st;
}

fmi2Status fmi2GetDerivatives(fmi2Component c, fmi2Real derivatives[], size_t nx) {
    ENTER(__func__, MASK_GetStates);
    return get_by_vr(s, __func__, model_derivative_vr, derivatives, nx);
}

fmi2Status fmi2GetContinuousStates(fmi2Component c, fmi2Real x[], size_t nx) {
    ENTER(__func__, MASK_GetStates);
    return get_by_vr(s, __func__, model_state_vr, x, nx);
}

fmi2Status fmi2GetEventIndicators(fmi2Component c, fmi2Real eventIndicators[], size_t ni) {
    ENTER(__func__, MASK_GetStates);
    (void)eventIndicators;
    if (ni != 0) return fail(s, __func__, "ni = %zu, but this model has no event indicators", ni);
    return fmi2OK;
}

fmi2Status fmi2GetNominalsOfContinuousStates(fmi2Component c, fmi2Real x_nominal[], size_t nx) {
    ENTER(__func__, MASK_GetStates);
    if (!states_count_ok(s, __func__, x_nominal, nx)) return fmi2Error;
    for (size_t i = 0; i < nx; i++) x_nominal[i] = 1.0;
    return fmi2OK;
}

#endif /* MODEL_N_STATES > 0 */
