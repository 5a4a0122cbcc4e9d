/* The open-loop forcing and linear recurrence of `dmp/openloop.py`, fused in C.
 *
 * Written for cdmp, not generated: CasADi's code generator writes the forcing as one
 * libm `exp` call per basis function and stage, and the weights as literals; numpy
 * takes ten passes over memory per feature array and, without AVX-512, a scalar `exp`.
 * Here the features of a chunk of Q stage points are evaluated together, the points in
 * the vector lanes (so no floating-point sum is reordered, and no multiply-add is fused
 * where the graph's rounding matters: NO_FMA_FN), with a polynomial `exp`,
 * and only the band of basis functions that matters is carried into the product with
 * the weights.
 *
 * The functions are the graph's (`dmp.basis`):
 *   discrete  phi_i = s e_i / sum_j e_j,  e_i = exp(max(a_i - max_j a_j, CLIP)),
 *             a_i = -h_i (s - c_i)^2
 *   rhythmic  phi_i = e_i / sum_j e_j,    e_i = exp(max(h_i (cos c_i u1 + sin c_i u2 - 1), CLIP)),
 *             (u1, u2) = (x1, x2) / |(x1, x2)|
 * A chunk's basis functions whose terms are all below e^band of their point's largest
 * are left out of the sum and of the product. band = -50 - log(largest / median norm of
 * a basis function's weight row) (`dmp.forcing_kernel.band_for`): the sum is at least 1,
 * so the left-out terms (each below 2e-22) do not change it, and they change the product
 * by less than 2e-22 N of the median row norm, however large the largest row is.
 *
 * The vector width follows the compiler's target (dmp/forcing_kernel.py builds with
 * -march=native where it can, keyed by the CPU): 8 lanes with AVX-512, 4 with AVX,
 * else 2. gcc's vector extensions, no intrinsics: the same source builds anywhere.
 */
#include <math.h>
#include <stdint.h>
#include <string.h>

#if defined(__AVX512F__)
#define VW 8
#elif defined(__AVX__)
#define VW 4
#else
#define VW 2
#endif
#define Q 16         /* stage points per chunk */
#define NV (Q / VW)  /* vectors per chunk */
#define CLIP (-700.0)

typedef double vec __attribute__((vector_size(VW * sizeof(double))));
typedef long long ivec __attribute__((vector_size(VW * sizeof(long long))));
typedef unsigned long long uvec __attribute__((vector_size(VW * sizeof(long long))));

/* Where the graph's rounding must be kept, no multiply-add is fused: a fused cos c u1 +
 * sin c u2 moves cos d by an ulp, and (cos d - 1) h with h = 2.5 N turns that into h eps
 * in every rhythmic feature (5e-14 at N = 500; CasADi's code and numpy do not fuse). */
#if defined(__clang__)
#define NO_FMA_FN __attribute__((noinline))
#define NO_FMA_BODY _Pragma("clang fp contract(off)")
#else
#define NO_FMA_FN __attribute__((noinline, optimize("fp-contract=off")))
#define NO_FMA_BODY
#endif

int cdmp_kernel_version(void) { return 4; }
int cdmp_kernel_lanes(void) { return VW; }

static inline vec vload(const double *p)
{
    vec v;
    memcpy(&v, p, sizeof v);
    return v;
}

static inline void vstore(double *p, vec v) { memcpy(p, &v, sizeof v); }

/* max(a, CLIP) that keeps a NaN a NaN (as numpy's maximum does) */
static inline vec vclip(vec a)
{
    const vec clip = (vec){0} + CLIP;
    ivec lt = a < clip;
    return (vec)(((ivec)clip & lt) | ((ivec)a & ~lt));
}

/* (a > b) ? a : b per lane, as a scalar C expression would give it (NaN a: b) */
static inline vec vmax(vec a, vec b)
{
    ivec gt = a > b;
    return (vec)(((ivec)a & gt) | ((ivec)b & ~gt));
}

/* exp(x) for x in [-708, 709], within 1 ulp of numpy's (tests/test_forcing_kernel.py):
 * x = k ln2 + r with |r| <= ln2/2, exp(r) by its Taylor polynomial of degree 13
 * (remainder below 6e-18 relative), 2^k written into the exponent bits. Above 709 (where
 * 2^k leaves the exponent range; the true value is within a factor 2.2 of overflow) it is
 * inf, so an overflow gives inf / inf = NaN as in the graph; the callers clip below. */
static inline vec vexp(vec x)
{
    const double shifter = 6755399441055744.0; /* 1.5 * 2^52: rounds to an integer */
    const double ln2_hi = 6.93147180369123816490e-01; /* low 21 bits zero: k ln2_hi exact */
    const double ln2_lo = 1.90821492927058770002e-10;
    vec kd = x * 1.4426950408889634074 + shifter;
    ivec ki = (ivec)kd; /* its low bits hold k */
    kd = kd - shifter;
    vec r = (x - kd * ln2_hi) - kd * ln2_lo;
    vec p = r * (1.0 / 6227020800.0) + 1.0 / 479001600.0;
    p = p * r + 1.0 / 39916800.0;
    p = p * r + 1.0 / 3628800.0;
    p = p * r + 1.0 / 362880.0;
    p = p * r + 1.0 / 40320.0;
    p = p * r + 1.0 / 5040.0;
    p = p * r + 1.0 / 720.0;
    p = p * r + 1.0 / 120.0;
    p = p * r + 1.0 / 24.0;
    p = p * r + 1.0 / 6.0;
    p = p * r + 0.5;
    p = p * r + 1.0;
    p = p * r + 1.0;
    vec y = p * (vec)(((uvec)ki + 1023u) << 52);
    ivec big = x > 709.0;
    return (vec)(((ivec)((vec){0} + INFINITY) & big) | ((ivec)y & ~big));
}

void cdmp_exp(long n, const double *restrict x, double *restrict out)
{
    long i = 0;
    for (; i + VW <= n; i += VW)
        vstore(out + i, vexp(vload(x + i)));
    if (i < n) {
        double t[VW] = {0};
        memcpy(t, x + i, (n - i) * sizeof(double));
        vstore(t, vexp(vload(t)));
        memcpy(out + i, t, (n - i) * sizeof(double));
    }
}

/* Exponents E[i * Q + q] of one chunk, shifted by their largest (discrete) and clipped;
 * [*lo, *hi] the rows with a term at or above `band` of its point's largest. */
NO_FMA_FN static void exponents(int kind, long nb, const double *restrict c1,
                                const double *restrict c2, const double *restrict h,
                                const vec *s, const vec *u1, const vec *u2, double band,
                                double *restrict E, long *lo, long *hi)
{
    NO_FMA_BODY
    vec m[NV];
    for (int b = 0; b < NV; b++)
        m[b] = (vec){0} - INFINITY;
    for (long i = 0; i < nb; i++) {
        for (int b = 0; b < NV; b++) {
            vec a;
            if (kind == 0) {
                vec d = s[b] - c1[i];
                a = (d * d) * -h[i];
            } else {
                a = vclip((c1[i] * u1[b] + c2[i] * u2[b] - 1.0) * h[i]);
            }
            vstore(E + i * Q + b * VW, a);
            m[b] = vmax(m[b], a);
        }
    }
    *lo = nb;
    *hi = -1;
    for (long i = 0; i < nb; i++) {
        ivec keep = (ivec){0};
        for (int b = 0; b < NV; b++) {
            vec a = vload(E + i * Q + b * VW);
            if (kind == 0) {
                a = vclip(a - m[b]);
                vstore(E + i * Q + b * VW, a);
                keep |= a >= band;
            } else {
                keep |= a - m[b] >= band;
            }
        }
        int any = 0;
        for (int l = 0; l < VW; l++)
            any |= keep[l] != 0;
        if (any) {
            if (i < *lo)
                *lo = i;
            *hi = i;
        }
    }
    if (*lo > *hi) { /* only where every point is NaN: carry the NaNs through */
        *lo = 0;
        *hi = nb - 1;
    }
}

/* (x1, x2) / |(x1, x2)| as the graph writes it (`dmp.basis.unit_vector`) */
NO_FMA_FN static void unit_vectors(const double *restrict x1, const double *restrict x2,
                                   double *restrict u1, double *restrict u2)
{
    NO_FMA_BODY
    for (int q = 0; q < Q; q++) {
        double r = sqrt(x1[q] * x1[q] + x2[q] * x2[q]);
        u1[q] = x1[q] / r;
        u2[q] = x2[q] / r;
    }
}

/* One leaf's input at every stage point, combined over the stages into W.
 *
 * kind        0 discrete, 1 rhythmic
 * n_points    stage points, step-major (point p = 4 k + j: stage j of step k); a multiple of 4
 * phase       the leaf's phase at point p is phase[p * stride] (and [p * stride + 1])
 * nb, c1, c2, h   basis functions: discrete c1 = centres (c2 unused), rhythmic c1 = cos, c2 = sin
 * coef        the leaf's coefficient at point p is coef[p * coef_stride]; NULL when it is 1
 * MT (nb, n)  the modulated weights a R W^T, transposed (row i: basis i over the dimensions)
 * cst (n,)    the constant part a R alpha_z beta_z g + alpha_z beta_z offset
 * G (2, 4)    stage gains of the linear RK4 step (`dmp.openloop.linear_step`)
 * band        log of the smallest term carried, relative to its point's largest (<= -50)
 * W (n_points / 4, 2 n)   accumulated: W[k] += (sum_j G[0, j] u_jk, sum_j G[1, j] u_jk)
 * work        (nb + n) * Q doubles
 */
void cdmp_leaf_forcing(int kind, long n_points, long stride, const double *restrict phase,
                       long nb, const double *restrict c1, const double *restrict c2,
                       const double *restrict h, const double *restrict coef, long coef_stride,
                       const double *restrict MT, const double *restrict cst, long n,
                       const double *restrict G, double band, double *restrict W,
                       double *restrict work)
{
    double *restrict E = work;          /* E[i * Q + q]: exponents, then features */
    double *restrict U = work + nb * Q; /* U[q * n + d]: the chunk's inputs */
    for (long p0 = 0; p0 < n_points; p0 += Q) {
        double ss[Q], x1[Q], x2[Q], kk[Q];
        long valid = n_points - p0 < Q ? n_points - p0 : Q;
        for (int q = 0; q < Q; q++) { /* a short last chunk repeats its last point */
            long pi = p0 + (q < valid ? q : valid - 1);
            kk[q] = coef ? coef[pi * coef_stride] : 1.0;
            ss[q] = x1[q] = phase[pi * stride];
            x2[q] = kind == 0 ? 0.0 : phase[pi * stride + 1];
        }
        double uu1[Q], uu2[Q];
        if (kind == 1)
            unit_vectors(x1, x2, uu1, uu2);
        vec s[NV], u1[NV], u2[NV], k[NV], z[NV], sc[NV];
        for (int b = 0; b < NV; b++) {
            s[b] = vload(ss + b * VW);
            k[b] = vload(kk + b * VW);
            if (kind == 1) {
                u1[b] = vload(uu1 + b * VW);
                u2[b] = vload(uu2 + b * VW);
            }
            z[b] = (vec){0};
        }
        long lo, hi;
        exponents(kind, nb, c1, c2, h, s, u1, u2, band, E, &lo, &hi);
        for (long i = lo; i <= hi; i++)
            for (int b = 0; b < NV; b++) {
                vec e = vexp(vload(E + i * Q + b * VW));
                vstore(E + i * Q + b * VW, e);
                z[b] += e;
            }
        for (int b = 0; b < NV; b++)
            sc[b] = (kind == 0 ? s[b] / z[b] : 1.0 / z[b]) * k[b];
        for (long i = lo; i <= hi; i++)
            for (int b = 0; b < NV; b++)
                vstore(E + i * Q + b * VW, vload(E + i * Q + b * VW) * sc[b]);
        /* U[q, d] = k cst[d] + sum_i MT[i, d] phi_i, the points in the lanes */
        for (long d = 0; d < n; d++) {
            vec acc[NV];
            for (int b = 0; b < NV; b++)
                acc[b] = k[b] * cst[d];
            for (long i = lo; i <= hi; i++) {
                const double w = MT[i * n + d];
                for (int b = 0; b < NV; b++)
                    acc[b] += w * vload(E + i * Q + b * VW);
            }
            double out[Q];
            for (int b = 0; b < NV; b++)
                vstore(out + b * VW, acc[b]);
            for (int q = 0; q < Q; q++)
                U[q * n + d] = out[q];
        }
        /* p0 is a multiple of 4: lane q is stage q % 4 of step (p0 + q) / 4 */
        for (long q0 = 0; q0 < valid; q0 += 4) {
            double *restrict wy = W + (p0 + q0) / 4 * 2 * n, *restrict wz = wy + n;
            const double *restrict v0 = U + q0 * n, *restrict v1 = v0 + n,
                         *restrict v2 = v1 + n, *restrict v3 = v2 + n;
            for (long d = 0; d < n; d++) {
                wy[d] += G[0] * v0[d] + G[1] * v1[d] + G[2] * v2[d] + G[3] * v3[d];
                wz[d] += G[4] * v0[d] + G[5] * v1[d] + G[6] * v2[d] + G[7] * v3[d];
            }
        }
    }
}

/* v+ = R v + w per dimension over the steps: y+ = r0 y + r1 z + w_y, z+ = r2 y + r3 z + w_z.
 * v0 (2 n,) = (y, z); W and Y (n_steps, 2 n). */
void cdmp_recurrence(long n_steps, long n, const double *restrict r,
                     const double *restrict v0, const double *restrict W, double *restrict Y)
{
    const double *prev = v0;
    for (long k = 0; k < n_steps; k++) {
        const double *w = W + k * 2 * n;
        double *out = Y + k * 2 * n;
        for (long d = 0; d < n; d++) {
            double y = prev[d], zz = prev[n + d];
            out[d] = r[0] * y + r[1] * zz + w[d];
            out[n + d] = r[2] * y + r[3] * zz + w[n + d];
        }
        prev = out;
    }
}

/* The phases' RK4 over n_steps, calling the compiled CasADi step function `fn`
 * (`dmp.openloop.stage_step_function`): (phase (P,), t) -> (next phase (P,), stage phases
 * (P, 4), coefficients (L, 4)), column-major: step k's stages land in rows 4 k .. 4 k + 3
 * of S (4 n_steps, P) and C (4 n_steps, L), its next phase in row k of Ph (n_steps, P).
 * arg, res, iw, w: the function's own tables and work arrays (`RawFunction.c_entry`).
 * Returns the step function's nonzero status, or 0. */
typedef int (*casadi_step)(const double **arg, double **res, long long *iw, double *w, int mem);

int cdmp_stage_loop(void *fn, long n_steps, long P, long L, const double *ph0,
                    const double *times, double *S, double *C, double *Ph, const double **arg,
                    double **res, long long *iw, double *w)
{
    casadi_step step;
    memcpy(&step, &fn, sizeof step); /* a function pointer from dlsym's object pointer */
    const double *ph = ph0;
    int status = 0;
    for (long k = 0; k < n_steps && !status; k++) {
        arg[0] = ph;
        arg[1] = times + k;
        res[0] = Ph + k * P;
        res[1] = S + 4 * k * P;
        res[2] = C + 4 * k * L;
        status = step(arg, res, iw, w, 0);
        ph = Ph + k * P;
    }
    arg[0] = arg[1] = NULL; /* nothing left pointing into the caller's buffers */
    res[0] = res[1] = res[2] = NULL;
    return status;
}
