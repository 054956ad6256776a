//! `(sin x, cos x)` of the joint angles of forward kinematics, two angles at a time.
//!
//! Forward kinematics needs the sine and cosine of every revolute joint's angle, and the
//! angles are known before the pass over the chain starts: [`sin_cos_into`] computes them
//! all first, two per SSE2 instruction on x86-64 (part of the baseline target, no
//! `target-cpu` needed), where one call of the `libm` crate's `sincos` per joint took a
//! quarter of the Jacobian's time on an Intel Xeon (perf).
//!
//! The method, the same in each lane and in the scalar [`sin_cos`]: for `|x| < 1024` one
//! Cody–Waite reduction by `π/2` (a 33-bit head, so `k·P1` and `x − k·P1` are exact, and a
//! tail `P1T` whose rounding the reduced argument carries as `y0 + y1`), then odd and even
//! polynomials on `[−π/4, π/4]` (near-minimax fits, relative error below 0.1 ulp, made for
//! this crate with mpmath's `chebyfit`) and the quadrant's swap and signs without
//! branches. The cases the short reduction cannot do exactly (`|x| ≥ 1024`, a reduced
//! argument below `2⁻²⁰`, where head and tail lose digits to cancellation, and non-finite
//! `x`) go to the `libm` crate's `sincos` (NaN for both at a non-finite `x`, as the C
//! library). Error below one ulp, tested against the C library; the lanes are bit for bit
//! the scalar function (the same operations in the same order, written once, generic over
//! the lane type).

use std::ops::{Add, Mul, Sub};

/// `π/2` to its first 33 bits (`k · PIO2_HEAD` is exact for `|k| < 2²⁰`).
const PIO2_HEAD: f64 = f64::from_bits(0x3ff9_21fb_5440_0000);
/// `π/2 − PIO2_HEAD` rounded (error 3.5e-27).
const PIO2_TAIL: f64 = 6.077100506506192e-11;
const INV_FRAC_PI_2: f64 = std::f64::consts::FRAC_2_PI;
/// `1.5 · 2⁵²`: `(y + TO_INT) − TO_INT` rounds `y` to an integer (no rounding instruction
/// in baseline x86-64), and the low bits of `y + TO_INT` are that integer's.
const TO_INT: f64 = 1.5 / f64::EPSILON;
/// Below this reduced argument the reduction is left to `libm` (also every `|x| < 2⁻²⁰`).
const REDUCED_MIN: f64 = 1.0 / (1u64 << 20) as f64;
/// From here on the reduction is left to `libm`.
const REDUCED_MAX: f64 = 1024.0;

/// What the kernels need of a lane type: `f64` itself, or two of them in one register.
trait Lane: Copy + Add<Output = Self> + Sub<Output = Self> + Mul<Output = Self> {
    fn splat(x: f64) -> Self;
}

impl Lane for f64 {
    #[inline(always)]
    fn splat(x: f64) -> Self {
        x
    }
}

/// The reduction of `x`: `(x · 2/π + TO_INT, y0, y1)` with `k` = the first minus `TO_INT`
/// and `x = k π/2 + y0 + y1`.
#[inline(always)]
fn reduce<T: Lane>(x: T) -> (T, T, T) {
    let t = x * T::splat(INV_FRAC_PI_2) + T::splat(TO_INT);
    let k = t - T::splat(TO_INT);
    let r = x - k * T::splat(PIO2_HEAD);
    let w = k * T::splat(PIO2_TAIL);
    let y0 = r - w;
    let y1 = (r - y0) - w;
    (t, y0, y1)
}

/// `sin(x + y)` for `|x| ≤ π/4` and a tail `|y| ≤ ulp(x)`: `x + x³ P(x²)`, the tail to first
/// order (`cos x ≈ 1 − x²/2`).
#[inline(always)]
fn sin_kernel<T: Lane>(x: T, y: T) -> T {
    const S: [f64; 6] = [
        -0.16666666666666666,
        0.008333333333330948,
        -0.00019841269836758574,
        2.755731610255244e-06,
        -2.5051131845003624e-08,
        1.5918129294866608e-10,
    ];
    let s = T::splat;
    let z = x * x;
    let w = z * z;
    // P(z) − S0 over z, in two halves for independent chains
    let r = s(S[1]) + z * (s(S[2]) + z * s(S[3])) + z * w * (s(S[4]) + z * s(S[5]));
    let v = z * x;
    // x + v (S0 + z r) + y (1 − z/2)
    x + (v * (s(S[0]) + z * r) + y * (s(1.0) - s(0.5) * z))
}

/// `cos(x + y)` for `|x| ≤ π/4` and a tail `|y| ≤ ulp(x)`: `1 − x²/2 + x⁴ Q(x²)`, with
/// `1 − x²/2`'s rounding error carried (`(1 − h) − hz`, exact), the tail to first order
/// (`−y sin x ≈ −x y`).
#[inline(always)]
fn cos_kernel<T: Lane>(x: T, y: T) -> T {
    const C: [f64; 6] = [
        0.041666666666666664,
        -0.0013888888888887398,
        2.480158729876569e-05,
        -2.7557317271729793e-07,
        2.08761462684032e-09,
        -1.1382632425521717e-11,
    ];
    let s = T::splat;
    let z = x * x;
    let w = z * z;
    let q = s(C[0]) + z * (s(C[1]) + z * s(C[2])) + w * z * (s(C[3]) + z * (s(C[4]) + z * s(C[5])));
    let hz = s(0.5) * z;
    let h = s(1.0) - hz;
    h + (((s(1.0) - h) - hz) + (w * q - x * y))
}

/// `(sin x, cos x)`, error below one ulp (see the module's notes).
#[inline]
pub(crate) fn sin_cos(x: f64) -> (f64, f64) {
    let (t, y0, y1) = reduce(x);
    if !(x.abs() < REDUCED_MAX && y0.abs() >= REDUCED_MIN) {
        return libm::sincos(x);
    }
    let (s, c) = (sin_kernel(y0, y1), cos_kernel(y0, y1));
    // quadrant k mod 4 (the low bits of t): 0 (s, c), 1 (c, −s), 2 (−s, −c), 3 (−c, s)
    let quadrant = t.to_bits();
    let (s, c) = if quadrant & 1 == 0 { (s, c) } else { (c, s) };
    let sign_s = (quadrant & 2) << 62;
    let sign_c = (quadrant.wrapping_add(1) & 2) << 62;
    (
        f64::from_bits(s.to_bits() ^ sign_s),
        f64::from_bits(c.to_bits() ^ sign_c),
    )
}

/// `out[i] = (sin xs[i], cos xs[i])`, each bit for bit [`sin_cos`]`(xs[i])`, two at a time.
/// `out` is at least as long as `xs`.
#[inline]
pub(crate) fn sin_cos_into(xs: &[f64], out: &mut [(f64, f64)]) {
    let out = &mut out[..xs.len()];
    let mut pairs = xs.chunks_exact(2);
    let mut outs = out.chunks_exact_mut(2);
    for (x, o) in (&mut pairs).zip(&mut outs) {
        let [a, b] = sin_cos_2([x[0], x[1]]);
        o[0] = a;
        o[1] = b;
    }
    if let ([x], [o]) = (pairs.remainder(), outs.into_remainder()) {
        *o = sin_cos(*x);
    }
}

#[cfg(target_arch = "x86_64")]
mod lanes {
    use std::arch::x86_64::*;
    use std::ops::{Add, Mul, Sub};

    use super::Lane;

    /// Two `f64` in one SSE2 register.
    #[derive(Clone, Copy)]
    pub(super) struct F2(pub(super) __m128d);

    /// `impl $op for F2` by the SSE2 instruction `$intrinsic`.
    macro_rules! lane_op {
        ($($op:ident $method:ident $intrinsic:ident),*) => {$(
            impl $op for F2 {
                type Output = F2;
                #[inline(always)]
                fn $method(self, o: F2) -> F2 {
                    // SAFETY: SSE2 is part of the x86-64 baseline
                    F2(unsafe { $intrinsic(self.0, o.0) })
                }
            }
        )*};
    }
    lane_op!(Add add _mm_add_pd, Sub sub _mm_sub_pd, Mul mul _mm_mul_pd);
    impl Lane for F2 {
        #[inline(always)]
        fn splat(x: f64) -> F2 {
            // SAFETY: SSE2 is part of the x86-64 baseline
            F2(unsafe { _mm_set1_pd(x) })
        }
    }

    /// [`super::sin_cos`] of both lanes (the `libm` cases lane by lane).
    #[inline(always)]
    pub(super) fn sin_cos_2(x: [f64; 2]) -> [(f64, f64); 2] {
        use super::{REDUCED_MAX, REDUCED_MIN, cos_kernel, reduce, sin_cos, sin_kernel};
        // SAFETY: SSE2 only (x86-64 baseline); loads and stores of local arrays
        unsafe {
            let xv = F2(_mm_loadu_pd(x.as_ptr()));
            let (t, y0, y1) = reduce(xv);
            let sign = _mm_set1_pd(-0.0);
            let ok = _mm_and_pd(
                _mm_cmplt_pd(_mm_andnot_pd(sign, xv.0), _mm_set1_pd(REDUCED_MAX)),
                _mm_cmpge_pd(_mm_andnot_pd(sign, y0.0), _mm_set1_pd(REDUCED_MIN)),
            );
            let (s, c) = (sin_kernel(y0, y1), cos_kernel(y0, y1));
            // quadrant bits of t; odd: all ones in the lane (bit 0 to bit 31 of the low
            // dword, copied to both dwords, arithmetic shift)
            let quadrant = _mm_castpd_si128(t.0);
            let odd = _mm_srai_epi32::<31>(_mm_shuffle_epi32::<0b1010_0000>(_mm_slli_epi32::<31>(
                quadrant,
            )));
            let odd = _mm_castsi128_pd(odd);
            let (s, c) = (
                _mm_or_pd(_mm_and_pd(odd, c.0), _mm_andnot_pd(odd, s.0)),
                _mm_or_pd(_mm_and_pd(odd, s.0), _mm_andnot_pd(odd, c.0)),
            );
            let two = _mm_set1_epi64x(2);
            let sign_s = _mm_slli_epi64::<62>(_mm_and_si128(quadrant, two));
            let sign_c = _mm_slli_epi64::<62>(_mm_and_si128(
                _mm_add_epi64(quadrant, _mm_set1_epi64x(1)),
                two,
            ));
            let s = _mm_xor_pd(s, _mm_castsi128_pd(sign_s));
            let c = _mm_xor_pd(c, _mm_castsi128_pd(sign_c));
            let (mut ss, mut cc) = ([0.0; 2], [0.0; 2]);
            _mm_storeu_pd(ss.as_mut_ptr(), s);
            _mm_storeu_pd(cc.as_mut_ptr(), c);
            let mut out = [(ss[0], cc[0]), (ss[1], cc[1])];
            let mask = _mm_movemask_pd(ok);
            if mask != 0b11 {
                for (i, o) in out.iter_mut().enumerate() {
                    if mask & (1 << i) == 0 {
                        *o = sin_cos(x[i]);
                    }
                }
            }
            out
        }
    }
}

#[cfg(not(target_arch = "x86_64"))]
mod lanes {
    /// [`super::sin_cos`] of both lanes.
    #[inline(always)]
    pub(super) fn sin_cos_2(x: [f64; 2]) -> [(f64, f64); 2] {
        [super::sin_cos(x[0]), super::sin_cos(x[1])]
    }
}

use lanes::sin_cos_2;

#[cfg(test)]
mod tests {
    use super::*;

    /// Angles that exercise the reduction: special values, multiples of π/2 (the
    /// cancellation of the reduction) and their neighbours, and random angles up to 4000.
    fn angles() -> Vec<f64> {
        let mut xs: Vec<f64> = vec![
            0.0,
            -0.0,
            1e-300,
            1e-9,
            0.3,
            std::f64::consts::FRAC_PI_4,
            std::f64::consts::FRAC_PI_2,
            std::f64::consts::PI,
            3.0 * std::f64::consts::FRAC_PI_2,
            2.0 * std::f64::consts::PI,
            1e3,
            REDUCED_MAX,
            999_999.0,
            1e6,
            1e7,
            1e300,
        ];
        for k in 1..2000 {
            let m = k as f64 * std::f64::consts::FRAC_PI_2;
            xs.extend([
                m,
                f64::from_bits(m.to_bits() + 1),
                f64::from_bits(m.to_bits() - 1),
            ]);
        }
        let mut u: u64 = 0x2545_f491_4f6c_dd1d;
        for _ in 0..200_000 {
            u ^= u << 13;
            u ^= u >> 7;
            u ^= u << 17;
            let unit = (u >> 11) as f64 / (1u64 << 53) as f64;
            xs.push((unit * 2.0 - 1.0) * [4.0, 40.0, 4000.0][(u % 3) as usize]);
        }
        let negated: Vec<f64> = xs.iter().map(|x| -x).collect();
        xs.extend(negated);
        xs
    }

    #[test]
    fn sin_cos_is_within_one_ulp_of_the_c_library() {
        // ulps between a and b (same sign or both tiny)
        let ulps = |a: f64, b: f64| {
            if a == b {
                return 0.0;
            }
            (a - b).abs() / (f64::EPSILON * a.abs().max(b.abs()).max(f64::MIN_POSITIVE))
        };
        let xs = angles();
        let mut worst = 0.0f64;
        // results not bit for bit the C library's (which rounds correctly almost always)
        let mut differ = 0usize;
        for &x in &xs {
            let (s, c) = sin_cos(x);
            let (s0, c0) = x.sin_cos();
            // absolute error in ulps of 1 near the zeros, relative elsewhere
            let es = ulps(s, s0).min((s - s0).abs() / f64::EPSILON);
            let ec = ulps(c, c0).min((c - c0).abs() / f64::EPSILON);
            worst = worst.max(es).max(ec);
            differ += usize::from(s != s0) + usize::from(c != c0);
            assert!(
                es <= 1.0 && ec <= 1.0,
                "x = {x:e}: ({s:e}, {c:e}) vs ({s0:e}, {c0:e})"
            );
            // the signs of zero
            if x == 0.0 {
                assert_eq!(s.to_bits(), x.to_bits());
            }
        }
        assert!(worst > 0.0, "compares something");
        // measured: 3.2 % (the `libm` crate's sincos: 3.1 %; a reduction without the
        // reduced argument's tail y1: 11 %)
        let results = 2 * xs.len();
        assert!(
            differ * 25 < results,
            "{differ} of {results} results differ from the C library's"
        );
        for x in [f64::NAN, f64::INFINITY, f64::NEG_INFINITY] {
            let (s, c) = sin_cos(x);
            assert!(s.is_nan() && c.is_nan());
        }
    }

    #[test]
    fn two_at_a_time_is_bit_for_bit_one_at_a_time() {
        // every angle in both lanes, beside a fast-path angle and beside a libm one
        // (|x| ≥ 1024, non-finite, tiny), in slices of odd and even length
        let mut xs = angles();
        xs.extend([f64::NAN, f64::INFINITY, -f64::INFINITY, 2e-21, -3e-300]);
        let bits = |(s, c): (f64, f64)| (s.to_bits(), c.to_bits());
        for partner in [0.7, 5000.0, f64::NAN, 1e-12] {
            for &x in &xs {
                for input in [[x, partner], [partner, x]] {
                    let mut out = [(0.0, 0.0); 2];
                    sin_cos_into(&input, &mut out);
                    for (o, &x) in out.iter().zip(&input) {
                        assert_eq!(bits(*o), bits(sin_cos(x)), "x = {x:e} beside {input:?}");
                    }
                }
            }
        }
        for len in [0, 1, 2, 3, 6, 7] {
            let input = &xs[100..100 + len];
            let mut out = vec![(0.0, 0.0); len + 1];
            sin_cos_into(input, &mut out);
            for (o, &x) in out.iter().zip(input) {
                assert_eq!(bits(*o), bits(sin_cos(x)));
            }
            // nothing past xs.len() written
            assert_eq!(out[len], (0.0, 0.0));
        }
    }
}
