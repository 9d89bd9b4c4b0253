/* What the FMI 2.0 and FMI 3.0 wrappers share: the version-independent part of an instance,
   start values, the checks of a value against the generated variable table, and the
   FMU-state blob. Each wrapper keeps its own call signatures, state machine and logging;
   everything here reports a problem as a message for the wrapper to log. */
#ifndef WRAPPER_CORE_H
#define WRAPPER_CORE_H

#include <math.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include "model.h"

#define CORE_MSG_LEN 1024

/* How a wrapper hands a finished message to its importer's logger (owner: its instance). */
typedef void (*CoreEmit)(void *owner, int status, const char *category, const char *message);

/* The wrapper's bits for the states the core acts on. */
typedef struct {
    uint64_t instantiated, init, error, fatal;
    uint64_t resumable; /* the states an FMU state may hold: every one but fatal */
} CoreStates;

/* The instance data that does not depend on the FMI version. `state` is the wrapper's
   state machine state, a single bit of a mask the wrapper defines (see `states`).
   The core's functions return a status as an int: 0 OK, 1 Warning, 3 Error, the values of
   fmi2Status and fmi3Status alike, so each wrapper casts it to its own type. */
typedef struct {
    uint64_t state;
    Experiment x;
    double time;
    int outputs_stale; /* an input or parameter changed in initialisation mode */
    ModelVariables v;
    ModelState *model;
    int category_on[MODEL_N_LOG_CATEGORIES];
    CoreEmit emit;
    void *owner;
    CoreStates states;
    Host host; /* what the model and the FMU states get: logging through the core, the wrapper's memory */
} Core;

/* A new instance's core: how it logs, its state bits, every log category on or off, the
   memory functions (ctx: the Core), start values, in the instantiated state; then the model.
   Returns 0 if the model could not be created (out of memory). */
int core_init(Core *c, CoreEmit emit, void *owner, CoreStates states, int logging_on,
              void *(*alloc)(void *ctx, size_t n, size_t size), void (*dealloc)(void *ctx, void *p));

/* Logging, the same for both versions: errors and warnings always (an error status must come
   with its cause), the other categories only when the importer switched them on. */
void core_vlog(Core *c, int status, int category, const char *fmt, va_list ap);
void core_log(Core *c, int status, int category, const char *fmt, ...) MODEL_PRINTF(4, 5);

/* The error exit of every wrapper function: log "fn: cause" as an error and move to the
   error state (a fatal instance stays fatal). Returns MODEL_ERROR, which is fmi2Error and
   fmi3Error alike. */
int core_fail(Core *c, const char *fn, const char *fmt, ...) MODEL_PRINTF(3, 4);

/* The model's Host.log: ctx is the Core. */
void core_host_log(void *ctx, ModelStatus status, int category, const char *fmt, ...) MODEL_PRINTF(4, 5);

/* A function kept out of line: the wrappers' general get and set paths, so that the fast paths
   that fall back to them need no saved registers (fmi2_wrapper.c, fmi3_wrapper.c). */
#if defined(__GNUC__)
#define CORE_NOINLINE __attribute__((noinline))
#else
#define CORE_NOINLINE
#endif

/* A model status as the wrapper's: an error (which the model has logged) through core_fail.
   Inline, as the per-step helpers below are: they run on every fmi2DoStep and fmi2SetReal (and
   their FMI 3.0 counterparts), where a call each was a measurable part of the controller's step. */
static inline int core_model_status(Core *c, const char *fn, ModelStatus st) {
    if (st == MODEL_OK || st == MODEL_WARNING) return (int)st;
    return core_fail(c, fn, "the model reported an error (see the message before this one)");
}

/* The experiment from fmi2SetupExperiment / fmi3EnterInitializationMode: a finite start time,
   a finite stop time >= start if defined; the time moves to the start. */
int core_set_experiment(Core *c, const char *fn, double start, int stop_defined, double stop);

/* In initialisation mode the outputs follow the inputs and parameters as they are set. */
int core_refresh_initial_outputs(Core *c, const char *fn);

/* One communication step [t, t + h]: t must be the FMU's time, h > 0, t + h not past the stop
   time; then the model steps and the time advances. */
int core_do_step(Core *c, const char *fn, double t, double h);

/* Where row i of the variable table lives in c's variables. */
static inline unsigned char *core_field(Core *c, size_t i) {
    return (unsigned char *)&c->v + model_variables[i].offset;
}

/* Where the scalar Real of row i (its FastRow says so) lives in c's variables: core_field from
   the getters' and setters' fast-path table (model_fast), which their step-time calls read
   instead of the wider variable table. */
static inline double *core_real_field(Core *c, size_t i) {
    return (double *)((unsigned char *)&c->v + model_fast[i].offset);
}

void core_apply_start_values(ModelVariables *v);

/* Start values, no experiment, time 0, no history: the state right after instantiation. */
void core_reset(Core *c);

/* The declared [min, max], inclusive as FMI's bounds are; no variable takes an infinity. */
int core_in_domain(const VariableInfo *info, double x);

/* Whether core_check_write allows the write, without its message: the same checks, for the
   wrappers' setters to ask first (the common case), and core_check_write only for the reason. */
static inline int core_write_allowed(const VariableInfo *info, double x, int fixed_settable) {
    if (info->causality == CAUS_OUTPUT || info->causality == CAUS_LOCAL || info->variability == VAR_CONSTANT)
        return 0;
    if (info->causality == CAUS_PARAMETER && info->variability == VAR_FIXED && !fixed_settable) return 0;
    return isfinite(x) && x >= info->min && x <= info->max;
}

/* 1 if the variable may be written now with x; else 0 and the reason in why. fixed_settable:
   whether the wrapper's state still allows fixed parameters (before the end of initialisation).
   reset_function names the call that makes them settable again. */
int core_check_write(const VariableInfo *info, double x, int fixed_settable, const char *state_name,
                     const char *reset_function, char *why, size_t n);

/* Switch the named log categories (every one for n = 0) to on, as fmi2/fmi3SetDebugLogging
   ask. Returns 1; or 0, the unknown name in why, and nothing changed. */
int core_set_log_categories(Core *c, int on, size_t n, const char *const categories[], char *why, size_t len);

/* Two times that are one instant (MODEL_TIME_TOLERANCE, relative above 1 s). The larger of 1
   and |b| without fmax's library call: the same value, 1 for a NaN b as fmax gives. */
static inline int core_time_matches(double a, double b) {
    const double scale = fabs(b) > 1.0 ? fabs(b) : 1.0;
    return fabs(a - b) <= MODEL_TIME_TOLERANCE * scale;
}

/* The value of row i of the variable table in v, as a double (Integer and Boolean widened). */
double core_value(const ModelVariables *v, size_t i);

/* The FMU-state functions of both versions, named fn in their messages. A handle is a pointer
   to a blob, allocated with the Host's memory:
     u32 magic | u32 format version | MODEL_GUID (40 bytes, zero-padded) | u64 payload length |
     u64 FNV-1a checksum of the payload | payload
   payload: u64 wrapper state | f64 time | f64 start | f64 stop | u64 stop defined |
            u64 sizeof(ModelVariables) | ModelVariables | the model's share.
   Every blob is validated completely (header, checksum, a wrapper state among
   states.resumable, every variable inside its domain, the model's share) before anything
   changes. MODEL_GUID differs between the FMI 2.0 and FMI 3.0 builds of a model, so a state
   of one is refused by the other. */
int core_get_state(Core *c, const char *fn, void **state);      /* *state: NULL, or one to overwrite */
int core_set_state(Core *c, const char *fn, const void *state);
int core_free_state(Core *c, const char *fn, void **state);
int core_state_size(Core *c, const char *fn, const void *state, size_t *size);
int core_serialize_state(Core *c, const char *fn, const void *state, unsigned char *out, size_t size);
int core_deserialize_state(Core *c, const char *fn, const unsigned char *in, size_t size, void **state);

#endif /* WRAPPER_CORE_H */
