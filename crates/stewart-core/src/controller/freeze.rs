//! When the online adaptation may learn: the freeze test on the adapted wrench estimate.
//!
//! Two tests, either of which freezes the learning:
//! - **a fixed level** (`adaptation.freeze_force`, `.freeze_moment`, raised to
//!   [`super::observer::FREEZE_NOISE_SIGMAS`] of the estimate's noise) on the estimate
//!   low-passed over [`FREEZE_FILTER_S`]: a push above it is never learnt, whatever the model's
//!   error. It is above the contact level on purpose: a machine's model error the adaptation is
//!   there to remove reads as a force too (5 % more friction than the model is some 15 N on the
//!   reference platform), and freezing on it would keep it.
//! - **a step in the residual** (the push test, `adaptation.push_level`): the estimate
//!   low-passed over [`PUSH_FILTER_S`] (at least [`PUSH_FILTER_PERIODS`] periods), its change
//!   from a baseline that follows it over [`BASELINE_S`] while the learning is free, against
//!   `push_level` ([`DEFAULT_PUSH_LEVEL`]) times the level of that change while free (it
//!   rises towards a larger change over [`LEVEL_S`] and falls over the adaptation's window);
//!   at least the contact level raised to [`PUSH_NOISE_SIGMAS`] of the estimate's deviation,
//!   at most the fixed level. A push below the fixed level is told from model error by its
//!   shape in time: the model's error changes as the motion does (seconds on the paper's
//!   reference) and the baseline follows it, whatever its size; a push arrives within the
//!   estimate's filters (tens of ms) and is a change from the baseline, which then holds.
//!   At the start the level is the fixed one, and falls over [`LEVEL_S`] to what the change
//!   is; while the model's error is still being learnt the change is large and so is the
//!   level. A change over the level freezes at once (what it taught meanwhile is the
//!   look-back's to undo), is a push once it has lasted the look-back (else a noise peak,
//!   over when it is back below the level) and then holds until the change is below
//!   [`RELEASE_SHARE`] of the level, or the estimate itself below that share of the floor.
//!   Holds that follow each other within [`BASELINE_S`] are one push (its dips): the
//!   baseline does not follow between them, and their time adds up. A push held for
//!   [`ESCAPE_WINDOWS`] of the adaptation's window (20 s at the default) is taken for a
//!   static load ([`Freeze::accepted`], subtracted with the tare: a payload put on, a hand
//!   that stays), not handed to the adaptation (learning a push as friction after a long hold
//!   set a machine swinging); a step against it, of half of it or more, is its end.
//! - The one fast change of the model's error is at a reversal, where its Coulomb share
//!   flips sign (twice the error per leg within tens of ms, before the adaptation has seen
//!   both directions many times over): while a leg reverses ([`Reversals`]: slower than
//!   [`REVERSAL_SMOOTHINGS`] `v_s` after it moved that fast, or a sign change between
//!   samples) and a tail after ([`REVERSAL_TAIL_FILTERS`]), and during the warm-up, the
//!   baseline follows at once and no hold begins. A push that begins there is seen only by
//!   the fixed level, as before the push test (on the paper's reference at 1 kHz a tenth of
//!   the time, at 50 Hz a quarter).
//! - **The lift**: a residual held frozen that shows itself to be the model's friction error
//!   (`super::friction_evidence`: it follows each moving leg's direction of motion across its
//!   reversals, which no push does) lifts the fixed levels above it ([`LIFT_MARGIN`], at most
//!   `freeze_lift` times the settings') and starts the push test afresh, until the estimate
//!   has stayed below the settings' levels for the adaptation's window while free (long
//!   enough for the legs to move both ways: the error peaks where they reverse, and a lift
//!   ended at mid-stroke had the next reversal held again). On a machine far
//!   from its file the model's error is above the fixed level from the first motion on; held
//!   there, nothing is ever learnt. Off by default (`freeze_lift = 1`): a push in the seconds
//!   after a lift is below the lifted levels and the push test's afresh, and was learnt in a
//!   hostile review's runs (docs/estimation.md).
//!
//! Measured in docs/estimation.md ("A push below the freeze level", "A machine far from its
//! file, without a warm-up").

use crate::pose::{angular, linear, Wrench};

/// Time constant of the low-pass on the wrench of the fixed-level test, s.
pub const FREEZE_FILTER_S: f64 = 0.02;

/// Time constant of the low-pass on the wrench of the push test, s, at least
/// [`PUSH_FILTER_PERIODS`] periods: slower than the fixed test's, for the noise (the paper
/// method's estimate at 1 kHz has 5 N of noise in its force's magnitude, and a third of that
/// after it), and short against the look-back (0.1 s, at least 20 periods): a step of twice
/// the level crosses it in 0.7 of this, one of 1.2 times in 1.8, before the look-back is out
/// of reach.
pub const PUSH_FILTER_S: f64 = 0.05;

/// The push test's low-pass is at least this many periods (at 50 Hz the estimate's noise is
/// twice that at 1 kHz, and a few samples do not average it): half the look-back's least
/// length in periods ([`super::adaptation::LOOKBACK_PERIODS`]).
pub const PUSH_FILTER_PERIODS: f64 = 10.0;

/// The push test's level by default (`adaptation.push_level`), in multiples of the level of
/// the residual's change while free (a level that rises over [`LEVEL_S`] and falls over the
/// window sits near the top of the change's range): half as much again as the model's error
/// and the noise have changed by. A noise peak over it that is shorter than the look-back
/// only pauses the learning.
pub const DEFAULT_PUSH_LEVEL: f64 = 1.5;

/// The push test's floor is the contact level raised to this many of the estimate's own
/// deviations (its force's and moment's rms magnitude, as the fixed levels'): a push within
/// the estimate's own noise is not told from it. Measured (docs/estimation.md): the contact
/// level alone held the learning on the half-size machine's harder case at 50 Hz, where the
/// model's error changes by as much (4 of the 36 unseen runs lost); two deviations missed
/// the 25 N push at 50 Hz with every method; one kept the 36 runs as they were.
pub const PUSH_NOISE_SIGMAS: f64 = 1.0;

/// Time constant of the residual's baseline, s: the push test looks at the residual's change
/// from it. Long against a push's onset (the estimate's filters, tens of ms; at 50 Hz a
/// tenth of a second and more), short against how the model's error changes along a motion
/// (the paper's reference: a period of 8 s; a sinusoidal error is followed to a lag of
/// `omega tau`, 40 % of it there).
pub const BASELINE_S: f64 = 0.5;

/// A leg reverses, to the push test, while its commanded Coulomb direction `tanh(v / v_s)` is
/// below this in magnitude after it has moved clearly one way ([`Reversals`]): there the
/// model's Coulomb error flips sign, a step in the residual of twice that error per leg that
/// the regressors explain.
pub const REVERSAL_DIRECTION: f64 = 0.9;

/// The leg rate of [`REVERSAL_DIRECTION`] in friction smoothing velocities `v_s`:
/// `atanh(0.9)`, so that the test compares rates, without a `tanh` per leg a sample.
pub const REVERSAL_SMOOTHINGS: f64 = 1.472_219_489_583_220_4;

/// After a reversal the push test waits this many of its low-pass's time constants, and the
/// look-back, before it may hold again (the flip reaches its low-pass through the method's
/// filter, which the look-back's 20 periods cover, and then through its own).
pub const REVERSAL_TAIL_FILTERS: f64 = 3.0;

/// Once the change has stayed over the level for the look-back (a push, as a freeze that long
/// is a contact to the adaptation; a shorter one is a noise peak, over when the change falls
/// below the level), the push test holds until the change falls below this share of its
/// level (the contact flag's hysteresis): a push's noise dips below the level now and then.
pub const RELEASE_SHARE: f64 = 0.5;

/// The level of the residual's change rises towards a larger change over this, s (long
/// against a push's onset, tens of ms, so a push does not lift the level ahead of itself;
/// short against the window), and the start level falls over it.
pub const LEVEL_S: f64 = 2.0;

/// The push test holds the learning for at most this many adaptation windows (20 s at the
/// 10 s default): then what it held is the residual's baseline, so that an error that
/// appears later and stays (a payload put on) is learnt after a while, not never. A push of
/// seconds is held whole.
pub const ESCAPE_WINDOWS: f64 = 2.0;

/// The lift measured in docs/estimation.md (`AdaptationParams::freeze_lift`, off by default):
/// the fixed levels while lifted at most this many times the settings' (a machine with 30 %
/// more friction than its file and a breakaway the file lacks read 50-75 N along z, against
/// the reference's 30 N level).
pub const MEASURED_FREEZE_LIFT: f64 = 4.0;

/// Lifted, the fixed levels are this many times the held residual's magnitude when it showed
/// itself to be friction (at least the settings', at most `freeze_lift` times them): lifted
/// only as far as the residual needs, so that a push on top of it is still held by them.
pub const LIFT_MARGIN: f64 = 1.5;

/// A wrench's force and moment magnitudes, N and N m.
fn magnitudes(w: &Wrench) -> [f64; 2] {
    [linear(w).norm(), angular(w).norm()]
}

/// The limits of one sample's freeze test.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FreezeLimits {
    /// The fixed levels (force N, moment N m): the settings, raised for noise.
    pub fixed: [f64; 2],
    /// The push test's least levels (force N, moment N m): the contact level, raised for noise.
    pub floor: [f64; 2],
    /// The push test's level in multiples of the level of the residual's change; 0: no push
    /// test.
    pub push_level: f64,
    /// The adaptation's window, s.
    pub window_s: f64,
    /// The adaptation's look-back, s (the wait after a reversal: [`REVERSAL_TAIL_FILTERS`]).
    pub lookback_s: f64,
    /// The largest scale of the fixed levels while lifted (`AdaptationParams::freeze_lift`;
    /// 1, the default: no lift).
    pub lift: f64,
    /// Whether the residual held frozen has shown itself to be the model's friction error
    /// (`super::friction_evidence::FrictionEvidence::shows_friction`): lift.
    pub friction_like: bool,
}

/// Which legs' motion reverses, for the push test: a leg that has moved one way at the
/// reversal rate or faster ([`REVERSAL_SMOOTHINGS`] `v_s`) reverses while it is slower, and
/// where its rate changes sign from one sample to the next (a reference of straight
/// segments). A leg that has not moved that fast (one the motion hardly uses) never reverses:
/// its Coulomb term does not flip.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct Reversals {
    /// Each leg's last direction at the reversal rate or faster: +1, -1, or 0 (none yet).
    direction: [i8; 6],
}

impl Reversals {
    /// No leg has moved yet.
    pub const fn new() -> Self {
        Self { direction: [0; 6] }
    }

    /// One sample of leg rates (m/s; the reference's in a loop) against the reversal rate
    /// `reversal_m_s` (m/s): whether a leg reverses now. A rate not finite is skipped.
    pub fn update(&mut self, leg_rates_m_s: &crate::pose::PerLeg, reversal_m_s: f64) -> bool {
        let mut any = false;
        for (d, &v) in self.direction.iter_mut().zip(leg_rates_m_s.iter()) {
            if !v.is_finite() {
                continue;
            }
            let sign: i8 = if v > 0.0 { 1 } else { -1 };
            if libm::fabs(v) >= reversal_m_s {
                any |= *d != 0 && *d != sign;
                *d = sign;
            } else if *d != 0 {
                any = true;
            }
        }
        any
    }
}

/// The freeze test's state: its low-passes, the residual's baseline and its change's level.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Freeze {
    /// The wrench of the fixed-level test, low-passed, N and N m.
    fast: Wrench,
    /// The wrench of the push test, low-passed, N and N m.
    slow: Wrench,
    /// The residual's baseline: `slow` low-passed over [`BASELINE_S`] while the learning is
    /// free (held while it is frozen, so a push stays a change from it), N and N m.
    baseline: Wrench,
    /// The level of `|slow - baseline|` while free (rising towards a larger one over
    /// [`LEVEL_S`], falling over the adaptation's window), force N and moment N m.
    level: [f64; 2],
    /// The level before anything is known, the fixed level's share (force N, moment N m): it
    /// falls over [`LEVEL_S`] while free; NaN until the first sample.
    start: [f64; 2],
    /// How long the push test has held the learning frozen, for the force and the moment, s
    /// (0: not holding; a hold begun on this sample counts from its period; a push once as
    /// long as the look-back).
    pushed_s: [f64; 2],
    /// Time since a leg last reversed, s (infinite: none yet).
    since_reversal_s: f64,
    /// The time held for the escape ([`ESCAPE_WINDOWS`]), s: it runs on through holds
    /// that follow each other within [`BASELINE_S`] (a dip is no end), for each axis.
    held_s: [f64; 2],
    /// Time since the last hold ended, s, for each axis.
    since_hold_s: [f64; 2],
    /// The baseline when the holds under way began (they follow each other within
    /// [`BASELINE_S`]): what a push taken for a static load is measured from, N and N m.
    episode_baseline: Wrench,
    /// The pushes held too long and taken for a static load, N and N m (base frame): the
    /// observer subtracts them with the tare ([`Freeze::accepted`]).
    accepted: Wrench,
    /// The last push taken for a static load, N and N m: a step against it is its end.
    escaped_push: Option<Wrench>,
    /// Whether the estimate is settling after that push's end (the learning paused).
    returning: bool,
    /// Whether the fixed levels are lifted ([`LIFT_MARGIN`]).
    lifted: bool,
    /// The lifted fixed levels, force N and moment N m ([`LIFT_MARGIN`]).
    lift_levels: [f64; 2],
    /// How long the estimate has stayed below the settings' fixed levels while lifted and
    /// free, s (the lift ends at the adaptation's window).
    lift_settled_s: f64,
}

impl Default for Freeze {
    fn default() -> Self {
        Self::new()
    }
}

impl Freeze {
    /// A test that has seen nothing: its push level starts at the fixed one.
    pub const fn new() -> Self {
        Self {
            fast: Wrench::new(0.0, 0.0, 0.0, 0.0, 0.0, 0.0),
            slow: Wrench::new(0.0, 0.0, 0.0, 0.0, 0.0, 0.0),
            baseline: Wrench::new(0.0, 0.0, 0.0, 0.0, 0.0, 0.0),
            level: [0.0; 2],
            start: [f64::NAN; 2],
            pushed_s: [0.0; 2],
            since_reversal_s: f64::INFINITY,
            held_s: [0.0; 2],
            since_hold_s: [f64::INFINITY; 2],
            episode_baseline: Wrench::new(0.0, 0.0, 0.0, 0.0, 0.0, 0.0),
            accepted: Wrench::new(0.0, 0.0, 0.0, 0.0, 0.0, 0.0),
            escaped_push: None,
            returning: false,
            lifted: false,
            lift_levels: [0.0; 2],
            lift_settled_s: 0.0,
        }
    }

    /// Whether the fixed levels are lifted for a residual shown to be the model's friction
    /// error ([`LIFT_MARGIN`]).
    pub fn lifted(&self) -> bool {
        self.lifted
    }

    /// The pushes held longer than [`ESCAPE_WINDOWS`] windows and taken for a static load,
    /// N and N m (base frame): part of the tare while they last.
    pub fn accepted(&self) -> &Wrench {
        &self.accepted
    }

    /// Whether holds are under way, or one ended less than `gap` (s) ago: a dip of the same
    /// push.
    fn in_episode(&self, gap: f64) -> bool {
        (0..2).any(|k| self.pushed_s[k] > 0.0 || self.since_hold_s[k] < gap)
    }

    /// The residual held frozen is the model's error (`limits.friction_like`): the fixed levels
    /// lifted above it ([`LIFT_MARGIN`], or further if lifted and held again), and the push
    /// test starts afresh from it, its level at the lifted fixed one, falling as at the start.
    /// The residual changes as it is learnt, by as much as it is: a push test at the settings'
    /// level held that as a push and nothing was learnt (measured; also with the test on the
    /// estimate without what the adaptation learnt since the lift: the model's error flips by
    /// twice itself where a leg reverses, longer than the reversal's tail). So a push in the
    /// seconds after a lift is held by the lifted levels alone, and partly learnt.
    fn lift(&mut self, limits: &FreezeLimits) {
        let held = magnitudes(&self.fast);
        let wanted: [f64; 2] = core::array::from_fn(|k| {
            (LIFT_MARGIN * held[k])
                .min(limits.lift * limits.fixed[k])
                .max(limits.fixed[k])
        });
        let higher = wanted.iter().zip(&self.lift_levels).any(|(w, l)| w > l);
        if self.lifted && !higher {
            return;
        }
        for (level, w) in self.lift_levels.iter_mut().zip(wanted) {
            *level = if self.lifted { level.max(w) } else { w };
        }
        if limits.push_level > 0.0 {
            for (start, level) in self.start.iter_mut().zip(self.lift_levels) {
                *start = level / limits.push_level;
            }
        }
        self.lifted = true;
        self.lift_settled_s = 0.0;
        self.baseline = self.slow;
        self.pushed_s = [0.0; 2];
        self.held_s = [0.0; 2];
        self.since_hold_s = [f64::INFINITY; 2];
        self.returning = false;
    }

    /// One sample of `dt_s` (s) with the adapted wrench estimate (N, N m, base frame);
    /// `restart`: the filters start on it (the level is kept: it is the residual of what the
    /// adaptation learnt, kept through resets); `reversing`: the residual changes for a reason
    /// the test knows, a leg's commanded motion reversing ([`REVERSAL_DIRECTION`]) or the
    /// adaptation's warm-up (learning whatever the estimate). Returns whether the learning is
    /// free.
    pub fn update(
        &mut self,
        wrench: &Wrench,
        dt_s: f64,
        restart: bool,
        reversing: bool,
        limits: &FreezeLimits,
    ) -> bool {
        if !wrench.iter().all(|v| v.is_finite()) {
            // Not an estimate: frozen, and nothing of it kept.
            return false;
        }
        let gain = |tau: f64| {
            if restart || !(dt_s > 0.0) {
                1.0
            } else {
                dt_s / (tau + dt_s)
            }
        };
        if restart {
            self.pushed_s = [0.0; 2];
            self.baseline = *wrench;
            self.returning = false;
            self.held_s = [0.0; 2];
        }
        let push_filter_s = PUSH_FILTER_S.max(PUSH_FILTER_PERIODS * dt_s);
        self.fast += (wrench - self.fast) * gain(FREEZE_FILTER_S);
        self.slow += (wrench - self.slow) * gain(push_filter_s);
        if limits.friction_like && limits.lift > 1.0 {
            self.lift(limits);
        }
        self.since_reversal_s = if reversing {
            0.0
        } else {
            self.since_reversal_s + dt_s.max(0.0)
        };
        // Within a reversal and its tail the residual's step is the model's (its Coulomb
        // error's flip): the baseline follows it at once, and no hold begins.
        let explained = self.since_reversal_s
            < REVERSAL_TAIL_FILTERS * push_filter_s + limits.lookback_s.max(0.0);
        let fast = magnitudes(&self.fast);
        let fixed_levels = if self.lifted {
            [
                self.lift_levels[0].max(limits.fixed[0]),
                self.lift_levels[1].max(limits.fixed[1]),
            ]
        } else {
            limits.fixed
        };
        let fixed_free = fast[0] < fixed_levels[0] && fast[1] < fixed_levels[1];
        let gap = BASELINE_S.max(limits.lookback_s);
        // Not while the fixed level freezes (a push above it stays out of the baseline), nor
        // within one push's holds.
        let in_episode = self.in_episode(gap);
        if explained && !in_episode && fixed_free {
            self.baseline = self.slow;
        }
        let change = self.slow - self.baseline;
        let size = magnitudes(&self.slow);
        let pushed = self.escaped_push.map_or([0.0; 2], |p| magnitudes(&p));
        // Whether the change is against the push taken for a static load (its end), force and
        // moment: more than 120 degrees from it, on an axis it was on.
        let against = self.escaped_push.map(|p| {
            let opposite = |c: nalgebra::Vector3<f64>, p: nalgebra::Vector3<f64>| {
                c.dot(&p) < -0.5 * c.norm() * p.norm()
            };
            [
                opposite(linear(&change), linear(&p)),
                opposite(angular(&change), angular(&p)),
            ]
        });
        let change = magnitudes(&change);
        if !in_episode {
            self.episode_baseline = self.baseline;
        }
        let mut free = true;
        let mut over_any = false;
        let mut ended = false;
        let mut escaped = false;
        let step = dt_s.max(0.0);
        for k in 0..2 {
            let fixed = fixed_levels[k];
            free &= fast[k] < fixed;
            if !(limits.push_level > 0.0) {
                continue;
            }
            if !self.start[k].is_finite() {
                // At the start the model's error is unknown: the push level is the fixed one.
                let start = fixed / limits.push_level;
                self.start[k] = if start.is_finite() { start } else { 0.0 };
            }
            let push = (limits.push_level * self.level[k].max(self.start[k]))
                .max(limits.floor[k])
                .min(fixed);
            let over = change[k] >= push;
            over_any |= over;
            let since = self.pushed_s[k];
            self.pushed_s[k] = if since == 0.0 {
                // A change over the level freezes at once (what it taught meanwhile is the
                // look-back's to undo), unless it is against the push taken for a static
                // load: that push's end.
                let back = pushed[k] >= limits.floor[k] && against.is_some_and(|a| a[k]);
                if back && change[k] >= RELEASE_SHARE * pushed[k] {
                    ended = true;
                } else if back && over {
                    // On its way back: paused, no hold, until it is half way.
                    self.returning = true;
                }
                if over && !explained && !self.returning && !ended && !back {
                    step.max(f64::MIN_POSITIVE)
                } else {
                    0.0
                }
            } else if since < limits.lookback_s {
                // Not yet a push: a noise peak over the level is over when it falls below it.
                if over {
                    since + step
                } else {
                    0.0
                }
            } else if change[k] < RELEASE_SHARE * push || size[k] < RELEASE_SHARE * limits.floor[k]
            {
                // A push: held until the change is gone, or the estimate itself is (nothing
                // left to keep from the learning: a push that began where the baseline
                // followed, at a reversal, ends as a change the other way).
                0.0
            } else if self.held_s[k] >= ESCAPE_WINDOWS * limits.window_s {
                escaped = true;
                0.0
            } else {
                since + step
            };
            // The escape's clock: on through holds that follow each other within the baseline's
            // time constant (a dip of the same push).
            if self.pushed_s[k] > 0.0 {
                if since == 0.0 && self.since_hold_s[k] >= gap {
                    self.held_s[k] = 0.0;
                }
                self.held_s[k] += step;
                self.since_hold_s[k] = 0.0;
            } else {
                self.since_hold_s[k] += step;
            }
        }
        if escaped {
            // Held too long for a push: a static load now (a payload put on, a hand that stays),
            // taken with the tare, not learnt (learning a push as friction after a long hold
            // set a machine oscillating); the holds end as the estimate drops by it.
            let p = self.slow - self.episode_baseline;
            self.baseline = self.episode_baseline;
            self.accepted += p;
            self.slow -= p;
            self.fast -= p;
            self.escaped_push = Some(p);
            self.pushed_s = [0.0; 2];
            self.held_s = [0.0; 2];
            self.since_hold_s = [f64::INFINITY; 2];
        }
        if ended {
            // That load's end: no longer subtracted; the learning pauses while the estimate
            // settles (the step's rest reads as the opposite of what it has not yet shown).
            if let Some(p) = self.escaped_push.take() {
                self.accepted -= p;
                self.slow += p;
                self.fast += p;
            }
            self.returning = true;
        } else if self.returning && !over_any {
            self.returning = false;
        }
        for k in 0..2 {
            free &= self.pushed_s[k] == 0.0;
        }
        free &= !self.returning;
        if self.lifted {
            let below = fast[0] < limits.fixed[0] && fast[1] < limits.fixed[1];
            self.lift_settled_s = if free && below {
                self.lift_settled_s + step
            } else {
                0.0
            };
            self.lifted = self.lift_settled_s < limits.window_s;
        }
        // The baseline and the change's level follow only while free: a push stays a change.
        // Not the level within a reversal (the change is zero there by the baseline's jump).
        // Nor between the holds of one push (its dips).
        if free && !restart && !explained && !self.in_episode(gap) {
            self.baseline += (self.slow - self.baseline) * gain(BASELINE_S);
            let keep = 1.0 - gain(limits.window_s);
            let g = gain(LEVEL_S);
            for (level, x) in self.level.iter_mut().zip(change) {
                *level = if x > *level {
                    *level + (x - *level) * g
                } else {
                    *level * keep
                };
            }
            for start in &mut self.start {
                *start -= *start * g;
            }
        }
        free
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const LIMITS: FreezeLimits = FreezeLimits {
        fixed: [30.0, 10.0],
        floor: [10.0, 1.0],
        push_level: 2.0,
        window_s: 10.0,
        lookback_s: 0.1,
        lift: MEASURED_FREEZE_LIFT,
        friction_like: false,
    };

    fn force(x: f64) -> Wrench {
        Wrench::new(x, 0.0, 0.0, 0.0, 0.0, 0.0)
    }

    /// Runs `n` samples of 1 ms of `x(k)` and returns how many were free.
    fn run(f: &mut Freeze, n: usize, x: impl Fn(usize) -> f64) -> usize {
        run_reversing(f, n, x, |_| false)
    }

    /// [`run`] with the legs reversing where `r(k)`.
    fn run_reversing(
        f: &mut Freeze,
        n: usize,
        x: impl Fn(usize) -> f64,
        r: impl Fn(usize) -> bool,
    ) -> usize {
        // As the observer does: the estimate without what the test took for a static load.
        (0..n)
            .filter(|&k| {
                let w = force(x(k)) - f.accepted;
                f.update(&w, 1e-3, false, r(k), &LIMITS)
            })
            .count()
    }

    #[test]
    fn a_leg_reverses_only_after_it_has_moved() {
        use crate::pose::PerLeg;
        let mut r = Reversals::new();
        let rev = 0.01;
        let legs = |v0: f64, v1: f64| PerLeg::from_row_slice(&[v0, v1, 0.0, 0.0, 0.0, 0.0]);
        // Leg 1 crawls (never at the reversal rate): never reversing, whatever its sign.
        for v in [0.005, -0.005, 0.009, -0.009, 0.0] {
            assert!(!r.update(&legs(0.0, v), rev));
        }
        // Leg 0 moves, then slows through zero: reversing below the reversal rate, and at
        // the sample it is back above it the other way.
        assert!(!r.update(&legs(0.05, 0.0), rev));
        assert!(!r.update(&legs(0.015, 0.0), rev));
        assert!(r.update(&legs(0.005, 0.0), rev));
        assert!(r.update(&legs(-0.005, 0.0), rev));
        assert!(r.update(&legs(-0.015, 0.0), rev));
        assert!(!r.update(&legs(-0.05, 0.0), rev));
        // A sign change from one sample to the next (straight segments): reversing.
        assert!(r.update(&legs(0.05, 0.0), rev));
        assert!(!r.update(&legs(0.05, f64::NAN), rev));
    }

    #[test]
    fn the_reversal_speed_is_that_of_the_reversal_direction() {
        assert!((libm::tanh(REVERSAL_SMOOTHINGS) - REVERSAL_DIRECTION).abs() < 1e-15);
    }

    #[test]
    fn at_the_start_only_the_fixed_level_freezes() {
        let mut f = Freeze::new();
        assert_eq!(run(&mut f, 500, |_| 25.0), 500);
        // 35 N crosses the 30 N level after ln 7 = 1.9 of the fixed test's 20 ms.
        let mut f = Freeze::new();
        assert!((35..=45).contains(&run(&mut f, 500, |_| 35.0)));
    }

    #[test]
    fn a_push_on_a_learnt_down_residual_freezes_below_the_fixed_level() {
        let mut f = Freeze::new();
        // Noise-like residual of 2 N for 10 s: the level falls to the floor.
        run(&mut f, 10_000, |k| 2.0 * ((k as f64) * 0.7).sin());
        assert_eq!(run(&mut f, 10, |_| 0.0), 10);
        // A 15 N step over a 10 N level: frozen after ln 3 = 1.1 of the push filter's time
        // constant (55 ms; a little more, as the baseline follows until then), and for the
        // rest of its 4 s.
        let free = run(&mut f, 4000, |_| 15.0);
        assert!((50..=70).contains(&free), "{free} samples free");
    }

    #[test]
    fn a_push_that_dips_below_the_level_holds_the_freeze_until_it_is_gone() {
        let mut f = Freeze::new();
        run(&mut f, 10_000, |_| 1.0);
        // 12 N +- 4 N at 1 Hz over a 10 N level: it dips to 8 N every second.
        let push = |k: usize| 12.0 + 4.0 * (2.0 * core::f64::consts::PI * k as f64 * 1e-3).sin();
        let free = run(&mut f, 4000, push);
        assert!(free < 150, "{free} samples free");
        // The release: free again once below half the level.
        assert!(run(&mut f, 1000, |_| 1.0) > 800);
    }

    #[test]
    fn a_residual_the_adaptation_learns_away_lowers_the_level_as_it_goes() {
        let mut f = Freeze::new();
        // 20 N of model error decaying over 3 s, never frozen on the way down.
        let free = run(&mut f, 6000, |k| 20.0 * (-(k as f64) * 1e-3 / 3.0).exp());
        assert_eq!(free, 6000);
    }

    #[test]
    fn a_model_error_that_changes_with_the_motion_is_followed_whatever_its_size() {
        let mut f = Freeze::new();
        run(&mut f, 10_000, |_| 1.0);
        // 15 N at the paper reference's 0.125 Hz, above the 10 N level: its change from the
        // baseline is 15 x 0.785 x 0.5 = 6 N at most.
        let error = |k: usize| 1.0 + 15.0 * (0.785 * k as f64 * 1e-3).sin();
        assert_eq!(run(&mut f, 16_000, error), 16_000);
    }

    #[test]
    fn the_coulomb_errors_flip_at_a_reversal_is_no_push() {
        let mut f = Freeze::new();
        run(&mut f, 10_000, |_| -8.0);
        // The residual flips from -8 to +8 N (over the 10 N level) while the legs
        // reverse (40 ms), through a 30 ms lag: free throughout.
        let flip = |k: usize| {
            let t = (k as f64 - 20.0) * 1e-3;
            if t < 0.0 {
                -8.0
            } else {
                8.0 - 16.0 * (-t / 0.03).exp()
            }
        };
        assert_eq!(run_reversing(&mut f, 3000, flip, |k| k < 40), 3000);
        // The same flip without the reversal is a step of 16 N: held.
        let mut g = Freeze::new();
        run(&mut g, 10_000, |_| -8.0);
        assert!(run(&mut g, 3000, flip) < 200);
    }

    #[test]
    fn a_push_during_a_hold_is_held_through_a_reversal() {
        let mut f = Freeze::new();
        run(&mut f, 10_000, |_| 1.0);
        assert!(run(&mut f, 1000, |_| 20.0) < 100);
        // The legs reverse in the middle of the push: still held, and free after it.
        assert_eq!(run_reversing(&mut f, 1000, |_| 20.0, |k| k < 50), 0);
        assert!(run(&mut f, 1000, |_| 1.0) > 800);
    }

    #[test]
    fn a_step_that_stays_is_taken_for_a_static_load_after_two_windows() {
        let mut f = Freeze::new();
        run(&mut f, 10_000, |_| 1.0);
        // A new constant 20 N (a payload put on): held for two windows (20 s), then taken with
        // the tare, and the learning free again.
        let held = run(&mut f, 19_000, |_| 20.0);
        assert!(held < 100, "{held}");
        let later = run(&mut f, 3000, |_| 20.0);
        assert!(later > 1800, "{later}");
        assert!((f.accepted()[0] - 19.0).abs() < 0.5, "{}", f.accepted()[0]);
    }

    #[test]
    fn the_escape_s_clock_runs_on_through_dips() {
        let mut f = Freeze::new();
        run(&mut f, 10_000, |_| 1.0);
        // 20 N with a dip to 1 N of 150 ms every 2 s (each ends the hold for a moment): the
        // clock runs on, and the push is a static load after the two windows.
        let dips = |k: usize| if k % 2000 < 150 { 1.0 } else { 20.0 };
        let free = run(&mut f, 19_000, dips);
        assert!(f.accepted()[0] == 0.0 && free < 3000, "{free}");
        run(&mut f, 3000, |_| 20.0);
        assert!(f.accepted()[0] > 10.0, "{}", f.accepted()[0]);
    }

    #[test]
    fn the_end_of_a_push_taken_for_a_static_load_is_no_push() {
        let mut f = Freeze::new();
        run(&mut f, 10_000, |_| 1.0);
        // 20 N for 25 s: held 20 s, then a static load.
        run(&mut f, 25_000, |_| 20.0);
        assert_eq!(run(&mut f, 1000, |_| 20.0), 1000);
        // Its end, back to 1 N: the load no longer subtracted, a pause while the estimate
        // settles, not a hold as a push the other way.
        assert!(run(&mut f, 1000, |_| 1.0) > 800);
        assert_eq!(f.accepted()[0], 0.0);
        // A new push after it is held again.
        assert!(run(&mut f, 1000, |_| 20.0) < 100);
    }

    #[test]
    fn a_non_finite_estimate_freezes_and_is_not_remembered() {
        let mut f = Freeze::new();
        run(&mut f, 1000, |_| 1.0);
        assert!(!f.update(&force(f64::NAN), 1e-3, false, false, &LIMITS));
        assert!(f.level.iter().all(|v| v.is_finite()));
        assert!(f.update(&force(1.0), 1e-3, false, false, &LIMITS));
    }

    /// `n` samples of 1 ms of `x` with `limits`; how many were free.
    fn run_with(f: &mut Freeze, n: usize, x: f64, limits: &FreezeLimits) -> usize {
        (0..n)
            .filter(|_| f.update(&force(x), 1e-3, false, false, limits))
            .count()
    }

    const FRICTION: FreezeLimits = FreezeLimits {
        friction_like: true,
        ..LIMITS
    };

    #[test]
    fn a_residual_shown_to_be_friction_lifts_the_fixed_level() {
        // 60 N of model error from the first motion: frozen by the 30 N level.
        let mut f = Freeze::new();
        assert!(run_with(&mut f, 2000, 60.0, &LIMITS) < 50);
        assert!(!f.lifted());
        // Shown to be friction: lifted to 1.5 times it, 90 N, the push test afresh from it:
        // free.
        assert_eq!(run_with(&mut f, 1, 60.0, &FRICTION), 1);
        assert!(f.lifted());
        assert_eq!(run_with(&mut f, 3000, 60.0, &LIMITS), 3000);
        // A step to 150 N freezes within tens of ms (the push test's step, the lifted 90 N).
        let mut g = f;
        assert!(run_with(&mut g, 1000, 150.0, &LIMITS) < 30);
        // With the lift at 1, as before it was added: frozen for good.
        let off = FreezeLimits {
            lift: 1.0,
            ..FRICTION
        };
        let mut f = Freeze::new();
        assert!(run_with(&mut f, 3000, 60.0, &off) < 50);
        assert!(!f.lifted());
    }

    #[test]
    fn the_lift_ends_after_a_window_below_the_settings_level() {
        let mut f = Freeze::new();
        run_with(&mut f, 1, 60.0, &FRICTION);
        assert!(f.lifted());
        // Learnt down to 5 N: lifted for the adaptation's window (10 s) below 30 N, no less.
        run_with(&mut f, 9_900, 5.0, &LIMITS);
        assert!(f.lifted());
        // Back above 30 N (the next reversal's peak, within the lift): the wait starts over.
        run_with(&mut f, 100, 40.0, &LIMITS);
        run_with(&mut f, 9_900, 5.0, &LIMITS);
        assert!(f.lifted());
        run_with(&mut f, 200, 5.0, &LIMITS);
        assert!(!f.lifted());
        // From here the settings' level: 60 N freezes again.
        assert!(run_with(&mut f, 1000, 60.0, &LIMITS) < 50);
    }

    #[test]
    fn a_push_while_lifted_still_freezes_by_its_step() {
        // Lifted, the residual learnt down to 5 N over 3 s, then a 50 N push: a step, held
        // by the push test though below the lifted level.
        let mut f = Freeze::new();
        run_with(&mut f, 1, 60.0, &FRICTION);
        run_with(&mut f, 3000, 5.0, &LIMITS);
        assert!(f.lifted());
        assert!(run_with(&mut f, 1000, 50.0, &LIMITS) < 100);
    }
}
