//! The machine's own force, moment and speed scales, from its platform file: what the
//! controller's force and speed defaults are multiples of.
//!
//! A default of 10 N or 0.05 m/s is right for one machine only. On a positioning hexapod of
//! 3 kg a push is 10 N and the legs move at 20 mm/s; on a motion simulator of 1.2 t a push is
//! 600 N and the sensorless estimate's error in free motion is 100 N and more. Defaults written
//! for the reference platform (120 kg, 20 N of Coulomb friction per leg, 0.5 m/s) froze the
//! simulator's adaptation all the time and flagged contact in 95 % of its free motion, and
//! let the adaptation learn a small hexapod's 10 N push as an offset (docs/estimation.md,
//! "Defaults that scale with the machine"). So each such default is a multiple of a scale the
//! platform file gives:
//!
//! - the force scale `F`, N: the larger of the legs' mean Coulomb friction and a sixtieth of
//!   the platform's weight (1 N for a file with neither). The estimate's error outside contact that is not noise grows with
//!   both: a friction the model has a few percent wrong, a payload it does not know. On the
//!   reference platform both are 20 N (19.6 N of weight share), so its defaults are the
//!   constants they were.
//! - the moment scale `M = F a`, N m, with the arm `a` = the platform joints' mean radius
//!   / 2.1 (a third of a metre on the reference platform).
//! - the speed scale, m/s: the file's `limits.max_leg_speed` (0.5 m/s when it gives none).
//!
//! The noise is not in these scales: the contact level and the gate's deadband are raised to
//! three standard deviations of the estimate wherever that is more (`gate`, `observer`).

use crate::params::ModelParams;

/// The force, moment and speed scales of a machine (see the module doc).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MachineScale {
    /// Force scale `F`, N.
    pub force_n: f64,
    /// Moment scale `M`, N m.
    pub moment_n_m: f64,
    /// The legs' mean viscous friction of the file, N s/m.
    pub viscous_n_s_m: f64,
    /// Speed scale: the fastest a leg may move, m/s.
    pub speed_m_s: f64,
    /// The platform file's `limits.max_leg_speed`, m/s, if it gives one: a bound on every leg
    /// command, whatever the supervisor's `velocity_limit` says.
    pub max_leg_speed_m_s: Option<f64>,
    /// A leg's force per ampere of motor current, N/A (`actuator::force_per_amp`).
    pub force_per_amp_n_a: f64,
}

/// The speed scale when the platform file gives no `limits.max_leg_speed`, m/s.
pub const DEFAULT_SPEED_M_S: f64 = 0.5;

impl MachineScale {
    /// The reference platform's (`presets/reference.toml`): 20 N, 20/3 N m, 200 N s/m, 0.5 m/s.
    pub const REFERENCE: Self = Self {
        force_n: 20.0,
        moment_n_m: 20.0 * 0.7 / 2.1,
        viscous_n_s_m: 200.0,
        speed_m_s: 0.5,
        max_leg_speed_m_s: Some(0.5),
        // 2 pi 0.9 0.95 N m/A / 0.01 m, to the last bit.
        force_per_amp_n_a: 537.2123437638546,
    };

    /// The scales of the machine a platform file describes (its calibration's per-leg friction
    /// where it has one). Values the file's validation would refuse (`Model::new`) give
    /// scales of no use, but no panic.
    pub fn of(params: &ModelParams) -> Self {
        let (coulomb, viscous) = match &params.calibration {
            Some(c) => (
                c.coulomb_friction.iter().sum::<f64>() / 6.0,
                c.viscous_friction.iter().sum::<f64>() / 6.0,
            ),
            None => (
                params.actuator.coulomb_friction,
                params.actuator.viscous_friction,
            ),
        };
        let g = params.gravity;
        let weight = params.platform.mass * libm::sqrt(g[0] * g[0] + g[1] * g[1] + g[2] * g[2]);
        // A file with neither friction nor weight (gravity off) still gets a scale: 1 N.
        let force_n = coulomb.abs().max(weight / 60.0);
        let force_n = if force_n > 0.0 && force_n.is_finite() {
            force_n
        } else {
            1.0
        };
        let radius = joint_radius(&params.platform.joints);
        Self {
            force_n,
            moment_n_m: force_n * radius / 2.1,
            viscous_n_s_m: viscous.abs(),
            speed_m_s: params.limits.max_leg_speed.unwrap_or(DEFAULT_SPEED_M_S),
            max_leg_speed_m_s: params.limits.max_leg_speed,
            force_per_amp_n_a: crate::actuator::force_per_amp(&params.actuator),
        }
    }

    /// How much larger this machine's forces are than the reference platform's: `F / 20 N`.
    pub fn force_ratio(&self) -> f64 {
        self.force_n / Self::REFERENCE.force_n
    }

    /// The paper method's default process noise density of the current residual, A^2/s: the
    /// reference platform's 1e-3 A^2/s as a density of leg force (288 N^2/s), scaled by the
    /// square of [`Self::force_ratio`] and brought back to current through this machine's
    /// force per ampere. The filter then passes a force of this machine's scale as fast as
    /// the reference's filter passes one of its own.
    pub fn current_process_noise_a2_per_s(&self) -> f64 {
        let r = self.force_ratio() * (Self::REFERENCE.force_per_amp_n_a / self.force_per_amp_n_a);
        1e-3 * r * r
    }

    /// The contact flag's default level: `F / 2`, N (10 N on the reference platform).
    pub fn contact_threshold_n(&self) -> f64 {
        0.5 * self.force_n
    }

    /// The contact gate's default deadband floor: `0.15 F` on the forces, `0.075 M` on the
    /// moments (3 N and 0.5 N m on the reference platform).
    pub fn gate_deadband(&self) -> [f64; 6] {
        let (f, m) = (0.15 * self.force_n, 0.075 * self.moment_n_m);
        [f, f, f, m, m, m]
    }

    /// The supervisor's default contact force limit: `7 F`, N (140 N on the reference).
    pub fn contact_force_limit_n(&self) -> f64 {
        7.0 * self.force_n
    }

    /// The supervisor's default limits of the wrench's components: none on the forces (the
    /// magnitude's limit bounds them), `15 M` on the moments (100 N m on the reference).
    pub fn wrench_component_limits(&self) -> [f64; 6] {
        let m = 15.0 * self.moment_n_m;
        [f64::INFINITY, f64::INFINITY, f64::INFINITY, m, m, m]
    }
}

/// The mean distance of the platform's joints from its origin's axis, m (their circle's radius
/// when the file gives one).
fn joint_radius(j: &crate::params::JointLayout) -> f64 {
    if let Some(points) = j.points {
        points
            .iter()
            .map(|p| libm::sqrt(p[0] * p[0] + p[1] * p[1]))
            .sum::<f64>()
            / 6.0
    } else {
        j.radius.unwrap_or(0.0)
    }
}
