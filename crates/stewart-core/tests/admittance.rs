//! The admittance's exact discretization against the continuous solution, and against the
//! explicit Euler step that a naive implementation would use.

use stewart_core::controller::admittance::{
    discretize_axis, slowest_time_constant_s, step_response, Admittance, ImpedanceParams,
    SecondOrder,
};
use stewart_core::Wrench;

/// Closed form of the overdamped step response (poles p1, p2 real), independent of the matrix
/// exponential: x(t) = F/K (1 - (p2 e^{p1 t} - p1 e^{p2 t}) / (p2 - p1)).
fn overdamped(m: f64, c: f64, k: f64, f: f64, t: f64) -> f64 {
    let wn = (k / m).sqrt();
    let xi = c / (2.0 * m * wn);
    let s = (xi * xi - 1.0).sqrt();
    let (p1, p2) = (-wn * (xi - s), -wn * (xi + s));
    f / k * (1.0 - (p2 * (p1 * t).exp() - p1 * (p2 * t).exp()) / (p2 - p1))
}

#[test]
fn exact_step_matches_the_closed_form_at_every_period() {
    for period in [0.02, 0.005, 0.001, 0.00025] {
        let mut adm =
            Admittance::new(&ImpedanceParams::uniform(20.0, 300.0, 500.0), period).unwrap();
        let u = Wrench::new(100.0, 0.0, -50.0, 0.0, 0.0, 0.0);
        let n = (2.0 / period).round() as usize;
        for k in 1..=n {
            adm.step(&u);
            let t = k as f64 * period;
            assert!((adm.offset()[0] - overdamped(20.0, 300.0, 500.0, 100.0, t)).abs() < 1e-9);
            assert!((adm.offset()[2] - overdamped(20.0, 300.0, 500.0, -50.0, t)).abs() < 1e-9);
        }
    }
    // The paper's numbers: 100 N for 2 s gives 0.195 m.
    assert!((step_response(20.0, 300.0, 500.0, 100.0, 2.0) - 0.19489).abs() < 1e-4);
}

#[test]
fn naive_explicit_euler_diverges_where_the_exact_step_does_not() {
    // A stiff but legitimate axis (fast pole at -300 rad/s) at the paper's 0.02 s.
    let (m, c, k, t) = (1.0, 300.0, 500.0, 0.02);
    let (mut x, mut v) = (0.0f64, 0.0f64);
    for _ in 0..200 {
        let a = (10.0 - c * v - k * x) / m;
        x += t * v;
        v += t * a;
    }
    assert!(!x.is_finite() || x.abs() > 1e6, "Euler stayed bounded: {x}");
    let mut adm = Admittance::new(&ImpedanceParams::uniform(m, c, k), t).unwrap();
    for _ in 0..2000 {
        adm.step(&Wrench::repeat(10.0));
    }
    assert!((adm.offset()[0] - 10.0 / k).abs() < 1e-9);
    // And the exact map's eigenvalues are inside the unit circle.
    let (phi, _) = discretize_axis(m, c, k, t);
    let eig = phi.complex_eigenvalues();
    assert!(eig.iter().all(|e| e.norm() < 1.0));
}

#[test]
fn second_order_helper_round_trips() {
    let p = ImpedanceParams::uniform(20.0, 300.0, 500.0);
    let s = p.second_order(0);
    assert!((s.natural_frequency_rad_s - 5.0).abs() < 1e-12);
    assert!((s.damping_ratio - 1.5).abs() < 1e-12);
    assert!((s.compliance - 0.002).abs() < 1e-15);
    let (m, c, k) = ImpedanceParams::axis_from_second_order(&s).unwrap();
    assert!((m - 20.0).abs() < 1e-9 && (c - 300.0).abs() < 1e-9 && (k - 500.0).abs() < 1e-9);
    let bad = SecondOrder {
        natural_frequency_rad_s: -1.0,
        damping_ratio: 1.0,
        compliance: 1.0,
    };
    assert!(ImpedanceParams::axis_from_second_order(&bad).is_err());
}

#[test]
fn invalid_impedance_is_refused_naming_the_axis() {
    let mut p = ImpedanceParams::uniform(20.0, 300.0, 500.0);
    p.mass[4] = 0.0;
    let msg = Admittance::new(&p, 0.001).unwrap_err().to_string();
    assert!(msg.contains("impedance.mass[ry]"), "{msg}");
    let mut p = ImpedanceParams::uniform(20.0, 300.0, 500.0);
    p.damping[0] = -1.0;
    assert!(Admittance::new(&p, 0.001)
        .unwrap_err()
        .to_string()
        .contains("impedance.damping[x]"));
}

#[test]
fn the_slowest_time_constant_is_the_step_responses_decay() {
    // Against the step response itself: the distance to the static deflection shrinks by
    // exp(-dt / tau) over a late interval (under-, critically and overdamped; the paper's).
    for (m, c, k) in [(20.0, 300.0, 500.0), (20.0, 40.0, 500.0), (1.0, 2.0, 1.0)] {
        let tau = slowest_time_constant_s(m, c, k);
        let gap = |t: f64| (1.0 / k - step_response(m, c, k, 1.0, t)).abs();
        if c * c < 4.0 * m * k {
            // Underdamped: the envelope, one period apart.
            let period = 2.0 * core::f64::consts::PI / libm::sqrt(k / m - (c / (2.0 * m)).powi(2));
            let (a, b) = (10.0 * tau, 10.0 * tau + period);
            let peak = |t0: f64| {
                (0..2000)
                    .map(|j| gap(t0 + period * j as f64 / 2000.0))
                    .fold(0.0, f64::max)
            };
            assert!(
                (peak(b) / peak(a) - libm::exp(-period / tau)).abs() < 1e-3,
                "{m} {c} {k}"
            );
        } else {
            let (a, b) = (20.0 * tau, 21.0 * tau);
            assert!(
                (gap(b) / gap(a) - libm::exp(-1.0)).abs() < 0.02,
                "{m} {c} {k}: {}",
                gap(b) / gap(a)
            );
        }
    }
    assert_eq!(slowest_time_constant_s(20.0, 300.0, 0.0), f64::INFINITY);
    assert_eq!(slowest_time_constant_s(20.0, 0.0, 500.0), f64::INFINITY);
}

#[test]
fn regression_a_step_response_far_beyond_its_settling_was_nan() {
    // The matrix exponential of a 1e100 s step overflowed (NaN); the response has long been
    // F / K there, and the switch to it at 50 slowest time constants is seamless.
    for (m, c, k) in [
        (20.0, 300.0, 500.0),
        (20.0, 10.0, 500.0),
        (20.0, 200.0, 500.0),
    ] {
        assert_eq!(step_response(m, c, k, 100.0, 1e100), 100.0 / k);
        assert_eq!(step_response(m, c, k, 100.0, f64::INFINITY), 100.0 / k);
        let t = stewart_core::controller::admittance::SETTLED_TIME_CONSTANTS
            * slowest_time_constant_s(m, c, k);
        let just_before = step_response(m, c, k, 100.0, t * (1.0 - 1e-9));
        assert!(
            (just_before - 100.0 / k).abs() <= 1e-13 * (100.0 / k),
            "{m} {c} {k}: {just_before}"
        );
    }
}

/// `Phi` and `Gamma` of an underdamped axis against the free and forced motion in closed form
/// (`sigma = C / 2M`, `omega_d = sqrt(K/M - sigma^2)`), to 1e-9 of each entry (the squarings
/// amplify rounding to some 1e-12 on a stiff axis over 20 ms), for periods from the
/// controller's to a second and for a soft, a stiff and a lightly damped axis. The module
/// promises the exponential "accurate to rounding"; the overdamped step above is checked at
/// 1e-9 m only, which a Taylor series cut at the fourth term (an error near 1e-6 of each
/// entry) still met. The exponential is the whole admittance: its error is a wrong virtual
/// mass, damping and stiffness at every sample.
#[test]
fn the_discretization_is_the_underdamped_closed_form_to_rounding() {
    for (m, c, k) in [
        (20.0f64, 40.0, 500.0),
        (2.0, 8.0, 2.0e5),
        (50.0, 1.0, 3.0e3),
        (1.0, 1.0, 1.0),
        (1.0, 0.5, 4.0),
    ] {
        let sigma = c / (2.0 * m);
        let wn2 = k / m;
        let wd = (wn2 - sigma * sigma).sqrt();
        for t in [1e-3f64, 4e-3, 2e-2, 0.3, 1.0] {
            let (e, cs, sn) = ((-sigma * t).exp(), (wd * t).cos(), (wd * t).sin());
            let phi = [
                [e * (cs + sigma / wd * sn), e * sn / wd],
                [-e * wn2 / wd * sn, e * (cs - sigma / wd * sn)],
            ];
            let gamma = [(1.0 - e * (cs + sigma / wd * sn)) / k, e * sn / (m * wd)];
            let (p, g) = discretize_axis(m, c, k, t);
            for r in 0..2 {
                // Each row's scale: position per position and per rate, rate per position.
                let scale =
                    phi[r][0]
                        .abs()
                        .max(phi[r][1].abs())
                        .max(if r == 0 { 1.0 } else { wn2.sqrt() });
                for col in 0..2 {
                    assert!(
                        (p[(r, col)] - phi[r][col]).abs() <= 1e-9 * scale,
                        "M {m} C {c} K {k} T {t}: Phi[{r}][{col}] {} against {}",
                        p[(r, col)],
                        phi[r][col]
                    );
                }
                let gscale = if r == 0 { 1.0 / k } else { 1.0 / (m * wd) };
                assert!(
                    (g[r] - gamma[r]).abs() <= 1e-9 * gscale,
                    "M {m} C {c} K {k} T {t}: Gamma[{r}] {} against {}",
                    g[r],
                    gamma[r]
                );
            }
            // Liouville: det Phi = exp(trace(A) T) = exp(-C T / M).
            let det = p[(0, 0)] * p[(1, 1)] - p[(0, 1)] * p[(1, 0)];
            assert!((det - (-c * t / m).exp()).abs() <= 1e-9, "det {det}");
        }
    }
}
