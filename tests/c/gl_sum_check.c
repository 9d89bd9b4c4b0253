/* The controller's Grunwald-Letnikov sum (fmu_src/controller/gl_sum.h): its implementations
   (plain C, SSE2, AVX where the CPU has it) give the same bits on the same data, at every
   length and alignment, and each lies within the classical bound of the exactly rounded sum
   (here: long double with compensated summation, exact to far below a double's ulp).

   Usage: gl_sum_check; prints one line per check and exits 1 on any failure. */

#include <float.h>
#include <math.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "gl_sum.h"

static uint64_t state = 0x9E3779B97F4A7C15u;
static double uniform(void) { /* xorshift64*, in [-1, 1) */
    state ^= state >> 12, state ^= state << 25, state ^= state >> 27;
    return (double)((state * 0x2545F4914F6CDD1Du) >> 11) / 9007199254740992.0 * 2.0 - 1.0;
}

/* sum w e with the error of each product and addition kept (Kahan-Babuska in long double) */
static long double exact_sum(const double *w, const double *e, size_t n, long double *abs_sum) {
    long double s = 0.0L, c = 0.0L, a = 0.0L;
    for (size_t j = 0; j < n; j++) {
        long double p = (long double)w[j] * (long double)e[j], t = s + p;
        c += fabsl(s) >= fabsl(p) ? (s - t) + p : (p - t) + s;
        s = t;
        a += fabsl(p);
    }
    *abs_sum = a;
    return s + c;
}

int main(void) {
    const size_t max_n = 4096;
    double *wbuf = malloc((max_n + 8) * sizeof(double)), *ebuf = malloc((max_n + 8) * sizeof(double));
    if (!wbuf || !ebuf) return 1;
    int failures = 0, checks = 0;
    double worst = 0.0;
    GlSum chosen = gl_sum_choose();
    for (size_t n = GL_LANES; n <= max_n; n += GL_LANES * (n < 256 ? 1 : 37)) {
        for (size_t offset = 0; offset < 4; offset++) { /* every alignment of an 8-byte value in 32 bytes */
            double *w = wbuf + offset, *e = ebuf + (3 - offset);
            double alpha = 0.05 + 1.9 * (uniform() + 1.0) / 2.0;
            w[0] = 1.0;
            for (size_t j = 1; j < n; j++) w[j] = w[j - 1] * (1.0 - (alpha + 1.0) / (double)j);
            for (size_t j = 0; j < n; j++) e[j] = 20.0 * uniform();
            double c = gl_sum_c(w, e, n), v = chosen(w, e, n);
            int same = memcmp(&c, &v, sizeof c) == 0;
#if defined(__x86_64__) && defined(__GNUC__)
            double s2 = gl_sum_sse2(w, e, n);
            same = same && memcmp(&c, &s2, sizeof c) == 0;
            if (__builtin_cpu_supports("avx")) {
                double a = gl_sum_avx(w, e, n);
                same = same && memcmp(&c, &a, sizeof c) == 0;
            }
#endif
            long double abs_sum;
            long double x = exact_sum(w, e, n, &abs_sum);
            double err = (double)(fabsl((long double)c - x) / abs_sum);
            double bound = (double)(n / GL_LANES + 4) * DBL_EPSILON; /* a lane's additions, then 4 levels */
            worst = err > worst ? err : worst;
            checks++;
            if (!same || err > bound) {
                failures++;
                printf("FAIL n=%zu offset=%zu: same bits %d, error %.3g of sum|w e| (bound %.3g)\n", n, offset, same,
                       err, bound);
            }
        }
    }
    printf("%d checks, %d failures; largest error %.3g of sum |w e|; implementations: c%s%s\n", checks, failures,
           worst,
#if defined(__x86_64__) && defined(__GNUC__)
           ", sse2", __builtin_cpu_supports("avx") ? ", avx" : ""
#else
           "", ""
#endif
    );
    free(wbuf);
    free(ebuf);
    return failures ? 1 : 0;
}
