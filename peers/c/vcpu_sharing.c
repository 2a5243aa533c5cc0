/* Whether CPUs 0 and 1 share one core's execution units (SMT siblings under a hypervisor
 * that does not say so) (own code). Each loop runs alone on CPU 0, then on CPUs 0 and 1
 * at once; the aggregate speed-up is alone/together summed over the two threads: about 2
 * for separate cores, about 1 for a unit the two share. Loops, each on 8 independent
 * 512-bit f64 chains (so throughput-bound) unless said:
 *   div   vdivpd           (the divide/root unit; the Aliev-Panfilov kernels' bound)
 *   sqrt  vsqrtpd          (the same unit)
 *   fma   vfmadd           (the multiply-add pipes)
 *   chain one dependent vfmadd chain (latency-bound: about 2 whatever the sharing)
 * A two-thread speed-up of a divider-bound kernel can reach 2 only where `div` and
 * `sqrt` do; docs/electrics.md §10 (session 24).
 * Build: gcc -O2 -mavx512f -mfma -pthread vcpu_sharing.c -o vcpu_sharing
 * Run:   ./vcpu_sharing   (AVX-512F CPUs with at least 2 CPUs; prints one JSON line) */
#define _GNU_SOURCE
#include <immintrin.h>
#include <pthread.h>
#include <sched.h>
#include <stdio.h>
#include <time.h>

enum { DIV, SQRT, FMA, CHAIN, KINDS };
static const char *NAMES[KINDS] = {"div", "sqrt", "fma", "chain"};
static const long ITERS[KINDS] = {25000000L, 12500000L, 100000000L, 100000000L};

struct job {
    int cpu, kind;
    double seconds, sink;
};

static double now(void) {
    struct timespec t;
    clock_gettime(CLOCK_MONOTONIC, &t);
    return t.tv_sec + 1e-9 * t.tv_nsec;
}

#define CHAINS8(OP)                                                                        \
    do {                                                                                   \
        a0 = OP(a0); a1 = OP(a1); a2 = OP(a2); a3 = OP(a3);                                \
        a4 = OP(a4); a5 = OP(a5); a6 = OP(a6); a7 = OP(a7);                                \
    } while (0)

static void *work(void *arg) {
    struct job *j = arg;
    cpu_set_t set;
    CPU_ZERO(&set);
    CPU_SET(j->cpu, &set);
    pthread_setaffinity_np(pthread_self(), sizeof set, &set);
    const __m512d b = _mm512_set1_pd(1.0000001), c = _mm512_set1_pd(1e-9);
    __m512d a0 = _mm512_set1_pd(1.1), a1 = _mm512_set1_pd(1.2), a2 = _mm512_set1_pd(1.3),
            a3 = _mm512_set1_pd(1.4), a4 = _mm512_set1_pd(1.5), a5 = _mm512_set1_pd(1.6),
            a6 = _mm512_set1_pd(1.7), a7 = _mm512_set1_pd(1.8);
#define DIVIDE(x) _mm512_div_pd(x, b)
#define ROOT(x) _mm512_add_pd(_mm512_sqrt_pd(x), c)
#define MULADD(x) _mm512_fmadd_pd(x, b, c)
    double t0 = now();
    for (long i = 0; i < ITERS[j->kind]; i++) switch (j->kind) {
        case DIV: CHAINS8(DIVIDE); break;
        case SQRT: CHAINS8(ROOT); break;
        case FMA: CHAINS8(MULADD); break;
        default: a0 = MULADD(a0);
        }
    j->seconds = now() - t0;
    __m512d s = _mm512_add_pd(_mm512_add_pd(_mm512_add_pd(a0, a1), _mm512_add_pd(a2, a3)),
                              _mm512_add_pd(_mm512_add_pd(a4, a5), _mm512_add_pd(a6, a7)));
    j->sink = _mm512_reduce_add_pd(s);
    return NULL;
}

/* Runs `n` threads of `kind` on CPUs 0..n-1 at once; fills jobs[0..n). */
static void together(int kind, int n, struct job *jobs) {
    pthread_t t[2];
    for (int i = 0; i < n; i++) {
        jobs[i] = (struct job){.cpu = i, .kind = kind};
        pthread_create(&t[i], NULL, work, &jobs[i]);
    }
    for (int i = 0; i < n; i++) pthread_join(t[i], NULL);
}

int main(void) {
    double sink = 0;
    printf("{");
    for (int kind = 0; kind < KINDS; kind++) {
        double up[3]; /* three rounds, the median printed */
        for (int round = 0; round < 3; round++) {
            struct job alone[1], pair[2];
            together(kind, 1, alone);
            together(kind, 2, pair);
            up[round] = alone[0].seconds / pair[0].seconds + alone[0].seconds / pair[1].seconds;
            sink += alone[0].sink + pair[0].sink + pair[1].sink;
        }
        double lo = up[0] < up[1] ? up[0] : up[1], hi = up[0] < up[1] ? up[1] : up[0];
        double median = up[2] < lo ? lo : (up[2] > hi ? hi : up[2]);
        printf("\"%s_two_thread_speedup\":%.3f,", NAMES[kind], median);
    }
    printf("\"sink\":%g}\n", sink);
    return 0;
}
