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
    /* Two lanes at a time (two points of a regular wave, two components of an irregular sea;
       SSE2 vectors through GCC's vector extensions, so the build needs no -march): sin/cos and exp by polynomials on
       reduced arguments, as accurate as libm to a few ulp. */
    #include <math.h>
    #include <string.h>
    typedef double v2d __attribute__((vector_size(16), aligned(8)));
    typedef long long v2i __attribute__((vector_size(16), aligned(8)));

    static inline v2d wv_ld(const double *p) { v2d v; memcpy(&v, p, sizeof v); return v; }
    static inline void wv_st(double *p, v2d v) { memcpy(p, &v, sizeof v); }
    static inline v2d wv_set(double a) { v2d v = {a, a}; return v; }
    static inline v2d wv_sel(v2i m, v2d a, v2d b) { return (v2d)(((v2i)a & m) | ((v2i)b & ~m)); }
    /* round to nearest (ties to even) for |x| < 2^51, in the current rounding mode */
    static inline v2d wv_round(v2d x) { const v2d big = wv_set(6755399441055744.0); return (x + big) - big; }

    /* sin and cos: x = q pi/2 + r, |r| <= pi/4 (Cody-Waite, exact for |q| < 2^20), fdlibm's
       minimax polynomials of __kernel_sin/__kernel_cos, then the quadrant q mod 4. */
    static inline void wv_sincos(v2d x, v2d *s, v2d *c) {
        v2d q = wv_round(x * 0.63661977236758134308);
        v2d r = ((x - q * 1.57079632673412561417e+00) - q * 6.07710050630396597660e-11)
                - q * 2.02226624871116645580e-21;
        /* Estrin's scheme (short dependency chains: the loop is latency-bound) */
        v2d z = r * r, z2 = z * z;
        v2d sa = -1.66666666666666324348e-01 + z * 8.33333333332248946124e-03;
        v2d sb = -1.98412698298579493134e-04 + z * 2.75573137070700676789e-06;
        v2d sc = -2.50507602534068634195e-08 + z * 1.58969099521155010221e-10;
        v2d sp = r + (r * z) * (sa + z2 * (sb + z2 * sc));
        v2d ca = 4.16666666666666019037e-02 + z * -1.38888888888741095749e-03;
        v2d cb = 2.48015872894767294178e-05 + z * -2.75573143513906633035e-07;
        v2d ccf = 2.08757232129817482790e-09 + z * -1.13596475577881948265e-11;
        v2d cp = (1.0 - 0.5 * z) + z2 * (ca + z2 * (cb + z2 * ccf));
        v2d q4 = q - 4.0 * wv_round(q * 0.25 - 0.375);          /* q mod 4 in {0, 1, 2, 3} */
        v2i odd = (q4 == 1.0) | (q4 == 3.0);
        v2d ss = wv_sel(odd, cp, sp), cc = wv_sel(odd, sp, cp);
        *s = wv_sel(q4 >= 2.0, -ss, ss);
        *c = wv_sel((q4 == 1.0) | (q4 == 2.0), -cc, cc);
    }

    /* e^x for x <= 0, x clamped to >= -708 (e^-708 ~ 3e-308 stands for anything smaller):
       x = n ln2 + r, |r| <= ln2/2, Taylor to r^13 (4e-18) by Estrin, times 2^n in the exponent bits. */
    static inline v2d wv_exp(v2d x) {
        x = wv_sel(x < -708.0, wv_set(-708.0), x);
        v2d n = wv_round(x * 1.44269504088896338700);
        v2d r = (x - n * 6.93147180369123816490e-01) - n * 1.90821492927058770002e-10;
        v2d r2 = r * r, r4 = r2 * r2, r8 = r4 * r4;                /* Estrin's scheme */
        v2d q0 = (1.0 + r) + r2 * (1.0 / 2 + r * (1.0 / 6));
        v2d q1 = (1.0 / 24 + r * (1.0 / 120)) + r2 * (1.0 / 720 + r * (1.0 / 5040));
        v2d q2 = (1.0 / 40320 + r * (1.0 / 362880)) + r2 * (1.0 / 3628800 + r * (1.0 / 39916800));
        v2d q3 = 1.0 / 479001600 + r * (1.0 / 6227020800.0);
        v2d p = q0 + r4 * (q1 + r4 * q2) + r8 * (r4 * q3);
        v2d e = n + (4503599627370496.0 + 1023.0);              /* low mantissa bits: n + 1023 */
        return p * (v2d)((v2i)e << 52);
    }

    static inline double wv_hsum(v2d v) { return v[0] + v[1]; }

    /* One point: comp rows (17, np) (np even, zero-padded), work (2, np); writes the unramped
       eta0, eta0_t, then (after the caller's stretching) the field. */
    static void wv_irregular_surface_pass(double x, double y, const double *comp, long np,
                                          const double *b, double *cw, double *sw,
                                          double *eta0, double *eta0t) {
        const double *kx = comp, *ky = comp + np, *amp = comp + 5 * np, *aws = comp + 6 * np;
        v2d e = wv_set(0.0), et = wv_set(0.0), big = wv_set(0.0), s, c, th;
        long j;
        for (j = 0; j < np; j += 2) {
            th = wv_ld(kx + j) * x + wv_ld(ky + j) * y + wv_ld(b + j);
            big = wv_sel((th > 1e5) | (th < -1e5), wv_set(1.0), big);
            wv_sincos(th, &s, &c);
            wv_st(cw + j, c);
            wv_st(sw + j, s);
            e += wv_ld(amp + j) * c;
            et += wv_ld(aws + j) * s;
        }
        if (big[0] != 0.0 || big[1] != 0.0) {       /* far from the origin: libm's full reduction */
            double e1 = 0.0, e2 = 0.0;
            for (j = 0; j < np; j++) {
                double t1 = kx[j] * x + ky[j] * y + b[j];
                cw[j] = cos(t1);
                sw[j] = sin(t1);
                e1 += amp[j] * cw[j];
                e2 += aws[j] * sw[j];
            }
            *eta0 = e1;
            *eta0t = e2;
            return;
        }
        *eta0 = wv_hsum(e);
        *eta0t = wv_hsum(et);
    }

    static void wv_irregular_field_pass(double zs, const double *comp, long np, const double *cw,
                                        const double *sw, double *out9) {
        const double *kk = comp + 4 * np, *e2h = comp + 7 * np;
        const double *row[9];
        v2d acc[9];
        long j, m;
        for (m = 0; m < 9; m++) { row[m] = comp + (8 + m) * np; acc[m] = wv_set(0.0); }
        for (j = 0; j < np; j += 2) {
            v2d e1 = wv_exp(wv_ld(kk + j) * zs);
            v2d e2 = wv_ld(e2h + j) / e1;                 /* e^{-k(z+2h)}; 0 for the deep ones */
            v2d ch = e1 + e2, sh = e1 - e2, c = wv_ld(cw + j), s = wv_ld(sw + j);
            v2d chc = ch * c, shs = sh * s, shc = sh * c, chs = ch * s;
            acc[0] += wv_ld(row[0] + j) * chc;
            acc[1] += wv_ld(row[1] + j) * chc;
            acc[2] += wv_ld(row[2] + j) * shs;
            acc[3] += wv_ld(row[3] + j) * shc;
            acc[4] += wv_ld(row[4] + j) * shc;
            acc[5] += wv_ld(row[5] + j) * shc;
            acc[6] += wv_ld(row[6] + j) * chs;
            acc[7] += wv_ld(row[7] + j) * chs;
            acc[8] += wv_ld(row[8] + j) * chs;
        }
        for (m = 0; m < 9; m++) out9[m] = wv_hsum(acc[m]);
    }

    /* Unramped elevation sum_j a_j cos(theta_j) at (x, y), time t: comp rows as above. */
    static double wv_irregular_eta(double x, double y, double t, const double *comp, long np) {
        const double *kx = comp, *ky = comp + np, *phi = comp + 2 * np, *om = comp + 3 * np;
        const double *amp = comp + 5 * np;
        v2d e = wv_set(0.0), big = wv_set(0.0), s, c, th;
        long j;
        for (j = 0; j < np; j += 2) {
            th = wv_ld(kx + j) * x + wv_ld(ky + j) * y - wv_ld(om + j) * t + wv_ld(phi + j);
            big = wv_sel((th > 1e5) | (th < -1e5), wv_set(1.0), big);
            wv_sincos(th, &s, &c);
            e += wv_ld(amp + j) * c;
        }
        if (big[0] != 0.0 || big[1] != 0.0) {       /* far from the origin or late: libm */
            double e1 = 0.0;
            for (j = 0; j < np; j++)
                e1 += amp[j] * cos(kx[j] * x + ky[j] * y - om[j] * t + phi[j]);
            return e1;
        }
        return wv_hsum(e);
    }

    /* Regular wave, two points at a time: prm = k, omega, dx, dy, phase, h, r, dr, e1, e1t, e2, e2t,
       a1, a2, inv1 = 1/(1 - e^{-2kh}), inv2 = f2/(1 - e^{-4kh}), e^{-2kh}, cx, cy; P, vel, acc (2,3). */
    static void wv_regular_pair(const double *P, double t, const double *prm, int wheeler, int add,
                                double *vel, double *acc, double *eta) {
        const double k = prm[0], om = prm[1], dx = prm[2], dy = prm[3], ph = prm[4], h = prm[5];
        const double r = prm[6], dr = prm[7], e1 = prm[8], e1t = prm[9], e2 = prm[10], e2t = prm[11];
        const double a1 = prm[12], a2 = prm[13], inv1 = prm[14], inv2 = prm[15], e2kh = prm[16];
        const double kh = k * h;
        v2d x = {P[0], P[3]}, y = {P[1], P[4]}, z = {P[2], P[5]}, s, c, zs, dzs;
        v2d th = k * (dx * x + dy * y) - om * t + ph;
        wv_sincos(th, &s, &c);
        v2d c2 = c * c - s * s, s2 = 2.0 * s * c;
        v2d eta0 = e1 * c + e2 * c2, eta0t = e1t * s + e2t * s2;    /* Airy: e2 = e2t = 0 */
        v2d et = r * eta0;
        z = wv_sel(z < -h, wv_set(-h), z);                          /* NaN stays NaN */
        if (wheeler) {
            v2d ett = dr * eta0 + r * eta0t, inv_he = 1.0 / (h + et);
            zs = h * (z + h) * inv_he - h;
            zs = wv_sel(zs > 0.0, wv_set(0.0), zs);
            dzs = wv_sel((z < et) & (z > -h), -(zs + h) * inv_he * ett, wv_set(0.0));
        } else {
            zs = wv_sel(z > 0.0, wv_set(0.0), z);
            dzs = wv_set(0.0);
        }
        v2d q = k * (zs + h);
        v2d ep = wv_exp(q - kh);                                      /* e^{kζ-kh} */
        v2d em = wv_sel(q - kh < -708.0, wv_set(0.0), e2kh / ep);     /* e^{-kζ-kh} */
        v2d C1 = (ep + em) * inv1, S1 = (ep - em) * inv1;
        v2d ep2 = ep * ep, em2 = em * em;
        v2d C2 = (ep2 + em2) * inv2, S2 = (ep2 - em2) * inv2;
        v2d u = a1 * C1 * c + a2 * C2 * c2, w = a1 * S1 * s + a2 * S2 * s2;
        v2d ut = om * (a1 * C1 * s + 2.0 * a2 * C2 * s2), wt = -om * (a1 * S1 * c + 2.0 * a2 * S2 * c2);
        v2d uz = k * (a1 * S1 * c + 2.0 * a2 * S2 * c2), wz = k * (a1 * C1 * s + 2.0 * a2 * C2 * s2);
        v2d du = r * (ut + uz * dzs) + dr * u, dw = r * (wt + wz * dzs) + dr * w;
        v2d vx = r * u * dx, vy = r * u * dy, vz = r * w;
        for (int l = 0; l < 2; l++) {
            eta[l] = et[l];
            if (add) {
                vel[3 * l] += vx[l]; vel[3 * l + 1] += vy[l]; vel[3 * l + 2] += vz[l];
            } else {
                vel[3 * l] = prm[17] + vx[l]; vel[3 * l + 1] = prm[18] + vy[l]; vel[3 * l + 2] = vz[l];
            }
            acc[3 * l] = du[l] * dx; acc[3 * l + 1] = du[l] * dy; acc[3 * l + 2] = dw[l];
        }
    }

    static void wv_regular(const double *P, long M, double t, const double *prm, int wheeler,
                           int add, double *vel, double *acc, double *eta) {
        long i;
        for (i = 0; i + 1 < M; i += 2)
            wv_regular_pair(P + 3 * i, t, prm, wheeler, add, vel + 3 * i, acc + 3 * i, eta + i);
        if (i < M) {            /* the last of an odd count, paired with itself */
            double p2[6], v2[6], a2[6], e2[2];
            for (int m = 0; m < 3; m++) {
                p2[m] = p2[3 + m] = P[3 * i + m];
                v2[m] = v2[3 + m] = vel[3 * i + m];
            }
            wv_regular_pair(p2, t, prm, wheeler, add, v2, a2, e2);
            for (int m = 0; m < 3; m++) { vel[3 * i + m] = v2[m]; acc[3 * i + m] = a2[m]; }
            eta[i] = e2[0];
        }
    }

    /* for the tests: the vector sin/cos and exp on arrays of even length */
    static void wv_sincos_array(const double *x, double *s, double *c, long n) {
        v2d vs, vc;
        for (long j = 0; j < n; j += 2) {
            wv_sincos(wv_ld(x + j), &vs, &vc);
            wv_st(s + j, vs);
            wv_st(c + j, vc);
        }
    }
    static void wv_exp_array(const double *x, double *e, long n) {
        for (long j = 0; j < n; j += 2) wv_st(e + j, wv_exp(wv_ld(x + j)));
    }
    """
    void wv_irregular_surface_pass(double x, double y, const double *comp, long n_pairs, const double *b,
                                   double *cw, double *sw, double *eta0, double *eta0t) nogil
    void wv_irregular_field_pass(double zs, const double *comp, long n_pairs, const double *cw,
                                 const double *sw, double *out9) nogil
    double wv_irregular_eta(double x, double y, double t, const double *comp, long n_pairs) nogil
    void wv_regular(const double *P, long M, double t, const double *prm, int wheeler, int add,
                    double *vel, double *acc, double *eta) nogil
    void wv_sincos_array(const double *x, double *s, double *c, long n) nogil
    void wv_exp_array(const double *x, double *e, long n) nogil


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
                                Py_ssize_t N, double h, double ramp_time, bint wheeler, bint add,
                                double cx, double cy, double* vel, double* acc, double* eta,
                                double* work) noexcept nogil:
    """``model.compiled.waves.irregular`` on raw arrays: P, vel, acc (M,3), eta (M,), comp
    (17, N) with N even, work (3, N)."""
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
        wv_irregular_surface_pass(P[3 * i], P[3 * i + 1], comp, N, work, work + N, work + 2 * N,
                                  &eta0, &eta0t)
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
        wv_irregular_field_pass(zs, comp, N, work + N, work + 2 * N, f)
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
