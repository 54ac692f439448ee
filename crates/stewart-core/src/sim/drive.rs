//! A position-mode servo drive, as real drives are built: a position loop (P, with velocity
//! feedforward) feeding a velocity loop (PI, anti-windup) feeding a current loop (PI with back-EMF
//! feedforward) that drives the armature (equation 21). All loops run at the plant step on the
//! quantized encoder; the current is limited, the voltage saturates.

use crate::params::ActuatorParams;

/// Tuning and limits of the drives (the same for all six).
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(
    feature = "toml",
    derive(serde::Deserialize),
    serde(deny_unknown_fields, default)
)]
pub struct DriveParams {
    /// Position loop gain: velocity command per position error, 1/s.
    pub position_gain: f64,
    /// Velocity loop proportional gain: current per leg velocity error, A s/m.
    pub velocity_gain: f64,
    /// Velocity loop integral gain: current per integrated velocity error, A/m.
    pub velocity_integral_gain: f64,
    /// Current loop bandwidth, Hz (PI gains `L w`, `R w` cancel the armature's pole).
    pub current_bandwidth_hz: f64,
    /// Current limit, A.
    pub current_limit: f64,
    /// Supply voltage limit, V.
    pub voltage_limit: f64,
}

impl Default for DriveParams {
    /// Tuned for the reference platform (about 95 kg per leg with the reflected inertia): a
    /// velocity loop near 50 Hz, an integral corner near 12 Hz, a position loop at 80 1/s, a
    /// 1 kHz current loop.
    fn default() -> Self {
        Self {
            position_gain: 80.0,
            velocity_gain: 56.0,
            velocity_integral_gain: 4400.0,
            current_bandwidth_hz: 1000.0,
            current_limit: 20.0,
            voltage_limit: 300.0,
        }
    }
}

impl DriveParams {
    /// Refuses non-positive gains and limits, naming the field.
    pub fn validate(&self) -> crate::Result<()> {
        let checks = [
            ("plant.drive.position_gain", self.position_gain),
            ("plant.drive.velocity_gain", self.velocity_gain),
            (
                "plant.drive.current_bandwidth_hz",
                self.current_bandwidth_hz,
            ),
            ("plant.drive.current_limit", self.current_limit),
            ("plant.drive.voltage_limit", self.voltage_limit),
        ];
        for (field, value) in checks {
            if !(value.is_finite() && value > 0.0) {
                return Err(crate::Error::InvalidParameter {
                    field,
                    value,
                    rule: "must be finite and > 0",
                });
            }
        }
        if !(self.velocity_integral_gain.is_finite() && self.velocity_integral_gain >= 0.0) {
            return Err(crate::Error::InvalidParameter {
                field: "plant.drive.velocity_integral_gain",
                value: self.velocity_integral_gain,
                rule: "must be finite and >= 0",
            });
        }
        Ok(())
    }
}

/// The internal state of one drive.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct DriveState {
    /// Armature current, A.
    pub current_a: f64,
    /// Velocity loop integrator, A.
    pub velocity_integral_a: f64,
    /// Current loop integrator, V.
    pub current_integral_v: f64,
    /// Last encoder position, m.
    pub last_position_m: f64,
    /// The drive's leg velocity estimate (encoder difference over the last step), m/s.
    pub velocity_m_s: f64,
}

impl DriveState {
    /// A drive at rest holding `current_a` at the encoder position `position_m`.
    pub fn holding(act: &ActuatorParams, current_a: f64, position_m: f64) -> Self {
        Self {
            current_a,
            velocity_integral_a: current_a,
            current_integral_v: act.resistance * current_a,
            last_position_m: position_m,
            velocity_m_s: 0.0,
        }
    }

    /// One step of `dt` seconds: the loops from the encoder position (m) and the commands (m,
    /// m/s), then the armature over the step with the voltage held; `motor_speed` (rad/s) is the
    /// true one (back-EMF). Returns the current at the end of the step, A.
    #[allow(clippy::too_many_arguments)]
    pub fn step(
        &mut self,
        p: &DriveParams,
        act: &ActuatorParams,
        dt: f64,
        position_cmd_m: f64,
        velocity_cmd_m_s: f64,
        encoder_position_m: f64,
        motor_speed_rad_s: f64,
    ) -> f64 {
        let decay = armature_decay(act, dt);
        self.step_with_decay(
            p,
            act,
            dt,
            decay,
            position_cmd_m,
            velocity_cmd_m_s,
            encoder_position_m,
            motor_speed_rad_s,
        )
    }

    /// [`DriveState::step`] with the armature's decay over the step, [`armature_decay`]`(act,
    /// dt)`, computed once by the caller for many steps of the same `dt` (the same result bit
    /// for bit).
    #[allow(clippy::too_many_arguments)]
    pub fn step_with_decay(
        &mut self,
        p: &DriveParams,
        act: &ActuatorParams,
        dt: f64,
        decay: f64,
        position_cmd_m: f64,
        velocity_cmd_m_s: f64,
        encoder_position_m: f64,
        motor_speed_rad_s: f64,
    ) -> f64 {
        let rad_per_m = crate::actuator::motor_rad_per_leg_m(act);
        let v_meas = (encoder_position_m - self.last_position_m) / dt;
        self.last_position_m = encoder_position_m;
        self.velocity_m_s = v_meas;
        // Position loop.
        let v_cmd = velocity_cmd_m_s + p.position_gain * (position_cmd_m - encoder_position_m);
        // Velocity loop, with conditional integration against windup.
        let v_err = v_cmd - v_meas;
        let i_unsat = p.velocity_gain * v_err + self.velocity_integral_a;
        let i_cmd = i_unsat.clamp(-p.current_limit, p.current_limit);
        if i_cmd == i_unsat || (i_unsat > p.current_limit) != (v_err > 0.0) {
            self.velocity_integral_a += p.velocity_integral_gain * v_err * dt;
            self.velocity_integral_a = self
                .velocity_integral_a
                .clamp(-p.current_limit, p.current_limit);
        }
        // Current loop.
        let w = 2.0 * core::f64::consts::PI * p.current_bandwidth_hz;
        let i_err = i_cmd - self.current_a;
        let emf = act.back_emf_constant * v_meas * rad_per_m;
        let u_unsat = act.inductance * w * i_err + self.current_integral_v + emf;
        let u = u_unsat.clamp(-p.voltage_limit, p.voltage_limit);
        if u == u_unsat {
            self.current_integral_v += act.resistance * w * i_err * dt;
        }
        // Armature, exact for the voltage held over the step: L di/dt = u - R i - K_e w_m.
        let i_inf = (u - act.back_emf_constant * motor_speed_rad_s) / act.resistance;
        self.current_a = i_inf + (self.current_a - i_inf) * decay;
        self.current_a
    }
}

/// The armature current's decay over a step of `dt` seconds with the voltage held,
/// `exp(-R dt / L)` (equation 21 with the back-EMF held).
pub fn armature_decay(act: &ActuatorParams, dt: f64) -> f64 {
    libm::exp(-act.resistance * dt / act.inductance)
}
