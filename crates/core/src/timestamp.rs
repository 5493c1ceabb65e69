//! Timestamps as integer nanoseconds, read from their decimal text and never through a
//! float, so that gaps that are equal in the files are equal in the pipeline whatever the
//! clock's offset or unit.
//!
//! - [`Decimal`]: a number exactly as written (`1305031102.175304`,
//!   `1403715572212143104.000000`, `1.403715572212143183e+09`).
//! - [`Nanos`]: a timestamp or a duration in nanoseconds (`i64`), within
//!   [`Nanos::LIMIT`] of 0 so that every difference of two timestamps fits too.
//! - [`TimeUnit`]: the unit of a file's timestamps, detected or given.

use std::fmt;
use std::str::FromStr;

/// Nanoseconds in a second.
pub const NANOS_PER_SECOND: i64 = 1_000_000_000;

/// Timestamps above this many units are nanoseconds: no plausible seconds value is that
/// large (1e10 s after 1970 is the year 2286), written as a power of ten.
pub const NANOSECOND_THRESHOLD_POW10: u32 = 10;

/// A timestamp or a duration in integer nanoseconds.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash, Default)]
pub struct Nanos(pub i64);

impl Nanos {
    /// Zero.
    pub const ZERO: Nanos = Nanos(0);
    /// The largest magnitude of a timestamp (4e9 s, about 126 years): the difference of
    /// any two timestamps then fits in an `i64` too, with room to spare.
    pub const LIMIT: i64 = 4_000_000_000 * NANOS_PER_SECOND;

    /// Whole seconds.
    pub const fn from_seconds(s: i64) -> Nanos {
        Nanos(s * NANOS_PER_SECOND)
    }

    /// Whole milliseconds.
    pub const fn from_millis(ms: i64) -> Nanos {
        Nanos(ms * 1_000_000)
    }

    /// The exact value of a float of seconds, rounded to the nearest nanosecond (half to
    /// even); `None` when it is not finite or beyond [`Nanos::LIMIT`].
    pub fn from_seconds_f64(x: f64) -> Option<Nanos> {
        round_f64_scaled(x, NANOS_PER_SECOND as u128, Nanos::LIMIT).map(Nanos)
    }

    /// The same for a duration or a threshold, which may be as long as any `i64` of
    /// nanoseconds (a gap between two timestamps reaches twice [`Nanos::LIMIT`]).
    pub fn duration_from_seconds_f64(x: f64) -> Option<Nanos> {
        round_f64_scaled(x, NANOS_PER_SECOND as u128, i64::MAX).map(Nanos)
    }

    /// The exact value of a float in `unit`, rounded to the nearest nanosecond.
    pub fn from_f64(x: f64, unit: TimeUnit) -> Option<Nanos> {
        round_f64_scaled(x, 10u128.pow(unit.nanos_exponent()), Nanos::LIMIT).map(Nanos)
    }

    /// The nearest `f64` number of seconds (the exact decimal, correctly rounded).
    pub fn seconds(self) -> f64 {
        if self.0.unsigned_abs() < 1 << 53 {
            // Both operands are exact, and IEEE division rounds correctly.
            self.0 as f64 / NANOS_PER_SECOND as f64
        } else {
            self.to_string().parse().expect("a decimal number")
        }
    }

    /// `|self - other|`.
    pub fn abs_diff(self, other: Nanos) -> Nanos {
        Nanos((self.0 - other.0).abs())
    }
}

impl std::ops::Sub for Nanos {
    type Output = Nanos;
    fn sub(self, other: Nanos) -> Nanos {
        Nanos(self.0 - other.0)
    }
}

impl std::ops::Add for Nanos {
    type Output = Nanos;
    fn add(self, other: Nanos) -> Nanos {
        Nanos(self.0 + other.0)
    }
}

/// Seconds, exactly: `36.2895`, `2`, `-0.5`, `1403715572.212143183`.
impl fmt::Display for Nanos {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let sign = if self.0 < 0 { "-" } else { "" };
        let abs = self.0.unsigned_abs();
        let (whole, frac) = (abs / 1_000_000_000, abs % 1_000_000_000);
        if frac == 0 {
            write!(f, "{sign}{whole}")
        } else {
            let digits = format!("{frac:09}");
            write!(f, "{sign}{whole}.{}", digits.trim_end_matches('0'))
        }
    }
}

/// `|x| * scale` exactly (x a float), rounded half to even, with x's sign; `None` when not
/// finite or beyond `limit`.
fn round_f64_scaled(x: f64, scale: u128, limit: i64) -> Option<i64> {
    if !x.is_finite() {
        return None;
    }
    let bits = x.to_bits();
    let exponent = ((bits >> 52) & 0x7ff) as i32;
    let fraction = bits & ((1 << 52) - 1);
    // x = mantissa * 2^shift
    let (mantissa, shift) = if exponent == 0 {
        (fraction, -1074)
    } else {
        (fraction | (1 << 52), exponent - 1075)
    };
    let product = u128::from(mantissa) * scale;
    let magnitude = if shift >= 0 {
        if product != 0 && product.leading_zeros() < shift as u32 {
            return None; // bits would be shifted out
        }
        product << shift
    } else {
        let k = (-shift) as u32;
        if k >= 127 {
            0
        } else {
            let q = product >> k;
            let r = product & ((1u128 << k) - 1);
            let half = 1u128 << (k - 1);
            if r > half || (r == half && q & 1 == 1) {
                q + 1
            } else {
                q
            }
        }
    };
    signed_within_limit(x < 0.0, magnitude, limit)
}

fn signed_within_limit(negative: bool, magnitude: u128, limit: i64) -> Option<i64> {
    if magnitude > limit as u128 {
        return None;
    }
    let v = magnitude as i64;
    Some(if negative { -v } else { v })
}

/// The unit of the timestamps of a file.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub enum TimeUnit {
    /// Seconds.
    Seconds,
    /// Microseconds (NCLT's `utime`).
    Microseconds,
    /// Nanoseconds.
    Nanoseconds,
}

impl TimeUnit {
    /// The unit of a set of timestamps as written: nanoseconds when any exceeds 1e10,
    /// else seconds.
    pub fn detect<'a>(values: impl IntoIterator<Item = &'a Decimal>) -> TimeUnit {
        if values
            .into_iter()
            .any(|v| v.exceeds_pow10(NANOSECOND_THRESHOLD_POW10))
        {
            TimeUnit::Nanoseconds
        } else {
            TimeUnit::Seconds
        }
    }

    /// The unit of float timestamps (an `.npz` array): nanoseconds when any exceeds 1e10.
    pub fn detect_f64(values: &[f64]) -> TimeUnit {
        let threshold = 10f64.powi(NANOSECOND_THRESHOLD_POW10 as i32);
        if values.iter().any(|v| v.abs() > threshold) {
            TimeUnit::Nanoseconds
        } else {
            TimeUnit::Seconds
        }
    }

    /// `k` such that one unit is `10^k` nanoseconds.
    pub fn nanos_exponent(self) -> u32 {
        match self {
            TimeUnit::Seconds => 9,
            TimeUnit::Microseconds => 3,
            TimeUnit::Nanoseconds => 0,
        }
    }

    /// The unit's symbol.
    pub fn symbol(self) -> &'static str {
        match self {
            TimeUnit::Seconds => "s",
            TimeUnit::Microseconds => "us",
            TimeUnit::Nanoseconds => "ns",
        }
    }
}

impl FromStr for TimeUnit {
    type Err = crate::error::Error;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        match s {
            "s" | "sec" | "seconds" => Ok(TimeUnit::Seconds),
            "ns" | "nanoseconds" => Ok(TimeUnit::Nanoseconds),
            _ => Err(crate::error::Error::Value(format!(
                "unknown time unit {s:?}: expected s or ns"
            ))),
        }
    }
}

/// The most significant digits a [`Decimal`] keeps (all of them fit in a `u128`).
const MAX_DIGITS: u32 = 38;

/// A finite decimal number exactly as written: `digits * 10^exponent`, with its sign, and
/// whether digits beyond the `MAX_DIGITS` kept were non-zero (which only matters for
/// rounding a tie).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Decimal {
    negative: bool,
    digits: u128,
    exponent: i32,
    sticky: bool,
}

impl Decimal {
    /// Parses `[+-]digits[.digits][(e|E)[+-]digits]` (at least one digit before the
    /// exponent); `None` for anything else, NaN and infinities included.
    pub fn parse(text: &str) -> Option<Decimal> {
        let bytes = text.as_bytes();
        let (negative, mut i) = match bytes.first()? {
            b'-' => (true, 1),
            b'+' => (false, 1),
            _ => (false, 0),
        };
        let mut d = Decimal {
            negative,
            digits: 0,
            exponent: 0,
            sticky: false,
        };
        let (mut kept, mut seen, mut point) = (0u32, false, false);
        while i < bytes.len() {
            match bytes[i] {
                b'0'..=b'9' => {
                    seen = true;
                    let v = u128::from(bytes[i] - b'0');
                    if kept < MAX_DIGITS {
                        if d.digits > 0 || v > 0 {
                            kept += 1;
                        }
                        d.digits = d.digits * 10 + v;
                        d.exponent -= i32::from(point);
                    } else {
                        d.sticky |= v > 0;
                        d.exponent += i32::from(!point);
                    }
                }
                b'.' if !point => point = true,
                _ => break,
            }
            i += 1;
        }
        if !seen {
            return None;
        }
        if i < bytes.len() {
            if !matches!(bytes[i], b'e' | b'E') {
                return None;
            }
            let e: i64 = exponent_value(&text[i + 1..])?;
            d.exponent = (i64::from(d.exponent) + e).clamp(-100_000, 100_000) as i32;
        }
        Some(d)
    }

    /// Whether `|value| > 10^p`.
    pub fn exceeds_pow10(&self, p: u32) -> bool {
        if self.digits == 0 {
            return false;
        }
        let need = i64::from(p) - i64::from(self.exponent);
        if need < 0 {
            return true; // digits >= 1 and 10^exponent > 10^p
        }
        match u32::try_from(need).ok().and_then(|k| 10u128.checked_pow(k)) {
            Some(bound) => self.digits > bound || (self.digits == bound && self.sticky),
            None => false,
        }
    }

    /// `value * 10^shift`, rounded to an integer (half to even); `None` beyond
    /// [`Nanos::LIMIT`].
    pub fn scaled(&self, shift: i32) -> Option<i64> {
        if self.digits == 0 {
            return Some(0);
        }
        let e = i64::from(self.exponent) + i64::from(shift);
        let magnitude = if e >= 0 {
            let p = 10u128.checked_pow(u32::try_from(e).ok()?)?;
            self.digits.checked_mul(p)?
        } else if e < -i64::from(MAX_DIGITS) {
            0
        } else {
            let p = 10u128.pow((-e) as u32);
            let (q, r) = (self.digits / p, self.digits % p);
            let twice = 2 * r;
            let up = twice > p || (twice == p && (self.sticky || q & 1 == 1));
            q + u128::from(up)
        };
        signed_within_limit(self.negative, magnitude, Nanos::LIMIT)
    }

    /// The value in `unit` as nanoseconds; `None` beyond [`Nanos::LIMIT`].
    pub fn to_nanos(&self, unit: TimeUnit) -> Option<Nanos> {
        self.scaled(unit.nanos_exponent() as i32).map(Nanos)
    }

    /// Whether `value * 10^shift` is an integer (digits dropped beyond the kept ones count
    /// as a fraction).
    fn integer_after(&self, shift: i32) -> bool {
        if self.digits == 0 {
            return true;
        }
        let e = i64::from(self.exponent) + i64::from(shift);
        !self.sticky
            && (e >= 0
                || u32::try_from(-e)
                    .ok()
                    .and_then(|k| 10u128.checked_pow(k))
                    .is_some_and(|p| self.digits.is_multiple_of(p)))
    }
}

/// The integer after an exponent marker, `[+-]digits`; saturated far beyond any use.
fn exponent_value(text: &str) -> Option<i64> {
    let (negative, digits) = match text.as_bytes().first()? {
        b'-' => (true, &text[1..]),
        b'+' => (false, &text[1..]),
        _ => (false, text),
    };
    if digits.is_empty() || !digits.bytes().all(|b| b.is_ascii_digit()) {
        return None;
    }
    let v = digits
        .bytes()
        .fold(0i64, |a, b| (a * 10 + i64::from(b - b'0')).min(1 << 40));
    Some(if negative { -v } else { v })
}

/// An exact positive decimal factor `mantissa / 10^scale` (the `f_time` of a combined
/// rule), so that `S_time < f_time * tau_time` is decided in integers.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Factor {
    mantissa: i64,
    scale: u32,
}

impl Factor {
    /// The integer `v`.
    pub const fn integer(v: i64) -> Factor {
        Factor {
            mantissa: v,
            scale: 0,
        }
    }

    /// Parses a non-negative decimal of at most 18 significant digits after scaling.
    pub fn parse(text: &str) -> Option<Factor> {
        let d = Decimal::parse(text)?;
        if d.negative && d.digits != 0 {
            return None;
        }
        let scale = (0..=18u32).find(|&k| d.integer_after(k as i32))?;
        let mantissa = d.scaled(scale as i32)?;
        (mantissa < 1_000_000_000_000_000_000).then_some(Factor { mantissa, scale })
    }

    /// Whether `s < self * t`, exactly.
    pub fn below_product(&self, s: Nanos, t: Nanos) -> bool {
        let lhs = i128::from(s.0) * 10i128.pow(self.scale);
        lhs < i128::from(self.mantissa) * i128::from(t.0)
    }
}

impl fmt::Display for Factor {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let p = 10i64.pow(self.scale);
        let (whole, frac) = (self.mantissa / p, self.mantissa % p);
        if frac == 0 {
            write!(f, "{whole}")
        } else {
            let digits = format!("{frac:0width$}", width = self.scale as usize);
            write!(f, "{whole}.{}", digits.trim_end_matches('0'))
        }
    }
}

/// The index of the timestamp of `sorted` (ascending) nearest to `t`, the earlier on a
/// tie; `None` when `sorted` is empty.
pub fn nearest(sorted: &[Nanos], t: Nanos) -> Option<usize> {
    let k = sorted.partition_point(|&s| s < t);
    [k.checked_sub(1), (k < sorted.len()).then_some(k)]
        .into_iter()
        .flatten()
        .min_by_key(|&i| sorted[i].abs_diff(t))
}

/// Whether some timestamp of `sorted` (ascending) lies within `tolerance` of `t`.
pub fn has_within(sorted: &[Nanos], t: Nanos, tolerance: Nanos) -> bool {
    nearest(sorted, t).is_some_and(|i| sorted[i].abs_diff(t) <= tolerance)
}

/// `first .. last s` of ascending timestamps, exactly (`none` when empty).
pub fn span(times: &[Nanos]) -> String {
    match (times.first(), times.last()) {
        (Some(a), Some(b)) => format!("{a} .. {b} s"),
        _ => "none".to_string(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn ns(text: &str, unit: TimeUnit) -> Option<i64> {
        Decimal::parse(text)?.to_nanos(unit).map(|n| n.0)
    }

    #[test]
    fn decimal_text_reads_exactly() {
        use TimeUnit::*;
        assert_eq!(
            ns("1305031102.175304", Seconds),
            Some(1_305_031_102_175_304_000)
        );
        assert_eq!(
            ns("1403715572212143104.000000", Nanoseconds),
            Some(1_403_715_572_212_143_104)
        );
        assert_eq!(
            ns("1.403715572212143183e+09", Seconds),
            Some(1_403_715_572_212_143_183)
        );
        assert_eq!(ns("0.1", Seconds), Some(100_000_000));
        assert_eq!(ns("-0.5", Seconds), Some(-500_000_000));
        assert_eq!(ns("+12", Seconds), Some(12_000_000_000));
        assert_eq!(ns(".5", Seconds), Some(500_000_000));
        assert_eq!(ns("5.", Seconds), Some(5_000_000_000));
        assert_eq!(
            ns("1326030975826043", Microseconds),
            Some(1_326_030_975_826_043_000)
        );
        assert_eq!(ns("1E-9", Seconds), Some(1));
        // Half a nanosecond rounds to even; more than half rounds up.
        assert_eq!(ns("0.0000000005", Seconds), Some(0));
        assert_eq!(ns("0.0000000015", Seconds), Some(2));
        assert_eq!(
            ns("0.00000000050000000000000000000000000000000001", Seconds),
            Some(1)
        );
        assert_eq!(ns("2.5", Nanoseconds), Some(2));
        assert_eq!(ns("3.5", Nanoseconds), Some(4));
        assert_eq!(ns("3.49999", Nanoseconds), Some(3));
        // Long digit strings keep their value.
        assert_eq!(
            ns("1403715572.2121431830000000000000000000000000001", Seconds),
            Some(1_403_715_572_212_143_183)
        );
        assert_eq!(
            ns("00000000000000000000000000000000000000000001.5", Seconds),
            Some(1_500_000_000)
        );
        for bad in [
            "", "-", ".", "e5", "1e", "1e+", "nan", "inf", "1.2.3", "1x", "--1", "1e5.5",
        ] {
            assert_eq!(Decimal::parse(bad), None, "{bad:?}");
        }
        // Out of range.
        assert_eq!(ns("4.000000001e9", Seconds), None);
        assert_eq!(ns("-4e9", Seconds), Some(-4_000_000_000_000_000_000));
        assert_eq!(ns("1e400", Seconds), None);
        assert_eq!(ns("1e-400", Seconds), Some(0));
    }

    #[test]
    fn the_unit_is_detected_from_the_text() {
        let d = |s: &str| Decimal::parse(s).unwrap();
        assert!(!d("10000000000").exceeds_pow10(10));
        assert!(d("10000000000.000001").exceeds_pow10(10));
        assert!(d("1.0000000001e10").exceeds_pow10(10));
        assert!(!d("9999999999.99").exceeds_pow10(10));
        assert!(d("-2e10").exceeds_pow10(10));
        assert!(!d("0").exceeds_pow10(10));
        let v = [d("1.4e9"), d("1403715572212143104")];
        assert_eq!(TimeUnit::detect(&v), TimeUnit::Nanoseconds);
        assert_eq!(TimeUnit::detect(&v[..1]), TimeUnit::Seconds);
    }

    #[test]
    fn floats_convert_exactly() {
        assert_eq!(Nanos::from_seconds_f64(0.1), Some(Nanos(100_000_000)));
        assert_eq!(Nanos::from_seconds_f64(-2.5), Some(Nanos(-2_500_000_000)));
        // The double nearest 1403715572.212143183 is 1403715572.2121431827545166015625.
        let nearest: f64 = "1403715572.212143183".parse().unwrap();
        assert_eq!(
            Nanos::from_seconds_f64(nearest),
            Some(Nanos(1_403_715_572_212_143_183))
        );
        assert_eq!(
            Nanos::from_f64(1_403_715_572_212_143_104.0, TimeUnit::Nanoseconds),
            Some(Nanos(1_403_715_572_212_143_104))
        );
        assert_eq!(Nanos::from_seconds_f64(f64::NAN), None);
        assert_eq!(Nanos::from_seconds_f64(1e10), None);
        assert_eq!(Nanos::from_seconds_f64(4e9), Some(Nanos(Nanos::LIMIT)));
        // Durations and thresholds may reach any i64 (a gap of two timestamps 8e9 s).
        assert_eq!(
            Nanos::duration_from_seconds_f64(8e9),
            Some(Nanos(8_000_000_000 * NANOS_PER_SECOND))
        );
        assert_eq!(Nanos::duration_from_seconds_f64(9.3e9), None);
        assert_eq!(Nanos::from_f64(1e300, TimeUnit::Nanoseconds), None);
        assert_eq!(Nanos::from_f64(2f64.powi(70), TimeUnit::Nanoseconds), None);
        assert_eq!(Nanos::from_seconds_f64(5e-324), Some(Nanos(0)));
        // A tie: 0.5 ns rounds to 0, 1.5 ns to 2.
        assert_eq!(Nanos::from_f64(0.5, TimeUnit::Nanoseconds), Some(Nanos(0)));
        assert_eq!(Nanos::from_f64(1.5, TimeUnit::Nanoseconds), Some(Nanos(2)));
    }

    #[test]
    fn nanoseconds_print_and_convert_to_seconds_exactly() {
        assert_eq!(Nanos(36_289_500_000).to_string(), "36.2895");
        assert_eq!(Nanos(36_289_500_000).seconds(), 36.2895);
        assert_eq!(Nanos::from_seconds(2).to_string(), "2");
        assert_eq!(Nanos(-500_000_000).to_string(), "-0.5");
        assert_eq!(Nanos(-1).to_string(), "-0.000000001");
        let big = Nanos(1_403_715_572_212_143_183);
        assert_eq!(big.to_string(), "1403715572.212143183");
        assert_eq!(
            big.seconds(),
            "1403715572.212143183".parse::<f64>().unwrap()
        );
        assert_eq!(span(&[Nanos(0), big]), "0 .. 1403715572.212143183 s");
    }

    #[test]
    fn factors_are_exact() {
        let f = Factor::parse("3.3").unwrap();
        assert_eq!(f.to_string(), "3.3");
        // 0.3 s * 3.3 = 0.99 s exactly.
        let tau = Nanos(300_000_000);
        assert!(f.below_product(Nanos(989_999_999), tau));
        assert!(!f.below_product(Nanos(990_000_000), tau));
        assert_eq!(Factor::parse("1e1"), Some(Factor::integer(10)));
        assert_eq!(Factor::parse("-1"), None);
        assert_eq!(Factor::parse("0.0000000000000000001"), None);
        assert_eq!(Factor::parse("2.50").unwrap().to_string(), "2.5");
    }
}
