/* The wave kernels of the f path (waves_core.pxi): included twice there, once on two-lane
   vectors for any x86-64 (SSE2) and once on four-lane vectors compiled for AVX2 with FMA. The
   includer defines WV_V (the vector type), WV_VI (its integer mask type), WV_LANES (2 or 4),
   WV_(name) (the names of this inclusion's functions) and WV_TARGET (its target attribute).

   Each lane does the same operations in the same order in both inclusions, and the sums over an
   irregular sea's components run in groups of four components in both (two two-lane
   accumulators, or one four-lane) added in one order; only the fused multiply-adds (``ma``: one
   rounding where the SSE2 build rounds twice) tell the two apart, at round-off. sin/cos and exp
   by polynomials on reduced arguments, as accurate as libm to a few ulp. */

#define WV_GROUPS (4 / WV_LANES)     /* vectors per group of four lanes */

/* unaligned loads and stores: AVX2's own (a memcpy of a vector in a function of another target
   than the file's went through the stack), a memcpy in the build for any CPU */
#if WV_LANES == 4
WV_INLINE WV_TARGET WV_V WV_(ld)(const double *p) { return (WV_V)_mm256_loadu_pd(p); }
WV_INLINE WV_TARGET void WV_(st)(double *p, WV_V v) { _mm256_storeu_pd(p, (__m256d)v); }
#else
WV_INLINE WV_TARGET WV_V WV_(ld)(const double *p) { WV_V v; memcpy(&v, p, sizeof v); return v; }
WV_INLINE WV_TARGET void WV_(st)(double *p, WV_V v) { memcpy(p, &v, sizeof v); }
#endif
WV_INLINE WV_TARGET WV_V WV_(set)(double a) {
    WV_V v;
    for (int l = 0; l < WV_LANES; l++) v[l] = a;
    return v;
}
WV_INLINE WV_TARGET WV_V WV_(sel)(WV_VI m, WV_V a, WV_V b) { return (WV_V)(((WV_VI)a & m) | ((WV_VI)b & ~m)); }
/* round to nearest (ties to even) for |x| < 2^51, in the current rounding mode */
WV_INLINE WV_TARGET WV_V WV_(round)(WV_V x) { const WV_V big = WV_(set)(6755399441055744.0); return (x + big) - big; }
WV_INLINE WV_TARGET int WV_(any)(WV_V v) {
    int a = 0;
    for (int l = 0; l < WV_LANES; l++) a |= v[l] != 0.0;
    return a;
}
/* a group of four lanes summed: lanes (0 + 2) + (1 + 3), from its vectors g[0..WV_GROUPS) */
WV_INLINE WV_TARGET double WV_(hsum)(const WV_V *g) {
    WV_V t = g[0];
    for (int m = 1; m < WV_GROUPS; m++) t += g[m];
#if WV_LANES == 4
    return (t[0] + t[2]) + (t[1] + t[3]);
#else
    return t[0] + t[1];
#endif
}

/* a * b + c: one FMA instruction (one rounding) in the AVX2 build, a product and a sum in the
   SSE2 build. Only these are fused: the build contracts nothing by itself (-ffp-contract=off,
   setup.py), so a kernel gives the same bits wherever it is inlined (the f kernel's copy and
   ``model.compiled.waves``'s). */
#if WV_LANES == 4
WV_INLINE WV_TARGET WV_V WV_(ma)(WV_V a, WV_V b, WV_V c) {
    return (WV_V)_mm256_fmadd_pd((__m256d)a, (__m256d)b, (__m256d)c);
}
#else
WV_INLINE WV_TARGET WV_V WV_(ma)(WV_V a, WV_V b, WV_V c) { return a * b + c; }
#endif
#define WV_K(c) WV_(set)(c)

/* sin and cos: x = q pi/2 + r, |r| <= pi/4 (Cody-Waite, exact for |q| < 2^20), fdlibm's
   minimax polynomials of __kernel_sin/__kernel_cos, then the quadrant q mod 4. */
WV_INLINE WV_TARGET void WV_(sincos)(WV_V x, WV_V *s, WV_V *c) {
    WV_V q = WV_(round)(x * 0.63661977236758134308);
    WV_V r = ((x - q * 1.57079632673412561417e+00) - q * 6.07710050630396597660e-11)
             - q * 2.02226624871116645580e-21;
    /* Estrin's scheme (short dependency chains: the loop is latency-bound) */
    WV_V z = r * r, z2 = z * z;
    WV_V sa = WV_(ma)(z, WV_K(8.33333333332248946124e-03), WV_K(-1.66666666666666324348e-01));
    WV_V sb = WV_(ma)(z, WV_K(2.75573137070700676789e-06), WV_K(-1.98412698298579493134e-04));
    WV_V sc = WV_(ma)(z, WV_K(1.58969099521155010221e-10), WV_K(-2.50507602534068634195e-08));
    WV_V sp = WV_(ma)(r * z, WV_(ma)(z2, WV_(ma)(z2, sc, sb), sa), r);
    WV_V ca = WV_(ma)(z, WV_K(-1.38888888888741095749e-03), WV_K(4.16666666666666019037e-02));
    WV_V cb = WV_(ma)(z, WV_K(-2.75573143513906633035e-07), WV_K(2.48015872894767294178e-05));
    WV_V ccf = WV_(ma)(z, WV_K(-1.13596475577881948265e-11), WV_K(2.08757232129817482790e-09));
    WV_V cp = WV_(ma)(z2, WV_(ma)(z2, WV_(ma)(z2, ccf, cb), ca), WV_(ma)(WV_K(-0.5), z, WV_K(1.0)));
    WV_V q4 = q - 4.0 * WV_(round)(q * 0.25 - 0.375);          /* q mod 4 in {0, 1, 2, 3} */
    WV_VI odd = (q4 == 1.0) | (q4 == 3.0);
    WV_V ss = WV_(sel)(odd, cp, sp), cc = WV_(sel)(odd, sp, cp);
    *s = WV_(sel)(q4 >= 2.0, -ss, ss);
    *c = WV_(sel)((q4 == 1.0) | (q4 == 2.0), -cc, cc);
}

/* e^x for x <= 0, x clamped to >= -708 (e^-708 ~ 3e-308 stands for anything smaller):
   x = n ln2 + r, |r| <= ln2/2, Taylor to r^13 (4e-18) by Estrin, times 2^n in the exponent bits. */
WV_INLINE WV_TARGET WV_V WV_(exp)(WV_V x) {
    x = WV_(sel)(x < -708.0, WV_(set)(-708.0), x);
    WV_V n = WV_(round)(x * 1.44269504088896338700);
    WV_V r = (x - n * 6.93147180369123816490e-01) - n * 1.90821492927058770002e-10;
    WV_V r2 = r * r, r4 = r2 * r2, r8 = r4 * r4;                /* Estrin's scheme */
    WV_V q0 = WV_(ma)(r2, WV_(ma)(r, WV_K(1.0 / 6), WV_K(1.0 / 2)), 1.0 + r);
    WV_V q1 = WV_(ma)(r2, WV_(ma)(r, WV_K(1.0 / 5040), WV_K(1.0 / 720)),
                      WV_(ma)(r, WV_K(1.0 / 120), WV_K(1.0 / 24)));
    WV_V q2 = WV_(ma)(r2, WV_(ma)(r, WV_K(1.0 / 39916800), WV_K(1.0 / 3628800)),
                      WV_(ma)(r, WV_K(1.0 / 362880), WV_K(1.0 / 40320)));
    WV_V q3 = WV_(ma)(r, WV_K(1.0 / 6227020800.0), WV_K(1.0 / 479001600));
    WV_V p = WV_(ma)(r8, r4 * q3, WV_(ma)(r4, WV_(ma)(r4, q2, q1), q0));
    WV_V e = n + (4503599627370496.0 + 1023.0);              /* low mantissa bits: n + 1023 */
    return p * (WV_V)((WV_VI)e << 52);
}

/* One point: comp rows (17, np) (np a multiple of 4, zero-padded), work (2, np); writes the
   unramped eta0, eta0_t, then (after the caller's stretching) the field. */
WV_TARGET
static void WV_(irregular_surface_pass)(double x, double y, const double *comp, long np,
                                        const double *b, double *cw, double *sw,
                                        double *eta0, double *eta0t) {
    const double *kx = comp, *ky = comp + np, *amp = comp + 5 * np, *aws = comp + 6 * np;
    WV_V e[WV_GROUPS], et[WV_GROUPS], big = WV_(set)(0.0), s, c, th;
    long j, i;
    int m;
    for (m = 0; m < WV_GROUPS; m++) e[m] = et[m] = WV_(set)(0.0);
    for (j = 0; j < np; j += 4) {
        for (m = 0; m < WV_GROUPS; m++) {
            i = j + m * WV_LANES;
            th = WV_(ma)(WV_(ld)(kx + i), WV_K(x), WV_(ma)(WV_(ld)(ky + i), WV_K(y), WV_(ld)(b + i)));
            big = WV_(sel)((th > 1e5) | (th < -1e5), WV_(set)(1.0), big);
            WV_(sincos)(th, &s, &c);
            WV_(st)(cw + i, c);
            WV_(st)(sw + i, s);
            e[m] = WV_(ma)(WV_(ld)(amp + i), c, e[m]);
            et[m] = WV_(ma)(WV_(ld)(aws + i), s, et[m]);
        }
    }
    if (WV_(any)(big)) {                        /* far from the origin: libm's full reduction */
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
    *eta0 = WV_(hsum)(e);
    *eta0t = WV_(hsum)(et);
}

WV_TARGET
static void WV_(irregular_field_pass)(double zs, const double *comp, long np, const double *cw,
                                      const double *sw, double *out9) {
    const double *kk = comp + 4 * np, *e2h = comp + 7 * np;
    const double *row[9];
    WV_V acc[9][WV_GROUPS];
    long j, i;
    int m, g;
    for (m = 0; m < 9; m++) {
        row[m] = comp + (8 + m) * np;
        for (g = 0; g < WV_GROUPS; g++) acc[m][g] = WV_(set)(0.0);
    }
    for (j = 0; j < np; j += 4) {
        for (g = 0; g < WV_GROUPS; g++) {
            i = j + g * WV_LANES;
            WV_V e1 = WV_(exp)(WV_(ld)(kk + i) * zs);
            WV_V e2 = WV_(ld)(e2h + i) / e1;             /* e^{-k(z+2h)}; 0 for the deep ones */
            WV_V ch = e1 + e2, sh = e1 - e2, c = WV_(ld)(cw + i), s = WV_(ld)(sw + i);
            WV_V chc = ch * c, shs = sh * s, shc = sh * c, chs = ch * s;
            acc[0][g] = WV_(ma)(WV_(ld)(row[0] + i), chc, acc[0][g]);
            acc[1][g] = WV_(ma)(WV_(ld)(row[1] + i), chc, acc[1][g]);
            acc[2][g] = WV_(ma)(WV_(ld)(row[2] + i), shs, acc[2][g]);
            acc[3][g] = WV_(ma)(WV_(ld)(row[3] + i), shc, acc[3][g]);
            acc[4][g] = WV_(ma)(WV_(ld)(row[4] + i), shc, acc[4][g]);
            acc[5][g] = WV_(ma)(WV_(ld)(row[5] + i), shc, acc[5][g]);
            acc[6][g] = WV_(ma)(WV_(ld)(row[6] + i), chs, acc[6][g]);
            acc[7][g] = WV_(ma)(WV_(ld)(row[7] + i), chs, acc[7][g]);
            acc[8][g] = WV_(ma)(WV_(ld)(row[8] + i), chs, acc[8][g]);
        }
    }
    for (m = 0; m < 9; m++) out9[m] = WV_(hsum)(acc[m]);
}

/* Unramped elevation sum_j a_j cos(theta_j) at (x, y), time t: comp rows as above. */
WV_TARGET
static double WV_(irregular_eta)(double x, double y, double t, const double *comp, long np) {
    const double *kx = comp, *ky = comp + np, *phi = comp + 2 * np, *om = comp + 3 * np;
    const double *amp = comp + 5 * np;
    WV_V e[WV_GROUPS], big = WV_(set)(0.0), s, c, th;
    long j, i;
    int m;
    for (m = 0; m < WV_GROUPS; m++) e[m] = WV_(set)(0.0);
    for (j = 0; j < np; j += 4) {
        for (m = 0; m < WV_GROUPS; m++) {
            i = j + m * WV_LANES;
            th = WV_(ld)(kx + i) * x + WV_(ld)(ky + i) * y - WV_(ld)(om + i) * t + WV_(ld)(phi + i);
            big = WV_(sel)((th > 1e5) | (th < -1e5), WV_(set)(1.0), big);
            WV_(sincos)(th, &s, &c);
            e[m] = WV_(ma)(WV_(ld)(amp + i), c, e[m]);
        }
    }
    if (WV_(any)(big)) {                        /* far from the origin or late: libm */
        double e1 = 0.0;
        for (j = 0; j < np; j++)
            e1 += amp[j] * cos(kx[j] * x + ky[j] * y - om[j] * t + phi[j]);
        return e1;
    }
    return WV_(hsum)(e);
}

/* ---- single precision (``wave.precision = "single"``): the sea's sums on WV_FLANES = 2 WV_LANES
   float lanes. The phases are reduced to a quadrant in double (as above), the remainder and the
   quadrant narrowed to float; sin/cos (cephes' sinf/cosf polynomials on |r| <= pi/4) and e^x
   (cephes' expf) and the sums then run in float: each sum within ~1e-6 of its largest term.
   Components in groups of eight in both builds (two float vectors or one), summed in one order. */
#define WV_FGROUPS (8 / WV_FLANES)
#if WV_LANES == 4
WV_INLINE WV_TARGET WV_F WV_(fld)(const float *p) { return (WV_F)_mm256_loadu_ps(p); }
WV_INLINE WV_TARGET void WV_(fst)(float *p, WV_F v) { _mm256_storeu_ps(p, (__m256)v); }
WV_INLINE WV_TARGET WV_F WV_(fma)(WV_F a, WV_F b, WV_F c) {
    return (WV_F)_mm256_fmadd_ps((__m256)a, (__m256)b, (__m256)c);
}
/* two double vectors -> one float vector: a's lanes, then b's */
WV_INLINE WV_TARGET WV_F WV_(narrow)(WV_V a, WV_V b) {
    return (WV_F)_mm256_insertf128_ps(_mm256_castps128_ps256(_mm256_cvtpd_ps((__m256d)a)),
                                      _mm256_cvtpd_ps((__m256d)b), 1);
}
#else
WV_INLINE WV_TARGET WV_F WV_(fld)(const float *p) { WV_F v; memcpy(&v, p, sizeof v); return v; }
WV_INLINE WV_TARGET void WV_(fst)(float *p, WV_F v) { memcpy(p, &v, sizeof v); }
WV_INLINE WV_TARGET WV_F WV_(fma)(WV_F a, WV_F b, WV_F c) { return a * b + c; }
WV_INLINE WV_TARGET WV_F WV_(narrow)(WV_V a, WV_V b) {
#if defined(__x86_64__)
    return (WV_F)_mm_movelh_ps(_mm_cvtpd_ps((__m128d)a), _mm_cvtpd_ps((__m128d)b));
#else
    WV_F f;
    for (int l = 0; l < WV_LANES; l++) { f[l] = (float)a[l]; f[l + WV_LANES] = (float)b[l]; }
    return f;
#endif
}
#endif
WV_INLINE WV_TARGET WV_F WV_(fset)(float a) {
    WV_F v;
    for (int l = 0; l < WV_FLANES; l++) v[l] = a;
    return v;
}
WV_INLINE WV_TARGET WV_F WV_(fsel)(WV_FI m, WV_F a, WV_F b) { return (WV_F)(((WV_FI)a & m) | ((WV_FI)b & ~m)); }
#define WV_FK(c) WV_(fset)(c)
/* a group of eight lanes summed: (l + l+4) folded, then (0 + 2) + (1 + 3), as a double */
WV_INLINE WV_TARGET double WV_(fhsum)(const WV_F *g) {
    WV_F t = g[0];
    float u[4];
    for (int m = 1; m < WV_FGROUPS; m++) t += g[m];
#if WV_FLANES == 8
    for (int l = 0; l < 4; l++) u[l] = t[l] + t[l + 4];
#else
    for (int l = 0; l < 4; l++) u[l] = t[l];
#endif
    return (double)((u[0] + u[2]) + (u[1] + u[3]));
}

/* sin and cos of q pi/2 + r, |r| <= pi/4, q in {0, 1, 2, 3} (both float) */
WV_INLINE WV_TARGET void WV_(fsincos_reduced)(WV_F r, WV_F q4, WV_F *s, WV_F *c) {
    WV_F z = r * r;
    WV_F sp = WV_(fma)(r * z, WV_(fma)(z, WV_(fma)(z, WV_FK(-1.9515295891e-4f), WV_FK(8.3321608736e-3f)),
                                       WV_FK(-1.6666654611e-1f)), r);
    WV_F cp = WV_(fma)(z * z, WV_(fma)(z, WV_(fma)(z, WV_FK(2.443315711809948e-5f),
                                                   WV_FK(-1.388731625493765e-3f)),
                                       WV_FK(4.166664568298827e-2f)),
                       WV_(fma)(WV_FK(-0.5f), z, WV_FK(1.0f)));
    WV_FI odd = (q4 == 1.0f) | (q4 == 3.0f);
    WV_F ss = WV_(fsel)(odd, cp, sp), cc = WV_(fsel)(odd, sp, cp);
    *s = WV_(fsel)(q4 >= 2.0f, -ss, ss);
    *c = WV_(fsel)((q4 == 1.0f) | (q4 == 2.0f), -cc, cc);
}

/* the double phase th -> its remainder r (|r| <= pi/4) and quadrant q mod 4, as in sincos */
WV_INLINE WV_TARGET void WV_(quadrant)(WV_V x, WV_V *r, WV_V *q4) {
    WV_V q = WV_(round)(x * 0.63661977236758134308);
    *r = ((x - q * 1.57079632673412561417e+00) - q * 6.07710050630396597660e-11)
         - q * 2.02226624871116645580e-21;
    *q4 = q - 4.0 * WV_(round)(q * 0.25 - 0.375);
}

/* e^x in float for x <= 0, clamped to >= -87 (e^-87 ~ 1.6e-38, the smallest normal float's
   order: e^{-2kh}/e^{kz} stays finite): x = n ln2 + r, cephes' expf polynomial, times 2^n. */
WV_INLINE WV_TARGET WV_F WV_(fexp)(WV_F x) {
    const WV_F big = WV_(fset)(12582912.0f);                    /* 1.5 2^23: rounds to integers */
    x = WV_(fsel)(x < -87.0f, WV_(fset)(-87.0f), x);
    WV_F n = (x * 1.44269504088896341f + big) - big;
    WV_F r = (x - n * 0.693359375f) + n * 2.12194440e-4f;
    WV_F p = WV_(fma)(r, WV_FK(1.9875691500e-4f), WV_FK(1.3981999507e-3f));
    p = WV_(fma)(p, r, WV_FK(8.3334519073e-3f));
    p = WV_(fma)(p, r, WV_FK(4.1665795894e-2f));
    p = WV_(fma)(p, r, WV_FK(1.6666665459e-1f));
    p = WV_(fma)(p, r, WV_FK(5.0000001201e-1f));
    p = WV_(fma)(p, r * r, r + 1.0f);
    WV_F e = n + 8388735.0f;                                   /* low mantissa bits: n + 127 */
    return p * (WV_F)((WV_FI)e << 23);
}

/* One point, single precision: comp the double rows (17, np) (kx, ky used), cf the float rows
   (13, np): a, a w, k, e^{-2kh} and the nine field rows; np a multiple of 8. cw, sw (np,) float. */
WV_TARGET
static void WV_(irregular_surface_pass_f)(double x, double y, const double *comp, const float *cf,
                                          long np, const double *b, float *cw, float *sw,
                                          double *eta0, double *eta0t) {
    const double *kx = comp, *ky = comp + np;
    const float *amp = cf, *aws = cf + np;
    WV_F e[WV_FGROUPS], et[WV_FGROUPS], s, c;
    WV_V big = WV_(set)(0.0), th0, th1, r0, r1, q0, q1;
    long j, i;
    int m;
    for (m = 0; m < WV_FGROUPS; m++) e[m] = et[m] = WV_(fset)(0.0f);
    for (j = 0; j < np; j += 8) {
        for (m = 0; m < WV_FGROUPS; m++) {
            i = j + m * WV_FLANES;
            th0 = WV_(ma)(WV_(ld)(kx + i), WV_K(x), WV_(ma)(WV_(ld)(ky + i), WV_K(y), WV_(ld)(b + i)));
            th1 = WV_(ma)(WV_(ld)(kx + i + WV_LANES), WV_K(x),
                          WV_(ma)(WV_(ld)(ky + i + WV_LANES), WV_K(y), WV_(ld)(b + i + WV_LANES)));
            big = WV_(sel)((th0 > 1e5) | (th0 < -1e5) | (th1 > 1e5) | (th1 < -1e5), WV_(set)(1.0), big);
            WV_(quadrant)(th0, &r0, &q0);
            WV_(quadrant)(th1, &r1, &q1);
            WV_(fsincos_reduced)(WV_(narrow)(r0, r1), WV_(narrow)(q0, q1), &s, &c);
            WV_(fst)(cw + i, c);
            WV_(fst)(sw + i, s);
            e[m] = WV_(fma)(WV_(fld)(amp + i), c, e[m]);
            et[m] = WV_(fma)(WV_(fld)(aws + i), s, et[m]);
        }
    }
    if (WV_(any)(big)) {                        /* far from the origin: libm's full reduction */
        double e1 = 0.0, e2 = 0.0;
        for (j = 0; j < np; j++) {
            double t1 = kx[j] * x + ky[j] * y + b[j];
            cw[j] = (float)cos(t1);
            sw[j] = (float)sin(t1);
            e1 += (double)amp[j] * cw[j];
            e2 += (double)aws[j] * sw[j];
        }
        *eta0 = e1;
        *eta0t = e2;
        return;
    }
    *eta0 = WV_(fhsum)(e);
    *eta0t = WV_(fhsum)(et);
}

WV_TARGET
static void WV_(irregular_field_pass_f)(double zs, const float *cf, long np, const float *cw,
                                        const float *sw, double *out9) {
    const float *kk = cf + 2 * np, *e2h = cf + 3 * np;
    const float *row[9];
    WV_F acc[9][WV_FGROUPS], zf = WV_(fset)((float)zs);
    long j, i;
    int m, g;
    for (m = 0; m < 9; m++) {
        row[m] = cf + (4 + m) * np;
        for (g = 0; g < WV_FGROUPS; g++) acc[m][g] = WV_(fset)(0.0f);
    }
    for (j = 0; j < np; j += 8) {
        for (g = 0; g < WV_FGROUPS; g++) {
            i = j + g * WV_FLANES;
            WV_F e1 = WV_(fexp)(WV_(fld)(kk + i) * zf);
            WV_F e2 = WV_(fld)(e2h + i) / e1;            /* e^{-k(z+2h)}; 0 for the deep ones */
            WV_F ch = e1 + e2, sh = e1 - e2, c = WV_(fld)(cw + i), s = WV_(fld)(sw + i);
            WV_F chc = ch * c, shs = sh * s, shc = sh * c, chs = ch * s;
            acc[0][g] = WV_(fma)(WV_(fld)(row[0] + i), chc, acc[0][g]);
            acc[1][g] = WV_(fma)(WV_(fld)(row[1] + i), chc, acc[1][g]);
            acc[2][g] = WV_(fma)(WV_(fld)(row[2] + i), shs, acc[2][g]);
            acc[3][g] = WV_(fma)(WV_(fld)(row[3] + i), shc, acc[3][g]);
            acc[4][g] = WV_(fma)(WV_(fld)(row[4] + i), shc, acc[4][g]);
            acc[5][g] = WV_(fma)(WV_(fld)(row[5] + i), shc, acc[5][g]);
            acc[6][g] = WV_(fma)(WV_(fld)(row[6] + i), chs, acc[6][g]);
            acc[7][g] = WV_(fma)(WV_(fld)(row[7] + i), chs, acc[7][g]);
            acc[8][g] = WV_(fma)(WV_(fld)(row[8] + i), chs, acc[8][g]);
        }
    }
    for (m = 0; m < 9; m++) out9[m] = WV_(fhsum)(acc[m]);
}

/* for the tests: the float sin/cos (of the double x, reduced in double) and e^x on arrays */
WV_TARGET
static void WV_(fsincos_array)(const double *x, float *s, float *c, long n) {
    WV_V r0, r1, q0, q1;
    WV_F vs, vc;
    double xp[WV_FLANES];
    float sp[WV_FLANES], cp[WV_FLANES];
    for (long j = 0; j < n; j += WV_FLANES) {
        long k = n - j < WV_FLANES ? n - j : WV_FLANES;
        memset(xp, 0, sizeof xp);
        memcpy(xp, x + j, k * sizeof(double));
        WV_(quadrant)(WV_(ld)(xp), &r0, &q0);
        WV_(quadrant)(WV_(ld)(xp + WV_LANES), &r1, &q1);
        WV_(fsincos_reduced)(WV_(narrow)(r0, r1), WV_(narrow)(q0, q1), &vs, &vc);
        WV_(fst)(sp, vs);
        WV_(fst)(cp, vc);
        memcpy(s + j, sp, k * sizeof(float));
        memcpy(c + j, cp, k * sizeof(float));
    }
}

WV_TARGET
static void WV_(fexp_array)(const float *x, float *e, long n) {
    float xp[WV_FLANES], ep[WV_FLANES];
    for (long j = 0; j < n; j += WV_FLANES) {
        long k = n - j < WV_FLANES ? n - j : WV_FLANES;
        memset(xp, 0, sizeof xp);
        memcpy(xp, x + j, k * sizeof(float));
        WV_(fst)(ep, WV_(fexp)(WV_(fld)(xp)));
        memcpy(e + j, ep, k * sizeof(float));
    }
}
#undef WV_FGROUPS
#undef WV_FK

/* Regular wave, WV_LANES points at a time: prm = k, omega, dx, dy, phase, h, r, dr, e1, e1t, e2,
   e2t, a1, a2, inv1 = 1/(1 - e^{-2kh}), inv2 = f2/(1 - e^{-4kh}), e^{-2kh}, cx, cy; P, vel, acc
   (WV_LANES, 3). */
WV_INLINE WV_TARGET void WV_(regular_lanes)(const double *P, double t, const double *prm, int wheeler,
                                  int add, double *vel, double *acc, double *eta) {
    const double k = prm[0], om = prm[1], dx = prm[2], dy = prm[3], ph = prm[4], h = prm[5];
    const double r = prm[6], dr = prm[7], e1 = prm[8], e1t = prm[9], e2 = prm[10], e2t = prm[11];
    const double a1 = prm[12], a2 = prm[13], inv1 = prm[14], inv2 = prm[15], e2kh = prm[16];
    const double kh = k * h;
    WV_V x, y, z, s, c, zs, dzs;
    for (int l = 0; l < WV_LANES; l++) {
        x[l] = P[3 * l];
        y[l] = P[3 * l + 1];
        z[l] = P[3 * l + 2];
    }
    WV_V th = k * (dx * x + dy * y) - om * t + ph;
    WV_(sincos)(th, &s, &c);
    WV_V c2 = c * c - s * s, s2 = 2.0 * s * c;
    WV_V eta0 = e1 * c + e2 * c2, eta0t = e1t * s + e2t * s2;    /* Airy: e2 = e2t = 0 */
    WV_V et = r * eta0;
    z = WV_(sel)(z < -h, WV_(set)(-h), z);                          /* NaN stays NaN */
    if (wheeler) {
        WV_V ett = dr * eta0 + r * eta0t, inv_he = 1.0 / (h + et);
        zs = h * (z + h) * inv_he - h;
        zs = WV_(sel)(zs > 0.0, WV_(set)(0.0), zs);
        dzs = WV_(sel)((z < et) & (z > -h), -(zs + h) * inv_he * ett, WV_(set)(0.0));
    } else {
        zs = WV_(sel)(z > 0.0, WV_(set)(0.0), z);
        dzs = WV_(set)(0.0);
    }
    WV_V q = k * (zs + h);
    WV_V ep = WV_(exp)(q - kh);                                      /* e^{kζ-kh} */
    WV_V em = WV_(sel)(q - kh < -708.0, WV_(set)(0.0), e2kh / ep);   /* e^{-kζ-kh} */
    WV_V C1 = (ep + em) * inv1, S1 = (ep - em) * inv1;
    WV_V ep2 = ep * ep, em2 = em * em;
    WV_V C2 = (ep2 + em2) * inv2, S2 = (ep2 - em2) * inv2;
    WV_V u = a1 * C1 * c + a2 * C2 * c2, w = a1 * S1 * s + a2 * S2 * s2;
    WV_V ut = om * (a1 * C1 * s + 2.0 * a2 * C2 * s2), wt = -om * (a1 * S1 * c + 2.0 * a2 * S2 * c2);
    WV_V uz = k * (a1 * S1 * c + 2.0 * a2 * S2 * c2), wz = k * (a1 * C1 * s + 2.0 * a2 * C2 * s2);
    WV_V du = r * (ut + uz * dzs) + dr * u, dw = r * (wt + wz * dzs) + dr * w;
    WV_V vx = r * u * dx, vy = r * u * dy, vz = r * w;
    for (int l = 0; l < WV_LANES; l++) {
        eta[l] = et[l];
        if (add) {
            vel[3 * l] += vx[l]; vel[3 * l + 1] += vy[l]; vel[3 * l + 2] += vz[l];
        } else {
            vel[3 * l] = prm[17] + vx[l]; vel[3 * l + 1] = prm[18] + vy[l]; vel[3 * l + 2] = vz[l];
        }
        acc[3 * l] = du[l] * dx; acc[3 * l + 1] = du[l] * dy; acc[3 * l + 2] = dw[l];
    }
}

WV_TARGET
static void WV_(regular)(const double *P, long M, double t, const double *prm, int wheeler,
                         int add, double *vel, double *acc, double *eta) {
    long i;
    for (i = 0; i + WV_LANES <= M; i += WV_LANES)
        WV_(regular_lanes)(P + 3 * i, t, prm, wheeler, add, vel + 3 * i, acc + 3 * i, eta + i);
    if (i < M) {            /* the last points, the last one repeated in the spare lanes */
        double pl[3 * WV_LANES], vl[3 * WV_LANES], al[3 * WV_LANES], el[WV_LANES];
        long n = M - i;
        for (long l = 0; l < WV_LANES; l++) {
            long src = i + (l < n ? l : n - 1);
            for (int m = 0; m < 3; m++) {
                pl[3 * l + m] = P[3 * src + m];
                vl[3 * l + m] = vel[3 * src + m];
            }
        }
        WV_(regular_lanes)(pl, t, prm, wheeler, add, vl, al, el);
        for (long l = 0; l < n && l < WV_LANES; l++) {
            for (int m = 0; m < 3; m++) {
                vel[3 * (i + l) + m] = vl[3 * l + m];
                acc[3 * (i + l) + m] = al[3 * l + m];
            }
            eta[i + l] = el[l];
        }
    }
}

/* for the tests: sin/cos and exp on arrays of any length (the last values in a zero-padded
   vector) */
WV_TARGET
static void WV_(sincos_array)(const double *x, double *s, double *c, long n) {
    WV_V vs, vc;
    long j;
    for (j = 0; j + WV_LANES <= n; j += WV_LANES) {
        WV_(sincos)(WV_(ld)(x + j), &vs, &vc);
        WV_(st)(s + j, vs);
        WV_(st)(c + j, vc);
    }
    if (j < n) {
        double xp[WV_LANES] = {0.0}, sp[WV_LANES], cp[WV_LANES];
        memcpy(xp, x + j, (n - j) * sizeof(double));
        WV_(sincos)(WV_(ld)(xp), &vs, &vc);
        WV_(st)(sp, vs);
        WV_(st)(cp, vc);
        memcpy(s + j, sp, (n - j) * sizeof(double));
        memcpy(c + j, cp, (n - j) * sizeof(double));
    }
}

WV_TARGET
static void WV_(exp_array)(const double *x, double *e, long n) {
    long j;
    for (j = 0; j + WV_LANES <= n; j += WV_LANES) WV_(st)(e + j, WV_(exp)(WV_(ld)(x + j)));
    if (j < n) {
        double xp[WV_LANES] = {0.0}, ep[WV_LANES];
        memcpy(xp, x + j, (n - j) * sizeof(double));
        WV_(st)(ep, WV_(exp)(WV_(ld)(xp)));
        memcpy(e + j, ep, (n - j) * sizeof(double));
    }
}

#undef WV_GROUPS
