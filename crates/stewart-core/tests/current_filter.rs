//! The current filter's change detector (`CurrentFilter::with_change_detection`): it follows a
//! step in a few samples instead of at the filter's steady-state bandwidth, and without a step
//! it is the plain filter (the same noise).

use stewart_core::controller::kalman::CurrentFilter;
use stewart_core::PerLeg;

/// A deterministic Gaussian-ish noise (sum of 12 uniforms - 6), unit variance.
fn gauss(k: usize, i: usize) -> f64 {
    let mut x =
        (k as u64).wrapping_mul(6364136223846793005) ^ (i as u64).wrapping_mul(1442695040888963407);
    let mut s = 0.0;
    for _ in 0..12 {
        x ^= x >> 33;
        x = x.wrapping_mul(0xff51afd7ed558ccd);
        x ^= x >> 29;
        s += (x >> 11) as f64 / (1u64 << 53) as f64;
    }
    s - 6.0
}

fn run(detect: bool, step_a: f64, n: usize) -> Vec<PerLeg> {
    let (q, r, t) = (1e-3, 9e-4, 1e-3);
    let mut f = CurrentFilter::new(q, r, t);
    if detect {
        f = f.with_change_detection();
    }
    f.start_at_steady_state(&PerLeg::zeros());
    (0..n)
        .map(|k| {
            let level = if k >= n / 2 { step_a } else { 0.0 };
            let m = PerLeg::from_fn(|i, _| level + 0.03 * gauss(k, i));
            f.update_dt(&m, t)
        })
        .collect()
}

fn samples_to_90_percent(out: &[PerLeg], step_a: f64) -> usize {
    let start = out.len() / 2;
    (start..out.len())
        .find(|&k| out[k].mean() > 0.9 * step_a)
        .map_or(usize::MAX, |k| k - start)
}

#[test]
fn a_step_is_followed_in_a_few_samples_with_the_detector() {
    // 0.1 A is 54 N on the reference platform's legs: a push.
    let plain = samples_to_90_percent(&run(false, 0.1, 4000), 0.1);
    let detected = samples_to_90_percent(&run(true, 0.1, 4000), 0.1);
    assert!(plain > 40, "plain {plain}");
    assert!(detected < plain / 3, "detected {detected} plain {plain}");
    eprintln!("samples to 90 %: plain {plain}, with the detector {detected}");
}

#[test]
fn without_a_step_the_detector_changes_nothing_measurable() {
    let n = 200_000;
    let var = |out: &[PerLeg]| {
        out[1000..]
            .iter()
            .map(|p| p.map(|v| v * v).sum())
            .sum::<f64>()
            / (6.0 * (out.len() - 1000) as f64)
    };
    let (plain, detected) = (var(&run(false, 0.0, n)), var(&run(true, 0.0, n)));
    assert!(
        detected < plain * 1.1,
        "noise variance {detected} against {plain}"
    );
}
