//! One mechanics interval of the coupled problem beside the same electrical work on a
//! rigid tissue, at the paper's resolution (200 x 200 electrical nodes, 50 x 50
//! mechanics nodes, `dt = 0.02`, 50 electrical steps per mechanics solve), so the
//! coupled/rigid ratio of issue 4 item 10 (target <= 1.5) is read from one run:
//!
//! - `mechanics_interval/coupled`: restriction, the warm-started Newton solve,
//!   prolongation of `F`, the conduction tensor and SAC refresh, then 50 electrical
//!   steps with the tensor diffusion and the SAC (`CoupledStepper::advance_interval`);
//! - `mechanics_interval/rigid`: 50 steps of the rigid stepper of `cardiomech init`
//!   (constant-diagonal diffusion, no source);
//! - `mechanics_interval/measurements`: what every case measures once per interval by
//!   default ([`cardiomech::study::Measurements`]: the tips, and the pseudo-ECG at two
//!   electrodes on the deformed tissue), to be read against `coupled`.
//!
//! Both start from the same spiral: the `init` state of the default configuration
//! (cached under Cargo's target tmp directory; the first run computes it), advanced by
//! five coupled intervals so the mechanics warm start is a realistic one. Every
//! iteration restarts from a clone of that state. The split of the coupled time
//! (electrics, mechanics, transfer) over all iterations is printed at the end.
//! `cargo bench --bench coupled`.

mod aligned;

use std::hint::black_box;
use std::path::Path;
use std::time::Duration;

use cardiomech::coupled::{IntervalReport, Observer, Sample, Timings};
use cardiomech::electrics::NoSource;
use cardiomech::study::{load_or_run_init, paper_stepper, Config, Measurements};
use criterion::{criterion_group, criterion_main, BatchSize, Criterion};

fn mechanics_interval(c: &mut Criterion) {
    let config = Config::default();
    let cache = Path::new(env!("CARGO_TARGET_TMPDIR")).join("coupled-bench-init");
    let init = load_or_run_init(&config, &cache).expect("initial condition");
    let mut coupled = paper_stepper(&config).expect("coupled stepper");
    let mut state = coupled.state_from(init);
    coupled
        .run(&mut state, 5, &mut [])
        .expect("five coupled intervals");
    let mut rigid = config
        .tissue
        .paper_stepper_in::<f64>()
        .expect("rigid stepper");
    let steps = config.coupling.mechanics_interval;
    let before = *coupled.timings();

    // both run inside a rayon pool, as in the CLI: parallel loops fork from a worker
    let pool = rayon::ThreadPoolBuilder::new()
        .build()
        .expect("thread pool");
    let mut group = c.benchmark_group("mechanics_interval");
    group
        .sample_size(20)
        .measurement_time(Duration::from_secs(8));
    group.bench_function("coupled", |b| {
        b.iter_batched(
            || state.clone(),
            |mut s| {
                pool.install(|| coupled.advance_interval(black_box(&mut s)).unwrap());
                s
            },
            BatchSize::LargeInput,
        )
    });
    group.bench_function("rigid", |b| {
        b.iter_batched(
            || state.tissue.clone(),
            |mut s| {
                pool.install(|| rigid.run(black_box(&mut s), steps, &NoSource).unwrap());
                s
            },
            BatchSize::LargeInput,
        )
    });
    let mut measurements = Measurements::new(
        &config.output,
        coupled.grid(),
        coupled.mechanics_grid(),
        Some(0),
        coupled.conduction(),
        config.mechanics_dt(),
    )
    .expect("measurements");
    let report = IntervalReport {
        newton: Default::default(),
        max_abs_j_minus_1: 0.0,
        mean_abs_j_minus_1: 0.0,
    };
    let mut sampled = state.clone();
    group.bench_function("measurements", |b| {
        b.iter(|| {
            // a new time per sample, as the tracker asks
            sampled.tissue.set_t(sampled.tissue.t() + 1.0);
            let sample = Sample {
                state: &sampled,
                grid: coupled.grid(),
                mechanics_grid: coupled.mechanics_grid(),
                deformation: coupled.deformation(),
                report: &report,
                timings: &Timings::default(),
            };
            pool.install(|| measurements.observe(black_box(&sample)).unwrap())
        })
    });
    group.finish();

    let after = coupled.timings();
    let split = [
        ("electrics", after.electrics - before.electrics),
        ("mechanics", after.mechanics - before.mechanics),
        ("transfer", after.transfer - before.transfer),
    ];
    let total: f64 = split.iter().map(|(_, d)| d.as_secs_f64()).sum();
    let parts: Vec<String> = split
        .iter()
        .map(|(name, d)| format!("{name} {:.1} %", 100.0 * d.as_secs_f64() / total))
        .collect();
    println!("coupled interval split: {}", parts.join(", "));
}

// criterion's HTML plots need plotters backends this crate does not enable (it builds
// plotters with the bitmap backend only), so plots are off; the numbers are printed.
criterion_group! {
    name = benches;
    config = Criterion::default().without_plots();
    targets = mechanics_interval
}
criterion_main!(benches);
