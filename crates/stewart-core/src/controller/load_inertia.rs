//! The inertia of a load the start tare found by its weight (a payload the platform file does
//! not know): fitted in free motion, a mass per base axis, and added to the estimate through
//! the estimate's own filter (docs/estimation.md, "A payload's inertia"). The weight itself
//! stays with the tare ([`super::tare_weight::TareWeight`]).

use super::adaptation::Response;
use crate::pose::{PerLeg, Wrench};
use crate::Data;
use nalgebra::{Matrix3, Vector3};

/// The time constant of the low-pass both sides of the inertia fit go through, s: the fit
/// weighs the motion's own accelerations, not the drives' and the noise's fast ones, where the
/// method's filter is followed least exactly (the kalman method's fit drifted from 180 to
/// -27 kg in 6 s without it, on a payload of 180 kg).
pub(crate) const FIT_LOW_PASS_S: f64 = 0.1;

/// Seconds of excitation at [`PRIOR_ACCELERATION_M_S2`] the fit's prior (no load) counts as: a
/// few seconds of a gentle motion's data outweigh it.
const PRIOR_S: f64 = 2.0;

/// The acceleration (m/s^2) that sets the priors' weight and the rate at which the fit
/// forgets: at rest it keeps what it learnt, at this acceleration and more it forgets over the
/// adaptation's window (a parameter that is not excited is not moved).
const PRIOR_ACCELERATION_M_S2: f64 = 0.1;

/// `phi.phi` at [`PRIOR_ACCELERATION_M_S2`] along one axis, N^2/kg^2: a leg factor of about 1/5
/// (a hexapod's legs share a force about evenly), over six legs. The prior's weight and the
/// forgetting's rate are in its units.
const REFERENCE_EXCITATION: f64 = 0.24 * PRIOR_ACCELERATION_M_S2 * PRIOR_ACCELERATION_M_S2;

/// How many of its standard deviations each fitted mass is taken nearer to none.
const CONFIDENCE_SIGMAS: f64 = 2.0;

/// The adaptation's timing the inertia fit follows, s.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct FitTiming {
    /// The window over which an excited fit forgets.
    pub(crate) window_s: f64,
    /// How long a sample waits before it is learnt (a freeze within it drops it).
    pub(crate) lookback_s: f64,
    /// How long after a freeze nothing is learnt.
    pub(crate) settle_s: f64,
}

/// The fit's sums: the upper triangle of `sum dt phi_j.phi_k` (`xx, xy, xz, yy, yz, zz`), then
/// `sum dt phi_k.e` (`x, y, z`), `sum dt e.e` and `sum dt`.
type Sums = [f64; 11];

/// The index of `phi_j.phi_k` in [`Sums`].
const fn pair(j: usize, k: usize) -> usize {
    let (a, b) = if j <= k { (j, k) } else { (k, j) };
    [[0, 1, 2], [1, 3, 4], [2, 4, 5]][a][b]
}

/// The tared load's inertia: a load the tare found by its weight (a payload the platform file
/// does not know) also takes force to accelerate, `m a_c` at its point `c`, which the model
/// does not ask of the drives, so the estimate reads it as an external push `-m a_c`. Through
/// the admittance that is a virtual mass added to the impedance's (a slower, less damped
/// response; measured on a 1.2 t simulator carrying 180 kg against a 200 kg virtual mass: the
/// push loop rang at 20 Hz and stopped, docs/estimation.md, "A payload's inertia"), or, where
/// the machine is lighter than its model, taken from it.
///
/// Each sample it takes the load point's velocity from the twist the method evaluated with
/// (at the method's instant), differences it over the interval into the mean acceleration,
/// maps each base axis' share `[a_k e_k; c x a_k e_k]` (base frame, about the platform
/// origin; the load's own rotational inertia unknown) to the legs and runs it through the
/// estimate's own filter ([`Response`], as the adaptation's regressors): `phi_k`, N/kg. The
/// correction is `sum_k m_k phi_k`, a mass per base axis, each fitted while the motion
/// excites it and otherwise left where it is: zero, the model's, at first.
///
/// Fitted, not taken from the tare, and per axis: a tare cannot tell a weight from current
/// offsets (0.05 A on each leg of the reference platform reads as 300 N along z at home, more
/// than a 20 kg payload's weight), and an inertia taken too large is a negative virtual mass,
/// which past the impedance's own makes the push loop run away (the whole tare as inertia
/// along every axis stopped `paper-mismatch` at its push on every seed: 40 kg taken for 24).
/// The model's errors that read as inertia are not one point mass either: the torque
/// constant's error scales the rotors' inertia, about 79 kg along each leg of the reference
/// platform, 12 kg along z of a 3 % error and 1 kg along x (one mass fitted on the paper's z
/// motion made x 5 kg too heavy, and the kalman method's push ran into the contact limit).
/// While the adaptation learns (free, no push, past its warm-up), a least-squares fit of the
/// three masses to what the estimate has left along the `phi_k`, both sides low-passed
/// ([`FIT_LOW_PASS_S`]), with a prior of zero worth [`PRIOR_S`] of excitation, forgetting
/// over the adaptation's window in proportion to the excitation; each mass then taken
/// [`CONFIDENCE_SIGMAS`] of its deviation nearer to none, and between zero and the tare's
/// weight over `g` (the most the load can weigh unless current offsets cancel part
/// of it; the inertia is then taken too small, as without this). The load's weight stays with
/// the tare ([`super::tare_weight::TareWeight`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct LoadInertia {
    /// The load point's velocity at the previous instant, m/s, base frame.
    velocity_base_m_s: Vector3<f64>,
    /// Whether the velocity and the filters hold a sample.
    started: bool,
    /// `phi_x, phi_y, phi_z` (N/kg) through the estimate's filter.
    phi: [PerLeg; 3],
    /// For [`Response::Momentum`]: their momentum error's shares.
    momentum_error: [PerLeg; 3],
    /// The `phi_k` and the residual (N) low-passed over [`FIT_LOW_PASS_S`].
    low: [PerLeg; 4],
    /// The fit's sums, excitation-weighted and forgetting.
    sums: Sums,
    /// The look-back's samples, not yet in the sums (older, newer), and the newer's age, s: a
    /// freeze drops them (a push's first samples, before the freeze saw it), as the
    /// adaptation undoes its own.
    pending: [Sums; 2],
    pending_s: f64,
    /// Time since the learning was last frozen, s (learning resumes `settle_s` after).
    since_frozen_s: f64,
    /// The fit's masses at the last look-back's end (kg, base axes), and within the tare's
    /// bound.
    sure_kg: Vector3<f64>,
    mass_kg: Vector3<f64>,
}

impl LoadInertia {
    /// Nothing seen yet, nothing learnt.
    pub(crate) fn new() -> Self {
        Self {
            velocity_base_m_s: Vector3::zeros(),
            started: false,
            phi: [PerLeg::zeros(); 3],
            momentum_error: [PerLeg::zeros(); 3],
            low: [PerLeg::zeros(); 4],
            sums: [0.0; 11],
            pending: [[0.0; 11]; 2],
            pending_s: 0.0,
            since_frozen_s: 0.0,
            sure_kg: Vector3::zeros(),
            mass_kg: Vector3::zeros(),
        }
    }

    /// The filters start again at the next sample (the estimate's did, or the samples have a
    /// gap); what was learnt stays.
    pub(crate) fn restart(&mut self) {
        self.started = false;
        self.phi = [PerLeg::zeros(); 3];
        self.momentum_error = [PerLeg::zeros(); 3];
        self.low = [PerLeg::zeros(); 4];
    }

    /// The fitted masses along the base axes, kg.
    pub(crate) fn mass_kg(&self) -> &Vector3<f64> {
        &self.mass_kg
    }

    /// Sets the masses (kg, base axes), as if fitted.
    #[cfg(test)]
    pub(crate) fn set_mass(&mut self, mass_kg: Vector3<f64>) {
        self.mass_kg = mass_kg;
    }

    /// One sample of the regressors: the load point at `lever_platform_m` (platform frame,
    /// from the platform origin), `data` holding the method's instant (pose, Jacobian and
    /// twist of its velocity stage), `dt_s` since the previous instant and the estimate's
    /// filter `response`. Returns the leg forces (N, positive pushes the leg out) to add to
    /// the estimate: `sum_k m_k phi_k`. Zero, and the filters restarted (their first sample
    /// only sets the velocity), without a response, an interval or a finite answer.
    pub(crate) fn follow(
        &mut self,
        lever_platform_m: &Vector3<f64>,
        data: &mut Data,
        dt_s: f64,
        response: Option<&Response>,
    ) -> PerLeg {
        let Some(response) = response else {
            self.restart();
            return PerLeg::zeros();
        };
        let lever = data.pose.rotation * lever_platform_m;
        let velocity =
            crate::pose::linear(&data.twist) + crate::pose::angular(&data.twist).cross(&lever);
        let was = core::mem::replace(&mut self.velocity_base_m_s, velocity);
        if !(self.started && dt_s > 0.0) {
            self.restart();
            self.started = velocity.iter().all(|v| v.is_finite());
            return PerLeg::zeros();
        }
        let a = (velocity - was) / dt_s;
        // The method factored this Jacobian at its instant: the memo's factors.
        let Ok(lu) = crate::kinematics::factor_jacobian(data) else {
            self.restart();
            return PerLeg::zeros();
        };
        for k in 0..3 {
            let mut f = Vector3::zeros();
            f[k] = a[k];
            let m = lever.cross(&f);
            let Ok(u) = lu.solve_transpose_finite(&Wrench::new(f.x, f.y, f.z, m.x, m.y, m.z))
            else {
                self.restart();
                return PerLeg::zeros();
            };
            for i in 0..6 {
                response.step(
                    i,
                    u[i],
                    u[i],
                    &mut self.phi[k][i],
                    &mut self.momentum_error[k][i],
                );
            }
        }
        if !self.phi.iter().all(|p| p.iter().all(|v| v.is_finite())) {
            self.restart();
            return PerLeg::zeros();
        }
        self.phi[0] * self.mass_kg.x + self.phi[1] * self.mass_kg.y + self.phi[2] * self.mass_kg.z
    }

    /// One sample of the fit: `residual_n` is what the estimate has left per leg without this
    /// correction (N: the method's leg forces less the tare's share, with the adaptation's
    /// correction), learnt from only if `free`; `dt_s` the sample's interval; `timing` the
    /// adaptation's window, look-back and settle time; `tared_kg` the tare's weight over `g`,
    /// the bound of each mass.
    ///
    /// A sample joins the sums once the learning stayed free for a look-back after it (one to
    /// two); a freeze drops the look-back's samples, and after it nothing is learnt for the
    /// settle time: the adaptation's rules ([`super::adaptation::AdaptationParams`]), kept here
    /// for the three parameters it does not hold.
    pub(crate) fn learn(
        &mut self,
        residual_n: &PerLeg,
        free: bool,
        dt_s: f64,
        timing: &FitTiming,
        tared_kg: f64,
    ) {
        if dt_s > 0.0 && residual_n.iter().all(|v| v.is_finite()) {
            let k = dt_s / (FIT_LOW_PASS_S + dt_s);
            let inputs = [self.phi[0], self.phi[1], self.phi[2], *residual_n];
            for (low, x) in self.low.iter_mut().zip(inputs) {
                *low += (x - *low) * k;
            }
        }
        let [px, py, pz, e] = &self.low;
        let x: Sums = [
            px.dot(px),
            px.dot(py),
            px.dot(pz),
            py.dot(py),
            py.dot(pz),
            pz.dot(pz),
            -px.dot(e),
            -py.dot(e),
            -pz.dot(e),
            e.dot(e),
            1.0,
        ];
        let reference = REFERENCE_EXCITATION;
        let usable = self.started && dt_s > 0.0 && x.iter().all(|v| v.is_finite());
        if !free {
            self.pending = [[0.0; 11]; 2];
            self.pending_s = 0.0;
            self.since_frozen_s = 0.0;
        } else if usable && timing.window_s > 0.0 {
            self.since_frozen_s += dt_s;
            if self.since_frozen_s >= timing.settle_s {
                let excitation = x[0] + x[3] + x[5];
                let rate = (dt_s / timing.window_s) * (excitation / reference).min(1.0);
                let keep = 1.0 - rate.min(1.0);
                for v in self
                    .sums
                    .iter_mut()
                    .chain(self.pending.iter_mut().flatten())
                {
                    *v *= keep;
                }
                for (v, xv) in self.pending[1].iter_mut().zip(x) {
                    *v += dt_s * xv;
                }
                self.pending_s += dt_s;
                if self.pending_s >= timing.lookback_s {
                    for (v, pv) in self.sums.iter_mut().zip(self.pending[0]) {
                        *v += pv;
                    }
                    self.pending[0] = self.pending[1];
                    self.pending[1] = [0.0; 11];
                    self.pending_s = 0.0;
                    // New samples in the sums: the fit again (once a look-back).
                    self.sure_kg = self.solve();
                }
            }
        }
        let bound = if tared_kg.is_finite() { tared_kg } else { 0.0 };
        let (lo, hi) = if bound >= 0.0 {
            (0.0, bound)
        } else {
            (bound, 0.0)
        };
        self.mass_kg = self.sure_kg.map(|v| v.clamp(lo, hi));
    }

    /// The masses the sums give (kg, base axes), each taken [`CONFIDENCE_SIGMAS`] of its
    /// deviation nearer to none; not yet within the tare's bound.
    fn solve(&self) -> Vector3<f64> {
        let w0 = PRIOR_S * REFERENCE_EXCITATION;
        // One mass for every axis first (a point mass: the sum of the three regressors), with
        // the prior of no load; then each axis' own, with that as its prior: an axis the
        // motion has not excited takes the mass of those it has.
        // Every entry of the symmetric 3x3, row by row.
        let [xx, xy, xz, yy, yz, zz] = [0, 1, 2, 3, 4, 5].map(|i| self.sums[i]);
        let sum_all = xx + xy + xz + xy + yy + yz + xz + yz + zz;
        let point = (self.sums[6] + self.sums[7] + self.sums[8]) / (sum_all + w0);
        let point = if point.is_finite() { point } else { 0.0 };
        let info = Matrix3::from_fn(|j, k| self.sums[pair(j, k)] + if j == k { w0 } else { 0.0 });
        let b =
            Vector3::new(self.sums[6], self.sums[7], self.sums[8]) + Vector3::repeat(w0 * point);
        let Some(chol) = info.cholesky() else {
            return Vector3::zeros();
        };
        let m = chol.solve(&b);
        // What the data are sure of: each mass [`CONFIDENCE_SIGMAS`] of its deviation nearer
        // to none (the residual's variance from the sums, its samples correlated over twice
        // the low-pass; an axis the motion did not excite has the point mass's deviation). An
        // inertia taken too large is the loop's danger, and on a weak motion (the paper's z
        // sine, 0.12 m/s^2, under one period before a push) the fit moved by 30 kg from seed
        // to seed on 20 kg of payload.
        let a = Matrix3::from_fn(|j, k| self.sums[pair(j, k)]);
        let bare = Vector3::new(self.sums[6], self.sums[7], self.sums[8]);
        let rss = (self.sums[9] - 2.0 * m.dot(&bare) + m.dot(&(a * m))).max(0.0);
        let per_s = if self.sums[10] > 0.0 {
            rss / self.sums[10]
        } else {
            0.0
        };
        let scale = per_s * 2.0 * FIT_LOW_PASS_S;
        let inverse = chol.inverse();
        let point_var = scale / (sum_all + w0);
        Vector3::from_fn(|k, _| {
            let sd = libm::sqrt((scale * inverse[(k, k)]).min(point_var));
            let v = m[k];
            let sure = if v >= 0.0 {
                (v - CONFIDENCE_SIGMAS * sd).max(0.0)
            } else {
                (v + CONFIDENCE_SIGMAS * sd).min(0.0)
            };
            if sure.is_finite() {
                sure
            } else {
                0.0
            }
        })
    }
}

#[cfg(test)]
mod tests {
    use super::LoadInertia;
    use crate::controller::adaptation::Response;
    use crate::pose::{PerLeg, Pose, Twist, Wrench};
    use nalgebra::{Rotation3, Vector3};

    /// The reference platform's model.
    fn reference() -> crate::Model {
        crate::platform_file::model_from_toml(include_str!("../../../../presets/reference.toml"))
            .unwrap()
    }

    /// The wrench (about the platform origin, base frame) the load's leg forces make.
    fn wrench_of(data: &crate::Data, legs: &PerLeg) -> Wrench {
        crate::kinematics::leg_forces_to_wrench(data, legs)
    }

    /// A load accelerated along a line: after one interval, the leg forces the correction adds
    /// make `m [a; c x a]` at the pose (the first sample only sets the velocity), with every
    /// filter at steady state: the first-order one with each weight, and the kalman method's.
    #[test]
    fn a_load_accelerated_along_a_line_is_its_mass_times_the_acceleration_at_its_point() {
        let model = reference();
        let mut data = model.data();
        let pose = Pose::from_euler_zxz([0.02, -0.01, 1.55], [0.1, 0.05, -0.2]);
        crate::kinematics::update_position(&model, &mut data, &pose);
        let (mass, lever) = (12.0, Vector3::new(0.03, -0.02, 0.12));
        let lever_base = pose.rotation * lever;
        let accel = Vector3::new(0.4, -0.3, 1.1);
        let expected_f = accel * mass;
        let expected_m = lever_base.cross(&expected_f);
        let dt = 1e-3;
        let responses = [
            Response::FirstOrder {
                gain: PerLeg::repeat(1.0),
                midpoint: false,
            },
            Response::FirstOrder {
                gain: PerLeg::repeat(0.05),
                midpoint: true,
            },
            Response::Momentum {
                momentum_gain: PerLeg::repeat(0.3),
                force_gain: PerLeg::repeat(20.0),
                dt_s: dt,
            },
        ];
        for response in responses {
            let mut load = LoadInertia::new();
            load.set_mass(Vector3::repeat(mass));
            let mut out = PerLeg::zeros();
            for k in 0..2000 {
                // A constant twist rate: the platform's origin and the load point alike (no
                // angular velocity).
                let v = Vector3::new(0.01, 0.0, -0.02) + accel * (k as f64 * dt);
                data.twist = Twist::new(v.x, v.y, v.z, 0.0, 0.0, 0.0);
                out = load.follow(&lever, &mut data, dt, Some(&response));
                if k == 0 {
                    assert_eq!(out, PerLeg::zeros());
                }
            }
            let w = wrench_of(&data, &out);
            let (f, m) = (crate::pose::linear(&w), crate::pose::angular(&w));
            assert!(
                (f - expected_f).norm() < 1e-6 * expected_f.norm(),
                "{response:?}: {f} against {expected_f}"
            );
            assert!(
                (m - expected_m).norm() < 1e-6 * expected_f.norm(),
                "{response:?}: {m} against {expected_m}"
            );
        }
    }

    /// A platform turning at a constant rate about an axis through its origin: the load point's
    /// velocity differenced gives its centripetal acceleration `w x (w x c)`, against the
    /// formula (to the first order in the angle per interval).
    #[test]
    fn a_load_on_a_turning_platform_reads_its_centripetal_acceleration() {
        let model = reference();
        let mut data = model.data();
        let (mass, lever) = (8.0, Vector3::new(0.2, 0.0, 0.05));
        let omega = Vector3::new(0.0, 0.0, 0.8);
        let dt = 1e-4;
        let response = Response::FirstOrder {
            gain: PerLeg::repeat(1.0),
            midpoint: false,
        };
        let mut load = LoadInertia::new();
        load.set_mass(Vector3::repeat(mass));
        let mut out = PerLeg::zeros();
        let mut rotation = Rotation3::identity();
        for _ in 0..3 {
            rotation = Rotation3::new(omega * dt) * rotation;
            let pose = Pose::new(Vector3::new(0.0, 0.0, 1.6), rotation);
            crate::kinematics::update_position(&model, &mut data, &pose);
            data.twist = Twist::new(0.0, 0.0, 0.0, omega.x, omega.y, omega.z);
            out = load.follow(&lever, &mut data, dt, Some(&response));
        }
        let c = rotation * lever;
        let expected = omega.cross(&omega.cross(&c)) * mass;
        let f = crate::pose::linear(&wrench_of(&data, &out));
        assert!(
            (f - expected).norm() < 1e-3 * expected.norm(),
            "{f} against {expected}"
        );
    }

    /// No response (the method gave no estimate), a singular pose's answer or a first sample:
    /// nothing added, and the next sample starts again.
    #[test]
    fn without_an_estimate_the_load_adds_nothing_and_starts_again() {
        let model = reference();
        let mut data = model.data();
        crate::kinematics::update_position(&model, &mut data, &model.home);
        let lever = Vector3::new(0.0, 0.0, 0.1);
        let response = Response::FirstOrder {
            gain: PerLeg::repeat(1.0),
            midpoint: false,
        };
        let mut load = LoadInertia::new();
        load.set_mass(Vector3::repeat(10.0));
        data.twist = Twist::new(0.0, 0.0, 0.1, 0.0, 0.0, 0.0);
        load.follow(&lever, &mut data, 1e-3, Some(&response));
        data.twist = Twist::new(0.0, 0.0, 0.2, 0.0, 0.0, 0.0);
        assert_eq!(load.follow(&lever, &mut data, 1e-3, None), PerLeg::zeros());
        // Started again: this sample only sets the velocity.
        data.twist = Twist::new(0.0, 0.0, 0.3, 0.0, 0.0, 0.0);
        assert_eq!(
            load.follow(&lever, &mut data, 1e-3, Some(&response)),
            PerLeg::zeros()
        );
        data.twist = Twist::new(0.0, 0.0, f64::NAN, 0.0, 0.0, 0.0);
        assert_eq!(
            load.follow(&lever, &mut data, 1e-3, Some(&response)),
            PerLeg::zeros()
        );
    }

    const TIMING: super::FitTiming = super::FitTiming {
        window_s: 10.0,
        lookback_s: 0.1,
        settle_s: 1.0,
    };

    /// A z sine (0.2 m at 0.125 Hz on the reference platform) for `seconds`, the residual
    /// `-m phi` plus a disturbance of `noise_n` per leg, learnt while `free(t)`; returns the
    /// fit.
    fn fit_on_a_z_sine(
        m_true: f64,
        tared: f64,
        noise_n: f64,
        seconds: f64,
        free: impl Fn(f64) -> bool,
        push: impl Fn(f64) -> f64,
    ) -> Vector3<f64> {
        let model = reference();
        let mut data = model.data();
        let dt = 1e-3;
        let w = 2.0 * core::f64::consts::PI * 0.125;
        let response = Response::FirstOrder {
            gain: PerLeg::repeat(0.2),
            midpoint: true,
        };
        let mut load = LoadInertia::new();
        let lever = Vector3::new(0.0, 0.0, 0.1);
        for k in 0..(seconds / dt) as usize {
            let t = k as f64 * dt;
            let pose = Pose::new(
                Vector3::new(0.0, 0.0, 1.6 + 0.2 * (w * t).sin()),
                Rotation3::identity(),
            );
            crate::kinematics::update_position(&model, &mut data, &pose);
            data.twist = Twist::new(0.0, 0.0, 0.2 * w * (w * t).cos(), 0.0, 0.0, 0.0);
            load.follow(&lever, &mut data, dt, Some(&response));
            let phi = load.phi[2];
            let e = PerLeg::from_fn(|i, _| noise_n * (37.0 * t + i as f64).sin() + push(t));
            load.learn(&(-phi * m_true + e), free(t), dt, &TIMING, tared);
        }
        *load.mass_kg()
    }

    /// The fit on the paper's z motion: the z mass near the truth (less what it is unsure
    /// of), the unexcited x and y the same point mass, none beyond the tare's.
    #[test]
    fn the_fit_finds_the_mass_the_z_motion_excites_and_gives_it_to_every_axis() {
        let m = fit_on_a_z_sine(20.0, 40.0, 0.5, 20.0, |_| true, |_| 0.0);
        assert!(m.z > 0.8 * 20.0 && m.z <= 20.5, "{m}");
        assert!(
            // The point mass is shrunk towards none a little more than z's own (x and y have
            // only the prior).
            m.x > 0.7 * m.z && m.x <= m.z && m.y > 0.7 * m.z && m.y <= m.z,
            "{m}"
        );
        // Bounded by the tare's weight.
        let m = fit_on_a_z_sine(20.0, 10.0, 0.5, 20.0, |_| true, |_| 0.0);
        assert!(m.iter().all(|&v| v <= 10.0), "{m}");
        // A noisier residual leaves less of it (what the data are not sure of).
        let quiet = fit_on_a_z_sine(20.0, 40.0, 0.5, 20.0, |_| true, |_| 0.0);
        let noisy = fit_on_a_z_sine(20.0, 40.0, 5.0, 20.0, |_| true, |_| 0.0);
        assert!(noisy.z < quiet.z, "{noisy} against {quiet}");
    }

    /// Nothing is learnt before the settle time after a freeze, and a push in the look-back
    /// before a freeze is dropped with it: the fit is the same as without the push.
    #[test]
    fn a_push_before_a_freeze_is_not_learnt() {
        let free = |t: f64| !(8.0..10.0).contains(&t);
        let with = fit_on_a_z_sine(20.0, 40.0, 0.5, 14.0, free, |t| {
            if (7.95..10.0).contains(&t) {
                300.0
            } else {
                0.0
            }
        });
        let without = fit_on_a_z_sine(20.0, 40.0, 0.5, 14.0, free, |_| 0.0);
        // The same but for the push's share still in the residual's low-pass after the
        // settle time (e^-10 of it).
        assert!(
            (with - without).norm() < 1e-3 * without.norm(),
            "{with} against {without}"
        );
        // The same push while free, not followed by a freeze, is learnt.
        let pulse = |t: f64| {
            if (7.95..8.05).contains(&t) {
                300.0
            } else {
                0.0
            }
        };
        let learnt = fit_on_a_z_sine(20.0, 40.0, 0.5, 14.0, |_| true, pulse);
        let clean = fit_on_a_z_sine(20.0, 40.0, 0.5, 14.0, |_| true, |_| 0.0);
        assert!(
            (learnt - clean).norm() > 1e-2 * clean.norm(),
            "{learnt} against {clean}"
        );
        // Frozen all the time: nothing fitted.
        let never = fit_on_a_z_sine(20.0, 40.0, 0.5, 5.0, |_| false, |_| 0.0);
        assert_eq!(never, Vector3::zeros());
    }
}
