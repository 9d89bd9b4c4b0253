#include <math.h>
#include <stdio.h>
#include <string.h>

#include "wrapper_core.h"

#define BLOB_MAGIC 0x53464456u /* "VDFS" */
#define BLOB_VERSION 1u
#define BLOB_GUID_LEN 40
/* where each header field starts (the layout is in wrapper_core.h) */
#define BLOB_AT_VERSION 4
#define BLOB_AT_GUID 8
#define BLOB_AT_LENGTH (BLOB_AT_GUID + BLOB_GUID_LEN)
#define BLOB_AT_CHECKSUM (BLOB_AT_LENGTH + 8)
#define BLOB_HEADER_LEN (BLOB_AT_CHECKSUM + 8)
#define BLOB_WRAPPER_FIELDS 6 /* the payload's u64/f64 fields before ModelVariables */

/* ---------------------------------------------------------------- logging */

void core_vlog(Core *c, int status, int category, const char *fmt, va_list ap) {
    int always = category == LOG_CATEGORY_logStatusError || category == LOG_CATEGORY_logStatusWarning;
    if (!(always || c->category_on[category])) return;
    char msg[CORE_MSG_LEN];
    vsnprintf(msg, sizeof msg, fmt, ap);
    c->emit(c->owner, status, model_log_categories[category], msg);
}

void core_log(Core *c, int status, int category, const char *fmt, ...) {
    va_list ap;
    va_start(ap, fmt);
    core_vlog(c, status, category, fmt, ap);
    va_end(ap);
}

int core_fail(Core *c, const char *fn, const char *fmt, ...) {
    char what[CORE_MSG_LEN];
    va_list ap;
    va_start(ap, fmt);
    vsnprintf(what, sizeof what, fmt, ap);
    va_end(ap);
    core_log(c, MODEL_ERROR, LOG_CATEGORY_logStatusError, "%s: %s", fn, what);
    if (c->state != c->states.fatal) c->state = c->states.error;
    return MODEL_ERROR;
}

void core_host_log(void *ctx, ModelStatus status, int category, const char *fmt, ...) {
    Core *c = (Core *)ctx;
    /* a category that is off costs a test, not the va_list and core_vlog's call (the controller
       logs every reference change: every sample, under a ramped reference) */
    if (!(category == LOG_CATEGORY_logStatusError || category == LOG_CATEGORY_logStatusWarning ||
          c->category_on[category]))
        return;
    va_list ap;
    va_start(ap, fmt);
    core_vlog(c, (int)status, category, fmt, ap);
    va_end(ap);
}

/* ---------------------------------------------------------------- life cycle */

int core_init(Core *c, CoreEmit emit, void *owner, CoreStates states, int logging_on,
              void *(*alloc)(void *ctx, size_t n, size_t size), void (*dealloc)(void *ctx, void *p)) {
    c->emit = emit;
    c->owner = owner;
    c->states = states;
    for (int i = 0; i < MODEL_N_LOG_CATEGORIES; i++) c->category_on[i] = logging_on ? 1 : 0;
    core_reset(c);
    c->state = states.instantiated;
    Host host = { c, core_host_log, alloc, dealloc };
    c->host = host;
    c->model = model_new(&c->host);
    return c->model != NULL;
}

int core_set_experiment(Core *c, const char *fn, double start, int stop_defined, double stop) {
    if (!isfinite(start)) return core_fail(c, fn, "startTime = %g is not finite", start);
    if (stop_defined && !(isfinite(stop) && stop >= start))
        return core_fail(c, fn, "stopTime = %g must be finite and >= startTime = %g", stop, start);
    c->x.start_time = start;
    c->x.stop_time_defined = stop_defined ? 1 : 0;
    c->x.stop_time = stop_defined ? stop : INFINITY;
    c->time = start;
    return MODEL_OK;
}

int core_refresh_initial_outputs(Core *c, const char *fn) {
    if (c->state != c->states.init || !c->outputs_stale) return MODEL_OK;
    int st = core_model_status(c, fn, model_initialize(c->model, &c->v, &c->x));
    if (st <= MODEL_WARNING) c->outputs_stale = 0;
    return st;
}

int core_do_step(Core *c, const char *fn, double t, double h) {
    if (!isfinite(t) || !core_time_matches(t, c->time))
        return core_fail(c, fn, "currentCommunicationPoint = %.17g is not the FMU's time %.17g", t, c->time);
    if (!(isfinite(h) && h > 0.0)) return core_fail(c, fn, "communicationStepSize = %g must be > 0", h);
    if (c->x.stop_time_defined && t + h > c->x.stop_time && !core_time_matches(t + h, c->x.stop_time))
        return core_fail(c, fn, "a step to %.17g goes past the stop time %.17g", t + h, c->x.stop_time);
    int st = core_model_status(c, fn, model_do_step(c->model, &c->v, t, h));
    if (st > MODEL_WARNING) return st;
    c->time = t + h;
    return st;
}

/* ---------------------------------------------------------------- variables */

void core_apply_start_values(ModelVariables *v) {
    for (size_t i = 0; i < MODEL_N_VARIABLES; i++) {
        const VariableInfo *info = &model_variables[i];
        unsigned char *field = (unsigned char *)v + info->offset;
        if (info->type == VT_REAL) *(double *)field = info->start;
        else *(int32_t *)field = (int32_t)info->start;
    }
}

void core_reset(Core *c) {
    core_apply_start_values(&c->v);
    c->x.start_time = 0.0;
    c->x.stop_time = INFINITY;
    c->x.stop_time_defined = 0;
    c->time = 0.0;
    c->outputs_stale = 0;
}

int core_in_domain(const VariableInfo *info, double x) {
    return isfinite(x) && x >= info->min && x <= info->max;
}

int core_check_write(const VariableInfo *info, double x, int fixed_settable, const char *state_name,
                     const char *reset_function, char *why, size_t n) {
    if (info->causality == CAUS_OUTPUT || info->causality == CAUS_LOCAL || info->variability == VAR_CONSTANT) {
        snprintf(why, n, "'%s' is an %s and cannot be set", info->name,
                 info->causality == CAUS_OUTPUT ? "output" : "internal variable");
        return 0;
    }
    if (info->causality == CAUS_PARAMETER && info->variability == VAR_FIXED && !fixed_settable) {
        snprintf(why, n, "'%s' is a fixed parameter: it can be set only before the end of initialisation "
                 "(state: %s); call %s to change it", info->name, state_name, reset_function);
        return 0;
    }
    if (!isfinite(x)) {
        snprintf(why, n, "'%s' = %g is not a finite number", info->name, x);
        return 0;
    }
    if (!core_in_domain(info, x)) {
        snprintf(why, n, "'%s' = %.17g is outside its domain [%g, %g]", info->name, x, info->min, info->max);
        return 0;
    }
    return 1;
}

int core_set_log_categories(Core *c, int on, size_t n, const char *const categories[], char *why, size_t len) {
    for (size_t i = 0; i < n; i++) {
        int found = 0;
        for (int k = 0; categories[i] && k < MODEL_N_LOG_CATEGORIES; k++)
            found |= strcmp(categories[i], model_log_categories[k]) == 0;
        if (!found) {
            snprintf(why, len, "unknown log category '%s'", categories[i] ? categories[i] : "(null)");
            return 0;
        }
    }
    for (int k = 0; k < MODEL_N_LOG_CATEGORIES; k++) {
        int named = n == 0;
        for (size_t i = 0; i < n; i++) named |= strcmp(categories[i], model_log_categories[k]) == 0;
        if (named) c->category_on[k] = on ? 1 : 0;
    }
    return 1;
}

double core_value(const ModelVariables *v, size_t i) {
    const VariableInfo *info = &model_variables[i];
    const unsigned char *field = (const unsigned char *)v + info->offset;
    return info->type == VT_REAL ? *(const double *)field : (double)*(const int32_t *)field;
}

/* ---------------------------------------------------------------- FMU-state blob
   (the layout is in wrapper_core.h) */

static size_t payload_size(const Core *c) {
    BlobWriter count = { NULL, 0 };
    model_state_write(c->model, &count);
    return BLOB_WRAPPER_FIELDS * 8 + sizeof(ModelVariables) + count.pos;
}

static size_t core_blob_size(const Core *c) { return BLOB_HEADER_LEN + payload_size(c); }

static void core_blob_write(const Core *c, unsigned char *out) {
    size_t payload_len = payload_size(c);
    BlobWriter w = { out, 0 };
    uint32_t magic = BLOB_MAGIC, version = BLOB_VERSION;
    char guid[BLOB_GUID_LEN] = { 0 };
    strncpy(guid, MODEL_GUID, BLOB_GUID_LEN - 1);
    blob_put(&w, &magic, 4);
    blob_put(&w, &version, 4);
    blob_put(&w, guid, BLOB_GUID_LEN);
    blob_put_u64(&w, payload_len);
    blob_put_u64(&w, 0); /* checksum, filled in below */
    blob_put_u64(&w, c->state);
    blob_put_f64(&w, c->time);
    blob_put_f64(&w, c->x.start_time);
    blob_put_f64(&w, c->x.stop_time);
    blob_put_u64(&w, (uint64_t)c->x.stop_time_defined);
    blob_put_u64(&w, sizeof(ModelVariables));
    blob_put(&w, &c->v, sizeof(ModelVariables));
    model_state_write(c->model, &w);
    uint64_t sum = blob_checksum(out + BLOB_HEADER_LEN, payload_len);
    memcpy(out + BLOB_AT_CHECKSUM, &sum, 8);
}

static int core_is_blob(const void *p) {
    uint32_t magic;
    memcpy(&magic, p, 4);
    return magic == BLOB_MAGIC;
}

static size_t core_blob_len(const void *p) {
    uint64_t n;
    memcpy(&n, (const unsigned char *)p + BLOB_AT_LENGTH, 8);
    return BLOB_HEADER_LEN + (size_t)n;
}

#define REFUSE(...) do { snprintf(why, n, __VA_ARGS__); return 0; } while (0)

/* The header: this project's magic number and format, this FMU's GUID, the length, the checksum. */
static int blob_header_ok(const unsigned char *p, size_t len, char *why, size_t n) {
    uint32_t magic, version;
    uint64_t payload_len, sum;
    if (len < BLOB_HEADER_LEN) REFUSE("FMU state of %zu bytes is too short", len);
    memcpy(&magic, p, 4);
    memcpy(&version, p + BLOB_AT_VERSION, 4);
    if (magic != BLOB_MAGIC) REFUSE("not an FMU state of this project (bad magic number)");
    if (version != BLOB_VERSION)
        REFUSE("FMU state format version %u, this FMU reads version %u", version, BLOB_VERSION);
    char guid[BLOB_GUID_LEN] = { 0 };
    strncpy(guid, MODEL_GUID, BLOB_GUID_LEN - 1);
    if (memcmp(p + BLOB_AT_GUID, guid, BLOB_GUID_LEN) != 0) /* all 40 bytes, padding included */
        REFUSE("FMU state belongs to another FMU (GUID %.40s, expected %s)", (const char *)p + BLOB_AT_GUID,
               MODEL_GUID);
    memcpy(&payload_len, p + BLOB_AT_LENGTH, 8);
    if (payload_len != len - BLOB_HEADER_LEN)
        REFUSE("FMU state is %zu bytes but its header says %llu", len,
               (unsigned long long)(payload_len + BLOB_HEADER_LEN));
    memcpy(&sum, p + BLOB_AT_CHECKSUM, 8);
    if (sum != blob_checksum(p + BLOB_HEADER_LEN, payload_len)) REFUSE("FMU state is corrupt (checksum mismatch)");
    return 1;
}

/* The wrapper's share of a payload. */
typedef struct {
    uint64_t state;
    double time;
    Experiment x;
    ModelVariables v;
} WrapperShare;

/* The wrapper's share from r, each value checked: a state among valid_states, finite times,
   every variable in its domain (an output finite, a Boolean 0 or 1). */
static int blob_wrapper_share(BlobReader *r, uint64_t valid_states, WrapperShare *s, char *why, size_t n) {
    s->state = blob_get_u64(r);
    s->time = blob_get_f64(r);
    s->x.start_time = blob_get_f64(r);
    s->x.stop_time = blob_get_f64(r);
    s->x.stop_time_defined = (int)blob_get_u64(r);
    uint64_t vsize = blob_get_u64(r);
    blob_get(r, &s->v, sizeof s->v);
    if (r->failed || vsize != sizeof(ModelVariables)) REFUSE("FMU state is truncated or from a different build");
    if (!(s->state & valid_states) || (s->state & (s->state - 1)) || !isfinite(s->time) || !isfinite(s->x.start_time))
        REFUSE("FMU state holds an invalid instance state");
    for (size_t i = 0; i < MODEL_N_VARIABLES; i++) {
        const VariableInfo *info = &model_variables[i];
        double val = core_value(&s->v, i);
        int ok = info->causality == CAUS_OUTPUT ? isfinite(val) : core_in_domain(info, val);
        if (info->type == VT_BOOLEAN) ok = val == 0.0 || val == 1.0;
        if (!ok) REFUSE("FMU state holds an invalid value %g for '%s'", val, info->name);
    }
    return 1;
}

static int core_blob_read(Core *c, const unsigned char *p, size_t len, uint64_t valid_states, int apply,
                          char *why, size_t n) {
    if (!blob_header_ok(p, len, why, n)) return 0;
    BlobReader r = { p + BLOB_HEADER_LEN, len - BLOB_HEADER_LEN, 0, 0 };
    WrapperShare s;
    if (!blob_wrapper_share(&r, valid_states, &s, why, n)) return 0;
    BlobReader check = r;
    if (model_state_read(c->model, &s.v, &s.x, &check, 0) != MODEL_OK)
        REFUSE("FMU state rejected by the model (see the message before this one)");
    if (check.failed || check.pos != check.len)
        REFUSE("FMU state has %zu bytes the model did not expect", check.len - check.pos);
    if (!apply) return 1;
    if (model_state_read(c->model, &s.v, &s.x, &r, 1) != MODEL_OK)
        REFUSE("could not restore the model's state (out of memory?)");
    c->v = s.v;
    c->x = s.x;
    c->time = s.time;
    c->state = s.state;
    c->outputs_stale = 0;
    return 1;
}

/* ---------------------------------------------------------------- FMU-state functions */

#define NOT_A_STATE "not an FMU state of this project (bad magic number)"
/* the handle's argument name, as each standard spells it */
#if MODEL_FMI_VERSION == 3
#define ARG "FMUState"
#else
#define ARG "FMUstate"
#endif

/* Validate a blob; with apply, make it c's state. */
static int read_state(Core *c, const char *fn, const unsigned char *p, size_t len, int apply) {
    char why[CORE_MSG_LEN];
    if (!core_blob_read(c, p, len, c->states.resumable, apply, why, sizeof why)) return core_fail(c, fn, "%s", why);
    return MODEL_OK;
}

int core_get_state(Core *c, const char *fn, void **state) {
    if (!state) return core_fail(c, fn, ARG " is NULL");
    if (*state && !core_is_blob(*state)) return core_fail(c, fn, "*" ARG " is neither NULL nor a state of this FMU");
    size_t size = core_blob_size(c);
    unsigned char *blob = (unsigned char *)c->host.alloc(c, size, 1);
    if (!blob) return core_fail(c, fn, "out of memory for %zu bytes", size);
    core_blob_write(c, blob);
    if (*state) c->host.dealloc(c, *state); /* overwrite a previous state, as FMI asks */
    *state = blob;
    return MODEL_OK;
}

int core_set_state(Core *c, const char *fn, const void *state) {
    if (!state) return core_fail(c, fn, ARG " is NULL");
    if (!core_is_blob(state)) return core_fail(c, fn, NOT_A_STATE);
    return read_state(c, fn, (const unsigned char *)state, core_blob_len(state), 1);
}

int core_free_state(Core *c, const char *fn, void **state) {
    if (!state) return core_fail(c, fn, ARG " is NULL");
    if (!*state) return MODEL_OK;
    if (!core_is_blob(*state)) return core_fail(c, fn, NOT_A_STATE);
    memset(*state, 0, 4); /* a second free of the same handle is then refused, not a double free */
    c->host.dealloc(c, *state);
    *state = NULL;
    return MODEL_OK;
}

int core_state_size(Core *c, const char *fn, const void *state, size_t *size) {
    if (!state || !size) return core_fail(c, fn, ARG " or size is NULL");
    if (!core_is_blob(state)) return core_fail(c, fn, NOT_A_STATE);
    *size = core_blob_len(state);
    return MODEL_OK;
}

int core_serialize_state(Core *c, const char *fn, const void *state, unsigned char *out, size_t size) {
    if (!state || !out) return core_fail(c, fn, ARG " or serializedState is NULL");
    if (!core_is_blob(state)) return core_fail(c, fn, NOT_A_STATE);
    size_t n = core_blob_len(state);
    if (size < n) return core_fail(c, fn, "buffer of %zu bytes, the state needs %zu", size, n);
    memcpy(out, state, n);
    return MODEL_OK;
}

int core_deserialize_state(Core *c, const char *fn, const unsigned char *in, size_t size, void **state) {
    if (!in || !state) return core_fail(c, fn, "serializedState or " ARG " is NULL");
    if (*state && !core_is_blob(*state)) return core_fail(c, fn, "*" ARG " is neither NULL nor a state of this FMU");
    int st = read_state(c, fn, in, size, 0);
    if (st != MODEL_OK) return st;
    unsigned char *blob = (unsigned char *)c->host.alloc(c, size, 1);
    if (!blob) return core_fail(c, fn, "out of memory for %zu bytes", size);
    memcpy(blob, in, size);
    if (*state) c->host.dealloc(c, *state);
    *state = blob;
    return MODEL_OK;
}
