//! `exp` for the softmaxes (spatial softmax, attention) in plain f32 arithmetic that the
//! compiler vectorises: libm's `expf` is a scalar call per value, and a map of 16 pixels or a
//! row of 17 keys spent most of its softmax there.

/// e^x for x at most 0 (a softmax's values less their maximum), within 2 ulp of libm's `expf`
/// (tested) and exactly 1 at 0; below -87.3, where e^x is not a normal f32 any more, 0.
///
/// Cephes' `expf`: x = n ln 2 + r with n the nearest integer to x / ln 2 and |r| <= ln 2 / 2
/// (ln 2 in two parts, so r is exact), e^r by its degree-6 Taylor-like polynomial, and 2^n put
/// into the exponent bits.
#[inline(always)]
pub(crate) fn exp_nonpositive(x: f32) -> f32 {
    const LOWEST: f32 = -87.3;
    const LOG2_E: f32 = std::f32::consts::LOG2_E;
    const LN2_HI: f32 = 0.693_359_4;
    const LN2_LO: f32 = -2.121_944_4e-4;
    // 1.5 * 2^23: adding and subtracting it rounds to the nearest integer, in two additions
    const ROUND: f32 = 12_582_912.0;
    #[allow(clippy::excessive_precision)]
    const P: [f32; 6] = [
        1.987_569_15e-4,
        1.398_199_950_7e-3,
        8.333_451_907_3e-3,
        4.166_579_589_4e-2,
        1.666_666_545_9e-1,
        5.000_000_120_1e-1,
    ];
    let clamped = x.clamp(LOWEST, 0.0);
    let n = (clamped * LOG2_E + ROUND) - ROUND;
    let r = (clamped - n * LN2_HI) - n * LN2_LO;
    let mut p = P[0];
    for &c in &P[1..] {
        p = p * r + c;
    }
    let e_r = p * r * r + r + 1.0;
    // n is in [-126, 0]: 2^n is a normal f32
    let two_to_n = f32::from_bits(((n as i32 + 127) as u32) << 23);
    if x < LOWEST { 0.0 } else { e_r * two_to_n }
}

#[cfg(test)]
mod tests {
    use super::exp_nonpositive;

    /// The distance between two finite, non-negative f32 in units in the last place.
    fn ulps(a: f32, b: f32) -> u32 {
        a.to_bits().abs_diff(b.to_bits())
    }

    #[test]
    fn agrees_with_libm_within_two_ulp_from_the_lowest_normal_result_to_zero() {
        let mut worst = 0;
        for i in 0..=873_000 {
            let x = -(i as f32) * 1e-4;
            worst = worst.max(ulps(exp_nonpositive(x), x.exp()));
        }
        assert!(worst <= 2, "{worst} ulp");
        assert_eq!(exp_nonpositive(0.0), 1.0);
        assert_eq!(exp_nonpositive(-0.0), 1.0);
    }

    #[test]
    fn vanishes_below_the_normal_range_and_on_minus_infinity() {
        assert_eq!(exp_nonpositive(-87.31), 0.0);
        assert_eq!(exp_nonpositive(-1e6), 0.0);
        assert_eq!(exp_nonpositive(f32::NEG_INFINITY), 0.0);
    }
}
