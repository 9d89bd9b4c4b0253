/* A tuning candidate's metrics in one pass over its run: vdsiflc.metrics.step_metrics (the
   reference, in numpy) in C, to the bit.

   A tuning evaluation reads four numbers from a 12,000-step run: the slowest block's settling
   time, the ITAE, |q|_max and |theta|_max. numpy needs some twenty passes over the recorded
   columns for them (0.3 ms, a tenth of the run's FMU time); this reads every column in one
   loop: the columns are the rows of one frame (12,000 rows of 48 bytes, more than the L2
   cache holds), so each further pass over it read the whole frame from memory again (four
   passes took 95 us, one 69 us). It computes
   what the reference computes with the same operations in the same order:
   - e = z_ref - z; the blocks start at 0 and where z_ref[i] - z_ref[i - 1] != 0 (np.diff);
   - a block's settling: the last sample of [start, response end) with |e| > 0.02 |height|,
     the response ending at the block's end or at the first internal-wave window (mission.strong
     > 0 rising) strictly inside it; the time itself is left to Python (its round() to the time
     tolerance);
   - the ITAE: np.trapezoid((t - t0) |e|, t), whose sum of (dt (y[i+1] + y[i])) / 2.0 is numpy's
     pairwise summation (numpy/_core/src/umath/loops_utils.h.src: blocks of at most 128 summed
     in 8 accumulators, halved on multiples of 8) over the terms, made first as numpy makes them;
   - |q| and |theta| over the blocks' samples, every sample but the last; theta in degrees as
     np.degrees does it, x * (180 / pi), after the maximum (rounding is monotonic).
   It is a CPython extension module only so that pip builds it at install time; Python calls
   vdsiflc_step_metrics through ctypes (vdsiflc.metrics.step_summary). */

#include <Python.h>

#include <math.h>
#include <stdint.h>
#include <stdlib.h>

#if defined(_WIN32)
#define METRICS_EXPORT __declspec(dllexport)
#else
#define METRICS_EXPORT __attribute__((visibility("default")))
#endif

enum { COL_T = 0, COL_Z_REF, COL_STRONG, COL_Z, COL_Q, COL_THETA, N_COLS };
enum { SETTLED_AT_ONCE = -1, NEVER_SETTLED = -2 };

/* numpy's pairwise sum of a[0 .. n - 1]. */
static double pairwise(const double *a, int64_t n) {
    if (n < 8) {
        double res = 0.0;
        for (int64_t i = 0; i < n; i++) res += a[i];
        return res;
    }
    if (n <= 128) {
        double r[8];
        for (int k = 0; k < 8; k++) r[k] = a[k];
        int64_t i = 8;
        for (; i < n - (n % 8); i += 8)
            for (int k = 0; k < 8; k++) r[k] += a[i + k];
        double res = ((r[0] + r[1]) + (r[2] + r[3])) + ((r[4] + r[5]) + (r[6] + r[7]));
        for (; i < n; i++) res += a[i];
        return res;
    }
    int64_t n2 = n / 2;
    n2 -= n2 % 8;
    return pairwise(a, n2) + pairwise(a + n2, n - n2);
}

/* A block's settling, read over its samples [start, response_end): SETTLED_AT_ONCE (no sample
   outside the band), NEVER_SETTLED (the last one is), or the index after its last sample outside. */
static int64_t settle_code(int64_t last_out, int64_t response_end) {
    if (last_out < 0) return SETTLED_AT_ONCE;
    return last_out + 1 >= response_end ? NEVER_SETTLED : last_out + 1;
}

#define AT(p, stride, i) (*(const double *)((p) + (i) * (stride)))

/* A running max |x|: x larger, or NaN (which makes the max NaN for good: nan_seen). */
static void note_abs(double x, double *m, int *nan_seen) {
    const double a = fabs(x);
    if (!(a <= *m)) {
        if (isnan(a)) *nan_seen = 1;
        else *m = a;
    }
}

/* n samples of the columns t, z_ref, strong, z, q, theta (col[k] + i * stride[k], float64); the
   ITAE from t0 over the samples from the first with t >= itae_from (t0 less the time tolerance:
   itae()'s window) to the end. Writes out[0] = max |e| (NaN if an e is NaN), out[1] = the ITAE,
   out[2] = |q|_max and out[3] = |theta|_max in degrees over the blocks' samples 0 .. n - 2 (NaN if
   any of them is NaN: numpy's argmax then picks by position, which the caller leaves to the
   reference), out[4] = the shortest time step (the caller's check that the reference's windows
   by time are these windows by index); per block, up to cap of them, its first sample and its
   settle_code. Returns the number of blocks (more than cap: only cap written), -1 for fewer
   than two samples, -2 for a step at the last sample (a block of no samples, whose extrema the
   reference cannot take: the caller leaves it to the reference), -3 out of memory. */
METRICS_EXPORT int64_t vdsiflc_step_metrics(int64_t n, const char *const col[N_COLS], const int64_t stride[N_COLS],
                                            double t0, double itae_from, int64_t cap, int64_t *block_start,
                                            int64_t *block_settle, double out[5]) {
    if (n < 2) return -1;
    const char *const pt = col[COL_T], *const pzr = col[COL_Z_REF], *const pg = col[COL_STRONG], *const pz = col[COL_Z];
    const int64_t st = stride[COL_T], szr = stride[COL_Z_REF], sg = stride[COL_STRONG], sz = stride[COL_Z];
    if (AT(pzr, szr, n - 1) - AT(pzr, szr, n - 2) != 0.0) return -2;
    double *terms = (double *)malloc((size_t)n * sizeof(double)); /* np.trapezoid's, then numpy's sum of them */
    if (!terms) return -3;
    int64_t first = 0; /* the ITAE's first sample */
    while (first < n && !(AT(pt, st, first) >= itae_from)) first++;

    const char *const pq = col[COL_Q], *const pth = col[COL_THETA];
    const int64_t sq = stride[COL_Q], sth = stride[COL_THETA];
    double max_e = 0.0, threshold = 0.0, z_ref_before = 0.0, t_before = 0.0, y_before = 0.0;
    double q_max = 0.0, theta_max = 0.0, dt_min = INFINITY;
    int e_nan = 0, q_nan = 0, theta_nan = 0, dt_nan = 0, gate_before = 0;
    int64_t blocks = 0, start = 0, response_end = -1, last_out = -1;
    for (int64_t i = 0; i < n; i++) {
        const double z_ref = AT(pzr, szr, i), t = AT(pt, st, i);
        const double ae = fabs(z_ref - AT(pz, sz, i));
        const double y = (t - t0) * ae; /* the ITAE's integrand */
        if (i > first) terms[i - 1] = (t - t_before) * (y + y_before) / 2.0; /* np.trapezoid's term */
        if (i > 0 && !(t - t_before >= dt_min)) { /* shorter, or NaN (which no check passes) */
            if (isnan(t - t_before)) dt_nan = 1;
            else dt_min = t - t_before;
        }
        t_before = t, y_before = y;
        note_abs(ae, &max_e, &e_nan);
        if (i == n - 1) break; /* the last sample ends the last block: in no block's band */
        note_abs(AT(pq, sq, i), &q_max, &q_nan);
        note_abs(AT(pth, sth, i), &theta_max, &theta_nan);
        const int gate = AT(pg, sg, i) > 0.0;
        const double step = z_ref - z_ref_before;
        if (i == 0) { /* the first block steps from the recorded start depth */
            threshold = 0.02 * fabs(z_ref - AT(pz, sz, 0));
        } else if (step != 0.0) { /* the block before ends here; the next steps from the reference before it */
            if (blocks < cap) {
                block_start[blocks] = start;
                block_settle[blocks] = settle_code(last_out, response_end < 0 ? i : response_end);
            }
            blocks++;
            start = i, response_end = -1, last_out = -1;
            threshold = 0.02 * fabs(step);
        } else if (gate && !gate_before && response_end < 0) {
            response_end = i; /* an internal-wave window opens strictly inside the block */
        }
        gate_before = gate, z_ref_before = z_ref;
        if (ae > threshold && response_end < 0) last_out = i;
    }
    if (blocks < cap) {
        block_start[blocks] = start;
        block_settle[blocks] = settle_code(last_out, response_end < 0 ? n - 1 : response_end);
    }
    blocks++;
    out[1] = n - first >= 2 ? pairwise(terms + first, n - first - 1) : 0.0;
    free(terms);
    out[0] = e_nan ? NAN : max_e;
    out[2] = q_nan ? NAN : q_max;
    out[3] = theta_nan ? NAN : theta_max * (180.0 / 3.14159265358979323846);
    out[4] = dt_nan ? NAN : dt_min;
    return blocks;
}

#undef AT

static struct PyModuleDef metrics_module = {
    PyModuleDef_HEAD_INIT, "_metrics",
    "a tuning candidate's metrics in one pass; called through ctypes (vdsiflc.metrics), nothing to import", -1,
    NULL, NULL, NULL, NULL, NULL};

PyMODINIT_FUNC PyInit__metrics(void) { return PyModule_Create(&metrics_module); }
