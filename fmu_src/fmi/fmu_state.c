#include <string.h>

#include "model_interface.h" /* first: the FMU's external names (fmu_names.h) */
#include "fmu_state.h"

void blob_put(BlobWriter *w, const void *data, size_t n) {
    if (w->p && n) memcpy(w->p + w->pos, data, n);
    w->pos += n;
}

void blob_put_u64(BlobWriter *w, uint64_t x) { blob_put(w, &x, sizeof x); }
void blob_put_f64(BlobWriter *w, double x) { blob_put(w, &x, sizeof x); }

const unsigned char *blob_take(BlobReader *r, size_t n) {
    if (r->failed || n > r->len - r->pos) {
        r->failed = 1;
        return NULL;
    }
    const unsigned char *at = r->p + r->pos;
    r->pos += n;
    return at;
}

void blob_get(BlobReader *r, void *out, size_t n) {
    const unsigned char *at = blob_take(r, n);
    if (at) memcpy(out, at, n);
    else memset(out, 0, n);
}

uint64_t blob_get_u64(BlobReader *r) { uint64_t x; blob_get(r, &x, sizeof x); return x; }
double blob_get_f64(BlobReader *r) { double x; blob_get(r, &x, sizeof x); return x; }

uint64_t blob_checksum(const unsigned char *p, size_t n) {
    uint64_t h = 14695981039346656037ull;
    for (size_t i = 0; i < n; i++) {
        h ^= p[i];
        h *= 1099511628211ull;
    }
    return h;
}
