/* The model API: what every model implements and the FMI wrappers call.

   A model is plain C over its own opaque ModelState and the generated ModelVariables
   (parameters, inputs, outputs). It knows nothing of FMI versions: the wrappers turn this
   API into fmi2 and fmi3 functions, apply start values, check every argument and the
   call sequence, and own the FMU-state blob format. */
#ifndef MODEL_H
#define MODEL_H

#include <stddef.h>
#include "glibc_floor.h"
#include "model_constants.h"
#include "model_interface.h"
#include "fmu_state.h"

/* printf-style checking of the logging functions. mingw-w64 builds use its C99 printf
   (__USE_MINGW_ANSI_STDIO, set by the builder), which gnu_printf describes; plain printf
   there would mean Microsoft's, which lacks %zu. */
#if defined(__MINGW32__)
#define MODEL_PRINTF(fmt, first) __attribute__((format(gnu_printf, fmt, first)))
#elif defined(__GNUC__)
#define MODEL_PRINTF(fmt, first) __attribute__((format(printf, fmt, first)))
#else
#define MODEL_PRINTF(fmt, first)
#endif

typedef enum { MODEL_OK = 0, MODEL_WARNING = 1, MODEL_ERROR = 3 } ModelStatus;

/* What the wrapper lends the model: logging and memory from the importer's callbacks. */
typedef struct {
    void *ctx;
    void (*log)(void *ctx, ModelStatus status, int category, const char *fmt, ...) MODEL_PRINTF(4, 5);
    void *(*alloc)(void *ctx, size_t n, size_t size); /* zeroed, like calloc; NULL on failure */
    void (*dealloc)(void *ctx, void *p);
} Host;

/* What the importer said in fmi2SetupExperiment or fmi3EnterInitializationMode. */
typedef struct {
    double start_time;
    double stop_time;
    int stop_time_defined;
} Experiment;

typedef struct ModelState ModelState;

/* NULL when out of memory. The model keeps a copy of *host. */
ModelState *model_new(const Host *host);
void model_free(ModelState *m);

/* Back to the state after model_new as a run sees it: history gone. A model may keep its
   buffers for the next initialisation (the controller does), which then runs as a fresh one. */
void model_reset(ModelState *m);

/* The one way a model reports an error: the message to the importer's logger (category
   logStatusError, which every model declares), then MODEL_ERROR from the calling function. */
#define MODEL_FAIL(host, ...)                                                                  \
    do {                                                                                       \
        (host)->log((host)->ctx, MODEL_ERROR, LOG_CATEGORY_logStatusError, __VA_ARGS__);       \
        return MODEL_ERROR;                                                                    \
    } while (0)

/* model_new, model_free and model_reset for a model whose whole state is one ModelState
   block with the Host as its member `host` and nothing else on the heap (include <string.h>). */
#define MODEL_SINGLE_BLOCK_LIFECYCLE                                                   \
    ModelState *model_new(const Host *host) {                                          \
        ModelState *m = (ModelState *)host->alloc(host->ctx, 1, sizeof(ModelState));   \
        if (m) m->host = *host;                                                        \
        return m;                                                                      \
    }                                                                                  \
    void model_free(ModelState *m) {                                                   \
        if (m) m->host.dealloc(m->host.ctx, m);                                        \
    }                                                                                  \
    void model_reset(ModelState *m) {                                                  \
        Host host = m->host;                                                           \
        memset(m, 0, sizeof *m);                                                       \
        m->host = host;                                                                \
    }

/* Check the parameters together, allocate what the run needs and compute the outputs at the
   start time from the current inputs. Called at exitInitializationMode and whenever outputs
   are read in initialisation mode; it may be called more than once. */
ModelStatus model_initialize(ModelState *m, ModelVariables *v, const Experiment *x);

/* Sample the inputs at t and set the outputs for [t, t + h]. No heap allocation. */
ModelStatus model_do_step(ModelState *m, ModelVariables *v, double t, double h);

/* FMU state: the model's share of the blob, written through w (a writer without a buffer
   only counts, which is how the wrapper sizes the blob). model_state_read checks everything
   against the variables and experiment it will run with; with apply = 0 it only checks, with
   apply = 1 it then restores. On MODEL_ERROR m is as it was. */
void model_state_write(const ModelState *m, BlobWriter *w);
ModelStatus model_state_read(ModelState *m, const ModelVariables *v, const Experiment *x, BlobReader *r,
                             int apply);

/* Model Exchange, for a model that declares continuous states (MODEL_N_STATES > 0; their value
   references and their derivatives' in model_state_vr and model_derivative_vr). The states are
   variables: the importer's integrator sets them through the wrapper. model_initialize computes
   the derivatives too. model_me_update: the outputs, locals and derivatives from the states and
   inputs at time t. model_me_event: the discrete changes of an event at t (the model's time
   events), then as model_me_update; *next_time the next time event (INFINITY: none). */
#if MODEL_N_STATES > 0
ModelStatus model_me_update(ModelState *m, ModelVariables *v, double t);
ModelStatus model_me_event(ModelState *m, ModelVariables *v, double t, double *next_time);
#endif

#endif /* MODEL_H */
