/* The Grunwald-Letnikov sum of the controller, sum_{j<n} w[j] e[j] over two contiguous arrays,
   n a multiple of GL_LANES (the caller pads the weights with zeros): the first GL_HEAD terms of
   the sum, the sum over the tail's exponential states (gl_tail.h), or the whole window where
   the tail is not used.

   The order of the additions is the definition, so that every platform gives the same bits:
   16 interleaved partial sums, lane l adding the terms j = l (mod 16) in increasing j, then
   the lanes added pairwise (lane l + 8 into l, then l + 4, l + 2, l + 1). Sixteen independent
   chains hide the adder's latency (four chains, the earlier order, left the sum waiting on
   it), and they map exactly onto 8 SSE2 vectors of 2 (what every x86-64 has) or 4 AVX vectors
   of 4 (chosen at run time where the CPU has AVX), and onto the plain C loop elsewhere
   (aarch64): the three give the same bits (tests/c/gl_sum_check.c). No multiply-add is fused
   (-ffp-contract=off, and no FMA target). The difference to the exactly rounded sum is
   bounded by n eps sum |w e| (docs/performance.md; tested over the mission).

   Included by controller.c and by tests/c/gl_sum_check.c: everything here is static. */
#ifndef GL_SUM_H
#define GL_SUM_H

#include <stddef.h>

#define GL_LANES 16

typedef double (*GlSum)(const double *w, const double *e, size_t n);

/* n rounded up to whole blocks of GL_LANES: what every sum here runs over. */
static inline size_t gl_blocks(size_t n) { return (n + GL_LANES - 1) / GL_LANES * GL_LANES; }

/* The pairwise reduction of the lanes: shared. */
static double gl_finish(double s[GL_LANES]) {
    for (size_t width = GL_LANES / 2; width > 0; width /= 2)
        for (size_t l = 0; l < width; l++) s[l] += s[l + width];
    return s[0];
}

/* Each implementation names its accumulators: kept in an array, GCC keeps them in memory at
   -O2 and every addition then waits on a store. */
static double gl_sum_c(const double *w, const double *e, size_t n) {
    double s0 = 0, s1 = 0, s2 = 0, s3 = 0, s4 = 0, s5 = 0, s6 = 0, s7 = 0;
    double s8 = 0, s9 = 0, s10 = 0, s11 = 0, s12 = 0, s13 = 0, s14 = 0, s15 = 0;
    for (size_t j = 0; j < n; j += GL_LANES) {
        const double *a = w + j, *b = e + j;
        s0 += a[0] * b[0], s1 += a[1] * b[1], s2 += a[2] * b[2], s3 += a[3] * b[3];
        s4 += a[4] * b[4], s5 += a[5] * b[5], s6 += a[6] * b[6], s7 += a[7] * b[7];
        s8 += a[8] * b[8], s9 += a[9] * b[9], s10 += a[10] * b[10], s11 += a[11] * b[11];
        s12 += a[12] * b[12], s13 += a[13] * b[13], s14 += a[14] * b[14], s15 += a[15] * b[15];
    }
    double s[GL_LANES] = { s0, s1, s2, s3, s4, s5, s6, s7, s8, s9, s10, s11, s12, s13, s14, s15 };
    return gl_finish(s);
}

#if defined(__x86_64__) && defined(__GNUC__)
#include <immintrin.h>

/* gl_finish in registers: the same additions of the same pairs, in the same order (lanes l and
   l + 8 are vectors a_i and a_(i+4), and so on), without the round trip through memory that
   made the 15 dependent additions wait on stores. */
static double gl_finish_sse2(__m128d a0, __m128d a1, __m128d a2, __m128d a3, __m128d a4, __m128d a5, __m128d a6,
                             __m128d a7) {
    a0 = _mm_add_pd(a0, a4), a1 = _mm_add_pd(a1, a5), a2 = _mm_add_pd(a2, a6), a3 = _mm_add_pd(a3, a7);
    a0 = _mm_add_pd(a0, a2), a1 = _mm_add_pd(a1, a3);
    a0 = _mm_add_pd(a0, a1);
    return _mm_cvtsd_f64(_mm_add_sd(a0, _mm_unpackhi_pd(a0, a0)));
}

#define GL_SSE2_TERM(k) a##k = _mm_add_pd(a##k, _mm_mul_pd(_mm_loadu_pd(w + j + 2 * k), _mm_loadu_pd(e + j + 2 * k)))

static double gl_sum_sse2(const double *w, const double *e, size_t n) {
    __m128d a0 = _mm_setzero_pd(), a1 = a0, a2 = a0, a3 = a0, a4 = a0, a5 = a0, a6 = a0, a7 = a0;
    for (size_t j = 0; j < n; j += GL_LANES) {
        GL_SSE2_TERM(0); GL_SSE2_TERM(1); GL_SSE2_TERM(2); GL_SSE2_TERM(3);
        GL_SSE2_TERM(4); GL_SSE2_TERM(5); GL_SSE2_TERM(6); GL_SSE2_TERM(7);
    }
    return gl_finish_sse2(a0, a1, a2, a3, a4, a5, a6, a7);
}

__attribute__((target("avx"))) static double gl_finish_avx(__m256d a0, __m256d a1, __m256d a2, __m256d a3) {
    a0 = _mm256_add_pd(a0, a2), a1 = _mm256_add_pd(a1, a3);
    a0 = _mm256_add_pd(a0, a1);
    __m128d x = _mm_add_pd(_mm256_castpd256_pd128(a0), _mm256_extractf128_pd(a0, 1));
    _mm256_zeroupper(); /* the rest of the FMU is SSE code: leave no upper halves in use */
    return _mm_cvtsd_f64(_mm_add_sd(x, _mm_unpackhi_pd(x, x)));
}

#define GL_AVX_TERM(k) \
    a##k = _mm256_add_pd(a##k, _mm256_mul_pd(_mm256_loadu_pd(w + j + 4 * k), _mm256_loadu_pd(e + j + 4 * k)))

__attribute__((target("avx"))) static double gl_sum_avx(const double *w, const double *e, size_t n) {
    __m256d a0 = _mm256_setzero_pd(), a1 = a0, a2 = a0, a3 = a0;
    for (size_t j = 0; j < n; j += GL_LANES) {
        GL_AVX_TERM(0); GL_AVX_TERM(1); GL_AVX_TERM(2); GL_AVX_TERM(3);
    }
    return gl_finish_avx(a0, a1, a2, a3);
}

/* The one CPU decision, for the sum and the tail's step (gl_tail.h) alike: AVX where the CPU
   (and the OS, which must save its registers: GCC's check includes that) has it, else SSE2. */
static int gl_cpu_has_avx(void) {
    __builtin_cpu_init();
    return __builtin_cpu_supports("avx");
}

static GlSum gl_sum_choose(void) {
    (void)gl_sum_c; /* the definition of the order, which the tests hold the vector sums to */
    return gl_cpu_has_avx() ? gl_sum_avx : gl_sum_sse2;
}
#else
static GlSum gl_sum_choose(void) { return gl_sum_c; }
#endif

#endif /* GL_SUM_H */
