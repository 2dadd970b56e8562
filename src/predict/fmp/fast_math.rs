//! Branch-free approximations of exp, sigmoid, tanh and softplus for the
//! native inference path, written so that loops over them vectorise.
//!
//! Why: libm's scalar `expf`/`tanhf`/`log1pf` took about half of an N = 64
//! prediction at the shipped size (perf: 29% expm1f, 8% tanhf, 6% log1pf,
//! 5% expf), more than the matrix products. The polynomials are the
//! Cephes single-precision minimax ones (expf, logf); their error is a few
//! units in the last place of an f32 (the unit tests bound it), far below
//! what the predictions resolve. No fused multiply-add is used, so the
//! results are the same whatever SIMD width the loops compile to.

const LOG2_E: f32 = std::f32::consts::LOG2_E;
/// ln 2 split in a part exact in f32 and the rest (Cephes).
const LN2_HI: f32 = 0.693_359_4;
const LN2_LO: f32 = -2.121_944_4e-4;
/// 1.5 × 2²³: adding it rounds an f32 of magnitude below 2²² to an integer.
const ROUND_MAGIC: f32 = 12_582_912.0;

/// e^x, relative error below 2e-7 for x in [−87, 88] (clamped outside).
#[inline(always)]
pub fn exp(x: f32) -> f32 {
    let x = x.clamp(-87.0, 88.0);
    let t = x * LOG2_E + ROUND_MAGIC;
    let n = t - ROUND_MAGIC;
    // The integer n sits in the low mantissa bits of t.
    let ni = (t.to_bits() as i32).wrapping_sub(ROUND_MAGIC.to_bits() as i32);
    let r = x - n * LN2_HI - n * LN2_LO;
    let z = r * r;
    let p = (((((1.987_569_1e-4 * r + 1.398_199_9e-3) * r + 8.333_452e-3) * r + 4.166_579_6e-2)
        * r
        + 1.666_666_5e-1)
        * r
        + 5e-1)
        * z
        + r
        + 1.0;
    f32::from_bits((p.to_bits() as i32).wrapping_add(ni << 23) as u32)
}

/// ln(x) for finite x > 0 (normal numbers), absolute error below 2e-7 near 1.
#[inline(always)]
pub fn ln(x: f32) -> f32 {
    let bits = x.to_bits() as i32;
    // x = m · 2^e with m in [√½, √2).
    let mut e = ((bits >> 23) & 0xff) - 126;
    let mut m = f32::from_bits(((bits & 0x007f_ffff) | 0x3f00_0000) as u32); // [0.5, 1)
    let small = m < std::f32::consts::FRAC_1_SQRT_2;
    e -= small as i32;
    m = if small { m + m } else { m } - 1.0;
    let z = m * m;
    let p = ((((((((7.037_683_6e-2 * m - 1.151_461e-1) * m + 1.167_699_9e-1) * m
        - 1.242_014_1e-1)
        * m
        + 1.424_932_3e-1)
        * m
        - 1.666_805_8e-1)
        * m
        + 2.000_071_5e-1)
        * m
        - 2.499_999_4e-1)
        * m
        + 3.333_333e-1)
        * m
        * z;
    let ef = e as f32;
    p + ef * LN2_LO - 0.5 * z + m + ef * LN2_HI
}

/// The logistic function 1 / (1 + e^−x).
#[inline(always)]
pub fn sigmoid(x: f32) -> f32 {
    1.0 / (1.0 + exp(-x))
}

/// tanh x, absolute error below 3e-7.
#[inline(always)]
pub fn tanh(x: f32) -> f32 {
    1.0 - 2.0 / (exp(2.0 * x) + 1.0)
}

/// softplus x = ln(1 + e^x), computed as max(x, 0) + ln(1 + e^−|x|).
#[inline(always)]
pub fn softplus(x: f32) -> f32 {
    x.max(0.0) + ln(1.0 + exp(-x.abs()))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn grid(lo: f32, hi: f32, n: usize) -> impl Iterator<Item = f32> {
        (0..=n).map(move |k| lo + (hi - lo) * k as f32 / n as f32)
    }

    #[test]
    fn exp_matches_std_to_a_few_ulps() {
        for x in grid(-80.0, 80.0, 200_001) {
            let (got, want) = (exp(x) as f64, (x as f64).exp());
            assert!(
                ((got - want) / want).abs() < 2e-7,
                "exp({x}) = {got}, want {want}"
            );
        }
        assert_eq!(exp(0.0), 1.0);
        assert!(exp(-1000.0) >= 0.0 && exp(-1000.0) < 1e-37);
        assert!(exp(1000.0).is_finite());
    }

    #[test]
    fn ln_matches_std() {
        for x in grid(1e-6, 4.0, 200_001).chain(grid(4.0, 1e6, 10_000)) {
            let (got, want) = (ln(x) as f64, (x as f64).ln());
            assert!(
                (got - want).abs() < 2e-7 * want.abs().max(1.0),
                "ln({x}) = {got}, want {want}"
            );
        }
    }

    #[test]
    fn sigmoid_tanh_and_softplus_match_std() {
        for x in grid(-30.0, 30.0, 600_001) {
            let xd = x as f64;
            let s = 1.0 / (1.0 + (-xd).exp());
            assert!((sigmoid(x) as f64 - s).abs() < 2e-7, "sigmoid({x})");
            assert!((tanh(x) as f64 - xd.tanh()).abs() < 3e-7, "tanh({x})");
            let sp = xd.max(0.0) + (-xd.abs()).exp().ln_1p();
            assert!(
                (softplus(x) as f64 - sp).abs() < 3e-7 * sp.max(1.0),
                "softplus({x}) = {}, want {sp}",
                softplus(x)
            );
        }
        assert_eq!(tanh(0.0), 0.0);
        assert_eq!(sigmoid(0.0), 0.5);
    }
}
