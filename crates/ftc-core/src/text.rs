//! Numbers as the text reports print them: four significant digits, so that a line of a
//! report reads the same on every machine whose results agree to that precision.

use std::fmt::Write as _;

/// Four significant digits, plain between 1e-3 and 1e4, else in exponent form.
pub fn short(x: f64) -> String {
    if x == 0.0 || !x.is_finite() {
        format!("{x}")
    } else if (1e-3..1e4).contains(&x.abs()) {
        let decimals = (3 - x.abs().log10().floor() as i32).max(0) as usize;
        let t = format!("{x:.decimals$}");
        if t.contains('.') {
            t.trim_end_matches('0').trim_end_matches('.').to_owned()
        } else {
            t
        }
    } else {
        format!("{x:.3e}")
    }
}

/// `[a b; c d]` with four significant digits.
pub fn matrix_text(m: &[Vec<f64>]) -> String {
    let mut s = String::from("[");
    for (i, row) in m.iter().enumerate() {
        if i > 0 {
            s.push_str("; ");
        }
        for (j, x) in row.iter().enumerate() {
            if j > 0 {
                s.push(' ');
            }
            let _ = write!(s, "{}", short(*x));
        }
    }
    s.push(']');
    s
}

/// Poles `re±im i`, comma separated, four significant digits.
pub fn poles_text(p: &[[f64; 2]]) -> String {
    p.iter()
        .map(|z| {
            if z[1] == 0.0 {
                short(z[0])
            } else {
                format!(
                    "{}{}{}i",
                    short(z[0]),
                    if z[1] < 0.0 { "-" } else { "+" },
                    short(z[1].abs())
                )
            }
        })
        .collect::<Vec<_>>()
        .join(", ")
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn short_numbers_keep_four_significant_digits() {
        assert_eq!(short(0.12354949809381971), "0.1235");
        assert_eq!(short(-16.0314), "-16.03");
        assert_eq!(short(0.1733), "0.1733");
        assert_eq!(short(-0.08), "-0.08");
        assert_eq!(short(1234.6), "1235");
        assert_eq!(short(2.842170943040401e-14), "2.842e-14");
        assert_eq!(short(66955675.2), "6.696e7");
        assert_eq!(short(0.0), "0");
        assert_eq!(
            matrix_text(&[vec![0.5, 2.0], vec![0.5, 1.4]]),
            "[0.5 2; 0.5 1.4]"
        );
        assert_eq!(poles_text(&[[-1.0, 0.0], [-0.5, -2.0]]), "-1, -0.5-2i");
    }
}
