//! Exact reductions over whole maps, written lane by lane so that they vectorise: a
//! maximum or minimum does not depend on the order its operands are combined in, so
//! these return bitwise what a serial left-to-right fold returns, at a fraction of its
//! cost (a serial fold is one dependent `max` per node).

/// Independent accumulators per reduction (one AVX-512 register of `f64`).
const LANES: usize = 8;

/// The first index of the largest value of `values` and that value; `(0, -inf)` if
/// `values` is empty or all NaN. NaNs are skipped: the same result as the serial fold
/// `if x > best { best = x }` from `(0, -inf)`.
pub(crate) fn first_maximum(values: &[f64]) -> (usize, f64) {
    let max = fold_lanes(values, f64::NEG_INFINITY, f64::max);
    let chunk = values
        .chunks(LANES)
        .position(|c| c.iter().fold(false, |hit, &x| hit | (x == max)));
    let index = chunk.map_or(0, |k| {
        let local = values[k * LANES..]
            .iter()
            .position(|&x| x == max)
            .expect("the chunk holds the maximum");
        k * LANES + local
    });
    (index, max)
}

/// `max - min` of `values` (`-inf` if empty); NaNs are skipped.
pub(crate) fn range(values: &[f64]) -> f64 {
    fold_lanes(values, f64::NEG_INFINITY, f64::max) - fold_lanes(values, f64::INFINITY, f64::min)
}

/// `values` folded with the associative, commutative `op` from `init`, in [`LANES`]
/// independent lanes.
fn fold_lanes(values: &[f64], init: f64, op: fn(f64, f64) -> f64) -> f64 {
    let mut lanes = [init; LANES];
    let chunks = values.chunks_exact(LANES);
    let rest = chunks.remainder();
    for chunk in chunks {
        for (lane, &x) in lanes.iter_mut().zip(chunk) {
            *lane = op(*lane, x);
        }
    }
    lanes.into_iter().chain(rest.iter().copied()).fold(init, op)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The serial folds these replace.
    fn serial_first_maximum(values: &[f64]) -> (usize, f64) {
        values
            .iter()
            .enumerate()
            .fold((0, f64::NEG_INFINITY), |best, (k, &c)| {
                if c > best.1 {
                    (k, c)
                } else {
                    best
                }
            })
    }

    #[test]
    fn agree_with_the_serial_folds() {
        let cases: Vec<Vec<f64>> = vec![
            vec![],
            vec![f64::NAN, f64::NAN],
            vec![3.0],
            (0..37).map(|k| ((k * 7919) % 23) as f64).collect(), // ties: first one wins
            (0..40).map(|k| -(k as f64)).collect(),
            (0..41)
                .map(|k| if k == 40 { 9.0 } else { f64::NAN })
                .collect(),
            (0..64).map(|k| (k as f64 * 0.37).sin()).collect(),
        ];
        for v in &cases {
            let (i, m) = first_maximum(v);
            let (si, sm) = serial_first_maximum(v);
            assert_eq!((i, m.to_bits()), (si, sm.to_bits()), "{v:?}");
            let finite: Vec<f64> = v.iter().copied().filter(|x| !x.is_nan()).collect();
            let lo = finite.iter().fold(f64::INFINITY, |a, &x| a.min(x));
            let hi = finite.iter().fold(f64::NEG_INFINITY, |a, &x| a.max(x));
            assert_eq!(range(v).to_bits(), (hi - lo).to_bits(), "{v:?}");
        }
    }
}
