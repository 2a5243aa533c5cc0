//! The models of a study, chosen in its configuration — `[ionic]`, `[material]`,
//! `[activation]` and `[sac]`, each a tagged table holding the library's own model type
//! — and the one place where a configuration becomes concrete types: [`with_stepper`]
//! (and [`with_ionic_model`] for the rigid pre-run) hands a generic computation the
//! stepper of the configured models, in the configured precision.

use serde::de::DeserializeOwned;
use serde::{Deserialize, Deserializer, Serialize};

use crate::constitutive::{
    ActiveStrain, HolzapfelOgden, NeoHookean, PaperMaterial, QuadraticPenalty, StrainEnergy, Vec2,
};
use crate::coupled::{CoupledSetup, CoupledStepper, Stepping};
use crate::error::Result;
use crate::fibres::FibreField;
use crate::ionic::{
    AlievPanfilov, BuenoOrovio, FentonKarma, IonicModel, LuoRudy1991, MitchellSchaeffer, Presets,
};
use crate::kinematics::{
    ActivationLaw, LinearActivation, NormalisedActivation, SaturatingActivation,
};
use crate::real::{Precision, Real};

use super::Config;

/// The ionic model (the `[ionic]` table, tagged by `model`), e.g.
///
/// ```toml
/// [ionic]
/// model = "mitchell-schaeffer"
/// tau_close = 150.0
/// ```
///
/// or, for a model with published parameter sets, a `preset` and keys that override it:
///
/// ```toml
/// [ionic]
/// model = "bueno-orovio"
/// preset = "endo"
/// tau_si = 3.0
/// ```
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(tag = "model", rename_all = "kebab-case")]
pub enum IonicChoice {
    /// [`AlievPanfilov`] (the paper's; default).
    AlievPanfilov(AlievPanfilov),
    /// [`MitchellSchaeffer`] (2003).
    MitchellSchaeffer(MitchellSchaeffer),
    /// [`FentonKarma`] (1998), presets `br` (default), `mbr`, `mlr-i`, `gp`.
    FentonKarma(Preset<FentonKarma>),
    /// [`BuenoOrovio`] (2008), presets `epi` (default), `endo`, `m`, `pb`, `tnnp`.
    BuenoOrovio(Preset<BuenoOrovio>),
    /// [`LuoRudy1991`] (dimensional: mV, ms), the paper's parameters with any key
    /// overridden.
    #[serde(rename = "luo-rudy-1991")]
    LuoRudy1991(LuoRudy1991),
}

/// A model's parameters chosen by a published set ([`Presets`]) with keys overriding
/// it: the TOML table `preset = "NAME"` (default: the first set) plus any of the model's
/// parameter keys. It serialises as the preset's name and *every* parameter, so that a
/// written configuration reads back to the same values whatever the sets become.
/// Unknown keys and unknown presets are refused, naming them.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Preset<M> {
    /// The name of the set the parameters started from.
    pub preset: &'static str,
    /// The parameters (the set's, with the overrides).
    pub parameters: M,
}

impl<M: Presets> Preset<M> {
    /// The set called `name`, without overrides.
    ///
    /// # Errors
    /// [`crate::Error::Config`] naming an unknown preset.
    pub fn named(name: &str) -> Result<Self> {
        let (preset, parameters) = M::try_preset(name).map_err(crate::Error::Config)?;
        Ok(Self { preset, parameters })
    }
}

impl<M: Presets> Default for Preset<M> {
    fn default() -> Self {
        let (preset, parameters) = M::PRESETS[0];
        Self { preset, parameters }
    }
}

impl<M: Presets + Serialize> Serialize for Preset<M> {
    fn serialize<S: serde::Serializer>(&self, serializer: S) -> Result<S::Ok, S::Error> {
        let mut table = toml::Table::new();
        table.insert("preset".into(), toml::Value::String(self.preset.into()));
        let parameters =
            toml::Table::try_from(self.parameters).map_err(serde::ser::Error::custom)?;
        table.extend(parameters);
        table.serialize(serializer)
    }
}

impl<'de, M: Presets + Serialize + DeserializeOwned> Deserialize<'de> for Preset<M> {
    fn deserialize<D: Deserializer<'de>>(deserializer: D) -> Result<Self, D::Error> {
        use serde::de::Error as _;
        let mut overrides = toml::Table::deserialize(deserializer)?;
        let name = match overrides.remove("preset") {
            None => M::PRESETS[0].0.to_string(),
            Some(toml::Value::String(name)) => name,
            Some(other) => {
                return Err(D::Error::custom(format!(
                    "preset: expected the name of a set, not {other}"
                )))
            }
        };
        let (preset, base) = M::try_preset(&name).map_err(D::Error::custom)?;
        let mut table = toml::Table::try_from(base).map_err(D::Error::custom)?;
        table.extend(overrides);
        let parameters = M::deserialize(toml::Value::Table(table))
            .map_err(|e| D::Error::custom(e.message().trim()))?;
        Ok(Self { preset, parameters })
    }
}

impl Default for IonicChoice {
    fn default() -> Self {
        Self::AlievPanfilov(AlievPanfilov::default())
    }
}

impl IonicChoice {
    /// The model's name ([`IonicModel::name`], the `model` of the table).
    pub fn name(&self) -> &str {
        match self {
            Self::AlievPanfilov(m) => IonicModel::<f64>::name(m),
            Self::MitchellSchaeffer(m) => IonicModel::<f64>::name(m),
            Self::FentonKarma(m) => IonicModel::<f64>::name(&m.parameters),
            Self::BuenoOrovio(m) => IonicModel::<f64>::name(&m.parameters),
            Self::LuoRudy1991(m) => IonicModel::<f64>::name(m),
        }
    }

    /// Checks the parameters of models whose serde form does not.
    ///
    /// # Errors
    /// [`crate::Error::InvalidParameter`] naming the parameter.
    pub fn validate(&self) -> Result<()> {
        match self {
            Self::AlievPanfilov(_) => Ok(()),
            Self::MitchellSchaeffer(m) => m.validate(),
            Self::FentonKarma(m) => m.parameters.validate(),
            Self::BuenoOrovio(m) => m.parameters.validate(),
            Self::LuoRudy1991(m) => m.validate(),
        }
    }
}

/// A tagged table whose tag may be left out: `tag = default` is then implied (so that
/// `[activation]\nbeta = 0.2` is the linear law), for the `deserialize_with` of the
/// configuration's model tables.
fn with_default_tag<'de, D, T>(deserializer: D, tag: &str, default: &str) -> Result<T, D::Error>
where
    D: Deserializer<'de>,
    T: DeserializeOwned,
{
    let mut table = toml::Table::deserialize(deserializer)?;
    table
        .entry(tag)
        .or_insert_with(|| toml::Value::String(default.into()));
    T::deserialize(toml::Value::Table(table)).map_err(serde::de::Error::custom)
}

/// `[ionic]`, `model = "aliev-panfilov"` when left out.
pub(super) fn ionic_table<'de, D: Deserializer<'de>>(d: D) -> Result<IonicChoice, D::Error> {
    with_default_tag(d, "model", "aliev-panfilov")
}

/// `[material]`, `kind = "neo-hookean-penalty"` when left out.
pub(super) fn material_table<'de, D: Deserializer<'de>>(d: D) -> Result<MaterialChoice, D::Error> {
    with_default_tag(d, "kind", "neo-hookean-penalty")
}

/// `[activation]`, `kind = "linear"` when left out.
pub(super) fn activation_table<'de, D: Deserializer<'de>>(
    d: D,
) -> Result<ActivationChoice, D::Error> {
    with_default_tag(d, "kind", "linear")
}

/// The tissue's strain energy (the `[material]` table, tagged by `kind`): an
/// active-strain composition `W(Fe) + U(J)` of a passive law and a volumetric penalty,
/// e.g.
///
/// ```toml
/// [material]
/// kind = "holzapfel-ogden"
/// [material.passive]
/// a = 2000.0
/// b = 8.023
/// a_f = 626237.0
/// b_f = 16.026
/// [material.volumetric]
/// alpha = 1200.0
/// ```
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "kebab-case", deny_unknown_fields)]
pub enum MaterialChoice {
    /// The paper's neo-Hookean law with a quadratic penalty (default: `mu = 2000`,
    /// `alpha = 1200`).
    NeoHookeanPenalty {
        /// `W = mu/2 (Fe : Fe - 2)` (SPEC §1).
        #[serde(default = "paper_neo_hookean")]
        passive: NeoHookean,
        /// `U = alpha/2 (J - 1)^2`.
        #[serde(default = "paper_penalty")]
        volumetric: QuadraticPenalty,
    },
    /// Holzapfel–Ogden (2009) isotropic and fibre terms with the quadratic penalty
    /// (default: the 2009 myocardium fit scaled so that `a` is the paper's `mu = 2000`).
    HolzapfelOgden {
        /// The Holzapfel–Ogden passive law.
        #[serde(default = "holzapfel_ogden_paper_units")]
        passive: HolzapfelOgden,
        /// `U = alpha/2 (J - 1)^2`.
        #[serde(default = "paper_penalty")]
        volumetric: QuadraticPenalty,
    },
}

impl Default for MaterialChoice {
    fn default() -> Self {
        Self::NeoHookeanPenalty {
            passive: paper_neo_hookean(),
            volumetric: paper_penalty(),
        }
    }
}

impl MaterialChoice {
    /// The kind's name (`kind` of the table).
    pub fn name(&self) -> &'static str {
        match self {
            Self::NeoHookeanPenalty { .. } => "neo-hookean-penalty",
            Self::HolzapfelOgden { .. } => "holzapfel-ogden",
        }
    }
}

fn paper_neo_hookean() -> NeoHookean {
    NeoHookean {
        mu: PaperMaterial::PAPER_MU,
    }
}

fn paper_penalty() -> QuadraticPenalty {
    QuadraticPenalty {
        alpha: PaperMaterial::PAPER_ALPHA,
    }
}

fn holzapfel_ogden_paper_units() -> HolzapfelOgden {
    let factor = PaperMaterial::PAPER_MU / HolzapfelOgden::MYOCARDIUM_2009.a();
    HolzapfelOgden::MYOCARDIUM_2009
        .scaled(factor)
        .expect("a positive factor")
}

/// The activation law `gamma(v)` (the `[activation]` table, tagged by `kind`).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "kebab-case")]
pub enum ActivationChoice {
    /// The paper's `gamma = -beta v` (default `beta = 0.15`).
    Linear(LinearActivation),
    /// `gamma = -gamma_max tanh(beta v / gamma_max)`.
    Saturating(SaturatingActivation),
    /// `gamma = -beta clamp((v - v_rest) / (v_peak - v_rest), 0, 1)`, for dimensional
    /// ionic models (e.g. Luo–Rudy 1991 in mV).
    Normalised(NormalisedActivation),
}

impl Default for ActivationChoice {
    fn default() -> Self {
        Self::Linear(LinearActivation { beta: 0.15 })
    }
}

impl ActivationChoice {
    /// The kind's name (`kind` of the table).
    pub fn name(&self) -> &'static str {
        match self {
            Self::Linear(_) => "linear",
            Self::Saturating(_) => "saturating",
            Self::Normalised(_) => "normalised",
        }
    }

    /// The contraction ratio `beta = -gamma'(0)` (what `--beta` sets).
    pub fn beta(&self) -> f64 {
        match self {
            Self::Linear(law) => law.beta,
            Self::Saturating(law) => law.beta(),
            Self::Normalised(law) => law.beta(),
        }
    }

    /// The same law with contraction ratio `beta`.
    ///
    /// # Errors
    /// As the law's constructor ([`SaturatingActivation::try_new`] needs `beta >= 0`,
    /// [`NormalisedActivation::try_new`] `0 <= beta < 1`).
    pub fn with_beta(self, beta: f64) -> Result<Self> {
        Ok(match self {
            Self::Linear(_) => Self::Linear(LinearActivation { beta }),
            Self::Saturating(law) => {
                Self::Saturating(SaturatingActivation::try_new(beta, law.gamma_max())?)
            }
            Self::Normalised(law) => Self::Normalised(NormalisedActivation::try_new(
                beta,
                law.v_rest(),
                law.v_peak(),
            )?),
        })
    }
}

/// A computation over the coupled stepper of any models, in any precision: what
/// [`with_stepper`] runs on the configured ones. The model types are `'static` (they
/// own their parameters), so that a computation may keep the stepper behind a trait
/// object ([`super::SteppedCase`]).
pub trait StepperVisitor {
    /// What the computation returns.
    type Output;

    /// Runs the computation; `build` makes a fresh stepper of the configured models
    /// (it may be called more than once, e.g. when a checkpoint is found unusable).
    ///
    /// # Errors
    /// The computation's own.
    fn visit<T, M, E, A>(
        self,
        build: &mut dyn FnMut() -> Result<CoupledStepper<M, E, A, T>>,
    ) -> Result<Self::Output>
    where
        T: Real,
        M: IonicModel<T> + 'static,
        E: StrainEnergy + 'static,
        A: ActivationLaw + 'static;
}

/// A computation over any ionic model in any precision: what [`with_ionic_model`] runs
/// on the configured one.
pub trait IonicVisitor {
    /// What the computation returns.
    type Output;

    /// Runs the computation with `model`.
    ///
    /// # Errors
    /// The computation's own.
    fn visit<T: Real, M: IonicModel<T> + Clone + 'static>(self, model: M) -> Result<Self::Output>;
}

/// Runs `visitor` with the ionic model of `config` (`[ionic]`, and for Aliev–Panfilov
/// `[tissue] kernel`) in precision `precision`: the one place where the model and
/// the float type are chosen.
///
/// # Errors
/// Invalid model parameters; the visitor's errors.
pub fn with_ionic_model<V: IonicVisitor>(
    config: &Config,
    precision: Precision,
    visitor: V,
) -> Result<V::Output> {
    fn in_precision<T: Real, V: IonicVisitor>(config: &Config, visitor: V) -> Result<V::Output> {
        config.ionic.validate()?;
        match &config.ionic {
            IonicChoice::AlievPanfilov(m) => {
                visitor.visit(m.configured_in::<T>(config.tissue.kernel))
            }
            IonicChoice::MitchellSchaeffer(m) => visitor.visit::<T, _>(*m),
            IonicChoice::FentonKarma(m) => visitor.visit::<T, _>(m.parameters),
            IonicChoice::BuenoOrovio(m) => visitor.visit::<T, _>(m.parameters),
            IonicChoice::LuoRudy1991(m) => visitor.visit::<T, _>(*m),
        }
    }
    match precision {
        Precision::F64 => in_precision::<f64, V>(config, visitor),
        Precision::F32 => in_precision::<f32, V>(config, visitor),
    }
}

/// The names of the states after `v` of `config`'s ionic model (`[ionic]`), in state
/// order.
///
/// # Errors
/// Invalid model parameters.
pub fn ionic_state_names(config: &Config) -> Result<Vec<&'static str>> {
    struct Names;
    impl IonicVisitor for Names {
        type Output = Vec<&'static str>;
        fn visit<T: Real, M: IonicModel<T> + Clone + 'static>(
            self,
            model: M,
        ) -> Result<Self::Output> {
            Ok(model.state_names().to_vec())
        }
    }
    with_ionic_model(config, Precision::F64, Names)
}

/// Runs `visitor` with the coupled stepper of `config`'s models (`[ionic]`,
/// `[material]`, `[activation]`, `[sac]`) in `[coupling] precision`.
///
/// # Errors
/// As [`with_ionic_model`].
pub fn with_stepper<V: StepperVisitor>(config: &Config, visitor: V) -> Result<V::Output> {
    with_ionic_model(
        config,
        config.coupling.precision,
        Materials { config, visitor },
    )
}

/// A computation over any strain energy and activation law: what [`with_mechanics`]
/// runs on the configured ones.
pub trait MechanicsVisitor {
    /// What the computation returns.
    type Output;

    /// Runs the computation with `energy` and `law`.
    ///
    /// # Errors
    /// The computation's own.
    fn visit<E, A>(self, energy: E, law: A) -> Result<Self::Output>
    where
        E: StrainEnergy + Clone + 'static,
        A: ActivationLaw + Clone + 'static;
}

/// Runs `visitor` with the strain energy of `[material]` and the activation law of
/// `[activation]`.
///
/// # Errors
/// The visitor's errors.
pub fn with_mechanics<V: MechanicsVisitor>(config: &Config, visitor: V) -> Result<V::Output> {
    fn with_energy<V: MechanicsVisitor, E: StrainEnergy + Clone + 'static>(
        config: &Config,
        energy: E,
        visitor: V,
    ) -> Result<V::Output> {
        match config.activation {
            ActivationChoice::Linear(law) => visitor.visit(energy, law),
            ActivationChoice::Saturating(law) => visitor.visit(energy, law),
            ActivationChoice::Normalised(law) => visitor.visit(energy, law),
        }
    }
    match config.material {
        MaterialChoice::NeoHookeanPenalty {
            passive,
            volumetric,
        } => with_energy(config, ActiveStrain::new(passive, volumetric), visitor),
        MaterialChoice::HolzapfelOgden {
            passive,
            volumetric,
        } => with_energy(config, ActiveStrain::new(passive, volumetric), visitor),
    }
}

/// The second stage of [`with_stepper`]: the material and the activation law.
struct Materials<'a, V> {
    config: &'a Config,
    visitor: V,
}

impl<V: StepperVisitor> IonicVisitor for Materials<'_, V> {
    type Output = V::Output;

    fn visit<T: Real, M: IonicModel<T> + Clone + 'static>(self, model: M) -> Result<V::Output> {
        let config = self.config;
        with_mechanics(
            config,
            Build {
                config,
                model,
                visitor: self.visitor,
                precision: std::marker::PhantomData,
            },
        )
    }
}

/// The last stage of [`with_stepper`]: hands the visitor a builder of the stepper.
struct Build<'a, T, M, V> {
    config: &'a Config,
    model: M,
    visitor: V,
    precision: std::marker::PhantomData<T>,
}

impl<T: Real, M: IonicModel<T> + Clone + 'static, V: StepperVisitor> MechanicsVisitor
    for Build<'_, T, M, V>
{
    type Output = V::Output;

    fn visit<E, A>(self, energy: E, law: A) -> Result<V::Output>
    where
        E: StrainEnergy + Clone + 'static,
        A: ActivationLaw + Clone + 'static,
    {
        let (config, model) = (self.config, self.model);
        self.visitor
            .visit(&mut || coupled_stepper(config, model.clone(), energy.clone(), law.clone()))
    }
}

/// The coupled stepper of `config`'s tissue, stepping and SAC with the given models.
///
/// # Errors
/// As [`CoupledStepper::try_new`]; invalid SAC parameters.
pub fn coupled_stepper<T, M, E, A>(
    config: &Config,
    model: M,
    energy: E,
    law: A,
) -> Result<CoupledStepper<M, E, A, T>>
where
    T: Real,
    M: IonicModel<T>,
    E: StrainEnergy,
    A: ActivationLaw,
{
    let cfg = &config.coupling;
    let setup = CoupledSetup {
        grid: config.tissue.grid,
        spacing: config.mechanics.spacing,
        conductivity: cfg.conductivity,
        fibres: FibreField::uniform(Vec2::new(cfg.fibre[0], cfg.fibre[1]))?,
        stepping: Stepping {
            dt: config.tissue.dt,
            mechanics_interval: cfg.mechanics_interval,
            scheme: config.tissue.scheme,
        },
        newton: config.mechanics.newton_options(),
    };
    let sac = crate::coupled::StretchActivatedCurrent::try_new(config.sac.gs, config.sac.form)?
        .with_reversal(config.sac.reversal)?;
    CoupledStepper::try_new(&setup, model, energy, law, sac)
}
