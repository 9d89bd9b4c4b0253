/* Bounds-checked cursors for the FMU-state blob, and its checksum. The blob layout itself
   (magic, format version, GUID, checksum, payload) is owned by the FMI wrapper; models write
   and read their share of the payload through these cursors only. */
#ifndef FMU_STATE_H
#define FMU_STATE_H

#include <stddef.h>
#include <stdint.h>

typedef struct {
    unsigned char *p;  /* NULL: only count the bytes (pos) */
    size_t pos;
} BlobWriter;

typedef struct {
    const unsigned char *p;
    size_t len, pos;
    int failed;        /* set by any read past the end; reads then return zeros */
} BlobReader;

void blob_put(BlobWriter *w, const void *data, size_t n);
void blob_put_u64(BlobWriter *w, uint64_t x);
void blob_put_f64(BlobWriter *w, double x);

void blob_get(BlobReader *r, void *out, size_t n);
uint64_t blob_get_u64(BlobReader *r);
double blob_get_f64(BlobReader *r);
/* A pointer to the next n bytes (and skip them), or NULL past the end. */
const unsigned char *blob_take(BlobReader *r, size_t n);

/* 64-bit FNV-1a: cheap, and any flipped byte changes it. */
uint64_t blob_checksum(const unsigned char *p, size_t n);

#endif /* FMU_STATE_H */
