/* FMI 3.0 co-simulation wrapper, shared by every model of the project.

   The FMI 3.0 face of the model API (model.h), beside fmi2_wrapper.c and over the same core
   (wrapper_core.h: start values, value checks, logging, the experiment and step checks, the
   FMU-state functions and their blob). It refuses what the FMI
   2.0 wrapper refuses, under FMI 3.0's rules: the call sequence (a mask of allowed states per
   function), NULL and bad arguments, NaN/inf and out-of-domain values, write permissions,
   foreign or corrupt FMU states. Co-simulation only, without event mode, clocks,
   intermediate update or early return: fmi3DoStep always completes the whole step, and every
   function of the other interface types returns fmi3Error with the reason. Arrays: a value
   reference addresses model_fmi3_size[vr] consecutive scalars of the variable table, so the
   model's C code is the same as for FMI 2.0. Any fmi3Error moves the instance to the error
   state; from there fmi3Reset, fmi3SetFMUState, the getters and fmi3FreeInstance are allowed.
   FMI 3.0 passes no memory callbacks: the instance uses calloc and free. */

#include <stdarg.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "fmi3Functions.h"
#include "wrapper_core.h"

#if MODEL_FMI_VERSION != 3
#error "model_interface.h was generated for another FMI version"
#endif

typedef enum {
    ST_INSTANTIATED = 1 << 0,
    ST_INIT = 1 << 1,
    ST_STEP = 1 << 2,
    ST_TERMINATED = 1 << 3,
    ST_ERROR = 1 << 4,
    ST_FATAL = 1 << 5
} FmiState;

/* The states in which each function may be called (FMI 3.0, section 4.2 and its state machine;
   without event mode the instance goes from initialisation straight to step mode). */
#define ALL_BUT_FATAL (ST_INSTANTIATED | ST_INIT | ST_STEP | ST_TERMINATED | ST_ERROR)
#define MASK_EnterInitializationMode ST_INSTANTIATED
#define MASK_ExitInitializationMode ST_INIT
#define MASK_Terminate ST_STEP
#define MASK_Get (ST_INIT | ST_STEP | ST_TERMINATED | ST_ERROR)
#define MASK_Set (ST_INSTANTIATED | ST_INIT | ST_STEP)
#define MASK_DoStep ST_STEP

#define INSTANCE_MAGIC 0x56445333u /* marks a live Instance; cleared when freed */
#define MSG_LEN CORE_MSG_LEN

typedef struct {
    uint32_t magic;
    fmi3LogMessageCallback logger;
    fmi3InstanceEnvironment env;
    char *name;
    Core core; /* state (an FmiState), experiment, time, variables, model, log categories */
} Instance;

static const char *state_name(uint64_t s) {
    switch (s) {
    case ST_INSTANTIATED: return "instantiated";
    case ST_INIT: return "initialization mode";
    case ST_STEP: return "step mode";
    case ST_TERMINATED: return "terminated";
    case ST_ERROR: return "error";
    case ST_FATAL: return "fatal";
    }
    return "unknown";
}

/* ---------------------------------------------------------------- logging
   FMI 3.0's message is plain text (no printf format, no instance name): the Core's finished
   text goes to the logger as it is. */

static void emit(void *owner, int status, const char *category, const char *message) {
    Instance *s = (Instance *)owner;
    if (s->logger) s->logger(s->env, (fmi3Status)status, category, message);
}

/* The error exit of every function (core_fail): log the cause, move to the error state. */
#define fail(s, ...) ((fmi3Status)core_fail(&(s)->core, __VA_ARGS__))

/* The memory of the model and of FMU states: FMI 3.0 lends none, so the C library's. */
static void *host_alloc(void *ctx, size_t n, size_t size) {
    (void)ctx;
    return calloc(n, size);
}

static void host_dealloc(void *ctx, void *p) {
    (void)ctx;
    free(p);
}

/* ---------------------------------------------------------------- checks */

/* Every function that takes an instance starts here: a live instance, a state that allows
   the call. On failure the function returns the status this yields. */
#define ENTER(fn, mask)                                                                       \
    Instance *s = (Instance *)instance;                                                       \
    if (!s || s->magic != INSTANCE_MAGIC) return fmi3Error;                                   \
    if (s->core.category_on[LOG_CATEGORY_logCalls])                                           \
        core_log(&s->core, fmi3OK, LOG_CATEGORY_logCalls, "%s (state: %s)", fn, state_name(s->core.state)); \
    if (!((mask) & s->core.state))                                                            \
        return fail(s, fn, "not allowed in state '%s'", state_name(s->core.state))

#define CHECK_ARRAYS(fn)                                                                          \
    if (nValueReferences > 0 && !valueReferences)                                                 \
        return fail(s, fn, "valueReferences is NULL with nValueReferences = %zu", nValueReferences); \
    if (nValues > 0 && !values) return fail(s, fn, "values is NULL with nValues = %zu", nValues)

static const char *type_name(VarType t) {
    return t == VT_REAL ? "Float64" : t == VT_INTEGER ? "Int32" : "Boolean";
}

/* How many values vr addresses if it is a variable of FMI 3.0 type `type` (VarType, or -1 for
   a type this FMU has none of) that may be read (or, with writing, written), else log why not
   and return 0. */
static size_t lookup(Instance *s, const char *fn, fmi3ValueReference vr, int type, const char *type_text,
                     int writing) {
    if (vr == MODEL_FMI3_TIME_VR) {
        if (type != VT_REAL) {
            fail(s, fn, "value reference %u is 'time', a Float64, not a %s", (unsigned)vr, type_text);
            return 0;
        }
        if (writing) {
            fail(s, fn, "'time' is the independent variable: fmi3EnterInitializationMode sets it and fmi3DoStep "
                 "advances it");
            return 0;
        }
        return 1;
    }
    if (vr >= MODEL_N_VARIABLES || model_fmi3_size[vr] == 0) {
        fail(s, fn, "unknown value reference %u", (unsigned)vr);
        return 0;
    }
    const VariableInfo *info = &model_variables[vr];
    if ((int)info->type != type) {
        fail(s, fn, "value reference %u is '%s', a %s, not a %s", (unsigned)vr, info->name, type_name(info->type),
             type_text);
        return 0;
    }
    return model_fmi3_size[vr];
}

/* Check every value reference and that nValues is what they address together. A variable of the
   type asked is counted inline (lookup's checks; the call for each was a fifth of a setter's
   cost); anything else takes lookup, for its count or its refusal. */
static int count_values(Instance *s, const char *fn, const fmi3ValueReference vr[], size_t nvr, size_t nValues,
                        VarType type, int writing) {
    size_t total = 0;
    for (size_t i = 0; i < nvr; i++) {
        if (vr[i] != MODEL_FMI3_TIME_VR && vr[i] < MODEL_N_VARIABLES && model_fmi3_size[vr[i]] != 0 &&
            model_variables[vr[i]].type == type) {
            total += model_fmi3_size[vr[i]];
            continue;
        }
        size_t n = lookup(s, fn, vr[i], (int)type, type_name(type), writing);
        if (!n) return 0;
        total += n;
    }
    if (total != nValues) {
        fail(s, fn, "nValues = %zu, but the %zu value references address %zu values", nValues, nvr, total);
        return 0;
    }
    return 1;
}

/* May the importer write this variable now, and is the value valid? */
static int check_write(Instance *s, const char *fn, size_t row, double x) {
    int fixed_settable = (s->core.state & (ST_INSTANTIATED | ST_INIT)) != 0;
    if (core_write_allowed(&model_variables[row], x, fixed_settable)) return 1; /* the reason only for a refusal */
    char why[MSG_LEN];
    if (core_check_write(&model_variables[row], x, fixed_settable, state_name(s->core.state), "fmi3Reset", why,
                         sizeof why))
        return 1;
    fail(s, fn, "%s", why);
    return 0;
}

/* Whether every value reference is a scalar Float64 of the model (not 'time', whose value
   reference is MODEL_N_VARIABLES, not an array, which model_fast calls FAST_OTHER): the
   co-simulation step's case, copied in one pass with lookup's and count_values' checks inline
   (their calls were a third of a getter's cost); any other call, and every refusal with its
   reason, takes the general path. */
static int scalar_reals(const fmi3ValueReference vr[], size_t nvr, size_t nValues) {
    if (nvr != nValues) return 0;
    for (size_t i = 0; i < nvr; i++)
        if (vr[i] >= MODEL_N_VARIABLES || model_fast[vr[i]].cls == FAST_OTHER) return 0;
    return 1;
}

/* The states in which a Float64 of each write class (model_fast, variable_info.h) may be written
   without further checks: fmi3SetFloat64's fast path, a table lookup and a mask test per value
   in place of check_write's checks of the VariableInfo row (fixed parameters until
   initialisation ends). A value that fails it takes the general path, for the refusal and its
   reason. */
static const uint64_t fast_write_states[FAST_N_CLASSES] = {
    [FAST_OTHER] = 0,
    [FAST_READ] = 0,
    [FAST_FIXED] = ST_INSTANTIATED | ST_INIT,
    [FAST_TUNABLE] = MASK_Set,
    [FAST_INPUT] = MASK_Set,
};

/* Whether every value may be written now by the fast path's test (nValues = nvr: scalars only). */
static int fast_writes(const Instance *s, const fmi3ValueReference vr[], size_t nvr, const double values[],
                       size_t nValues) {
    if (nvr != nValues) return 0;
    const uint64_t state = s->core.state;
    for (size_t i = 0; i < nvr; i++) {
        if (vr[i] >= MODEL_N_VARIABLES) return 0; /* 'time' or unknown */
        const FastRow *f = &model_fast[vr[i]];
        if (!(fast_write_states[f->cls] & state) || !(values[i] >= f->lo && values[i] <= f->hi)) return 0;
    }
    return 1;
}

/* ---------------------------------------------------------------- model glue */


/* ---------------------------------------------------------------- creation */

const char *fmi3GetVersion(void) { return fmi3Version; }

/* A refusal before an instance exists: logged through the importer's callback if there is one. */
static fmi3Instance refuse_instance(fmi3LogMessageCallback logger, fmi3InstanceEnvironment env, const char *fmt,
                                    ...) MODEL_PRINTF(3, 4);
static fmi3Instance refuse_instance(fmi3LogMessageCallback logger, fmi3InstanceEnvironment env, const char *fmt,
                                    ...) {
    char msg[MSG_LEN];
    va_list ap;
    va_start(ap, fmt);
    vsnprintf(msg, sizeof msg, fmt, ap);
    va_end(ap);
    if (logger) logger(env, fmi3Error, "logStatusError", msg);
    return NULL;
}

fmi3Instance fmi3InstantiateCoSimulation(fmi3String instanceName, fmi3String instantiationToken,
                                         fmi3String resourcePath, fmi3Boolean visible, fmi3Boolean loggingOn,
                                         fmi3Boolean eventModeUsed, fmi3Boolean earlyReturnAllowed,
                                         const fmi3ValueReference requiredIntermediateVariables[],
                                         size_t nRequiredIntermediateVariables,
                                         fmi3InstanceEnvironment instanceEnvironment,
                                         fmi3LogMessageCallback logMessage,
                                         fmi3IntermediateUpdateCallback intermediateUpdate) {
    (void)resourcePath;
    (void)visible;
    (void)earlyReturnAllowed; /* never used: every step completes */
    (void)requiredIntermediateVariables;
    (void)intermediateUpdate;
    const fmi3LogMessageCallback lg = logMessage;
    const fmi3InstanceEnvironment env = instanceEnvironment;
    if (!instanceName || !instanceName[0])
        return refuse_instance(lg, env, "fmi3InstantiateCoSimulation: instanceName is missing or empty");
    if (!instantiationToken || strcmp(instantiationToken, MODEL_GUID) != 0)
        return refuse_instance(lg, env, "fmi3InstantiateCoSimulation: instantiation token %s does not match this "
                               "FMU's %s", instantiationToken ? instantiationToken : "(null)", MODEL_GUID);
    if (eventModeUsed)
        return refuse_instance(lg, env, "fmi3InstantiateCoSimulation: eventModeUsed = true, but %s has no event "
                               "mode (hasEventMode = false)", MODEL_IDENTIFIER_STRING);
    if (nRequiredIntermediateVariables > 0)
        return refuse_instance(lg, env, "fmi3InstantiateCoSimulation: %zu required intermediate variables, but "
                               "%s provides no intermediate update", nRequiredIntermediateVariables,
                               MODEL_IDENTIFIER_STRING);

    Instance *s = (Instance *)calloc(1, sizeof(Instance));
    size_t n = strlen(instanceName) + 1;
    char *name = s ? (char *)malloc(n) : NULL;
    if (!name) {
        free(s);
        return refuse_instance(lg, env, "fmi3InstantiateCoSimulation: out of memory");
    }
    memcpy(name, instanceName, n);
    s->name = name;
    s->logger = lg;
    s->env = env;
    s->magic = INSTANCE_MAGIC;
    const CoreStates states = { ST_INSTANTIATED, ST_INIT, ST_ERROR, ST_FATAL, ALL_BUT_FATAL };
    if (!core_init(&s->core, emit, s, states, loggingOn, host_alloc, host_dealloc)) {
        s->magic = 0;
        free(s->name);
        free(s);
        return refuse_instance(lg, env, "fmi3InstantiateCoSimulation: out of memory");
    }
    return s;
}

fmi3Instance fmi3InstantiateModelExchange(fmi3String instanceName, fmi3String instantiationToken,
                                          fmi3String resourcePath, fmi3Boolean visible, fmi3Boolean loggingOn,
                                          fmi3InstanceEnvironment instanceEnvironment,
                                          fmi3LogMessageCallback logMessage) {
    (void)instanceName; (void)instantiationToken; (void)resourcePath; (void)visible; (void)loggingOn;
    return refuse_instance(logMessage, instanceEnvironment, "fmi3InstantiateModelExchange: %s supports "
                           "co-simulation only", MODEL_IDENTIFIER_STRING);
}

fmi3Instance fmi3InstantiateScheduledExecution(fmi3String instanceName, fmi3String instantiationToken,
                                               fmi3String resourcePath, fmi3Boolean visible, fmi3Boolean loggingOn,
                                               fmi3InstanceEnvironment instanceEnvironment,
                                               fmi3LogMessageCallback logMessage, fmi3ClockUpdateCallback clockUpdate,
                                               fmi3LockPreemptionCallback lockPreemption,
                                               fmi3UnlockPreemptionCallback unlockPreemption) {
    (void)instanceName; (void)instantiationToken; (void)resourcePath; (void)visible; (void)loggingOn;
    (void)clockUpdate; (void)lockPreemption; (void)unlockPreemption;
    return refuse_instance(logMessage, instanceEnvironment, "fmi3InstantiateScheduledExecution: %s supports "
                           "co-simulation only", MODEL_IDENTIFIER_STRING);
}

void fmi3FreeInstance(fmi3Instance instance) {
    Instance *s = (Instance *)instance;
    if (!s || s->magic != INSTANCE_MAGIC) return;
    model_free(s->core.model);
    s->magic = 0;
    free(s->name);
    free(s);
}

fmi3Status fmi3SetDebugLogging(fmi3Instance instance, fmi3Boolean loggingOn, size_t nCategories,
                               const fmi3String categories[]) {
    ENTER(__func__, ALL_BUT_FATAL);
    if (nCategories > 0 && !categories) return fail(s, __func__, "categories is NULL");
    char why[MSG_LEN];
    if (!core_set_log_categories(&s->core, loggingOn, nCategories, categories, why, sizeof why))
        return fail(s, __func__, "%s", why);
    return fmi3OK;
}

/* ---------------------------------------------------------------- initialisation */

fmi3Status fmi3EnterInitializationMode(fmi3Instance instance, fmi3Boolean toleranceDefined, fmi3Float64 tolerance,
                                       fmi3Float64 startTime, fmi3Boolean stopTimeDefined, fmi3Float64 stopTime) {
    ENTER(__func__, MASK_EnterInitializationMode);
    (void)toleranceDefined;
    (void)tolerance; /* fixed-step model: no tolerance to honour */
    fmi3Status st = (fmi3Status)core_set_experiment(&s->core, __func__, startTime,
                                                     stopTimeDefined, stopTime);
    if (st > fmi3Warning) return st;
    s->core.state = ST_INIT;
    s->core.outputs_stale = 1;
    return fmi3OK;
}

fmi3Status fmi3ExitInitializationMode(fmi3Instance instance) {
    ENTER(__func__, MASK_ExitInitializationMode);
    fmi3Status st = (fmi3Status)core_model_status(&s->core, __func__,
                                 model_initialize(s->core.model, &s->core.v, &s->core.x));
    if (st > fmi3Warning) return st;
    s->core.outputs_stale = 0;
    s->core.state = ST_STEP; /* no event mode: straight to step mode */
    return st;
}

fmi3Status fmi3Terminate(fmi3Instance instance) {
    ENTER(__func__, MASK_Terminate);
    s->core.state = ST_TERMINATED;
    return fmi3OK;
}

fmi3Status fmi3Reset(fmi3Instance instance) {
    ENTER(__func__, ALL_BUT_FATAL);
    model_reset(s->core.model);
    core_reset(&s->core);
    s->core.state = ST_INSTANTIATED;
    return fmi3OK;
}

/* ---------------------------------------------------------------- get and set */

/* fmi3GetFloat64's and fmi3SetFloat64's fast path. The co-simulation step's calls are decided
   without a call or a saved register: a live instance, logCalls off, a state that allows the
   call, the arrays there, every value reference a scalar Float64 (scalar_reals, fast_writes)
   and, for a setter, every value accepted by fast_write_states and its finite bounds; for a
   getter no outputs to refresh. Anything else goes to the general function from its start
   (get_float64, set_float64: ENTER, every check in its order, each refusal with its message),
   which the fast path only ever agrees with. The general functions stay out of line
   (CORE_NOINLINE): inlined, their calls would make the fast path save registers again. */
static inline int fast_entry(const Instance *s, uint64_t mask, size_t nvr, const void *vr, size_t nValues,
                             const void *values) {
    return s && s->magic == INSTANCE_MAGIC && !s->core.category_on[LOG_CATEGORY_logCalls] &&
           (mask & s->core.state) && (nvr == 0 || vr) && (nValues == 0 || values);
}

static CORE_NOINLINE fmi3Status get_float64(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                                            size_t nValueReferences, fmi3Float64 values[], size_t nValues) {
    const char *fn = "fmi3GetFloat64";
    ENTER(fn, MASK_Get);
    CHECK_ARRAYS(fn);
    if (!count_values(s, fn, valueReferences, nValueReferences, nValues, VT_REAL, 0))
        return fmi3Error;
    fmi3Status st = (fmi3Status)core_refresh_initial_outputs(&s->core, fn);
    if (st > fmi3Warning) return st;
    size_t k = 0;
    for (size_t i = 0; i < nValueReferences; i++) {
        if (valueReferences[i] == MODEL_FMI3_TIME_VR) {
            values[k++] = s->core.time;
            continue;
        }
        for (uint32_t j = 0; j < model_fmi3_size[valueReferences[i]]; j++)
            values[k++] = *(const double *)core_field(&s->core, valueReferences[i] + j);
    }
    return st;
}

fmi3Status fmi3GetFloat64(fmi3Instance instance, const fmi3ValueReference valueReferences[], size_t nValueReferences,
                          fmi3Float64 values[], size_t nValues) {
    Instance *s = (Instance *)instance;
    if (!fast_entry(s, MASK_Get, nValueReferences, valueReferences, nValues, values) ||
        (s->core.outputs_stale && s->core.state == ST_INIT) || /* core_refresh_initial_outputs would act */
        !scalar_reals(valueReferences, nValueReferences, nValues))
        return get_float64(instance, valueReferences, nValueReferences, values, nValues);
    for (size_t i = 0; i < nValueReferences; i++)
        values[i] = *core_real_field(&s->core, valueReferences[i]);
    return fmi3OK;
}

/* Int32 and Boolean share the int32_t storage of the variable table. */
static fmi3Status get_int32(Instance *s, const char *fn, VarType t, const fmi3ValueReference vr[], size_t nvr,
                            int32_t *ints, fmi3Boolean *bools, size_t nValues) {
    if (!count_values(s, fn, vr, nvr, nValues, t, 0)) return fmi3Error;
    fmi3Status st = (fmi3Status)core_refresh_initial_outputs(&s->core, fn);
    if (st > fmi3Warning) return st;
    size_t k = 0;
    for (size_t i = 0; i < nvr; i++)
        for (uint32_t j = 0; j < model_fmi3_size[vr[i]]; j++, k++) {
            int32_t x = *(const int32_t *)core_field(&s->core, vr[i] + j);
            if (ints) ints[k] = x;
            else bools[k] = x != 0;
        }
    return st;
}

fmi3Status fmi3GetInt32(fmi3Instance instance, const fmi3ValueReference valueReferences[], size_t nValueReferences,
                        fmi3Int32 values[], size_t nValues) {
    ENTER(__func__, MASK_Get);
    CHECK_ARRAYS(__func__);
    return get_int32(s, __func__, VT_INTEGER, valueReferences, nValueReferences, values, NULL, nValues);
}

fmi3Status fmi3GetBoolean(fmi3Instance instance, const fmi3ValueReference valueReferences[], size_t nValueReferences,
                          fmi3Boolean values[], size_t nValues) {
    ENTER(__func__, MASK_Get);
    CHECK_ARRAYS(__func__);
    return get_int32(s, __func__, VT_BOOLEAN, valueReferences, nValueReferences, NULL, values, nValues);
}

/* Check every value first, then write them all: a refused call changes nothing. */
static CORE_NOINLINE fmi3Status set_float64(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                                            size_t nValueReferences, const fmi3Float64 values[], size_t nValues) {
    const char *fn = "fmi3SetFloat64";
    ENTER(fn, MASK_Set);
    CHECK_ARRAYS(fn);
    if (!count_values(s, fn, valueReferences, nValueReferences, nValues, VT_REAL, 1))
        return fmi3Error;
    size_t k = 0;
    for (size_t i = 0; i < nValueReferences; i++)
        for (uint32_t j = 0; j < model_fmi3_size[valueReferences[i]]; j++)
            if (!check_write(s, fn, valueReferences[i] + j, values[k++])) return fmi3Error;
    k = 0;
    for (size_t i = 0; i < nValueReferences; i++)
        for (uint32_t j = 0; j < model_fmi3_size[valueReferences[i]]; j++)
            *(double *)core_field(&s->core, valueReferences[i] + j) = values[k++];
    if (nValueReferences) s->core.outputs_stale = 1;
    return fmi3OK;
}

fmi3Status fmi3SetFloat64(fmi3Instance instance, const fmi3ValueReference valueReferences[], size_t nValueReferences,
                          const fmi3Float64 values[], size_t nValues) {
    Instance *s = (Instance *)instance;
    if (!fast_entry(s, MASK_Set, nValueReferences, valueReferences, nValues, values) ||
        !fast_writes(s, valueReferences, nValueReferences, values, nValues))
        return set_float64(instance, valueReferences, nValueReferences, values, nValues);
    for (size_t i = 0; i < nValueReferences; i++) *core_real_field(&s->core, valueReferences[i]) = values[i];
    if (nValueReferences) s->core.outputs_stale = 1;
    return fmi3OK;
}

static fmi3Status set_int32(Instance *s, const char *fn, VarType t, const fmi3ValueReference vr[], size_t nvr,
                            const int32_t *ints, const fmi3Boolean *bools, size_t nValues) {
    if (!count_values(s, fn, vr, nvr, nValues, t, 1)) return fmi3Error;
    size_t k = 0;
    for (size_t i = 0; i < nvr; i++)
        for (uint32_t j = 0; j < model_fmi3_size[vr[i]]; j++, k++)
            if (!check_write(s, fn, vr[i] + j, ints ? (double)ints[k] : (double)(bools[k] != 0))) return fmi3Error;
    k = 0;
    for (size_t i = 0; i < nvr; i++)
        for (uint32_t j = 0; j < model_fmi3_size[vr[i]]; j++, k++)
            *(int32_t *)core_field(&s->core, vr[i] + j) = ints ? ints[k] : (int32_t)(bools[k] != 0);
    if (nvr) s->core.outputs_stale = 1;
    return fmi3OK;
}

fmi3Status fmi3SetInt32(fmi3Instance instance, const fmi3ValueReference valueReferences[], size_t nValueReferences,
                        const fmi3Int32 values[], size_t nValues) {
    ENTER(__func__, MASK_Set);
    CHECK_ARRAYS(__func__);
    return set_int32(s, __func__, VT_INTEGER, valueReferences, nValueReferences, values, NULL, nValues);
}

fmi3Status fmi3SetBoolean(fmi3Instance instance, const fmi3ValueReference valueReferences[], size_t nValueReferences,
                          const fmi3Boolean values[], size_t nValues) {
    ENTER(__func__, MASK_Set);
    CHECK_ARRAYS(__func__);
    return set_int32(s, __func__, VT_BOOLEAN, valueReferences, nValueReferences, NULL, values, nValues);
}

/* The types this FMU has no variable of: any value reference is unknown or of another type. */
static fmi3Status none_of_type(Instance *s, const char *fn, const char *type_text,
                               const fmi3ValueReference vr[], size_t nvr) {
    if (nvr > 0) {
        lookup(s, fn, vr[0], -1, type_text, 0);
        return fmi3Error;
    }
    return fmi3OK;
}

#define NO_VARIABLES_OF_TYPE(T)                                                                              \
    fmi3Status fmi3Get##T(fmi3Instance instance, const fmi3ValueReference valueReferences[],                \
                          size_t nValueReferences, fmi3##T values[], size_t nValues) {                      \
        ENTER(__func__, MASK_Get);                                                                       \
        CHECK_ARRAYS(__func__);                                                                          \
        return none_of_type(s, __func__, #T, valueReferences, nValueReferences);                         \
    }                                                                                                        \
    fmi3Status fmi3Set##T(fmi3Instance instance, const fmi3ValueReference valueReferences[],                \
                          size_t nValueReferences, const fmi3##T values[], size_t nValues) {                \
        ENTER(__func__, MASK_Set);                                                                       \
        CHECK_ARRAYS(__func__);                                                                          \
        return none_of_type(s, __func__, #T, valueReferences, nValueReferences);                         \
    }

NO_VARIABLES_OF_TYPE(Float32)
NO_VARIABLES_OF_TYPE(Int8)
NO_VARIABLES_OF_TYPE(UInt8)
NO_VARIABLES_OF_TYPE(Int16)
NO_VARIABLES_OF_TYPE(UInt16)
NO_VARIABLES_OF_TYPE(UInt32)
NO_VARIABLES_OF_TYPE(Int64)
NO_VARIABLES_OF_TYPE(UInt64)
NO_VARIABLES_OF_TYPE(String)

fmi3Status fmi3GetBinary(fmi3Instance instance, const fmi3ValueReference valueReferences[], size_t nValueReferences,
                         size_t valueSizes[], fmi3Binary values[], size_t nValues) {
    ENTER(__func__, MASK_Get);
    CHECK_ARRAYS(__func__);
    (void)valueSizes;
    return none_of_type(s, __func__, "Binary", valueReferences, nValueReferences);
}

fmi3Status fmi3SetBinary(fmi3Instance instance, const fmi3ValueReference valueReferences[], size_t nValueReferences,
                         const size_t valueSizes[], const fmi3Binary values[], size_t nValues) {
    ENTER(__func__, MASK_Set);
    CHECK_ARRAYS(__func__);
    (void)valueSizes;
    return none_of_type(s, __func__, "Binary", valueReferences, nValueReferences);
}

/* ---------------------------------------------------------------- FMU state
   The handle is a blob of wrapper_core.c, allocated with calloc. */

fmi3Status fmi3GetFMUState(fmi3Instance instance, fmi3FMUState *FMUState) {
    ENTER(__func__, ALL_BUT_FATAL);
    return (fmi3Status)core_get_state(&s->core, __func__, FMUState);
}

fmi3Status fmi3SetFMUState(fmi3Instance instance, fmi3FMUState FMUState) {
    ENTER(__func__, ALL_BUT_FATAL);
    return (fmi3Status)core_set_state(&s->core, __func__, FMUState);
}

fmi3Status fmi3FreeFMUState(fmi3Instance instance, fmi3FMUState *FMUState) {
    ENTER(__func__, ALL_BUT_FATAL);
    return (fmi3Status)core_free_state(&s->core, __func__, FMUState);
}

fmi3Status fmi3SerializedFMUStateSize(fmi3Instance instance, fmi3FMUState FMUState, size_t *size) {
    ENTER(__func__, ALL_BUT_FATAL);
    return (fmi3Status)core_state_size(&s->core, __func__, FMUState, size);
}

fmi3Status fmi3SerializeFMUState(fmi3Instance instance, fmi3FMUState FMUState, fmi3Byte serializedState[],
                                 size_t size) {
    ENTER(__func__, ALL_BUT_FATAL);
    return (fmi3Status)core_serialize_state(&s->core, __func__, FMUState,
                                             (unsigned char *)serializedState, size);
}

fmi3Status fmi3DeserializeFMUState(fmi3Instance instance, const fmi3Byte serializedState[], size_t size,
                                   fmi3FMUState *FMUState) {
    ENTER(__func__, ALL_BUT_FATAL);
    return (fmi3Status)core_deserialize_state(&s->core, __func__,
                                             (const unsigned char *)serializedState, size, FMUState);
}

/* ---------------------------------------------------------------- stepping */

fmi3Status fmi3DoStep(fmi3Instance instance, fmi3Float64 currentCommunicationPoint,
                      fmi3Float64 communicationStepSize, fmi3Boolean noSetFMUStatePriorToCurrentPoint,
                      fmi3Boolean *eventHandlingNeeded, fmi3Boolean *terminateSimulation, fmi3Boolean *earlyReturn,
                      fmi3Float64 *lastSuccessfulTime) {
    ENTER(__func__, MASK_DoStep);
    (void)noSetFMUStatePriorToCurrentPoint;
    if (!eventHandlingNeeded || !terminateSimulation || !earlyReturn || !lastSuccessfulTime)
        return fail(s, __func__, "an out-argument (eventHandlingNeeded, terminateSimulation, earlyReturn, "
                    "lastSuccessfulTime) is NULL");
    /* no events, no request to stop, never an early return: only the time says what happened */
    *eventHandlingNeeded = false;
    *terminateSimulation = false;
    *earlyReturn = false;
    *lastSuccessfulTime = s->core.time;
    fmi3Status st = (fmi3Status)core_do_step(&s->core, __func__, currentCommunicationPoint,
                                             communicationStepSize);
    if (st <= fmi3Warning) *lastSuccessfulTime = s->core.time;
    return st;
}

/* ---------------------------------------------------------------- not provided
   Each of these belongs to a capability the model description does not claim; the call is
   refused with the reason, as any illegal call is. */

#define NOT_PROVIDED(fn, why) return fail(s, fn, "not provided (%s)", why)

fmi3Status fmi3GetNumberOfVariableDependencies(fmi3Instance instance, fmi3ValueReference valueReference,
                                               size_t *nDependencies) {
    ENTER(__func__, ALL_BUT_FATAL);
    (void)valueReference; (void)nDependencies;
    NOT_PROVIDED(__func__, "providesPerElementDependencies = false");
}

fmi3Status fmi3GetVariableDependencies(fmi3Instance instance, fmi3ValueReference dependent,
                                       size_t elementIndicesOfDependent[], fmi3ValueReference independents[],
                                       size_t elementIndicesOfIndependents[], fmi3DependencyKind dependencyKinds[],
                                       size_t nDependencies) {
    ENTER(__func__, ALL_BUT_FATAL);
    (void)dependent; (void)elementIndicesOfDependent; (void)independents; (void)elementIndicesOfIndependents;
    (void)dependencyKinds; (void)nDependencies;
    NOT_PROVIDED(__func__, "providesPerElementDependencies = false");
}

fmi3Status fmi3GetDirectionalDerivative(fmi3Instance instance, const fmi3ValueReference unknowns[], size_t nUnknowns,
                                        const fmi3ValueReference knowns[], size_t nKnowns, const fmi3Float64 seed[],
                                        size_t nSeed, fmi3Float64 sensitivity[], size_t nSensitivity) {
    ENTER(__func__, ALL_BUT_FATAL);
    (void)unknowns; (void)nUnknowns; (void)knowns; (void)nKnowns; (void)seed; (void)nSeed; (void)sensitivity;
    (void)nSensitivity;
    NOT_PROVIDED(__func__, "providesDirectionalDerivatives = false");
}

fmi3Status fmi3GetAdjointDerivative(fmi3Instance instance, const fmi3ValueReference unknowns[], size_t nUnknowns,
                                    const fmi3ValueReference knowns[], size_t nKnowns, const fmi3Float64 seed[],
                                    size_t nSeed, fmi3Float64 sensitivity[], size_t nSensitivity) {
    ENTER(__func__, ALL_BUT_FATAL);
    (void)unknowns; (void)nUnknowns; (void)knowns; (void)nKnowns; (void)seed; (void)nSeed; (void)sensitivity;
    (void)nSensitivity;
    NOT_PROVIDED(__func__, "providesAdjointDerivatives = false");
}

fmi3Status fmi3EnterConfigurationMode(fmi3Instance instance) {
    ENTER(__func__, ALL_BUT_FATAL);
    NOT_PROVIDED(__func__, "the FMU has no structural parameters");
}

fmi3Status fmi3ExitConfigurationMode(fmi3Instance instance) {
    ENTER(__func__, ALL_BUT_FATAL);
    NOT_PROVIDED(__func__, "the FMU has no structural parameters");
}

fmi3Status fmi3EnterEventMode(fmi3Instance instance) {
    ENTER(__func__, ALL_BUT_FATAL);
    NOT_PROVIDED(__func__, "hasEventMode = false");
}

fmi3Status fmi3EnterStepMode(fmi3Instance instance) {
    ENTER(__func__, ALL_BUT_FATAL);
    NOT_PROVIDED(__func__, "hasEventMode = false: fmi3ExitInitializationMode enters step mode");
}

fmi3Status fmi3EvaluateDiscreteStates(fmi3Instance instance) {
    ENTER(__func__, ALL_BUT_FATAL);
    NOT_PROVIDED(__func__, "providesEvaluateDiscreteStates = false");
}

fmi3Status fmi3UpdateDiscreteStates(fmi3Instance instance, fmi3Boolean *discreteStatesNeedUpdate,
                                    fmi3Boolean *terminateSimulation, fmi3Boolean *nominalsOfContinuousStatesChanged,
                                    fmi3Boolean *valuesOfContinuousStatesChanged, fmi3Boolean *nextEventTimeDefined,
                                    fmi3Float64 *nextEventTime) {
    ENTER(__func__, ALL_BUT_FATAL);
    (void)discreteStatesNeedUpdate; (void)terminateSimulation; (void)nominalsOfContinuousStatesChanged;
    (void)valuesOfContinuousStatesChanged; (void)nextEventTimeDefined; (void)nextEventTime;
    NOT_PROVIDED(__func__, "hasEventMode = false");
}

fmi3Status fmi3GetOutputDerivatives(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                                    size_t nValueReferences, const fmi3Int32 orders[], fmi3Float64 values[],
                                    size_t nValues) {
    ENTER(__func__, ALL_BUT_FATAL);
    (void)valueReferences; (void)nValueReferences; (void)orders; (void)values; (void)nValues;
    NOT_PROVIDED(__func__, "maxOutputDerivativeOrder = 0");
}

/* Clocks: the FMU has none, so every clock value reference is unknown. */
#define NO_CLOCKS(fn) \
    ENTER(fn, ALL_BUT_FATAL); \
    NOT_PROVIDED(fn, "the FMU has no clocks")

fmi3Status fmi3GetClock(fmi3Instance instance, const fmi3ValueReference valueReferences[], size_t nValueReferences,
                        fmi3Clock values[]) {
    (void)valueReferences; (void)nValueReferences; (void)values;
    NO_CLOCKS(__func__);
}

fmi3Status fmi3SetClock(fmi3Instance instance, const fmi3ValueReference valueReferences[], size_t nValueReferences,
                        const fmi3Clock values[]) {
    (void)valueReferences; (void)nValueReferences; (void)values;
    NO_CLOCKS(__func__);
}

fmi3Status fmi3GetIntervalDecimal(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                                  size_t nValueReferences, fmi3Float64 intervals[],
                                  fmi3IntervalQualifier qualifiers[]) {
    (void)valueReferences; (void)nValueReferences; (void)intervals; (void)qualifiers;
    NO_CLOCKS(__func__);
}

fmi3Status fmi3GetIntervalFraction(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                                   size_t nValueReferences, fmi3UInt64 counters[], fmi3UInt64 resolutions[],
                                   fmi3IntervalQualifier qualifiers[]) {
    (void)valueReferences; (void)nValueReferences; (void)counters; (void)resolutions; (void)qualifiers;
    NO_CLOCKS(__func__);
}

fmi3Status fmi3GetShiftDecimal(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                               size_t nValueReferences, fmi3Float64 shifts[]) {
    (void)valueReferences; (void)nValueReferences; (void)shifts;
    NO_CLOCKS(__func__);
}

fmi3Status fmi3GetShiftFraction(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                                size_t nValueReferences, fmi3UInt64 counters[], fmi3UInt64 resolutions[]) {
    (void)valueReferences; (void)nValueReferences; (void)counters; (void)resolutions;
    NO_CLOCKS(__func__);
}

fmi3Status fmi3SetIntervalDecimal(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                                  size_t nValueReferences, const fmi3Float64 intervals[]) {
    (void)valueReferences; (void)nValueReferences; (void)intervals;
    NO_CLOCKS(__func__);
}

fmi3Status fmi3SetIntervalFraction(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                                   size_t nValueReferences, const fmi3UInt64 counters[],
                                   const fmi3UInt64 resolutions[]) {
    (void)valueReferences; (void)nValueReferences; (void)counters; (void)resolutions;
    NO_CLOCKS(__func__);
}

fmi3Status fmi3SetShiftDecimal(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                               size_t nValueReferences, const fmi3Float64 shifts[]) {
    (void)valueReferences; (void)nValueReferences; (void)shifts;
    NO_CLOCKS(__func__);
}

fmi3Status fmi3SetShiftFraction(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                                size_t nValueReferences, const fmi3UInt64 counters[],
                                const fmi3UInt64 resolutions[]) {
    (void)valueReferences; (void)nValueReferences; (void)counters; (void)resolutions;
    NO_CLOCKS(__func__);
}

fmi3Status fmi3ActivateModelPartition(fmi3Instance instance, fmi3ValueReference clockReference,
                                      fmi3Float64 activationTime) {
    (void)clockReference; (void)activationTime;
    NO_CLOCKS(__func__);
}

/* Model exchange: not an interface of this FMU. */
#define NO_MODEL_EXCHANGE(fn) \
    ENTER(fn, ALL_BUT_FATAL); \
    NOT_PROVIDED(fn, "co-simulation only")

fmi3Status fmi3EnterContinuousTimeMode(fmi3Instance instance) { NO_MODEL_EXCHANGE(__func__); }

fmi3Status fmi3CompletedIntegratorStep(fmi3Instance instance, fmi3Boolean noSetFMUStatePriorToCurrentPoint,
                                       fmi3Boolean *enterEventMode, fmi3Boolean *terminateSimulation) {
    (void)noSetFMUStatePriorToCurrentPoint; (void)enterEventMode; (void)terminateSimulation;
    NO_MODEL_EXCHANGE(__func__);
}

fmi3Status fmi3SetTime(fmi3Instance instance, fmi3Float64 time) {
    (void)time;
    NO_MODEL_EXCHANGE(__func__);
}

fmi3Status fmi3SetContinuousStates(fmi3Instance instance, const fmi3Float64 continuousStates[],
                                   size_t nContinuousStates) {
    (void)continuousStates; (void)nContinuousStates;
    NO_MODEL_EXCHANGE(__func__);
}

fmi3Status fmi3GetContinuousStateDerivatives(fmi3Instance instance, fmi3Float64 derivatives[],
                                             size_t nContinuousStates) {
    (void)derivatives; (void)nContinuousStates;
    NO_MODEL_EXCHANGE(__func__);
}

fmi3Status fmi3GetEventIndicators(fmi3Instance instance, fmi3Float64 eventIndicators[], size_t nEventIndicators) {
    (void)eventIndicators; (void)nEventIndicators;
    NO_MODEL_EXCHANGE(__func__);
}

fmi3Status fmi3GetContinuousStates(fmi3Instance instance, fmi3Float64 continuousStates[], size_t nContinuousStates) {
    (void)continuousStates; (void)nContinuousStates;
    NO_MODEL_EXCHANGE(__func__);
}

fmi3Status fmi3GetNominalsOfContinuousStates(fmi3Instance instance, fmi3Float64 nominals[],
                                             size_t nContinuousStates) {
    (void)nominals; (void)nContinuousStates;
    NO_MODEL_EXCHANGE(__func__);
}

fmi3Status fmi3GetNumberOfEventIndicators(fmi3Instance instance, size_t *nEventIndicators) {
    (void)nEventIndicators;
    NO_MODEL_EXCHANGE(__func__);
}

fmi3Status fmi3GetNumberOfContinuousStates(fmi3Instance instance, size_t *nContinuousStates) {
    (void)nContinuousStates;
    NO_MODEL_EXCHANGE(__func__);
}
