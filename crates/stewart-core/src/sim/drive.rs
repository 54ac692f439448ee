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
    /// The time constant of a first-order low pass on the velocity the drive reports (CiA 402
    /// 0x606C), s: 0 (the default) reports the encoder's difference over the last step. Many
    /// drives report their velocity loop's filtered feedback; the filtered report lags the
    /// positions by about this (the loops themselves are not filtered). docs/estimation.md,
    /// "The velocities, too, must be the sample's".
    pub velocity_filter: f64,
    /// The time constant of a first-order low pass on the current the drive reports (CiA 402
    /// 0x6078), s: 0 (the default) reports the current loop's own current (the period's mean
    /// or the sample's, `plant.current_report`). Drives that filter the reported current (a
    /// display filter of 0.5-2 ms is common) report it lagging the motion by about this; the
    /// current loop itself is not filtered. docs/estimation.md, "Drives that filter their
    /// reported current".
    pub current_filter: f64,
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
            velocity_filter: 0.0,
            current_filter: 0.0,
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
        let non_negative = [(
            "plant.drive.velocity_integral_gain",
            self.velocity_integral_gain,
        )];
        for (field, value) in non_negative {
            if !(value.is_finite() && value >= 0.0) {
                return Err(crate::Error::InvalidParameter {
                    field,
                    value,
                    rule: "must be finite and >= 0",
                });
            }
        }
        // A drive's report filter of a second is none a machine has (and `inf` reaches the
        // core as the largest float: it froze the reported velocity).
        let filters = [
            ("plant.drive.velocity_filter", self.velocity_filter),
            ("plant.drive.current_filter", self.current_filter),
        ];
        for (field, value) in filters {
            if !(0.0..=1.0).contains(&value) {
                return Err(crate::Error::InvalidParameter {
                    field,
                    value,
                    rule: "must be in [0, 1] s",
                });
            }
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
    /// Whether the drive ran at its current limit in the last step: the velocity loop asked
    /// for more than the limit (the command was clamped) and the armature current reached it
    /// (within 2 %). CiA 402's "internal limit active", statusword bit 11. (A command clamped
    /// for a step while the current is far from the limit, a velocity loop's kick at a sharp
    /// command, is not counted: the current the drive reports is still the force's.)
    pub current_limited: bool,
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
            current_limited: false,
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
        self.step_with(
            &DriveCoefficients::new(p, act, dt),
            decay,
            position_cmd_m,
            velocity_cmd_m_s,
            encoder_position_m,
            motor_speed_rad_s,
        )
    }

    /// [`DriveState::step_with_decay`] with the step's coefficients computed once by the
    /// caller ([`DriveCoefficients::new`]): the same result bit for bit, without the divisions
    /// and products that do not change from step to step.
    #[inline(always)]
    pub fn step_with(
        &mut self,
        c: &DriveCoefficients,
        decay: f64,
        position_cmd_m: f64,
        velocity_cmd_m_s: f64,
        encoder_position_m: f64,
        motor_speed_rad_s: f64,
    ) -> f64 {
        let v_meas = (encoder_position_m - self.last_position_m) / c.dt;
        self.last_position_m = encoder_position_m;
        self.velocity_m_s = v_meas;
        // Position loop.
        let v_cmd = velocity_cmd_m_s + c.position_gain * (position_cmd_m - encoder_position_m);
        // Velocity loop, with conditional integration against windup.
        let v_err = v_cmd - v_meas;
        let i_unsat = c.velocity_gain * v_err + self.velocity_integral_a;
        let i_cmd = i_unsat.clamp(-c.current_limit, c.current_limit);
        let clamped = i_cmd != i_unsat;
        if i_cmd == i_unsat || (i_unsat > c.current_limit) != (v_err > 0.0) {
            self.velocity_integral_a += c.velocity_integral_gain * v_err * c.dt;
            self.velocity_integral_a = self
                .velocity_integral_a
                .clamp(-c.current_limit, c.current_limit);
        }
        // Current loop (PI gains `L w`, `R w`).
        let i_err = i_cmd - self.current_a;
        let emf = c.back_emf_constant * v_meas * c.rad_per_m;
        let u_unsat = c.inductance_w * i_err + self.current_integral_v + emf;
        let u = u_unsat.clamp(-c.voltage_limit, c.voltage_limit);
        if u == u_unsat {
            self.current_integral_v += c.resistance_w * i_err * c.dt;
        }
        // Armature, exact for the voltage held over the step: L di/dt = u - R i - K_e w_m.
        let i_inf = (u - c.back_emf_constant * motor_speed_rad_s) / c.resistance;
        self.current_a = i_inf + (self.current_a - i_inf) * decay;
        self.current_limited = clamped && self.current_a.abs() >= 0.98 * c.current_limit;
        self.current_a
    }
}

/// What a drive's step needs of its tuning, its actuator and the step `dt`, the products and
/// quotients that do not change between steps computed once ([`DriveState::step_with`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DriveCoefficients {
    /// The step, s.
    dt: f64,
    /// [`DriveParams`]' gains and limits, as there.
    position_gain: f64,
    velocity_gain: f64,
    velocity_integral_gain: f64,
    current_limit: f64,
    voltage_limit: f64,
    /// The current loop's gains `L w` (V/A) and `R w` (V/(A s)), `w = 2 pi f_c` rad/s.
    inductance_w: f64,
    resistance_w: f64,
    /// `K_e`, V s/rad, and `R`, ohm.
    back_emf_constant: f64,
    resistance: f64,
    /// Motor radians per metre of leg, `2 pi / P`.
    rad_per_m: f64,
}

impl DriveCoefficients {
    /// Motor radians per metre of leg, `2 pi / P` ([`crate::actuator::motor_rad_per_leg_m`]).
    pub fn rad_per_m(&self) -> f64 {
        self.rad_per_m
    }

    /// The coefficients of steps of `dt` seconds.
    pub fn new(p: &DriveParams, act: &ActuatorParams, dt: f64) -> Self {
        let w = 2.0 * core::f64::consts::PI * p.current_bandwidth_hz;
        Self {
            dt,
            position_gain: p.position_gain,
            velocity_gain: p.velocity_gain,
            velocity_integral_gain: p.velocity_integral_gain,
            current_limit: p.current_limit,
            voltage_limit: p.voltage_limit,
            // As the loop multiplies them, left to right: `L w i_err` is `(L w) i_err`.
            inductance_w: act.inductance * w,
            resistance_w: act.resistance * w,
            back_emf_constant: act.back_emf_constant,
            resistance: act.resistance,
            rad_per_m: crate::actuator::motor_rad_per_leg_m(act),
        }
    }
}

/// The armature current's decay over a step of `dt` seconds with the voltage held,
/// `exp(-R dt / L)` (equation 21 with the back-EMF held).
pub fn armature_decay(act: &ActuatorParams, dt: f64) -> f64 {
    libm::exp(-act.resistance * dt / act.inductance)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The step as it was written before [`DriveCoefficients`], every product in the loop.
    #[allow(clippy::too_many_arguments)]
    fn step_as_written(
        s: &mut DriveState,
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
        let v_meas = (encoder_position_m - s.last_position_m) / dt;
        s.last_position_m = encoder_position_m;
        s.velocity_m_s = v_meas;
        let v_cmd = velocity_cmd_m_s + p.position_gain * (position_cmd_m - encoder_position_m);
        let v_err = v_cmd - v_meas;
        let i_unsat = p.velocity_gain * v_err + s.velocity_integral_a;
        let i_cmd = i_unsat.clamp(-p.current_limit, p.current_limit);
        let clamped = i_cmd != i_unsat;
        if i_cmd == i_unsat || (i_unsat > p.current_limit) != (v_err > 0.0) {
            s.velocity_integral_a += p.velocity_integral_gain * v_err * dt;
            s.velocity_integral_a = s
                .velocity_integral_a
                .clamp(-p.current_limit, p.current_limit);
        }
        let w = 2.0 * core::f64::consts::PI * p.current_bandwidth_hz;
        let i_err = i_cmd - s.current_a;
        let emf = act.back_emf_constant * v_meas * rad_per_m;
        let u_unsat = act.inductance * w * i_err + s.current_integral_v + emf;
        let u = u_unsat.clamp(-p.voltage_limit, p.voltage_limit);
        if u == u_unsat {
            s.current_integral_v += act.resistance * w * i_err * dt;
        }
        let i_inf = (u - act.back_emf_constant * motor_speed_rad_s) / act.resistance;
        s.current_a = i_inf + (s.current_a - i_inf) * decay;
        s.current_limited = clamped && s.current_a.abs() >= 0.98 * p.current_limit;
        s.current_a
    }

    #[test]
    fn prepared_drive_coefficients_change_no_bit() {
        let model = crate::platform_file::model_from_toml(include_str!(
            "../../../../presets/reference.toml"
        ))
        .unwrap();
        let act = *model.actuator();
        let p = DriveParams::default();
        // A small deterministic generator: commands and encoder readings from slow motion to
        // far past the current and voltage limits, so that every branch is taken.
        let mut x = 0x2545_f491_4f6c_dd1du64;
        let mut next = move || {
            x ^= x << 13;
            x ^= x >> 7;
            x ^= x << 17;
            (x >> 11) as f64 / (1u64 << 53) as f64 * 2.0 - 1.0
        };
        let (mut saturated, mut free) = (0, 0);
        for dt in [1e-4, 2.5e-4, 1e-3] {
            let decay = armature_decay(&act, dt);
            let c = DriveCoefficients::new(&p, &act, dt);
            let mut a = DriveState::holding(&act, 3.0 * next(), 1.5);
            let mut b = a;
            for k in 0..20_000 {
                let scale = [1e-5, 1e-3, 0.1][k % 3];
                let enc = 1.5 + scale * next();
                let (pos, vel, speed) = (1.5 + scale * next(), next(), 300.0 * next());
                let before = a;
                let ia = step_as_written(&mut a, &p, &act, dt, decay, pos, vel, enc, speed);
                let ib = b.step_with(&c, decay, pos, vel, enc, speed);
                assert_eq!(ia.to_bits(), ib.to_bits(), "dt {dt}, step {k}");
                assert_eq!(a, b, "dt {dt}, step {k}");
                // The voltage limit holds the current loop's integrator.
                if a.current_integral_v == before.current_integral_v {
                    saturated += 1;
                } else {
                    free += 1;
                }
            }
        }
        assert!(
            saturated > 100 && free > 100,
            "{saturated} saturated, {free} free"
        );
    }
}
