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

use super::drive::{DriveParams, DriveState};
use super::mechanism::rkmk4_step;
use crate::actuator::{
    leg_length_to_motor_angle, motor_angle_to_leg_length, motor_rad_per_leg_m, reflected_inertia_kg,
};
use crate::data::Data;
use crate::dynamics::{forward_dynamics, inverse_dynamics};
use crate::error::Result;
use crate::kinematics::update_velocity;
use crate::model::Model;
use crate::pose::{PerLeg, Pose, Twist, TwistRate, Wrench};
use rand_chacha::ChaCha8Rng;
use rand_core::SeedableRng;
use rand_distr::{Distribution, StandardNormal};

/// What the drives report at a sample.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Measurement {
    /// Leg lengths from the quantized encoders, m.
    pub leg_lengths_m: PerLeg,
    /// Motor currents with noise, offset and resolution, A.
    pub currents_a: PerLeg,
    /// The drives' leg velocity estimates (encoder difference over the drive's last step), m/s.
    pub leg_rates_m_s: PerLeg,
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
        };
        // The velocity loop differences the encoder: start it one step behind, on the motion.
        let enc = plant.encoder();
        let rates = plant.data.leg_rates_m_s;
        for i in 0..6 {
            plant.drives[i].last_position_m = enc[i] - rates[i] * step_s;
            plant.drives[i].velocity_m_s = rates[i];
        }
        Ok(plant)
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
        update_velocity(&self.model, &mut self.data, &self.pose, &self.twist);
        let counts = self.model.params.sensing.encoder_counts_per_rev as f64;
        let quantum = core::f64::consts::TAU / counts;
        let model = &self.model;
        PerLeg::from_fn(|i, _| {
            let angle = leg_length_to_motor_angle(model, self.data.leg_lengths_m[i]);
            motor_angle_to_leg_length(model, libm::floor(angle / quantum) * quantum)
        })
    }

    /// What the drives report now: quantized encoders, and the currents averaged over the steps
    /// since the last report (a cycle-synchronous current filter; the instantaneous current on
    /// the first call) with Gaussian noise of the platform's `current_noise_std`, the scenario's
    /// offset, and the platform's resolution.
    pub fn measure(&mut self) -> Measurement {
        let mean = if self.current_steps > 0 {
            self.current_sum / self.current_steps as f64
        } else {
            self.currents_a()
        };
        self.current_sum = PerLeg::zeros();
        self.current_steps = 0;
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
        let leg_rates_m_s = PerLeg::from_fn(|i, _| self.drives[i].velocity_m_s);
        Measurement {
            leg_lengths_m,
            currents_a,
            leg_rates_m_s,
        }
    }

    /// Twist rate of the mechanism at a state with the drive currents held.
    fn rate(&mut self, pose: &Pose, twist: &Twist, wrench_ext: &Wrench) -> Result<TwistRate> {
        update_velocity(&self.model, &mut self.data, pose, twist);
        let rates = self.data.leg_rates_m_s;
        let model = &self.model;
        let forces = PerLeg::from_fn(|i, _| {
            self.drives[i].current_a * model.leg_drives[i].force_per_amp_n_a
                - model.leg_friction_force(i, rates[i])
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
        self.current_sum += self.currents_a();
        self.current_steps += 1;
        Ok(())
    }
}
