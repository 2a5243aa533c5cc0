//! What a sweep computes: [`SweepPlan`] (a base configuration and its swept keys) and
//! its [`Point`]s.

use super::{ParamRange, Shard, SweepAxis, SweepKey};
use crate::error::{Error, Result};
use crate::io::Lattice;
use crate::study::Config;

/// One point of a sweep: indices into the axes' ranges and the values there.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Point {
    /// Index into the first axis (`beta` in the paper's map).
    pub i: usize,
    /// Index into the second axis (`Gs`; 0 for a sweep along one key).
    pub j: usize,
    /// The value of the first axis's key.
    pub x: f64,
    /// The value of the second axis's key (`None` for a sweep along one key).
    pub y: Option<f64>,
}

/// What a sweep computes: a base configuration and the values of one or two of its
/// keys ([`SweepAxis`]); the paper's map is [`SweepPlan::new`], over `beta` and `Gs`.
#[derive(Clone, Debug, PartialEq)]
pub struct SweepPlan {
    /// The configuration of every point, except the swept keys.
    pub config: Config,
    /// The first swept key (x axis of the maps).
    pub x: SweepAxis,
    /// The second swept key (y axis), if any.
    pub y: Option<SweepAxis>,
}

impl SweepPlan {
    /// The plan of `config` over `beta x gs` (the paper's map), with `config`'s kernel
    /// resolved ([`Config::resolved`]): every point of a sweep directory, on whichever
    /// machine computes it, runs the kernel of the plan.
    pub fn new(config: Config, beta: ParamRange, gs: ParamRange) -> Self {
        Self {
            config: config.resolved(),
            x: SweepAxis {
                key: SweepKey::beta(),
                range: beta,
            },
            y: Some(SweepAxis {
                key: SweepKey::gs(),
                range: gs,
            }),
        }
    }

    /// The plan of `config` over one or two keys (`cardiomech sweep --over`), the
    /// kernel resolved as in [`SweepPlan::new`].
    ///
    /// # Errors
    /// [`Error::Config`] for no axis, more than two, a key swept twice, a key that is
    /// not a number of `config` or a value it refuses (each naming the key).
    pub fn over(config: Config, axes: Vec<SweepAxis>) -> Result<Self> {
        let mut axes = axes.into_iter();
        let (Some(x), y, None) = (axes.next(), axes.next(), axes.next()) else {
            return Err(Error::Config(
                "a sweep varies one or two keys (--over KEY=start:stop:step, at most twice)".into(),
            ));
        };
        if y.as_ref().is_some_and(|y| y.key.path() == x.key.path()) {
            return Err(Error::Config(format!(
                "sweep key `{}` is swept twice",
                x.key
            )));
        }
        let plan = Self {
            config: config.resolved(),
            x,
            y,
        };
        for axis in plan.axes() {
            axis.key.get(&plan.config)?;
            for value in axis.range.values() {
                axis.key.set(&mut plan.config.clone(), value)?;
            }
        }
        Ok(plan)
    }

    /// The swept axes, first (x) then second (y).
    pub fn axes(&self) -> impl Iterator<Item = &SweepAxis> {
        std::iter::once(&self.x).chain(&self.y)
    }

    /// Number of values along the second axis (1 for a sweep along one key).
    fn ny(&self) -> usize {
        self.y.as_ref().map_or(1, |y| y.range.len())
    }

    /// Number of points.
    pub fn len(&self) -> usize {
        self.x.range.len() * self.ny()
    }

    /// Always `false`: a plan has at least one point.
    pub fn is_empty(&self) -> bool {
        false
    }

    /// Every point, sorted by the first key, then the second (point `n` has
    /// `i = n / ny`).
    pub fn points(&self) -> Vec<Point> {
        let ny = self.ny();
        (0..self.len())
            .map(|n| {
                let (i, j) = (n / ny, n % ny);
                Point {
                    i,
                    j,
                    x: self.x.range.value(i),
                    y: self.y.as_ref().map(|y| y.range.value(j)),
                }
            })
            .collect()
    }

    /// The points of `shard` (see [`Shard::contains`]), sorted.
    pub fn shard_points(&self, shard: Shard) -> Vec<Point> {
        self.points()
            .into_iter()
            .enumerate()
            .filter(|(n, _)| shard.contains(*n))
            .map(|(_, p)| p)
            .collect()
    }

    /// The keys and values of `point`.
    pub fn point_values(&self, point: &Point) -> Vec<(&SweepKey, f64)> {
        std::iter::once((&self.x.key, point.x))
            .chain(self.y.as_ref().zip(point.y).map(|(y, v)| (&y.key, v)))
            .collect()
    }

    /// `KEY<value>` of each swept key joined by `_`, the name of its record and case
    /// directory (e.g. `beta0.15_gs0.2`, `ionic.tau_si30`).
    pub fn point_name(&self, point: &Point) -> String {
        self.point_values(point)
            .iter()
            .map(|(key, value)| format!("{key}{value}"))
            .collect::<Vec<_>>()
            .join("_")
    }

    /// The configuration of `point`: the base with its swept keys set.
    ///
    /// # Errors
    /// A value that the configuration refuses ([`SweepKey::set`]).
    pub fn point_config(&self, point: &Point) -> Result<Config> {
        let mut config = self.config.clone();
        for (key, value) in self.point_values(point) {
            key.set(&mut config, value)?;
        }
        Ok(config)
    }

    /// The swept plane as a map lattice (the first key along x; one row for a sweep
    /// along one key).
    pub fn lattice(&self) -> Lattice {
        let y = self.y.as_ref().map_or_else(
            || ParamRange::single(0.0).expect("0 is a valid value").axis(),
            |y| y.range.axis(),
        );
        Lattice::new(self.x.range.axis(), y)
    }

    /// Index of `point` in [`SweepPlan::lattice`]'s layout (`j * len(x) + i`).
    pub fn lattice_index(&self, point: &Point) -> usize {
        point.j * self.x.range.len() + point.i
    }

    /// Whether two plans compute the same points: the same axes and the same base
    /// configuration up to the swept keys (which every point overrides). A plan whose
    /// configuration refuses its first point agrees with none.
    pub fn agrees_with(&self, other: &SweepPlan) -> bool {
        let base = |plan: &SweepPlan| plan.point_config(&plan.points()[0]).ok();
        let mine = base(self);
        self.x == other.x && self.y == other.y && mine.is_some() && mine == base(other)
    }
}
