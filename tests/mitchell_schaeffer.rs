//! Mitchell–Schaeffer (2003) against exact properties of its equations.
//!
//! At rest the gate is open, `h = 1`, and stays so while `v < v_gate` (its rate
//! `(1 - h) / tau_open` vanishes there), so below the gate threshold the potential obeys
//! exactly `dv/dt = v (v (1 - v) / tau_in - 1 / tau_out)`, whose fixed points are `0`
//! and `v± = (1 ± sqrt(1 - 4 tau_in / tau_out)) / 2` (Mitchell and Schaeffer, Bull.
//! Math. Biol. 65, 2003, §2): `v-` is the excitation threshold, and since `h <= 1` the
//! potential can never exceed `v+`.

use cardiomech::ionic::cell::{CellRun, HeldStretch};
use cardiomech::ionic::{IonicModel, MitchellSchaeffer, Scheme};

fn run(model: &MitchellSchaeffer, v0: f64, t_end: f64) -> cardiomech::ionic::cell::Trace {
    CellRun {
        dt: 0.001,
        t_end,
        scheme: Scheme::ExplicitEuler,
        stretch: HeldStretch::NONE,
    }
    .run(model, v0, &[1.0])
    .unwrap()
}

fn roots(m: &MitchellSchaeffer) -> (f64, f64) {
    let s = (1.0 - 4.0 * m.tau_in / m.tau_out).sqrt();
    ((1.0 - s) / 2.0, (1.0 + s) / 2.0)
}

#[test]
fn the_threshold_and_the_ceiling_are_the_roots_of_the_open_gate_equation() {
    for model in [
        MitchellSchaeffer::default(),
        MitchellSchaeffer {
            tau_in: 0.5,
            tau_out: 10.0,
            ..MitchellSchaeffer::default()
        },
    ] {
        let (threshold, ceiling) = roots(&model);
        assert!(
            threshold < model.v_gate,
            "the threshold is below the gate's"
        );
        // 2 % below the threshold: decays back to rest without firing
        let below = run(&model, 0.98 * threshold, 100.0);
        let peak = below.v.iter().copied().fold(f64::MIN, f64::max);
        assert_eq!(peak, 0.98 * threshold, "{model:?}");
        assert!(*below.v.last().unwrap() < 0.01 * threshold);
        // 2 % above: fires, up to just below the ceiling v+
        let above = run(&model, 1.02 * threshold, 50.0);
        let peak = above.v.iter().copied().fold(f64::MIN, f64::max);
        assert!(peak <= ceiling, "{peak} above v+ = {ceiling}");
        assert!(peak > 0.97 * ceiling, "{peak} far below v+ = {ceiling}");
    }
}

#[test]
fn an_action_potential_repolarises_and_the_gate_recovers() {
    let model = MitchellSchaeffer::default();
    let trace = run(&model, 0.2, 1500.0);
    let ap = trace.action_potential(0.0);
    let apd = ap.apd90.expect("one action potential that repolarises");
    // the plateau lasts while h decays from 1 to the value 4 tau_in / tau_out at which
    // the excited state disappears (the paper's estimate tau_close ln(tau_out /
    // (4 tau_in)) = 241 ms), plus the slow passage near that saddle-node
    let estimate = model.tau_close * (model.tau_out / (4.0 * model.tau_in)).ln();
    assert!(apd > estimate && apd < 1.3 * estimate, "APD90 {apd} ms");
    // after repolarisation the gate reopens with tau_open: h(t) = 1 - (1 - h_r) e^(-t/tau_open)
    let h: Vec<f64> = trace.state(0).collect();
    let h_end = *h.last().unwrap();
    assert!(h_end > 0.99, "h = {h_end} after 1500 ms");
    assert_eq!(IonicModel::<f64>::resting_state(&model), (0.0, vec![1.0]));
}

#[test]
fn f32_and_f64_agree_on_the_action_potential() {
    let model = MitchellSchaeffer::default();
    let (mut v64, mut h64) = (vec![0.2f64; 8], vec![1.0f64; 8]);
    let (mut v32, mut h32) = (vec![0.2f32; 8], vec![1.0f32; 8]);
    let (mut n64, mut n32) = (vec![0.0f64; 8], vec![0.0f32; 8]);
    for _ in 0..20_000 {
        IonicModel::<f64>::step(
            &model,
            Scheme::ExplicitEuler,
            0.01,
            &v64,
            &[0.0; 8],
            &mut h64,
            &mut n64,
        );
        IonicModel::<f32>::step(
            &model,
            Scheme::ExplicitEuler,
            0.01,
            &v32,
            &[0.0; 8],
            &mut h32,
            &mut n32,
        );
        std::mem::swap(&mut v64, &mut n64);
        std::mem::swap(&mut v32, &mut n32);
    }
    // t = 200 ms, on the plateau
    assert!(v64[0] > 0.5);
    assert!(
        (v64[0] - f64::from(v32[0])).abs() < 1e-3,
        "{} {}",
        v64[0],
        v32[0]
    );
    assert!((h64[0] - f64::from(h32[0])).abs() < 1e-3);
}
