/* The plant's noise samples against the libm Box-Muller they replaced (fmu_src/plant/plant.c,
   sincos_turn), compiled with plant.c itself included (its static functions in reach):

   1. sincos_turn(k) for the angles 2 pi k 2^-53 of N generator outputs (and the quadrants' and
      halves' edges): the largest difference from libm's sin and cos of the rounded angle, and the
      largest error against a long double reference reduced the same exact way, in units in the
      last place.
   2. The sea: the model's own transitions (internal_step over cells of h_int, the default
      parameters) driven once by its own samples and once by the old ones (sqrt(-2 log u1) times
      libm's cos and sin of 2 pi u2, from a generator seeded alike), the internal wave on; the two
      disturbances d_wave and d_strong of every cell of both runs are written to OUT as doubles
      (old d_wave, old d_strong, new d_wave, new d_strong per cell), for the test to compare
      their variances and spectra.

   usage: plant_noise_check N CELLS OUT
   prints: "sincos max_libm_difference max_ulp_error" and "sea max_abs_difference" */

#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>

#include "plant.c"

void core_apply_start_values(ModelVariables *v); /* wrapper_core.c: the declared start values */

static void quiet(void *ctx, ModelStatus status, int category, const char *fmt, ...) {
    (void)ctx, (void)status, (void)category, (void)fmt;
}
static void *zeroed(void *ctx, size_t n, size_t size) { (void)ctx; return calloc(n, size); }
static void release(void *ctx, void *p) { (void)ctx; free(p); }

/* |v - exact| in units in the last place of exact (0 = exact, a zero compared absolutely) */
static double ulps(double v, long double exact) {
    double e = fabs((double)((long double)v - exact)), a = fabs((double)exact);
    int ex;
    if (a == 0.0) return v == 0.0 ? 0.0 : 1e9;
    frexp(a, &ex);
    return e / ldexp(1.0, ex - 53);
}

static void check_angle(uint64_t k, double *max_libm, double *max_ulp) {
    double s, c;
    sincos_turn(k, &s, &c);
    const double angle = 6.283185307179586476925286766559 * (k * 0x1.0p-53);
    *max_libm = fmax(*max_libm, fmax(fabs(s - sin(angle)), fabs(c - cos(angle))));
    /* the reference: the quadrant exactly, sinl and cosl within it (relative error about 2^-63) */
    const uint64_t q = k >> 51, r = k & ((UINT64_C(1) << 51) - 1);
    const long double half_pi = 1.5707963267948966192313216916397514L;
    long double S = sinl(half_pi * ((long double)r * 0x1.0p-51L)), C = cosl(half_pi * ((long double)r * 0x1.0p-51L));
    if (r > (UINT64_C(1) << 50)) {
        const long double mirrored = half_pi * ((long double)((UINT64_C(1) << 51) - r) * 0x1.0p-51L);
        S = cosl(mirrored), C = sinl(mirrored);
    }
    const long double sin_exact = q == 0 ? S : q == 1 ? C : q == 2 ? -S : -C;
    const long double cos_exact = q == 0 ? C : q == 1 ? -S : q == 2 ? -C : S;
    *max_ulp = fmax(*max_ulp, fmax(ulps(s, sin_exact), ulps(c, cos_exact)));
}

/* The old draw_cell: libm's cos and sin of the rounded angle. */
static void old_normal_pair(uint64_t s[RNG_WORDS], double *a, double *b) {
    const double two_pi = 6.283185307179586476925286766559;
    double u1 = ((xoshiro256ss(s) >> 11) + 1) * 0x1.0p-53;
    double u2 = (xoshiro256ss(s) >> 11) * 0x1.0p-53;
    double r = sqrt(-2.0 * log(u1));
    *a = r * cos(two_pi * u2);
    *b = r * sin(two_pi * u2);
}

int main(int argc, char **argv) {
    if (argc != 4) {
        fprintf(stderr, "usage: plant_noise_check N CELLS OUT\n");
        return 2;
    }
    const long n = atol(argv[1]), cells = atol(argv[2]);
    uint64_t s[RNG_WORDS];
    seed_rng(s, 12345);
    double max_libm = 0.0, max_ulp = 0.0;
    for (uint64_t q = 0; q < 4; q++) /* each quadrant's and half's edges */
        for (uint64_t half = 0; half < 2; half++)
            for (int64_t d = -2; d <= 2; d++) {
                const int64_t k = (int64_t)((q << 51) | (half << 50)) + d;
                if (k >= 0 && k < (int64_t)1 << 53) check_angle((uint64_t)k, &max_libm, &max_ulp);
            }
    for (long i = 0; i < n; i++) check_angle(xoshiro256ss(s) >> 11, &max_libm, &max_ulp);
    printf("sincos %.3e %.3f\n", max_libm, max_ulp);

    Host host = { NULL, quiet, zeroed, release };
    ModelState *old = model_new(&host), *now = model_new(&host);
    ModelVariables v;
    core_apply_start_values(&v);
    v.strong = 1.0;
    const Experiment x = { 0.0, 0.0, 0 };
    if (!old || !now || model_initialize(old, &v, &x) != MODEL_OK || model_initialize(now, &v, &x) != MODEL_OK)
        return 1;
    FILE *out = fopen(argv[3], "wb");
    if (!out) return 1;
    double max_abs = 0.0;
    for (long c = 0; c < cells; c++) {
        draw_cell(now, &v); /* the model's own samples */
        old_normal_pair(old->rng, &old->noise[0], &old->noise[1]);
        old->noise[0] *= old->noise_sd, old->noise[1] *= old->noise_sd;
        internal_step(old, &v, v.h_int);
        internal_step(now, &v, v.h_int);
        const double row[4] = { old->k_wave * old->x[X_WAVE2], old->k_strong * old->x[X_STRONG2],
                                now->k_wave * now->x[X_WAVE2], now->k_strong * now->x[X_STRONG2] };
        max_abs = fmax(max_abs, fmax(fabs(row[2] - row[0]), fabs(row[3] - row[1])));
        if (fwrite(row, sizeof row, 1, out) != 1) return 1;
    }
    fclose(out);
    printf("sea %.3e\n", max_abs);
    model_free(old);
    model_free(now);
    return 0;
}
