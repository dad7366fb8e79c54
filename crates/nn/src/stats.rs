//! Order statistics of plain values (no gradient): DreamerV3 scales its returns by the range
//! between their 5th and 95th percentiles.

/// The `q`-quantile (`q` in `[0, 1]`) of `values` by linear interpolation between the closest
/// ranks, as `numpy.quantile` and `torch.quantile` compute it by default. `None` when `values`
/// is empty, holds a NaN, or `q` is outside `[0, 1]`.
pub fn quantile(values: &[f32], q: f32) -> Option<f32> {
    if values.is_empty() || !(0.0..=1.0).contains(&q) || values.iter().any(|v| v.is_nan()) {
        return None;
    }
    let mut v = values.to_vec();
    v.sort_by(f32::total_cmp);
    let pos = q as f64 * (v.len() - 1) as f64;
    let (lo, hi) = (pos.floor() as usize, pos.ceil() as usize);
    let frac = (pos - lo as f64) as f32;
    Some(v[lo] + (v[hi] - v[lo]) * frac)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn quantiles_interpolate_between_ranks() {
        let v = [3.0, 1.0, 4.0, 1.0, 5.0, 9.0, 2.0, 6.0];
        assert_eq!(quantile(&v, 0.0), Some(1.0));
        assert_eq!(quantile(&v, 1.0), Some(9.0));
        // Sorted 1 1 2 3 4 5 6 9: position 0.5·7 = 3.5 -> (3 + 4)/2.
        assert_eq!(quantile(&v, 0.5), Some(3.5));
        // numpy.quantile(v, 0.05) = 1.0, numpy.quantile(v, 0.95) = 7.95.
        assert!((quantile(&v, 0.95).unwrap() - 7.95).abs() < 1e-5);
        assert_eq!(quantile(&[], 0.5), None);
        assert_eq!(quantile(&[1.0, f32::NAN], 0.5), None);
        assert_eq!(quantile(&v, 1.5), None);
    }
}
