# The regular-wave kernel of the f path (ramp, the vector C block, the kernel's parameters),
# included by waves.pyx and explicit.pyx: one source for both (the numpy reference is
# model.waves).

from libc.math cimport cos, sin, exp, expm1, nearbyint, M_PI


cdef inline double ramp_value(double t, double T, double *dr) noexcept nogil:
    """r = ½(1 − cos(π t/T)) on 0 < t < T, 0 before, 1 after (1 for T = 0); dr/dt [1/s] into dr."""
    cdef double s
    if T == 0.0:
        dr[0] = 0.0
        return 1.0
    s = t / T
    if s < 0.0:
        s = 0.0
    elif s > 1.0:
        s = 1.0
    if t > 0.0 and t < T:
        dr[0] = 0.5 * M_PI / T * sin(M_PI * s)
    else:
        dr[0] = 0.0
    return 0.5 * (1.0 - cos(M_PI * s))


cdef extern from *:
    """
    /* The kernels in wave_kernels.h, on two-lane vectors for any x86-64 (SSE2; GCC's vector
       extensions, so the build needs no -march) and on four-lane vectors compiled for AVX2 with
       FMA; the first call asks the CPU which to run (``wv_vector_isa``). They agree to round-off
       (FMA rounds a product and a sum once), not bit for bit. */
    #include <math.h>
    #include <string.h>
    #if defined(__GNUC__) && defined(__x86_64__)
    #include <immintrin.h>
    #define WV_HAVE_AVX2 1
    #else
    #define WV_HAVE_AVX2 0
    #endif
    typedef double v2d __attribute__((vector_size(16), aligned(8)));
    typedef long long v2i __attribute__((vector_size(16), aligned(8)));
    typedef double v4d __attribute__((vector_size(32), aligned(8)));
    typedef long long v4i __attribute__((vector_size(32), aligned(8)));
    typedef float v4f __attribute__((vector_size(16), aligned(4)));
    typedef int v4fi __attribute__((vector_size(16), aligned(4)));
    typedef float v8f __attribute__((vector_size(32), aligned(4)));
    typedef int v8fi __attribute__((vector_size(32), aligned(4)));
    /* the helpers are always inlined, so the AVX2 kernels have them compiled for AVX2 and no
       v4d crosses a call (GCC's ABI notes on passing one with and without AVX, silenced by
       setup.py's -Wno-psabi, are moot) */
    #define WV_INLINE static inline __attribute__((always_inline))

    #define WV_V v2d
    #define WV_VI v2i
    #define WV_LANES 2
    #define WV_F v4f
    #define WV_FI v4fi
    #define WV_FLANES 4
    #define WV_(name) wv2_##name
    #define WV_TARGET
    #include "wave_kernels.h"
    #undef WV_V
    #undef WV_VI
    #undef WV_LANES
    #undef WV_F
    #undef WV_FI
    #undef WV_FLANES
    #undef WV_
    #undef WV_TARGET
    #if WV_HAVE_AVX2
    #define WV_V v4d
    #define WV_VI v4i
    #define WV_LANES 4
    #define WV_F v8f
    #define WV_FI v8fi
    #define WV_FLANES 8
    #define WV_(name) wv4_##name
    #define WV_TARGET __attribute__((target("avx2,fma")))
    #include "wave_kernels.h"
    #undef WV_V
    #undef WV_VI
    #undef WV_LANES
    #undef WV_F
    #undef WV_FI
    #undef WV_FLANES
    #undef WV_
    #undef WV_TARGET
    #endif

    /* which kernels run: 1 the AVX2 + FMA ones, 0 the others; -1 until first asked (the CPU decides) */
    static int wv_avx2 = -1;
    static int wv_vector_isa(int want) {
        /* want: -1 ask, 0 the SSE2 kernels, 1 AVX2 + FMA where the CPU has both; returns the one in use */
    #if WV_HAVE_AVX2
        if (wv_avx2 < 0 || want >= 0) {
            __builtin_cpu_init();
            wv_avx2 = want != 0 && __builtin_cpu_supports("avx2") && __builtin_cpu_supports("fma");
        }
    #else
        wv_avx2 = 0;
    #endif
        return wv_avx2;
    }
    #if WV_HAVE_AVX2
    #define WV_DISPATCH(f, ...) ((wv_avx2 < 0 ? wv_vector_isa(-1) : wv_avx2) ? wv4_##f(__VA_ARGS__) : wv2_##f(__VA_ARGS__))
    #else
    #define WV_DISPATCH(f, ...) wv2_##f(__VA_ARGS__)
    #endif
    static void wv_irregular_surface_pass(double x, double y, const double *comp, long np,
                                          const double *b, double *cw, double *sw,
                                          double *eta0, double *eta0t) {
        WV_DISPATCH(irregular_surface_pass, x, y, comp, np, b, cw, sw, eta0, eta0t);
    }
    static void wv_irregular_field_pass(double zs, const double *comp, long np, const double *cw,
                                        const double *sw, double *out9) {
        WV_DISPATCH(irregular_field_pass, zs, comp, np, cw, sw, out9);
    }
    static void wv_irregular_surface_pass_f(double x, double y, const double *comp, const float *cf,
                                            long np, const double *b, float *cw, float *sw,
                                            double *eta0, double *eta0t) {
        WV_DISPATCH(irregular_surface_pass_f, x, y, comp, cf, np, b, cw, sw, eta0, eta0t);
    }
    static void wv_irregular_field_pass_f(double zs, const float *cf, long np, const float *cw,
                                          const float *sw, double *out9) {
        WV_DISPATCH(irregular_field_pass_f, zs, cf, np, cw, sw, out9);
    }
    static void wv_fsincos_array(const double *x, float *s, float *c, long n) {
        WV_DISPATCH(fsincos_array, x, s, c, n);
    }
    static void wv_fexp_array(const float *x, float *e, long n) {
        WV_DISPATCH(fexp_array, x, e, n);
    }
    static double wv_irregular_eta(double x, double y, double t, const double *comp, long np) {
        return WV_DISPATCH(irregular_eta, x, y, t, comp, np);
    }
    static void wv_regular(const double *P, long M, double t, const double *prm, int wheeler,
                           int add, double *vel, double *acc, double *eta) {
        WV_DISPATCH(regular, P, M, t, prm, wheeler, add, vel, acc, eta);
    }

    /* for the tests: the vector sin/cos and exp of the kernels in use, on arrays of any length */
    static void wv_sincos_array(const double *x, double *s, double *c, long n) {
        WV_DISPATCH(sincos_array, x, s, c, n);
    }
    static void wv_exp_array(const double *x, double *e, long n) {
        WV_DISPATCH(exp_array, x, e, n);
    }
    """
    void wv_irregular_surface_pass(double x, double y, const double *comp, long n_pairs, const double *b,
                                   double *cw, double *sw, double *eta0, double *eta0t) nogil
    void wv_irregular_field_pass(double zs, const double *comp, long n_pairs, const double *cw,
                                 const double *sw, double *out9) nogil
    void wv_irregular_surface_pass_f(double x, double y, const double *comp, const float *cf, long n_pairs,
                                     const double *b, float *cw, float *sw, double *eta0,
                                     double *eta0t) nogil
    void wv_irregular_field_pass_f(double zs, const float *cf, long n_pairs, const float *cw,
                                   const float *sw, double *out9) nogil
    void wv_fsincos_array(const double *x, float *s, float *c, long n) nogil
    void wv_fexp_array(const float *x, float *e, long n) nogil
    double wv_irregular_eta(double x, double y, double t, const double *comp, long n_pairs) nogil
    void wv_regular(const double *P, long M, double t, const double *prm, int wheeler, int add,
                    double *vel, double *acc, double *eta) nogil
    int wv_vector_isa(int want) nogil
    void wv_sincos_array(const double *x, double *s, double *c, long n) nogil
    void wv_exp_array(const double *x, double *e, long n) nogil


def vector_isa(want: str | None = None) -> str:
    """The wave kernels this module runs: "avx2" (x86-64 CPUs with AVX2 and FMA) or "base" (SSE2,
    any x86-64); ``want`` "base" or "avx2" (where the CPU has it) selects them, for the tests that
    hold the two to each other and the benchmarks that time both. Each module including this
    file (``waves``, ``explicit``) has its own choice."""
    if want not in (None, "base", "avx2"):
        raise ValueError(f"vector_isa: want None, 'base' or 'avx2', not {want!r}")
    return "avx2" if wv_vector_isa(-1 if want is None else int(want == "avx2")) else "base"


cdef inline void regular_parameters(const double* wave, double t, double cx, double cy,
                                    double* prm) noexcept nogil:
    """The 19 parameters of ``wv_regular`` from the 14 of ``wave`` (see :func:`regular`) at t."""
    cdef double kh = wave[0] * wave[5], dr
    cdef int m
    for m in range(6):
        prm[m] = wave[m]
    prm[6] = ramp_value(t, wave[6], &dr)
    prm[7] = dr
    for m in range(6):
        prm[8 + m] = wave[7 + m]
    prm[14] = 1.0 / -expm1(-2.0 * kh)
    prm[15] = wave[13] / -expm1(-4.0 * kh)
    prm[16] = exp(-2.0 * kh)
    prm[17], prm[18] = cx, cy


cdef inline void irregular_core(const double* P, Py_ssize_t M, double t, const double* comp,
                                const float* single, Py_ssize_t N, double h, double ramp_time,
                                bint wheeler, bint add, double cx, double cy, double* vel,
                                double* acc, double* eta, double* work) noexcept nogil:
    """``model.compiled.waves.irregular`` on raw arrays: P, vel, acc (M,3), eta (M,), comp
    (17, N) with N a multiple of 4, work (3, N); ``single`` NULL (double precision) or the float
    rows (13, N) of the single-precision sums (N a multiple of 8)."""
    cdef Py_ssize_t i, j
    cdef double r, dr, z, zs, dzs, et, ett, eta0, eta0t, inv_he, th
    cdef double two_pi = 2.0 * M_PI
    cdef double f[9]
    cdef const double* phi = comp + 2 * N
    cdef const double* om = comp + 3 * N
    cdef double* b = work
    r = ramp_value(t, ramp_time, &dr)
    for j in range(N):              # time part of the phase, reduced to [-pi, pi]
        th = phi[j] - om[j] * t
        b[j] = th - two_pi * nearbyint(th / two_pi)
    for i in range(M):
        if single == NULL:
            wv_irregular_surface_pass(P[3 * i], P[3 * i + 1], comp, N, work, work + N, work + 2 * N,
                                      &eta0, &eta0t)
        else:               # the floats' cos, sin in the doubles' place (2N floats in N doubles)
            wv_irregular_surface_pass_f(P[3 * i], P[3 * i + 1], comp, single, N, work,
                                        <float*>(work + N), <float*>(work + N) + N, &eta0, &eta0t)
        et = r * eta0
        eta[i] = et
        z = P[3 * i + 2]
        if z < -h:
            z = -h
        if wheeler:
            ett = dr * eta0 + r * eta0t
            inv_he = 1.0 / (h + et)
            zs = h * (z + h) * inv_he - h
            if zs > 0.0:
                zs = 0.0
            if z < et and z > -h:
                dzs = -(zs + h) * inv_he * ett
            else:
                dzs = 0.0
        else:
            zs = z
            if zs > 0.0:
                zs = 0.0
            dzs = 0.0
        if single == NULL:
            wv_irregular_field_pass(zs, comp, N, work + N, work + 2 * N, f)
        else:
            wv_irregular_field_pass_f(zs, single, N, <float*>(work + N), <float*>(work + N) + N, f)
        # f: u dx, u dy, w; u_z dx, u_z dy, w_t; u_t dx, u_t dy, w_z (unramped)
        # acceleration r (du/dt + du/dz dzs/dt) + r' u; velocity r u
        acc[3 * i] = r * (f[6] + f[3] * dzs) + dr * f[0]
        acc[3 * i + 1] = r * (f[7] + f[4] * dzs) + dr * f[1]
        acc[3 * i + 2] = r * (f[5] + f[8] * dzs) + dr * f[2]
        if add:
            vel[3 * i] += r * f[0]
            vel[3 * i + 1] += r * f[1]
            vel[3 * i + 2] += r * f[2]
        else:
            vel[3 * i] = cx + r * f[0]
            vel[3 * i + 1] = cy + r * f[1]
            vel[3 * i + 2] = r * f[2]
