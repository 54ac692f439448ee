//! Running a wrench observer over a recording: timestamps (possibly jittery, with gaps), leg
//! lengths and motor currents, as a real machine logs them.

use crate::controller::adaptation::LegCorrection;
use crate::controller::observer::{EstimatorInput, ObserverOutput, ObserverParams, WrenchObserver};
use crate::error::{Error, Result};
use crate::forward_kinematics::{forward_kinematics, FkSettings};
use crate::model::Model;
use crate::pose::{PerLeg, Pose, Wrench};

/// How a recording is processed.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RecordingSettings {
    /// The observer.
    pub observer: ObserverParams,
    /// An interval longer than this many times the median interval is a gap: the observer
    /// restarts after it (its output is invalid until ready again).
    pub gap_factor: f64,
    /// Tare at this time (s), if given: from then on the mean raw estimate over the
    /// `tare_window_s` before it is subtracted (the platform must be unloaded then; if it
    /// moved, the share of the friction error the tare took is carried with the legs as the
    /// adaptation learns it: `WrenchObserver::offset_at`).
    pub tare_at_s: Option<f64>,
    /// Length of the tare window, s.
    pub tare_window_s: f64,
}

#[cfg(feature = "config")]
impl RecordingSettings {
    /// The observer's settings for a recording from the controller's `estimator` section, the
    /// same front as the loop's ([`crate::config::EstimatorSpec::observer_params`]: every
    /// adaptation setting, the contact levels raised to `noise_sigmas` of the estimate's own
    /// deviation, the same defaults). `period_s` is the recording's
    /// ([`median_interval_s`]; it sets the defaults the section leaves to the period). What
    /// has no meaning over a recording is changed here, and only this: the contact flag's
    /// release level `contact_off_n` (N, at most the threshold: there is no admittance to
    /// chatter, so the flag gets a hysteresis of its own), the estimate marked invalid above
    /// `condition_limit` (no supervisor watches it), the paper method's change detector on,
    /// and no tare at start (the tare is `tare_at_s`'s).
    pub fn from_estimator(
        spec: &crate::config::EstimatorSpec,
        period_s: f64,
        nominal: &crate::params::ModelParams,
        contact_off_n: f64,
        condition_limit: f64,
    ) -> ObserverParams {
        ObserverParams {
            contact_off_n,
            condition_limit,
            detect_changes: true,
            start_tare_s: 0.0,
            tare_inertia: true,
            ..spec.observer_params(period_s, nominal)
        }
    }
}

/// The median interval between a recording's samples, s (NaN with fewer than two samples):
/// the period its observer is set up at.
pub fn median_interval_s(time_s: &[f64]) -> f64 {
    if time_s.len() < 2 {
        return f64::NAN;
    }
    let mut dts: Vec<f64> = time_s.windows(2).map(|w| w[1] - w[0]).collect();
    dts.sort_by(|a, b| a.total_cmp(b));
    dts[dts.len() / 2]
}

/// Timestamps that are noisier than the samples they stamp: the rms deviation of the
/// recording's intervals from their median (in sample periods) when it exceeds
/// [`TIMESTAMP_JITTER_LIMIT`] and the leg lengths' accelerations, over the samples whose two
/// intervals are within half a period of the median (a gap's neighbours left out), are more
/// than [`TIMESTAMP_ROUGHNESS_RATIO`] times rougher (the energy of their sample-to-sample
/// change) taken at the recorded times than at even ones. Samples taken evenly and stamped on
/// arrival read so; samples taken at jittered times stamped truly read the other way (their
/// accelerations are smooth at the recorded times) and pass. `None`: the times are
/// taken as they are.
///
/// `median_s` is the recording's [`median_interval_s`] (its caller's, computed once).
pub fn timestamp_jitter(time_s: &[f64], leg_lengths_m: &[PerLeg], median_s: f64) -> Option<f64> {
    let n = time_s.len().min(leg_lengths_m.len());
    if n < 4 || !(median_s > 0.0) {
        return None;
    }
    let h = median_s;
    let regular = |d: f64| (d - h).abs() <= 0.5 * h;
    let (mut dev, mut count) = (0.0, 0usize);
    for w in time_s[..n].windows(2) {
        let d = w[1] - w[0];
        if regular(d) {
            dev += (d - h) * (d - h);
            count += 1;
        }
    }
    let jitter = (dev / count.max(1) as f64).sqrt() / h;
    if !(jitter > TIMESTAMP_JITTER_LIMIT) {
        return None;
    }
    let (mut rough_recorded, mut rough_even) = (0.0, 0.0);
    let mut last: Option<(PerLeg, PerLeg)> = None;
    for k in 2..n {
        let (h1, h2) = (time_s[k - 1] - time_s[k - 2], time_s[k] - time_s[k - 1]);
        if !(regular(h1) && regular(h2)) {
            last = None;
            continue;
        }
        let (l0, l1, l2) = (leg_lengths_m[k - 2], leg_lengths_m[k - 1], leg_lengths_m[k]);
        let recorded = ((l2 - l1) / h2 - (l1 - l0) / h1) * (2.0 / (h1 + h2));
        let even = (l2 - l1 * 2.0 + l0) / (h * h);
        if let Some((r, e)) = last {
            rough_recorded += (recorded - r).norm_squared();
            rough_even += (even - e).norm_squared();
        }
        last = Some((recorded, even));
    }
    (rough_recorded > TIMESTAMP_ROUGHNESS_RATIO * rough_even).then_some(jitter)
}

/// Timestamps jittering by less than this (rms, in sample periods) are taken as they are.
/// Measured with noise stamped on the even samples of two 1 kHz recordings: `identify` on
/// the identify scenario's, 0.8 % moved the payload by 0.4 sigma, 1.6 % by 0.8, 4 % by 7;
/// `estimate` on paper-1khz's, the paper method's fz scatter over its first 2 s was 5.0 N
/// without, 5.2 N at 0.08 %, 6.9 at 0.25 %, 41 at 0.8 %, 275 at 4 %.
pub const TIMESTAMP_JITTER_LIMIT: f64 = 0.002;

/// How much rougher the accelerations at the recorded times must be than at even ones for
/// the timestamps to be the noise (measured: 1e4-1e8 with noise of 0.4-25 % of a period
/// stamped on even samples; 1e-7 with the samples truly taken at jittered times; 1 without
/// jitter).
pub const TIMESTAMP_ROUGHNESS_RATIO: f64 = 100.0;

/// Refuses a recording whose timestamps are noisier than its samples ([`timestamp_jitter`]),
/// naming the time column: what `estimate_recording` and `identify` check first.
pub fn check_timestamps(time_s: &[f64], leg_lengths_m: &[PerLeg], median_s: f64) -> Result<()> {
    match timestamp_jitter(time_s, leg_lengths_m, median_s) {
        None => Ok(()),
        Some(jitter) => Err(Error::InvalidParameter {
            field: "time",
            value: jitter,
            rule: "jitters (the value: the rms deviation of its intervals, in sample periods) while the leg lengths were sampled evenly (their accelerations are over a hundred times smoother taken at even intervals): times stamped on arrival, not the drives' sample times. Differenced over them the motion is wrong (4 % of a period: an estimate 50 times noisier, a fitted payload 7 sigma off). Record the drives' sample times, or write the times evenly spaced",
        }),
    }
}

/// The observer's output for every sample, and where gaps were found.
#[derive(Debug, Clone, PartialEq)]
pub struct RecordingEstimate {
    /// One output per sample.
    pub outputs: Vec<ObserverOutput>,
    /// Indices of the samples after which a gap was found.
    pub gaps: Vec<usize>,
    /// What the online adaptation had learnt per leg by the last sample (zeros when off).
    pub corrections: [LegCorrection; 6],
    /// The static split's leg-space share of the tare by the last sample, N per leg (zeros
    /// unless `static_split` and a tare).
    pub static_split: PerLeg,
    /// The tared load's inertia fitted along the base axes by the last sample, kg
    /// ([`crate::controller::observer::WrenchObserver::load_inertia_kg`]; zeros without a tare that
    /// found a weight).
    pub load_mass_kg: [f64; 3],
}

/// Runs the observer over a recording. `time_s` strictly increasing; `leg_lengths_m`,
/// `currents_a` (and `leg_rates_m_s` and `reference` if given) one per sample. A sample whose
/// forward kinematics fails is marked invalid and the observer restarts after it.
///
/// `reference`, the pose reference the machine followed (base frame): as in the loop, the
/// adaptation then learns a leg only while the reference's own motion moves it
/// ([`crate::controller::adaptation::Adaptation::update_with_split`]; a recording of a platform
/// held at one pose and pushed otherwise has its yield learnt as friction). Without it, every
/// leg that moves.
pub fn estimate_recording(
    model: &Model,
    time_s: &[f64],
    leg_lengths_m: &[PerLeg],
    currents_a: &[PerLeg],
    leg_rates_m_s: Option<&[PerLeg]>,
    reference: Option<&[Pose]>,
    settings: &RecordingSettings,
) -> Result<RecordingEstimate> {
    let n = time_s.len();
    if n < 2
        || leg_lengths_m.len() != n
        || currents_a.len() != n
        || leg_rates_m_s.is_some_and(|r| r.len() != n)
        || reference.is_some_and(|r| r.len() != n)
    {
        return Err(Error::InvalidInput {
            what: "recording",
            rule: "needs at least 2 samples and one row of each column per sample",
        });
    }
    if let Some(k) = (1..n).find(|&k| !(time_s[k] > time_s[k - 1])) {
        let _ = k;
        return Err(Error::InvalidInput {
            what: "time",
            rule: "must increase strictly",
        });
    }
    if !(settings.gap_factor > 1.0) {
        return Err(Error::InvalidParameter {
            field: "gap_factor",
            value: settings.gap_factor,
            rule: "must be > 1",
        });
    }
    let median = median_interval_s(time_s);
    check_timestamps(time_s, leg_lengths_m, median)?;
    // The adaptation's look-back at the recording's rate (as in a loop at that period).
    let mut params = settings.observer;
    params.adaptation = params.adaptation.at_period(median);
    let mut observer = WrenchObserver::new(params, median, model)?;
    let mut data = model.data();
    let mut last = model.home;
    let fk = FkSettings {
        condition_limit: f64::INFINITY,
        ..FkSettings::default()
    };
    let invalid = ObserverOutput {
        wrench_base: Wrench::repeat(f64::NAN),
        sigma_base: Wrench::repeat(f64::NAN),
        contact: false,
        valid: false,
        leg_forces_n: PerLeg::repeat(f64::NAN),
        currents_filtered_a: PerLeg::repeat(f64::NAN),
        currents_model_a: PerLeg::repeat(f64::NAN),
        adaptation_runaway: false,
    };
    let mut outputs = Vec::with_capacity(n);
    let mut gaps = Vec::new();
    let tare_index = settings
        .tare_at_s
        .map(|t| time_s.partition_point(|&x| x <= t));
    let tare_start = settings
        .tare_at_s
        .map_or(f64::INFINITY, |t| t - settings.tare_window_s);
    for k in 0..n {
        let dt = if k == 0 {
            median
        } else {
            time_s[k] - time_s[k - 1]
        };
        if k > 0 && dt > settings.gap_factor * median {
            observer.reset();
            gaps.push(k - 1);
        }
        let pose = match forward_kinematics(model, &mut data, &leg_lengths_m[k], &last, &fk) {
            Ok(sol) => sol.pose,
            Err(_) => {
                observer.reset();
                outputs.push(invalid);
                continue;
            }
        };
        last = pose;
        let rates = leg_rates_m_s.map(|r| &r[k]);
        // The motion the recorded reference commanded over the last interval, as in the loop.
        let reference_twist_base = reference.map(|r| match k {
            0 => crate::pose::Twist::zeros(),
            _ => r[k - 1].twist_to(&r[k], dt),
        });
        let input = EstimatorInput {
            pose,
            leg_lengths_m: leg_lengths_m[k],
            leg_rates_m_s: rates.copied(),
            currents_a: currents_a[k],
            dt_s: dt,
            reference_twist_base,
        };
        let mut out = observer.update(model, &mut data, &input)?;
        let before_tare = tare_index.is_some_and(|i| k < i);
        if before_tare && out.valid && time_s[k] >= tare_start {
            observer.add_to_tare(&data);
        }
        if tare_index.is_some_and(|i| i >= 1 && k + 1 == i) {
            if !observer.finish_tare() {
                return Err(Error::InvalidParameter {
                    field: "tare_at",
                    value: settings.tare_at_s.unwrap_or(f64::NAN),
                    rule: "no valid sample in the tare window before it",
                });
            }
            out.wrench_base = *observer.last_raw() - observer.offset_at(&data);
        }
        outputs.push(out);
    }
    Ok(RecordingEstimate {
        outputs,
        gaps,
        corrections: observer.corrections(),
        static_split: observer.static_split(),
        load_mass_kg: observer.load_inertia_kg().into(),
    })
}
