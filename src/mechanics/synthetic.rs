//! Synthetic potential maps shared by the mechanics tests, benchmarks and examples.

use crate::grid::Grid;

/// A spiral-like potential map `v(X, Y) = 0.5 + 0.5 tanh(4 (cos phi - 0.5))` with the
/// Archimedean phase `phi = atan2(Y - Yc, X - Xc) - 2 pi r / wavelength + phase` around
/// the centre of the domain: an excited arm about a third of the wavelength wide winding
/// out of the centre, `0 <= v <= 1` like the Aliev–Panfilov potential. Increasing `phase`
/// rotates the spiral clockwise. Not periodic across the domain boundary (a jump there,
/// as a sharp wave front would give).
pub fn spiral_potential(grid: &Grid, wavelength: f64, phase: f64) -> Vec<f64> {
    let [ex, ey] = grid.extent();
    let [x0, y0] = grid.origin();
    let (xc, yc) = (x0 + 0.5 * ex, y0 + 0.5 * ey);
    grid.sample(|x, y| {
        let (dx, dy) = (x - xc, y - yc);
        let r = dx.hypot(dy);
        let phi = dy.atan2(dx) - std::f64::consts::TAU * r / wavelength + phase;
        0.5 + 0.5 * (4.0 * (phi.cos() - 0.5)).tanh()
    })
}
