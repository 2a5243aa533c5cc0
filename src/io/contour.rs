//! Contour lines of a sampled field by marching squares.
//!
//! Each square of four neighbouring samples is classified by which corners are at or
//! above the level; the contour crosses an edge whose ends are on opposite sides, at
//! the point where the linear interpolation of the two end values equals the level.
//! Ambiguous squares (opposite corners above, the other two below) are resolved by the
//! mean of the four corners ("asymptotic decider" simplified to the centre value).
//! Squares with a non-finite corner are skipped. Crossings are computed with the edge
//! always oriented left→right or bottom→top, so the two squares sharing an edge produce
//! bitwise the same point and the segments join into polylines exactly.
//!
//! The error of a crossing is that of linear interpolation: `O(h^2)` for a smooth field
//! sampled with spacing `h` (measured in the tests).

use super::lattice::Lattice;
use crate::error::Result;

/// A straight piece of a contour line, between two points `[x, y]`.
pub type Segment = [[f64; 2]; 2];

/// Edges of a square: 0 bottom (c0–c1), 1 right (c1–c2), 2 top (c3–c2), 3 left (c0–c3),
/// with corners c0 = (i, j), c1 = (i+1, j), c2 = (i+1, j+1), c3 = (i, j+1).
/// Edge pairs joined in each unambiguous case (bit k set: corner k at or above the level).
const CASES: [&[(usize, usize)]; 16] = [
    &[],
    &[(3, 0)],
    &[(0, 1)],
    &[(3, 1)],
    &[(1, 2)],
    &[], // saddle, see `saddle`
    &[(0, 2)],
    &[(3, 2)],
    &[(2, 3)],
    &[(0, 2)],
    &[], // saddle
    &[(1, 2)],
    &[(1, 3)],
    &[(0, 1)],
    &[(3, 0)],
    &[],
];

/// The segments of the contour `values = level` on `lattice` (values at `j * nx + i`).
///
/// # Errors
/// [`crate::Error::ShapeMismatch`] if `values` does not match the lattice;
/// [`crate::Error::NonFinite`] if `level` is not finite.
pub fn contour_segments(lattice: &Lattice, values: &[f64], level: f64) -> Result<Vec<Segment>> {
    lattice.check_len("contour field", values)?;
    if !level.is_finite() {
        return Err(crate::Error::NonFinite {
            what: "contour level",
            index: 0,
        });
    }
    let nx = lattice.nx();
    let mut out = Vec::new();
    for j in 0..lattice.ny().saturating_sub(1) {
        for i in 0..nx.saturating_sub(1) {
            let idx = [
                j * nx + i,
                j * nx + i + 1,
                (j + 1) * nx + i + 1,
                (j + 1) * nx + i,
            ];
            let f = idx.map(|k| values[k]);
            if f.iter().any(|x| !x.is_finite()) {
                continue;
            }
            let case = (0..4).fold(0, |c, k| c | (usize::from(f[k] >= level) << k));
            let square = Square {
                lattice,
                i,
                j,
                f,
                level,
            };
            let pairs: &[(usize, usize)] = match case {
                5 | 10 => saddle(case, f, level),
                _ => CASES[case],
            };
            out.extend(
                pairs
                    .iter()
                    .map(|&(a, b)| [square.crossing(a), square.crossing(b)]),
            );
        }
    }
    Ok(out)
}

/// Edge pairs of an ambiguous square: if the centre is above the level the two corners
/// above are connected through it and the two below are cut off, and conversely.
fn saddle(case: usize, f: [f64; 4], level: f64) -> &'static [(usize, usize)] {
    let centre_above = 0.25 * (f[0] + f[1] + f[2] + f[3]) >= level;
    // corner k is cut off by the edge pair (k - 1 mod 4, k)
    const CUT_0_2: &[(usize, usize)] = &[(3, 0), (1, 2)];
    const CUT_1_3: &[(usize, usize)] = &[(0, 1), (2, 3)];
    match (case, centre_above) {
        (5, true) | (10, false) => CUT_1_3,
        _ => CUT_0_2,
    }
}

struct Square<'a> {
    lattice: &'a Lattice,
    i: usize,
    j: usize,
    f: [f64; 4],
    level: f64,
}

impl Square<'_> {
    /// The level crossing on `edge`, interpolated from its left or bottom end.
    fn crossing(&self, edge: usize) -> [f64; 2] {
        let (i, j) = (self.i, self.j);
        // (start corner, end corner, start node) with start = left or bottom end
        let (a, b, (ia, ja), along_x) = match edge {
            0 => (0, 1, (i, j), true),
            1 => (1, 2, (i + 1, j), false),
            2 => (3, 2, (i, j + 1), true),
            _ => (0, 3, (i, j), false),
        };
        let t = (self.level - self.f[a]) / (self.f[b] - self.f[a]);
        let [x, y] = self.lattice.point(ia, ja);
        if along_x {
            [x + t * self.lattice.x.step(), y]
        } else {
            [x, y + t * self.lattice.y.step()]
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::io::lattice::Axis;
    use std::collections::HashMap;

    fn lattice(h: f64, n: usize) -> Lattice {
        // offset so that no node lies exactly on the contours
        let a = Axis::try_new(-2.0 + 0.013, h, n).unwrap();
        Lattice::new(a, a)
    }

    fn sample(l: &Lattice, f: impl Fn(f64, f64) -> f64) -> Vec<f64> {
        (0..l.ny())
            .flat_map(|j| (0..l.nx()).map(move |i| (i, j)))
            .map(|(i, j)| {
                let [x, y] = l.point(i, j);
                f(x, y)
            })
            .collect()
    }

    /// Largest |r - R| over the endpoints of the contour r^2 = R^2.
    fn circle_error(h: f64, radius: f64) -> (f64, Vec<Segment>) {
        let n = (4.0 / h).round() as usize;
        let l = lattice(h, n);
        let f = sample(&l, |x, y| x * x + y * y);
        let segs = contour_segments(&l, &f, radius * radius).unwrap();
        let err = segs
            .iter()
            .flatten()
            .map(|p| (p[0].hypot(p[1]) - radius).abs())
            .fold(0.0, f64::max);
        (err, segs)
    }

    #[test]
    fn circle_contour_converges_at_second_order_and_is_closed() {
        let radius = 1.234;
        let (e1, segs) = circle_error(0.1, radius);
        let (e2, _) = circle_error(0.05, radius);
        let (e3, _) = circle_error(0.025, radius);
        let order_a = (e1 / e2).log2();
        let order_b = (e2 / e3).log2();
        assert!(e1 < 0.1 * 0.1 / radius, "error {e1}");
        assert!(order_a > 1.7 && order_b > 1.7, "orders {order_a} {order_b}");
        // closed curve: every endpoint is shared by exactly two segments
        let mut count: HashMap<[u64; 2], usize> = HashMap::new();
        for p in segs.iter().flatten() {
            *count.entry(p.map(f64::to_bits)).or_default() += 1;
        }
        assert!(count.values().all(|&c| c == 2));
        // length close to the circumference
        let len: f64 = segs
            .iter()
            .map(|[a, b]| (a[0] - b[0]).hypot(a[1] - b[1]))
            .sum();
        let circ = 2.0 * std::f64::consts::PI * radius;
        assert!((len - circ).abs() < 1e-2 * circ, "{len} vs {circ}");
        println!("circle contour max radius error: h=0.1 {e1:.3e}, 0.05 {e2:.3e}, 0.025 {e3:.3e}; orders {order_a:.2}, {order_b:.2}");
    }

    #[test]
    fn linear_field_contours_are_exact() {
        let l = lattice(0.3, 12);
        let f = sample(&l, |x, y| 0.7 * x - 1.3 * y);
        for level in [-1.0, 0.0, 0.45] {
            let segs = contour_segments(&l, &f, level).unwrap();
            assert!(!segs.is_empty());
            for p in segs.iter().flatten() {
                assert!((0.7 * p[0] - 1.3 * p[1] - level).abs() < 1e-12);
            }
        }
    }

    #[test]
    fn saddles_nans_and_bad_input() {
        let a = Axis::try_new(0.0, 1.0, 2).unwrap();
        let l = Lattice::new(a, a);
        // corners c0, c1, c3, c2 in storage order: c0 = 1, c1 = 0, c3 = 0, c2 = 1
        let high_centre = [1.0, 0.0, 0.0, 1.0];
        let segs = contour_segments(&l, &high_centre, 0.4).unwrap();
        assert_eq!(segs.len(), 2);
        // centre above: the two low corners (1, 0) and (0, 1) are cut off
        let near = |p: [f64; 2], q: [f64; 2]| (p[0] - q[0]).abs() + (p[1] - q[1]).abs() < 1e-12;
        assert!(segs
            .iter()
            .any(|s| near(s[0], [0.6, 0.0]) || near(s[1], [0.6, 0.0])));
        let low_centre = contour_segments(&l, &high_centre, 0.6).unwrap();
        assert_eq!(low_centre.len(), 2);
        assert!(contour_segments(&l, &[1.0, f64::NAN, 0.0, 1.0], 0.5)
            .unwrap()
            .is_empty());
        assert!(contour_segments(&l, &[1.0; 3], 0.5).is_err());
        assert!(contour_segments(&l, &[1.0; 4], f64::NAN).is_err());
    }
}
