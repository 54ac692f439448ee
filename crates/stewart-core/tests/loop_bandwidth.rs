//! `ObserverParams::in_loop`: in a loop, the paper method's residual filter is never faster than
//! `LOOP_BANDWIDTH_PER_SAMPLE` per sample, whatever the current sensor; a noisier sensor is left
//! as it is. Cross-checked against the filter itself: its steady-state gain, measured as its
//! answer to a unit step, against the closed form the floor comes from.

mod common;

use stewart_core::controller::kalman::CurrentFilter;
use stewart_core::controller::observer::{Method, ObserverParams, LOOP_BANDWIDTH_PER_SAMPLE};
use stewart_core::PerLeg;

fn params(method: Method, std_a: f64) -> ObserverParams {
    common::observer_params(method, std_a)
}

/// The filter's steady-state gain: its first answer to a unit step from steady state.
fn steady_gain(q: f64, r: f64, t: f64) -> f64 {
    let mut f = CurrentFilter::new(q, r, t);
    f.start_at_steady_state(&PerLeg::zeros());
    // Settle the covariance (start_at_steady_state already does; a few more samples are free).
    for _ in 0..2000 {
        f.update_dt(&PerLeg::zeros(), t);
    }
    f.update_dt(&PerLeg::repeat(1.0), t)[0]
}

#[test]
fn the_paper_filter_in_a_loop_is_never_faster_than_the_bound_whatever_the_sensor() {
    let model = common::reference();
    let k_max = 1.0 - (-LOOP_BANDWIDTH_PER_SAMPLE).exp();
    for &q in &[1e-4, 1e-3, 1e-2, 1e-1] {
        for &t in &[1.0 / 8000.0, 1e-3, 5e-3, 0.02] {
            for &std in &[1e-4, 3e-3, 0.03, 0.3] {
                let p = params(
                    Method::Paper {
                        current_process_noise_a2_per_s: q,
                    },
                    std,
                );
                let in_loop = p.in_loop(t, &model);
                let s = in_loop.current_noise_std_a;
                assert!(s >= std, "the noise is never lowered: {s} < {std}");
                let gain = steady_gain(q, s * s, t);
                let given = steady_gain(q, std * std, t);
                assert!(
                    gain <= k_max * (1.0 + 1e-6),
                    "q {q} T {t} std {std}: gain {gain} above {k_max}"
                );
                if given <= k_max {
                    // Slow enough already: left alone.
                    assert_eq!(s, std, "q {q} T {t} std {std}");
                } else {
                    // Raised exactly to the bound.
                    assert!(
                        (gain - k_max).abs() < 1e-6 * k_max,
                        "q {q} T {t} std {std}: gain {gain} against {k_max}"
                    );
                }
            }
        }
    }
}

#[test]
fn the_other_methods_in_a_loop_keep_a_noisy_sensor_as_it_is() {
    let model = common::reference();
    for method in [
        Method::Momentum {
            bandwidth_rad_s: 50.0,
        },
        Method::Kalman {
            force_noise_n2_per_s: 3e3,
        },
    ] {
        let p = params(method, 0.03);
        assert_eq!(p.in_loop(1e-3, &model).current_noise_std_a, 0.03);
    }
    // A quiet sensor under the Kalman method at 50 Hz is raised; at 1 kHz the momentum
    // measurement's own variance already bounds the filter.
    let quiet = params(
        Method::Kalman {
            force_noise_n2_per_s: 150.0,
        },
        1e-4,
    );
    assert!(quiet.in_loop(0.02, &model).current_noise_std_a > 1e-3);
    let quiet_1khz = params(
        Method::Kalman {
            force_noise_n2_per_s: 3e3,
        },
        1e-4,
    );
    assert_eq!(quiet_1khz.in_loop(1e-3, &model).current_noise_std_a, 1e-4);
}
