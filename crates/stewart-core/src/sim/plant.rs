//! The simulated machine: the platform's rigid-body dynamics with leg inertia, six electric
//! cylinders (motor, screw, friction) in position mode, and the sensors a drive reports.
//!
//! Integration: the mechanism (pose on SO(3), twist) by a fixed-step fourth-order Runge-Kutta
//! Munthe-Kaas scheme (RK4 in the rotation vector relative to the step's start, with the
//! inverse of the exponential map's differential to third order), independent of the
//! controller's period. The armature current is advanced exactly for the voltage held over the
//! step (it is stiff: `L/R` = 3.9 ms, a 1 kHz loop), then held while the mechanism moves, like a
//! zero-order hold. Coulomb friction (tanh, 1 mm/s) and the servo loops are evaluated inside
//! the stages, so RK4 sees a smooth right-hand side.
//!
//! That is the `"fine"` integrator ([`Integrator::Fine`]), the reference. The `"fast"` one
//! ([`Integrator::Fast`], [`Plant::with_integrator`]) runs the drives exactly as it does, at
//! every step, and integrates the mechanism in leg coordinates at the same step by RK4,
//! `l_ddot = (M_l + m_r I)^-1 (k i - F_f(l_dot) + J^-T W_ext - Q_l l_dot - G_l)` (eq. 28 with
//! the drive's inertia), with the configuration terms `M_l`, `Q_l l_dot + G_l` and `J^-T` from
//! the rigid body once per body step (1 ms by default; `Q_l l_dot + G_l` extrapolated linearly
//! in time over it), where forward kinematics puts the pose back on the legs (docs/model.md,
//! "Integrators").

use super::drive::{armature_decay, DriveCoefficients, DriveParams, DriveState};
use super::mechanism::rkmk4_step;
pub use super::scenario::{CurrentReport, Integrator};
use crate::actuator::{
    leg_length_to_motor_angle, motor_angle_to_leg_length, motor_rad_per_leg_m, reflected_inertia_kg,
};
use crate::controller::current_lag::HeldStep;
use crate::data::Data;
use crate::dynamics::{forward_dynamics, inverse_dynamics, joint_space_terms_factored};
use crate::error::{Error, Result};
use crate::forward_kinematics::{forward_kinematics, FkSettings};
use crate::kinematics::{update_velocity, Lu6};
use crate::model::Model;
use crate::pose::{PerLeg, Pose, Twist, TwistRate, Wrench};
use nalgebra::Matrix6;
use rand_chacha::ChaCha8Rng;
use rand_core::SeedableRng;
use rand_distr::{Distribution, StandardNormal};

/// A singular Jacobian or mass matrix on the way.
fn singular() -> Error {
    Error::Singular {
        condition: f64::INFINITY,
        limit: f64::INFINITY,
    }
}

/// What the drives report at a sample.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Measurement {
    /// Leg lengths from the quantized encoders, m.
    pub leg_lengths_m: PerLeg,
    /// Motor currents with noise, offset and resolution, A.
    pub currents_a: PerLeg,
    /// The drives' leg velocity estimates, m/s: the difference of their last two encoder
    /// readings over the step, the newest being `leg_lengths_m` (position and velocity from
    /// one servo tick, as a drive latches them); with `plant.drive.velocity_filter` that
    /// difference through the drive's first-order filter at every step (lagging by about the
    /// filter's time constant and a step).
    pub leg_rates_m_s: PerLeg,
    /// Per leg (bit `i` for leg `i + 1`): the drive is at its current limit at the report's
    /// instant, its last step ([`super::drive::DriveState::current_limited`]), as CiA 402's
    /// "internal limit active" (statusword bit 11) is the drive's state when the PDO is
    /// sampled. (Latched over the period, a 50 Hz command step's velocity-loop kick at the
    /// period's start, settled by its end, held every sample of a push on a 1.2 t simulator
    /// and stopped it: `benches/bench_unseen_machines.py`.)
    pub current_limited_legs: u8,
}

/// The machine.
#[derive(Debug, Clone)]
pub struct Plant {
    model: Model,
    drive: DriveParams,
    data: Data,
    drives: [DriveState; 6],
    reflected: PerLeg,
    pose: Pose,
    twist: Twist,
    current_offset_a: PerLeg,
    rng: ChaCha8Rng,
    current_sum: PerLeg,
    current_steps: u32,
    /// The legs whose drive was current-limited in the last step (bits).
    current_limited_legs: u8,
    /// The last step's length, s (0 before the first).
    last_step_s: f64,
    /// The drives' reported velocities through `drive.velocity_filter` (m/s): None without a
    /// filter.
    reported_velocity: Option<ReportFilter>,
    /// The drives' reported currents through `drive.current_filter` (A, before noise, offset
    /// and resolution): None without a filter.
    reported_current: Option<ReportFilter>,
    /// What [`Plant::measure`] reports of the current.
    current_report: CurrentReport,
    /// The fast integrator's state; `None` for the fine one.
    fast: Option<Box<LegSpace>>,
    /// The machine's Stribeck rise of its Coulomb friction, if any ([`Plant::with_stribeck`]).
    stribeck: Option<Stribeck>,
}

/// The mechanism in leg coordinates between two body steps (the `"fast"` integrator).
#[derive(Debug, Clone)]
struct LegSpace {
    /// Plant steps per body step.
    body_ticks: usize,
    /// Plant steps done since the last body step.
    tick: usize,
    /// Leg lengths, m, and rates, m/s: the mechanism's state.
    lengths_m: PerLeg,
    rates_m_s: PerLeg,
    /// The configuration terms at the last body step and their rates over it (per second;
    /// zero before the second body step), extrapolated linearly in time to the next.
    /// `(M_l + m_r I)^-1`, 1/kg.
    inv_mass: Matrix6<f64>,
    inv_mass_rate: Matrix6<f64>,
    /// `Q_l l_dot + G_l`, N.
    bias_n: PerLeg,
    bias_rate_n_s: PerLeg,
    /// The pose and leg lengths at the last body step, and `J`'s factors there and at the
    /// body step before (`J^-T` maps a wrench, base frame, about the platform origin, to leg
    /// forces).
    body_pose: Pose,
    body_lengths_m: PerLeg,
    lu: Lu6,
    previous_lu: Option<Lu6>,
    /// The last body step's length, s.
    body_s: f64,
    /// Whether [`Plant::pose`] and [`Plant::twist`] follow every plant step (to first order
    /// from the last body step) or only the body steps.
    track_pose: bool,
    /// The drives' armature decay for `decay_dt` s, [`armature_decay`], and their coefficients
    /// for steps of `decay_dt`.
    decay: f64,
    decay_dt: f64,
    drive: Option<DriveCoefficients>,
    /// `J^-T W` at the last body step and the one before (N; `None` before the second body
    /// step) for the external wrench `W` (N, N m), kept while `W` stays the same bit for bit
    /// (a constant push is solved once per body step, not twice per plant step).
    wrench_legs: Option<(Wrench, PerLeg, Option<PerLeg>)>,
    /// Per leg: Coulomb friction, N, viscous friction, N s/m, and force per ampere, N/A (the
    /// true machine's, [`Model::leg_friction_force`]); one over the friction's smoothing
    /// velocity, s/m.
    coulomb_n: PerLeg,
    viscous_n_s_m: PerLeg,
    force_per_amp_n_a: PerLeg,
    inv_smoothing_s_m: f64,
    /// The platform file's Stribeck term ([`Model::leg_coulomb_level_n`]), if any leg has one.
    file_stribeck: Option<FileStribeck>,
}

/// The platform file's Stribeck term of the machine's friction, as the fast plant evaluates it
/// ([`Model::leg_coulomb_level_n`]): per leg `F_st` (N) and one over `v_st` (s/m).
#[derive(Debug, Clone, Copy, PartialEq)]
struct FileStribeck {
    stribeck_n: PerLeg,
    inv_velocity_s_m: f64,
}

impl FileStribeck {
    fn of(model: &Model) -> Option<Self> {
        model.has_stribeck.then(|| Self {
            stribeck_n: PerLeg::from_fn(|i, _| model.leg_drives[i].stribeck_n),
            inv_velocity_s_m: model.inv_stribeck_velocity_s_m,
        })
    }

    /// Leg `c`'s rise at leg rate `v_m_s`, N.
    #[inline]
    fn rise_n(&self, c: usize, v_m_s: f64) -> f64 {
        self.stribeck_n[c] * crate::model::stribeck_shape(v_m_s, self.inv_velocity_s_m)
    }
}

/// What the fast plant's leg accelerations need over one plant step (the drives' currents
/// and the external wrench held): `l_ddot = g (held - F_f(l_dot) - bias - rate t)`.
struct StageTerms {
    /// `(M_l + m_r I)^-1` at the step's middle, by columns, 1/kg.
    g: [[f64; 6]; 6],
    /// The drives' and the external wrench's leg forces, N.
    held: PerLeg,
    /// `Q_l l_dot + G_l` at the last body step, N, and its rate, N/s (`t` from that step).
    bias: PerLeg,
    rate: PerLeg,
    /// The friction, [`Model::leg_friction_force`]: Coulomb, N, viscous, N s/m, and one over
    /// the smoothing velocity, s/m.
    coulomb_n: PerLeg,
    viscous_n_s_m: PerLeg,
    inv_smoothing_s_m: f64,
    /// The machine's Stribeck rise of the Coulomb friction at low speed beyond its platform
    /// file's (the mismatch), if any.
    stribeck: Option<Stribeck>,
    /// The platform file's own Stribeck term, if any.
    file_stribeck: Option<FileStribeck>,
}

impl StageTerms {
    /// The leg accelerations (m/s^2) at leg rates `v` (m/s), `t` s after the last body step.
    /// Friction as [`Model::leg_friction_force`], `F_c tanh(v / v_s) + b v`; `g f` column by
    /// column as nalgebra's product sums it, on plain arrays (a quarter of the plant's
    /// instructions are its four stages a step).
    #[inline]
    fn accel(&self, v: &PerLeg, t: f64) -> PerLeg {
        let mut out = [0.0; 6];
        for (c, column) in self.g.iter().enumerate() {
            let mut coulomb = self.coulomb_n[c];
            if let Some(s) = &self.stribeck {
                coulomb *= s.factor(v[c]);
            }
            if let Some(s) = &self.file_stribeck {
                coulomb += s.rise_n(c, v[c]);
            }
            let friction = coulomb * tanh_from_exp(v[c] * self.inv_smoothing_s_m)
                + self.viscous_n_s_m[c] * v[c];
            let f = self.held[c] - friction - self.bias[c] - self.rate[c] * t;
            for (o, gc) in out.iter_mut().zip(column) {
                *o += gc * f;
            }
        }
        PerLeg::from(out)
    }
}

/// The machine's friction at low speed above its Coulomb level beyond what its platform file
/// says (the Stribeck effect of a ball screw and its seals, which the model's law,
/// [`Model::leg_friction_force`], lacks unless the file gives one): the file's Coulomb
/// friction `F_c` times `1 + (r - 1) exp(-(v / v_st)^2)` in place of `F_c`, the file's own
/// Stribeck term added as it is, `r` the breakaway (static) friction over the Coulomb
/// friction and `v_st` the Stribeck velocity (`mismatch.stribeck_ratio`,
/// `mismatch.stribeck_velocity`; [`Plant::with_stribeck`]). A plant-only law: the machine
/// the model does not match.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Stribeck {
    /// `r - 1`, the rise at rest over the Coulomb friction (dimensionless).
    excess: f64,
    /// `1 / v_st`, s/m.
    inv_velocity_s_m: f64,
}

impl Stribeck {
    /// The largest breakaway over Coulomb friction accepted (no ball screw sticks ten times
    /// harder than it slides; a larger one, or an infinite one, would only blow the plant up).
    pub const MAX_RATIO: f64 = 10.0;
    /// The Stribeck velocities accepted, m/s (below, `1 / v_st` loses its precision): the
    /// platform file's range, [`crate::params::ActuatorParams::STRIBECK_VELOCITY_RANGE_M_S`].
    pub const MIN_VELOCITY_M_S: f64 = crate::params::ActuatorParams::STRIBECK_VELOCITY_RANGE_M_S.0;
    /// See [`Stribeck::MIN_VELOCITY_M_S`].
    pub const MAX_VELOCITY_M_S: f64 = crate::params::ActuatorParams::STRIBECK_VELOCITY_RANGE_M_S.1;

    /// The law for breakaway over Coulomb friction `ratio` (0 ..= [`Stribeck::MAX_RATIO`];
    /// 1 is none) and Stribeck velocity `velocity_m_s` (m/s, within
    /// [`Stribeck::MIN_VELOCITY_M_S`] ..= [`Stribeck::MAX_VELOCITY_M_S`]); `None` for
    /// `ratio = 1`.
    pub fn new(ratio: f64, velocity_m_s: f64) -> Result<Option<Self>> {
        if !(0.0..=Self::MAX_RATIO).contains(&ratio) {
            return Err(Error::InvalidParameter {
                field: "mismatch.stribeck_ratio",
                value: ratio,
                rule: "must be within 0 ..= 10 (1: no Stribeck rise)",
            });
        }
        if !(Self::MIN_VELOCITY_M_S..=Self::MAX_VELOCITY_M_S).contains(&velocity_m_s) {
            return Err(Error::InvalidParameter {
                field: "mismatch.stribeck_velocity",
                value: velocity_m_s,
                rule: "must be within 1e-5 ..= 10 m/s",
            });
        }
        Ok((ratio != 1.0).then_some(Self {
            excess: ratio - 1.0,
            inv_velocity_s_m: 1.0 / velocity_m_s,
        }))
    }

    /// The factor on the Coulomb friction at leg rate `v_m_s` (m/s).
    #[inline]
    pub fn factor(&self, v_m_s: f64) -> f64 {
        1.0 + self.excess * crate::model::stribeck_shape(v_m_s, self.inv_velocity_s_m)
    }
}

/// `tanh x` from one exponential, `(1 - e^-2|x|) / (1 + e^-2|x|)` with the sign of `x`: within a
/// few units in the last place of `libm::tanh` (the friction it gives differs by less than
/// 1e-14 N), about half its cost; exactly +-1 beyond |x| = 20, as `tanh` rounds there.
#[inline]
fn tanh_from_exp(x: f64) -> f64 {
    let a = x.abs();
    if a > 20.0 {
        return 1.0f64.copysign(x);
    }
    tanh_from_exp_below_20(x, a)
}

/// [`tanh_from_exp`] for `|x| <= 20`, apart: the fast plant's legs are mostly faster than 20
/// smoothing velocities, and a call to the exponential on the common path would make the
/// leg stages keep their sums on the stack around it.
#[cold]
#[inline(never)]
fn tanh_from_exp_below_20(x: f64, a: f64) -> f64 {
    let e = libm::exp(-2.0 * a);
    ((1.0 - e) / (1.0 + e)).copysign(x)
}

/// Whether two wrenches are the same bit for bit (`+0` and `-0` differ).
#[inline]
fn same_bits(a: &Wrench, b: &Wrench) -> bool {
    a.iter()
        .zip(b.iter())
        .all(|(x, y)| x.to_bits() == y.to_bits())
}

/// `floor(x)`, value for value (for finite `x`; the sign of a zero aside): by truncation to an
/// integer below 2^52, where every such `f64` is exact; `f64::floor` beyond (already an
/// integer) and for non-finite `x`. Without SSE4.1 (x86-64's baseline) `f64::floor` is a call
/// into libm's software floor, about 40 instructions; this is a few.
#[inline]
fn floor(x: f64) -> f64 {
    const EXACT: f64 = 4_503_599_627_370_496.0; // 2^52
    if x.abs() < EXACT {
        let t = x as i64 as f64;
        if t > x {
            t - 1.0
        } else {
            t
        }
    } else {
        x.floor()
    }
}

impl Plant {
    /// The machine exactly as `model` with the default drive tuning, at rest at its home pose,
    /// without current offsets (the simulated drives' and the benches' bench).
    pub fn at_home(model: Model, seed: u64, step_s: f64) -> Result<Self> {
        let home = model.home;
        Self::new(
            model,
            DriveParams::default(),
            home,
            Twist::zeros(),
            TwistRate::zeros(),
            PerLeg::zeros(),
            seed,
            step_s,
        )
    }

    /// The machine at `pose` moving with `twist` and `twist_rate` (base frame), its drives
    /// already carrying that motion (the velocity loops primed for steps of `step_s`) (integrators preloaded with the currents of the inverse
    /// dynamics, so there is no start-up transient). `model` is the true machine (mismatch
    /// already applied).
    #[allow(clippy::too_many_arguments)]
    pub fn new(
        model: Model,
        drive: DriveParams,
        pose: Pose,
        twist: Twist,
        twist_rate: TwistRate,
        current_offset_a: PerLeg,
        seed: u64,
        step_s: f64,
    ) -> Result<Self> {
        drive.validate()?;
        let mut data = model.data();
        let f = inverse_dynamics(
            &model,
            &mut data,
            &pose,
            &twist,
            &twist_rate,
            &Wrench::zeros(),
        )?;
        let l_ddot = crate::kinematics::leg_accelerations(&data, &twist_rate);
        let act = *model.actuator();
        let drives = core::array::from_fn(|i| {
            // The true current: the model's current without any sensor offset.
            let i_a = model.leg_motor_current(i, f[i], data.leg_rates_m_s[i], l_ddot[i])
                - model.leg_drives[i].current_offset_a;
            DriveState::holding(&act, i_a, data.leg_lengths_m[i])
        });
        let mut plant = Self {
            reflected: PerLeg::repeat(reflected_inertia_kg(&act)),
            model,
            drive,
            data,
            drives,
            pose,
            twist,
            current_offset_a,
            rng: ChaCha8Rng::seed_from_u64(seed),
            current_sum: PerLeg::zeros(),
            current_steps: 0,
            current_limited_legs: 0,
            last_step_s: 0.0,
            reported_velocity: None,
            reported_current: None,
            current_report: CurrentReport::PeriodMean,
            fast: None,
            stribeck: None,
        };
        // The velocity loop differences the encoder: start it one step behind, on the motion.
        let enc = plant.encoder();
        let rates = plant.data.leg_rates_m_s;
        for i in 0..6 {
            plant.drives[i].last_position_m = enc[i] - rates[i] * step_s;
            plant.drives[i].velocity_m_s = rates[i];
        }
        if plant.drive.velocity_filter > 0.0 {
            plant.reported_velocity = Some(ReportFilter::new(plant.drive.velocity_filter, rates));
        }
        if plant.drive.current_filter > 0.0 {
            let currents = plant.currents_a();
            plant.reported_current = Some(ReportFilter::new(plant.drive.current_filter, currents));
        }
        Ok(plant)
    }

    /// This plant, integrated by the `"fast"` integrator with a body step of `body_ticks` plant
    /// steps (docs/model.md, "Integrators"), from its present state; `Integrator::Fine` gives
    /// it the fine one (the reference, as [`Plant::new`] builds it). With `track_pose`, [`Plant::pose`] and [`Plant::twist`] follow every plant
    /// step (to first order from the last body step: for wrenches that depend on the pose);
    /// without, they change at the body steps only (where they are exact).
    pub fn with_integrator(
        mut self,
        integrator: Integrator,
        body_ticks: usize,
        track_pose: bool,
    ) -> Result<Self> {
        if integrator == Integrator::Fine {
            self.fast = None;
            return Ok(self);
        }
        if body_ticks == 0 {
            return Err(Error::InvalidParameter {
                field: "plant.body_step",
                value: 0.0,
                rule: "must be at least one plant step",
            });
        }
        update_velocity(&self.model, &mut self.data, &self.pose, &self.twist);
        let lu = Lu6::new(&self.data.jacobian).ok_or_else(singular)?;
        let mut legs = Box::new(LegSpace {
            body_ticks,
            tick: 0,
            lengths_m: self.data.leg_lengths_m,
            rates_m_s: self.data.leg_rates_m_s,
            inv_mass: Matrix6::zeros(),
            inv_mass_rate: Matrix6::zeros(),
            bias_n: PerLeg::zeros(),
            bias_rate_n_s: PerLeg::zeros(),
            body_pose: self.pose,
            body_lengths_m: self.data.leg_lengths_m,
            lu,
            previous_lu: None,
            body_s: 0.0,
            track_pose,
            decay: f64::NAN,
            decay_dt: f64::NAN,
            drive: None,
            wrench_legs: None,
            coulomb_n: PerLeg::from_fn(|i, _| self.model.leg_drives[i].coulomb_n),
            viscous_n_s_m: PerLeg::from_fn(|i, _| self.model.leg_drives[i].viscous_n_s_m),
            force_per_amp_n_a: PerLeg::from_fn(|i, _| self.model.leg_drives[i].force_per_amp_n_a),
            inv_smoothing_s_m: 1.0 / self.model.smoothing_velocity_m_s,
            file_stribeck: FileStribeck::of(&self.model),
        });
        self.body_terms(&mut legs, lu, 0.0)?;
        self.fast = Some(legs);
        Ok(self)
    }

    /// Which integrator steps this plant.
    pub fn integrator(&self) -> Integrator {
        match self.fast {
            Some(_) => Integrator::Fast,
            None => Integrator::Fine,
        }
    }

    /// The configuration terms at the present pose and twist (a body step, the position stage
    /// there in `self.data` and `J`'s factors `lu`): `(M_l + m_r I)^-1` and `Q_l l_dot + G_l`,
    /// and their rates over the last `body_s` seconds (none for the first, `body_s = 0`).
    fn body_terms(&mut self, legs: &mut LegSpace, lu: Lu6, body_s: f64) -> Result<()> {
        let terms = joint_space_terms_factored(&self.model, &mut self.data, &lu, &self.twist)?;
        let mass = terms.mass_kg + Matrix6::from_diagonal(&self.reflected);
        let inv_mass = mass.cholesky().ok_or_else(singular)?.inverse();
        let bias = terms.velocity_n + terms.gravity_n;
        if body_s > 0.0 {
            legs.inv_mass_rate = (inv_mass - legs.inv_mass) / body_s;
            legs.bias_rate_n_s = (bias - legs.bias_n) / body_s;
            legs.previous_lu = Some(legs.lu);
        }
        legs.inv_mass = inv_mass;
        legs.bias_n = bias;
        legs.body_pose = self.pose;
        legs.body_lengths_m = self.data.leg_lengths_m;
        legs.lu = lu;
        legs.body_s = body_s;
        legs.tick = 0;
        legs.wrench_legs = None;
        Ok(())
    }

    /// The true pose.
    pub fn pose(&self) -> &Pose {
        &self.pose
    }

    /// The true twist, base frame.
    pub fn twist(&self) -> &Twist {
        &self.twist
    }

    /// The true model.
    pub fn model(&self) -> &Model {
        &self.model
    }

    /// True armature currents, A.
    pub fn currents_a(&self) -> PerLeg {
        PerLeg::from_fn(|i, _| self.drives[i].current_a)
    }

    /// Leg lengths through the encoders (quantized to one count of the motor), m.
    pub fn encoder(&mut self) -> PerLeg {
        let lengths = match &self.fast {
            Some(legs) => legs.lengths_m,
            None => {
                update_velocity(&self.model, &mut self.data, &self.pose, &self.twist);
                self.data.leg_lengths_m
            }
        };
        self.quantize(&lengths)
    }

    /// This plant with a Stribeck rise of its legs' Coulomb friction at low speed
    /// ([`Stribeck`]; `None`: the model's Coulomb-viscous law), for both integrators. The
    /// drives are primed at [`Plant::new`] with the model's law (the same at rest).
    pub fn with_stribeck(mut self, stribeck: Option<Stribeck>) -> Self {
        self.stribeck = stribeck;
        self
    }

    /// The machine's friction force along leg `i` (N) at leg rate `v_m_s` (m/s), opposing the
    /// motion: [`Model::leg_friction_force`] (with the platform file's own Stribeck term, if
    /// any), and where the plant has a Stribeck mismatch, its Coulomb share `F_c tanh(v / v_s)`
    /// (without the file's rise) times that factor less one on top.
    #[inline]
    pub fn friction_n(&self, i: usize, v_m_s: f64) -> f64 {
        let m = &self.model;
        match &self.stribeck {
            None => m.leg_friction_force(i, v_m_s),
            Some(s) => {
                // Model::leg_friction_force with its tanh kept for the rise on top.
                let d = &m.leg_drives[i];
                let direction = libm::tanh(v_m_s / m.smoothing_velocity_m_s);
                let f = m.leg_coulomb_level_n(i, v_m_s) * direction + d.viscous_n_s_m * v_m_s;
                f + (s.factor(v_m_s) - 1.0) * (d.coulomb_n * direction)
            }
        }
    }

    /// Leg lengths (m) through the encoders: to one count of the motor, rounded down.
    fn quantize(&self, lengths_m: &PerLeg) -> PerLeg {
        let counts = self.model.params.sensing.encoder_counts_per_rev as f64;
        let quantum = core::f64::consts::TAU / counts;
        let model = &self.model;
        PerLeg::from_fn(|i, _| {
            let angle = leg_length_to_motor_angle(model, lengths_m[i]);
            motor_angle_to_leg_length(model, floor(angle / quantum) * quantum)
        })
    }

    /// This plant with drives that report `report` of their current (the period's mean by
    /// default).
    pub fn with_current_report(mut self, report: CurrentReport) -> Self {
        self.current_report = report;
        self
    }

    /// What the drives report now: quantized encoders, and the currents averaged over the steps
    /// since the last report (a cycle-synchronous current filter; the instantaneous current on
    /// the first call, and always with [`CurrentReport::Sample`]) with Gaussian noise of the
    /// platform's `current_noise_std`, the scenario's offset, and the platform's resolution.
    pub fn measure(&mut self) -> Measurement {
        let mean = if self.current_steps > 0 && self.current_report == CurrentReport::PeriodMean {
            self.current_sum / self.current_steps as f64
        } else {
            self.reported_currents_a()
        };
        self.current_sum = PerLeg::zeros();
        self.current_steps = 0;
        let current_limited_legs = self.current_limited_legs;
        self.current_limited_legs = 0;
        let leg_lengths_m = self.encoder();
        let s = &self.model.params.sensing;
        let (std, res) = (s.current_noise_std, s.current_resolution);
        let mut currents_a = PerLeg::zeros();
        for i in 0..6 {
            let noise: f64 = StandardNormal.sample(&mut self.rng);
            let mut c = mean[i] + self.current_offset_a[i] + std * noise;
            if res > 0.0 {
                c = libm::round(c / res) * res;
            }
            currents_a[i] = c;
        }
        // From the reading reported and the one before (the drive's own velocity is from the
        // step before that: 1.5 steps, 0.15 ms, behind the sample; at a ramp's corner at 1 kHz
        // every estimator read that as 85-130 N, docs/estimation.md, "A ramp's corner").
        let dt = self.last_step_s;
        let leg_rates_m_s = PerLeg::from_fn(|i, _| {
            if let Some(f) = &self.reported_velocity {
                f.value[i]
            } else if dt > 0.0 {
                (leg_lengths_m[i] - self.drives[i].last_position_m) / dt
            } else {
                self.drives[i].velocity_m_s
            }
        });
        Measurement {
            leg_lengths_m,
            currents_a,
            leg_rates_m_s,
            current_limited_legs,
        }
    }

    /// The drives' report filters (`drive.velocity_filter`, `drive.current_filter`) over a
    /// step of `dt`, after it: the velocity's on the step's encoder difference, the current's
    /// on the current loop's current at the step's end.
    fn filter_reports(&mut self, dt: f64) {
        if let Some(f) = &mut self.reported_velocity {
            f.step(dt, &PerLeg::from_fn(|i, _| self.drives[i].velocity_m_s));
        }
        if self.reported_current.is_some() {
            let currents = self.currents_a();
            if let Some(f) = &mut self.reported_current {
                f.step(dt, &currents);
            }
        }
    }

    /// The current the drives report at the last step's end, before noise, offset and
    /// resolution: the current loop's, or through `drive.current_filter`.
    fn reported_currents_a(&self) -> PerLeg {
        self.reported_current
            .as_ref()
            .map_or_else(|| self.currents_a(), |f| f.value)
    }

    /// What the last step adds to the period's mean of the reported current: the current
    /// loop's current held over the step, or its filtered value's mean over the step.
    fn reported_step_currents_a(&self) -> PerLeg {
        self.reported_current
            .as_ref()
            .map_or_else(|| self.currents_a(), |f| f.step_mean)
    }

    /// The drives current-limited in the last step: the report's at its instant.
    fn note_current_limits(&mut self) {
        self.current_limited_legs = 0;
        for (i, d) in self.drives.iter().enumerate() {
            self.current_limited_legs |= (d.current_limited as u8) << i;
        }
    }

    /// Twist rate of the mechanism at a state with the drive currents held.
    fn rate(&mut self, pose: &Pose, twist: &Twist, wrench_ext: &Wrench) -> Result<TwistRate> {
        update_velocity(&self.model, &mut self.data, pose, twist);
        let rates = self.data.leg_rates_m_s;
        let model = &self.model;
        let forces = PerLeg::from_fn(|i, _| {
            self.drives[i].current_a * model.leg_drives[i].force_per_amp_n_a
                - self.friction_n(i, rates[i])
        });
        forward_dynamics(
            &self.model,
            &mut self.data,
            pose,
            twist,
            &forces,
            wrench_ext,
            &self.reflected,
        )
    }

    /// Advances the machine by `dt` (s): drives first (encoder, loops, armature), then the
    /// mechanism by one RK4 step with the external wrench (N, N m; base frame, about the
    /// platform origin) held.
    pub fn step(
        &mut self,
        dt: f64,
        position_cmd_m: &PerLeg,
        velocity_cmd_m_s: &PerLeg,
        wrench_ext: &Wrench,
    ) -> Result<()> {
        if let Some(mut legs) = self.fast.take() {
            let r = self.step_fast(&mut legs, dt, position_cmd_m, velocity_cmd_m_s, wrench_ext);
            self.fast = Some(legs);
            return r;
        }
        let act = *self.model.actuator();
        let enc = self.encoder();
        let rates = self.data.leg_rates_m_s;
        let k = motor_rad_per_leg_m(&act);
        for i in 0..6 {
            self.drives[i].step(
                &self.drive,
                &act,
                dt,
                position_cmd_m[i],
                velocity_cmd_m_s[i],
                enc[i],
                rates[i] * k,
            );
        }
        // RKMK4 on (phi, p, twist), phi the rotation vector relative to the step's start.
        let (p0, t0) = (self.pose, self.twist);
        let (pose, twist) = rkmk4_step(&p0, &t0, dt, |p, t| self.rate(p, t, wrench_ext))?;
        self.pose = pose;
        self.twist = twist;
        self.filter_reports(dt);
        self.current_sum += self.reported_step_currents_a();
        self.current_steps += 1;
        self.note_current_limits();
        self.last_step_s = dt;
        Ok(())
    }

    /// [`Plant::step`] by the fast integrator: the drives as in the fine one (from the leg
    /// state's encoders and true rates), then the legs by one RK4 step of `dt` with the
    /// currents and the external wrench held and the configuration terms of the last body step
    /// (`Q_l l_dot + G_l` extrapolated to the stage's time); every `body_ticks` steps a body
    /// step.
    fn step_fast(
        &mut self,
        legs: &mut LegSpace,
        dt: f64,
        position_cmd_m: &PerLeg,
        velocity_cmd_m_s: &PerLeg,
        wrench_ext: &Wrench,
    ) -> Result<()> {
        let enc = self.quantize(&legs.lengths_m);
        let coefficients = match legs.drive {
            Some(c) if legs.decay_dt == dt => c,
            _ => {
                let act = self.model.actuator();
                legs.decay = armature_decay(act, dt);
                legs.decay_dt = dt;
                *legs
                    .drive
                    .insert(DriveCoefficients::new(&self.drive, act, dt))
            }
        };
        let k = coefficients.rad_per_m();
        for i in 0..6 {
            self.drives[i].step_with(
                &coefficients,
                legs.decay,
                position_cmd_m[i],
                velocity_cmd_m_s[i],
                enc[i],
                legs.rates_m_s[i] * k,
            );
        }
        // The leg forces that do not depend on the leg rates over the step: the drives'
        // (current held) and the external wrench's, N.
        // The configuration terms at the step's middle (second order over the step), the
        // bias at each stage's time.
        let t0 = legs.tick as f64 * dt;
        let mid = t0 + dt / 2.0;
        let mut held = PerLeg::from_fn(|i, _| self.drives[i].current_a * legs.force_per_amp_n_a[i]);
        if wrench_ext.iter().any(|&w| w != 0.0) {
            // J^-T W at the step's middle, from the last two body steps' J.
            let (f, previous) = match legs.wrench_legs {
                Some((w, f, previous)) if same_bits(&w, wrench_ext) => (f, previous),
                _ => {
                    let f = legs.lu.solve_transpose(wrench_ext);
                    let previous = legs.previous_lu.map(|lu| lu.solve_transpose(wrench_ext));
                    legs.wrench_legs = Some((*wrench_ext, f, previous));
                    (f, previous)
                }
            };
            held += match previous {
                Some(fp) => f + (f - fp) * (mid / legs.body_s),
                None => f,
            };
        }
        // `(M_l + m_r I)^-1` at the step's middle, by columns.
        let g: [[f64; 6]; 6] = core::array::from_fn(|c| {
            core::array::from_fn(|r| legs.inv_mass[(r, c)] + legs.inv_mass_rate[(r, c)] * mid)
        });
        let (bias, rate) = (legs.bias_n, legs.bias_rate_n_s);
        let (fc, fv, inv_vs) = (legs.coulomb_n, legs.viscous_n_s_m, legs.inv_smoothing_s_m);
        let stage = StageTerms {
            g,
            held,
            bias,
            rate,
            coulomb_n: fc,
            viscous_n_s_m: fv,
            inv_smoothing_s_m: inv_vs,
            stribeck: self.stribeck,
            file_stribeck: legs.file_stribeck,
        };
        let accel = |v: &PerLeg, t: f64| stage.accel(v, t);
        let (l0, v0) = (legs.lengths_m, legs.rates_m_s);
        let a1 = accel(&v0, t0);
        let v2 = v0 + a1 * (dt / 2.0);
        let a2 = accel(&v2, t0 + dt / 2.0);
        let v3 = v0 + a2 * (dt / 2.0);
        let a3 = accel(&v3, t0 + dt / 2.0);
        let v4 = v0 + a3 * dt;
        let a4 = accel(&v4, t0 + dt);
        legs.lengths_m = l0 + (v0 + v2 * 2.0 + v3 * 2.0 + v4) * (dt / 6.0);
        legs.rates_m_s = v0 + (a1 + a2 * 2.0 + a3 * 2.0 + a4) * (dt / 6.0);
        legs.tick += 1;
        self.filter_reports(dt);
        self.current_sum += self.reported_step_currents_a();
        self.current_steps += 1;
        self.note_current_limits();
        self.last_step_s = dt;
        if legs.tick >= legs.body_ticks {
            self.body_step(legs, dt * legs.tick as f64)
        } else {
            if legs.track_pose {
                let dq = legs.lu.solve(&(legs.lengths_m - legs.body_lengths_m));
                self.pose = legs.body_pose.integrated(&dq, 1.0);
                self.twist = legs.lu.solve(&legs.rates_m_s);
            }
            Ok(())
        }
    }

    /// A body step after `body_s` seconds: the pose from the leg lengths (forward kinematics
    /// from the pose the last twist predicts, to 1e-12 m), the twist from the leg rates, the
    /// configuration terms there.
    fn body_step(&mut self, legs: &mut LegSpace, body_s: f64) -> Result<()> {
        let guess = legs.body_pose.integrated(&self.twist, body_s);
        let settings = FkSettings {
            tolerance_m: 1e-12,
            max_iterations: 20,
            condition_limit: f64::INFINITY,
        };
        let fk = forward_kinematics(
            &self.model,
            &mut self.data,
            &legs.lengths_m,
            &guess,
            &settings,
        )?;
        self.pose = fk.pose;
        let lu = Lu6::new(&self.data.jacobian).ok_or_else(singular)?;
        self.twist = lu.solve(&legs.rates_m_s);
        self.body_terms(legs, lu, body_s)
    }
}

/// A drive's first-order filter on a value it reports (CiA 402 0x606C, 0x6078), per leg: the
/// exact response to the input held over each step.
#[derive(Debug, Clone)]
struct ReportFilter {
    /// The time constant, s (> 0).
    tau_s: f64,
    /// The filtered value at the last step's end, in the input's unit.
    value: PerLeg,
    /// The filtered value's mean over the last step, in the input's unit.
    step_mean: PerLeg,
    /// The last step's factors.
    step: HeldStep,
}

impl ReportFilter {
    /// A filter of time constant `tau_s` (s) settled at `value`.
    fn new(tau_s: f64, value: PerLeg) -> Self {
        Self {
            tau_s,
            value,
            step_mean: value,
            step: HeldStep::UNSET,
        }
    }

    /// One step of `dt` (s) towards `input`, held over it: the exact response, its end value
    /// and its mean over the step (a drive's period mean of its filtered current sums the
    /// means: its values at the steps' ends led it by half a step, a 0.5 ms filter at the
    /// 0.1 ms plant step read as 0.45 ms).
    fn step(&mut self, dt: f64, input: &PerLeg) {
        self.step.set(self.tau_s, dt);
        self.step_mean = self.step.mean(&self.value, input);
        self.value = self.step.end(&self.value, input);
    }
}

#[cfg(test)]
mod tests {
    use super::{floor, Plant, ReportFilter, Stribeck};
    use crate::controller::current_lag::CurrentLag;
    use crate::pose::PerLeg;

    #[test]
    fn regression_the_simulated_current_filter_was_half_a_step_short() {
        // A drive's current constant over each 1 ms period, through its 0.5 ms report filter
        // at the 0.1 ms plant step, reported as the period's mean: the estimator's inversion
        // (the same time constant) gives the current back exactly. Before, the period's mean
        // summed the filter's values at the steps' ends (half a step ahead of its means: a
        // 0.5 ms filter read as 0.45 ms), and the inversion missed a 4 A step by 0.29 A.
        let (tau, period, steps) = (5e-4, 1e-3, 10);
        let h = period / steps as f64;
        let mut filter = ReportFilter::new(tau, PerLeg::repeat(3.0));
        let mut lag = CurrentLag::new(tau, period).unwrap();
        for k in 0..20 {
            let c = if k < 5 { 3.0 } else { 7.0 };
            let mut sum = PerLeg::zeros();
            for _ in 0..steps {
                filter.step(h, &PerLeg::repeat(c));
                sum += filter.step_mean;
            }
            let got = lag.currents(&(sum / steps as f64), period, k > 0)[0];
            assert!((got - c).abs() < 1e-12, "{k}: {got} vs {c}");
        }
        // The step's mean against a fine integration of the same step.
        let mut f = ReportFilter::new(tau, PerLeg::repeat(1.0));
        f.step(h, &PerLeg::repeat(5.0));
        let (mut v, mut mean, n) = (1.0_f64, 0.0, 100_000);
        for _ in 0..n {
            let before = v;
            v += (5.0 - v) * (1.0 - libm::exp(-h / n as f64 / tau));
            mean += 0.5 * (before + v) / n as f64;
        }
        assert!((f.step_mean[0] - mean).abs() < 1e-9 && (f.value[0] - v).abs() < 1e-9);
    }

    #[test]
    fn stribeck_friction_is_the_law_and_none_at_a_ratio_of_one() {
        let model = crate::platform_file::model_from_toml(include_str!(
            "../../../../presets/reference.toml"
        ))
        .unwrap();
        let plain = Plant::at_home(model.clone(), 0, 1e-4).unwrap();
        assert!(Stribeck::new(1.0, 0.02).unwrap().is_none());
        let s = Stribeck::new(1.5, 0.02).unwrap().unwrap();
        let rough = Plant::at_home(model.clone(), 0, 1e-4)
            .unwrap()
            .with_stribeck(Some(s));
        let d = &model.leg_drives[2];
        let vs = model.params.actuator.friction_smoothing_velocity.unwrap();
        for v in [-0.3, -0.02, -1e-3, 0.0, 5e-4, 0.01, 0.02, 0.1, 0.3] {
            let law = d.coulomb_n * (1.0 + 0.5 * (-(v / 0.02f64).powi(2)).exp()) * (v / vs).tanh()
                + d.viscous_n_s_m * v;
            assert!((rough.friction_n(2, v) - law).abs() < 1e-9, "v = {v}");
            assert_eq!(plain.friction_n(2, v), model.leg_friction_force(2, v));
        }
        assert_eq!(s.factor(0.0), 1.5);
        assert!((s.factor(1.0) - 1.0).abs() < 1e-15);
    }

    #[test]
    fn a_stribeck_setting_out_of_range_is_refused_naming_it() {
        for (ratio, v) in [
            (-0.1, 0.01),
            (f64::INFINITY, 0.01),
            (f64::NAN, 0.01),
            (11.0, 0.01),
        ] {
            let e = Stribeck::new(ratio, v).unwrap_err().to_string();
            assert!(e.contains("mismatch.stribeck_ratio"), "{e}");
        }
        for v in [0.0, -0.01, 1e-320, f64::NAN, f64::INFINITY] {
            let e = Stribeck::new(1.5, v).unwrap_err().to_string();
            assert!(e.contains("mismatch.stribeck_velocity"), "{e}");
        }
    }

    #[test]
    fn floor_by_truncation_matches_f64_floor() {
        let mut values = vec![
            0.0,
            -0.0,
            0.5,
            -0.5,
            1.0,
            -1.0,
            1.0 - f64::EPSILON,
            -1.0 + f64::EPSILON,
            4_503_599_627_370_495.5,
            -4_503_599_627_370_495.5,
            4_503_599_627_370_496.0,
            1e300,
            -1e300,
            f64::INFINITY,
            f64::NEG_INFINITY,
        ];
        // Encoder angles in counts, either side of whole counts (2^20 and 2^40 per revolution).
        for k in 0..2000 {
            let x = (k as f64 - 1000.0) * 1_234.567_89 + 0.1 * (k % 7) as f64;
            values.extend([x, x.floor(), x.floor() - 1e-9, x * 1048576.0]);
        }
        for x in values {
            let (a, b) = (floor(x), x.floor());
            assert!(a == b, "{x}: {a} against {b}");
        }
        assert!(floor(f64::NAN).is_nan());
    }
}
