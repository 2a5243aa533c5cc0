//! The tissue stepper: thread-count independence, error reporting, subnormal flushing,
//! the spiral protocols.

mod common;

use cardiomech::electrics::protocol::{BrokenWave, Literal, Protocol, Region, Segments};
use cardiomech::electrics::{NoSource, Prerun, Source, Tissue, TissueState, TissueStepper};
use cardiomech::fd::{ConstantDiagonal, DiffusionOperator};
use cardiomech::ionic::cell::sac_source;
use cardiomech::ionic::{AlievPanfilov, IonicModel, Kernel, Scheme};
use cardiomech::real::Precision;
use cardiomech::{Error, Grid};
use common::in_pool;

/// 64 x 512 cells, at least MIN_BAND_CELLS per band: 4 bands of 128 rows on one thread,
/// 8 of 64 on two, so the thread-count tests compare different band layouts (they
/// assert it).
fn layout_grid() -> Grid {
    Grid::try_new(64, 512, 1.0, [-32.0, -256.0]).unwrap()
}

/// Asserts that 1 and 2 threads cut `grid` into different bands.
fn assert_layouts_differ(grid: Grid) {
    let layout = |threads| {
        in_pool(threads, || {
            stepper(grid, Scheme::SemiImplicit).band_layout()
        })
    };
    assert_ne!(
        layout(1),
        layout(2),
        "1 and 2 threads split the rows differently"
    );
}

/// SAC with a stretch that varies over the grid (a stand-in for the coupled run).
struct VaryingStretch {
    nx: usize,
}

impl Source for VaryingStretch {
    fn add_row(&self, _t: f64, j: usize, v_row: &[f64], out: &mut [f64]) {
        for (i, (o, &v)) in out.iter_mut().zip(v_row).enumerate() {
            let ic = 1.0
                + 0.1
                    * ((i as f64 / self.nx as f64) * std::f64::consts::TAU).sin()
                    * (j as f64 * 0.05).cos();
            *o += sac_source(0.2, ic, v);
        }
    }
}

fn stepper(grid: Grid, scheme: Scheme) -> TissueStepper<AlievPanfilov, ConstantDiagonal> {
    let d = ConstantDiagonal::try_new(grid, 2.0, 1.0).unwrap();
    TissueStepper::try_new(AlievPanfilov::default(), d, scheme, 0.02).unwrap()
}

/// A broken-wave start scaled to a small grid centred on the origin.
fn small_protocol(half_x: f64) -> Protocol {
    Protocol::Literal(Literal {
        segments: Segments {
            excited: Region {
                x: [-half_x, half_x],
                y: [0.0, 4.0],
            },
            refractory: Region {
                x: [-half_x, half_x],
                y: [-2.0, 1.0],
            },
            w_r: 1.0,
        },
    })
}

/// `max_k |a_k - b_k|`.
fn max_abs_difference(a: &[f64], b: &[f64]) -> f64 {
    a.iter()
        .zip(b)
        .map(|(x, y)| (x - y).abs())
        .fold(0.0, f64::max)
}

#[test]
fn results_are_bitwise_independent_of_the_thread_count() {
    let grid = layout_grid();
    let run = |threads: usize, scheme: Scheme| {
        in_pool(threads, || {
            let mut st = stepper(grid, scheme);
            let mut s = small_protocol(20.0)
                .initial_state(&grid, st.model())
                .unwrap();
            st.run(&mut s, 300, &VaryingStretch { nx: grid.nx() })
                .unwrap();
            (s, st.band_layout())
        })
    };
    for scheme in [Scheme::SemiImplicit, Scheme::ExplicitEuler] {
        let ((one, layout_one), (two, layout_two)) = (run(1, scheme), run(2, scheme));
        assert_ne!(
            layout_one, layout_two,
            "1 and 2 threads split the rows differently"
        );
        assert!(one.v().iter().any(|&v| v > 0.5), "a wave is present");
        assert_eq!(one.v(), two.v());
        assert_eq!(one.states(), two.states());
        assert_eq!(one.t(), two.t());
    }
}

struct Kick {
    node: (usize, usize),
    value: f64,
}

impl Source for Kick {
    fn add_row(&self, _t: f64, j: usize, _v: &[f64], out: &mut [f64]) {
        if j == self.node.1 {
            out[self.node.0] += self.value;
        }
    }
}

#[test]
fn blow_up_and_nan_are_reported_with_time_and_node() {
    let grid = Grid::try_new(40, 300, 1.0, [0.0; 2]).unwrap();
    for value in [1e7, f64::NAN] {
        let mut st = stepper(grid, Scheme::SemiImplicit);
        let mut s = st.resting_state();
        st.run(&mut s, 3, &cardiomech::electrics::NoSource).unwrap();
        let kick = Kick {
            node: (7, 250),
            value,
        };
        match st.step_with(&mut s, &kick) {
            Err(Error::BlowUp {
                field, time, i, j, ..
            }) => {
                assert_eq!((field, i, j), ("v", 7, 250));
                assert!((time - 0.08).abs() < 1e-12);
            }
            other => panic!("expected a blow-up, got {other:?}"),
        }
    }
}

/// A model that only implements forward Euler (the trait's default `step`).
struct EulerOnly;

impl IonicModel for EulerOnly {
    fn name(&self) -> &str {
        "euler-only"
    }
    fn state_names(&self) -> &[&'static str] {
        &[]
    }
    fn resting_state(&self) -> (f64, Vec<f64>) {
        (0.0, vec![])
    }
    fn rates(&self, v: f64, _s: &[f64], _ds: &mut [f64]) -> f64 {
        -v
    }
}

#[test]
fn construction_rejects_bad_schemes_steps_and_states() {
    let grid = Grid::try_new(16, 16, 1.0, [0.0; 2]).unwrap();
    let d = ConstantDiagonal::try_new(grid, 2.0, 1.0).unwrap();
    assert!((d.stable_dt() - 1.0 / 6.0).abs() < 1e-15);
    let m = AlievPanfilov::default();
    assert!(matches!(
        TissueStepper::try_new(m, d, Scheme::SemiImplicit, 0.2),
        Err(Error::UnstableTimeStep { .. })
    ));
    assert!(matches!(
        TissueStepper::try_new(m, d, Scheme::SemiImplicit, 0.0),
        Err(Error::InvalidParameter { name: "dt", .. })
    ));
    assert!(matches!(
        TissueStepper::try_new(EulerOnly, d, Scheme::SemiImplicit, 0.02),
        Err(Error::UnsupportedScheme { .. })
    ));
    // a state from another grid
    let mut st = TissueStepper::try_new(m, d, Scheme::SemiImplicit, 0.02).unwrap();
    let other = Grid::try_new(16, 8, 1.0, [0.0; 2]).unwrap();
    let mut s = TissueState::resting(&other, &m);
    assert!(matches!(st.step(&mut s), Err(Error::ShapeMismatch { .. })));
    assert!(TissueState::from_fields(&grid, &m, 0.0, vec![f64::NAN; 256], vec![0.0; 256]).is_err());
    // replacing the operator re-checks stability and keeps the old one on error
    let fast = ConstantDiagonal::try_new(grid, 30.0, 1.0).unwrap();
    assert!(matches!(
        st.set_diffusion(fast),
        Err(Error::UnstableTimeStep { .. })
    ));
    assert_eq!(st.diffusion().conductivities(), (2.0, 1.0));
    let ok = ConstantDiagonal::try_new(grid, 1.0, 1.0).unwrap();
    st.set_diffusion(ok).unwrap();
    assert_eq!(st.diffusion().conductivities(), (1.0, 1.0));
    assert!(matches!(
        st.update_diffusion(|d| {
            *d = fast;
            Ok(())
        }),
        Err(Error::UnstableTimeStep { .. })
    ));
    let mut s = st.resting_state();
    assert!(matches!(
        st.step(&mut s),
        Err(Error::UnstableTimeStep { .. })
    ));
}

#[test]
fn flushing_subnormals_changes_nothing_above_the_flush_level() {
    let grid = Grid::try_new(48, 48, 1.0, [-24.0, -24.0]).unwrap();
    let run = |model: AlievPanfilov, steps: usize| {
        let d = ConstantDiagonal::try_new(grid, 2.0, 1.0).unwrap();
        let mut st = TissueStepper::try_new(model, d, Scheme::SemiImplicit, 0.02).unwrap();
        let mut s = small_protocol(12.0).initial_state(&grid, &model).unwrap();
        // resting tissue seeded with values from 1e-100 down into the subnormal range
        for (c, v) in s.v_mut().iter_mut().enumerate() {
            if *v == 0.0 {
                *v = 10f64.powf(-100.0 - 220.0 * ((c * 7919) % 1000) as f64 / 1000.0);
            }
        }
        st.run(&mut s, steps, &cardiomech::electrics::NoSource)
            .unwrap();
        s
    };
    let raw_model = AlievPanfilov::default().with_flush_below(0.0).unwrap();
    let (flushed, raw) = (run(AlievPanfilov::default(), 1), run(raw_model, 1));
    let acted = flushed
        .v()
        .iter()
        .zip(raw.v())
        .filter(|(f, r)| **f == 0.0 && **r != 0.0)
        .count();
    assert!(
        acted > 100,
        "the flush zeroed {acted} values in the first step"
    );
    let (flushed, raw) = (run(AlievPanfilov::default(), 1000), run(raw_model, 1000));
    assert!(raw.v().iter().any(|&v| v > 0.5), "a wave is present");
    let (dv, dw) = (
        max_abs_difference(flushed.v(), raw.v()),
        max_abs_difference(flushed.states(), raw.states()),
    );
    println!("flush vs raw after 1000 steps: max |dv| = {dv:e}, max |dw| = {dw:e} ({acted} values flushed in step 1)");
    assert!(dv < 1e-140 && dw < 1e-140);
}

#[test]
fn protocols_lay_down_the_paper_segments_and_break() {
    let grid = Grid::paper_electrical();
    let m = AlievPanfilov::default();
    let p = Protocol::default();
    let s = p.initial_state(&grid, &m).unwrap();
    let w = s.state_field(0);
    let excited: Vec<_> = (0..grid.len())
        .filter(|&c| s.v()[c] == 1.0)
        .map(|c| grid.ij(c))
        .collect();
    let refractory: Vec<_> = (0..grid.len())
        .filter(|&c| w[c] == 1.0)
        .map(|c| grid.ij(c))
        .collect();
    assert_eq!(excited.len(), 80 * 4);
    assert_eq!(refractory.len(), 80 * 3);
    assert!(excited
        .iter()
        .all(|&(i, j)| (60..140).contains(&i) && (100..104).contains(&j)));
    assert!(refractory
        .iter()
        .all(|&(i, j)| (60..140).contains(&i) && (98..101).contains(&j)));
    let overlap = excited.iter().filter(|e| refractory.contains(e)).count();
    assert_eq!(overlap, 80, "one row of overlap");
    assert_eq!(
        p,
        toml::from_str::<Protocol>("kind = \"broken-wave\"").unwrap()
    );
    let literal: Protocol = toml::from_str("kind = \"literal\"\n[segments]\nw_r = 0.5").unwrap();
    assert_eq!(
        literal.segments(&Grid::paper_electrical()).unwrap().w_r,
        0.5
    );
    assert!(toml::from_str::<Protocol>("kind = \"ring\"").is_err());
    // the break keeps only -40 <= X < 40, Y >= 2
    let b = BrokenWave::default();
    let mut s = TissueState::from_fields(
        &grid,
        &m,
        30.0,
        vec![0.5; grid.len()],
        vec![0.7; grid.len()],
    )
    .unwrap();
    b.apply_break(&grid, &m, &mut s);
    for c in 0..grid.len() {
        let (i, j) = grid.ij(c);
        let kept = (60..140).contains(&i) && j >= 102;
        assert_eq!(s.v()[c], if kept { 0.5 } else { 0.0 });
        assert_eq!(s.states()[c], if kept { 0.7 } else { 0.0 });
    }
}

#[test]
fn prerun_config_parses_and_validates() {
    let cfg: Prerun = toml::from_str("t_end = 50.0\n[protocol]\nkind = \"literal\"").unwrap();
    assert_eq!(cfg.t_end, 50.0);
    assert!(matches!(cfg.protocol, Protocol::Literal(_)));
    let tissue: Tissue = toml::from_str("").unwrap();
    assert_eq!(tissue.dt, 0.02);
    let bad: Tissue = toml::from_str("dt = 0.5").unwrap();
    assert!(matches!(
        bad.paper_stepper_in::<f64>(),
        Err(Error::UnstableTimeStep { .. })
    ));
}

/// The full rigid pre-run of SPEC §4 (200 x 200 to T = 600, 1.2e9 cell updates):
/// release mode only, `cargo test --release --test tissue -- --ignored`.
#[test]
#[ignore]
fn broken_wave_persists_and_literal_dies_out_by_t600() {
    let tissue = Tissue::default();
    let broken = Prerun::default().run_paper_in::<f64>(&tissue).unwrap();
    let max_v = broken.v().iter().copied().fold(f64::MIN, f64::max);
    let excited = broken.v().iter().filter(|&&v| v > 0.5).count();
    println!("broken wave at T = 600: max v {max_v}, excited nodes {excited}");
    assert!(max_v > 0.9 && excited > 500);
    let literal = Prerun {
        protocol: Protocol::Literal(Literal::default()),
        ..Prerun::default()
    }
    .run_paper_in::<f64>(&tissue)
    .unwrap();
    let max_v = literal.v().iter().copied().fold(f64::MIN, f64::max);
    println!("literal at T = 600: max v {max_v}");
    assert!(max_v < 0.1);
}

/// The `f32` path from the `f64` broken-wave start rounded to `f32`: bitwise independent
/// of the thread count, and close to the `f64` run after 500 steps (`t = 10`, the front
/// has moved about 10 nodes).
#[test]
fn f32_tissue_tracks_f64_and_is_bitwise_independent_of_the_thread_count() {
    let grid = layout_grid();
    assert_layouts_differ(grid);
    let start = small_protocol(20.0)
        .initial_state(&grid, &AlievPanfilov::default())
        .unwrap();
    let run = |threads: usize, single: bool| {
        in_pool(threads, || {
            let st = stepper(grid, Scheme::SemiImplicit);
            if single {
                let model = st.model().to_precision::<f32>();
                let d = st.diffusion().to_precision::<f32>();
                let mut st = TissueStepper::try_new(model, d, Scheme::SemiImplicit, 0.02).unwrap();
                let mut s = start.to_precision::<f32>().unwrap();
                st.run(&mut s, 500, &NoSource).unwrap();
                s.to_precision::<f64>().unwrap()
            } else {
                let mut st = st;
                let mut s = start.clone();
                st.run(&mut s, 500, &NoSource).unwrap();
                s
            }
        })
    };
    let (one, two, exact) = (run(1, true), run(2, true), run(1, false));
    assert_eq!(one, two, "f32: 1 and 2 threads");
    assert!(exact.v().iter().any(|&v| v > 0.5), "a wave is present");
    let (dv, dw) = (
        max_abs_difference(one.v(), exact.v()),
        max_abs_difference(one.states(), exact.states()),
    );
    println!("f32 vs f64 after 500 steps: max |dv| = {dv:e}, max |dw| = {dw:e}");
    // bound: the f32 kernel is within 4 f32 ulps of the f64 one per step (measured
    // 2.2 in tests/ionic_cell.rs), and these errors at most add up linearly over the
    // 500 steps, relative to the largest value of each field
    let linear = |field: &[f64]| {
        let scale = field.iter().fold(0.0_f64, |m, x| m.max(x.abs()));
        500.0 * 4.0 * f64::from(f32::EPSILON) * scale
    };
    let (bound_v, bound_w) = (linear(exact.v()), linear(exact.states()));
    assert!(
        dv < bound_v && dw < bound_w,
        "{dv} > {bound_v} or {dw} > {bound_w}"
    );
}

/// `[prerun] precision = "f32"`: parsed, left out of the serialised default (so the
/// cache key of existing `f64` configurations is unchanged), and the pre-run then takes
/// the `f32` path (its result differs from the `f64` run by round-off only).
#[test]
fn prerun_precision_key_selects_the_f32_path() {
    let parsed: Prerun = toml::from_str("precision = \"f32\"").unwrap();
    assert_eq!(parsed.precision, Precision::F32);
    assert!(toml::from_str::<Prerun>("precision = \"f16\"").is_err());
    assert!(!toml::to_string(&Prerun::default())
        .unwrap()
        .contains("precision"));
    let tissue = Tissue {
        grid: Grid::try_new(64, 64, 1.0, [-32.0, -32.0]).unwrap(),
        ..Tissue::default()
    };
    let base = Prerun {
        protocol: small_protocol(20.0),
        t_end: 10.0,
        ..Prerun::default()
    };
    let single = Prerun {
        precision: Precision::F32,
        ..base
    };
    // the precision key is dispatched by the study's pre-run
    let prerun = |prerun| {
        cardiomech::study::prerun_state(&cardiomech::study::Config {
            tissue,
            prerun,
            ..Default::default()
        })
        .unwrap()
    };
    let (s32, s64) = (prerun(single), prerun(base));
    assert_eq!(
        s32,
        base.run_paper_in::<f32>(&tissue)
            .unwrap()
            .to_precision()
            .unwrap()
    );
    let dv = s32
        .v()
        .iter()
        .zip(s64.v())
        .map(|(a, b)| (a - b).abs())
        .fold(0.0, f64::max);
    // 500 steps: the linear-accumulation bound of the test above (|v| <= 1)
    assert!(
        dv > 0.0 && dv < 500.0 * 4.0 * f64::from(f32::EPSILON),
        "{dv}"
    );
}

/// Each kernel variant on a tissue: bitwise independent of the thread count, in `f64`
/// and `f32`, and within round-off of the other variant after 500 steps (the kernels
/// differ by a few ulps per step; bound: 8 ulps per step, accumulated linearly).
#[test]
fn every_kernel_variant_is_thread_count_independent_and_agrees_with_the_other() {
    let grid = layout_grid();
    assert_layouts_differ(grid);
    let start = small_protocol(20.0)
        .initial_state(&grid, &AlievPanfilov::default())
        .unwrap();
    let run = |kernel: Kernel, threads: usize, single: bool| {
        in_pool(threads, || {
            let model = AlievPanfilov::default().with_kernel(kernel);
            let d = ConstantDiagonal::try_new(grid, 2.0, 1.0).unwrap();
            if single {
                let (model, d) = (model.to_precision::<f32>(), d.to_precision::<f32>());
                let mut st = TissueStepper::try_new(model, d, Scheme::SemiImplicit, 0.02).unwrap();
                let mut s = start.to_precision::<f32>().unwrap();
                st.run(&mut s, 500, &NoSource).unwrap();
                s.to_precision::<f64>().unwrap()
            } else {
                let mut st = TissueStepper::try_new(model, d, Scheme::SemiImplicit, 0.02).unwrap();
                let mut s = start.clone();
                st.run(&mut s, 500, &NoSource).unwrap();
                s
            }
        })
    };
    let mut results = Vec::new();
    for kernel in [Kernel::DivisionFree, Kernel::Divide] {
        for single in [false, true] {
            let one = run(kernel, 1, single);
            assert_eq!(one, run(kernel, 2, single), "{kernel}, f32 {single}");
            results.push(one);
        }
    }
    let ulps = |single: bool| {
        if single {
            f64::from(f32::EPSILON)
        } else {
            f64::EPSILON
        }
    };
    for (pair, single) in [((0, 2), false), ((1, 3), true)] {
        let (a, b) = (&results[pair.0], &results[pair.1]);
        assert_ne!(a, b, "different arithmetic (f32 {single})");
        let dv = max_abs_difference(a.v(), b.v());
        let dw = max_abs_difference(a.states(), b.states());
        let bound = 500.0 * 8.0 * ulps(single) * 2.0;
        assert!(
            dv < bound && dw < bound,
            "f32 {single}: {dv}, {dw} > {bound}"
        );
    }
}

/// `[tissue] kernel`: parsed, left out of the serialised default, refused with its
/// name when unknown, and selecting the kernel of the pre-run's model.
#[test]
fn prerun_kernel_key_selects_the_variant() {
    for kernel in [Kernel::DivisionFree, Kernel::Divide] {
        let parsed: Tissue = toml::from_str(&format!("kernel = \"{kernel}\"")).unwrap();
        assert_eq!(parsed.kernel, kernel);
        let stepper = parsed.paper_stepper_in::<f32>().unwrap();
        assert_eq!(stepper.model().kernel(), kernel);
        let stepper = parsed.paper_stepper_in::<f64>().unwrap();
        assert_eq!(stepper.model().kernel(), kernel);
    }
    let auto = Tissue::default();
    assert_eq!(auto.kernel, Kernel::Auto);
    let stepper = auto.paper_stepper_in::<f64>().unwrap();
    assert_eq!(stepper.model().kernel(), Kernel::Auto.resolve());
    assert!(!toml::to_string(&auto).unwrap().contains("kernel"));
    let err = toml::from_str::<Tissue>("kernel = \"fastest\"").unwrap_err();
    assert!(err.to_string().contains("fastest"), "{err}");
}
