//! `WrenchMap`: the leg forces' map to the wrench through the estimate's filter. Checked against
//! the filter itself: a constant wrench's leg forces on a moving platform, run through each
//! kind of leg filter (the recursions the methods use), map back to that wrench, to second
//! order in the pose's change over the filter's lag when every leg has the same filter; the
//! exact map (`F(J^-T)^-1`, computed here on its own) to rounding; the sample's own `J^T` does
//! not (the bug: -0.9 N of a 100 N push at 50 Hz while z moved).

mod common;

use nalgebra::Matrix6;
use stewart_core::controller::adaptation::Response;
use stewart_core::controller::wrench_map::WrenchMap;
use stewart_core::kinematics::{
    factor_jacobian, leg_forces_to_wrench, update_position, wrench_to_leg_forces,
};
use stewart_core::{PerLeg, Pose, Wrench};

/// The platform displaced along x and following a z sine (the paper's, 0.2 m at 0.125 Hz),
/// tilted a little about y, at sample `k` of period `dt`.
fn pose(model: &stewart_core::Model, k: usize, dt: f64) -> Pose {
    let t = k as f64 * dt;
    let w = 2.0 * std::f64::consts::PI * 0.125;
    let mut p = model.home;
    p.position_base.x += 0.19;
    p.position_base.z += 0.2 * (w * t).sin();
    p.rotation = nalgebra::Rotation3::from_euler_angles(0.0, 0.05 * (w * t).cos(), 0.0);
    p
}

/// A leg filter of each kind, as the methods run them: the paper method's first order at the
/// sample, the momentum observer's on the interval's mean, the kalman method's momentum filter.
fn responses(dt: f64) -> [Response; 3] {
    [
        Response::FirstOrder {
            gain: PerLeg::repeat(0.14),
            midpoint: false,
        },
        Response::FirstOrder {
            gain: PerLeg::from_fn(|i, _| 0.1 + 0.01 * i as f64),
            midpoint: true,
        },
        Response::Momentum {
            momentum_gain: PerLeg::repeat(0.3),
            force_gain: PerLeg::repeat(4.0),
            dt_s: dt,
        },
    ]
}

/// One sample of a leg filter of kind `response` on `input` (rows or entries per leg), with
/// its state: the output, the previous input and the momentum error.
fn filter<const C: usize>(
    response: &Response,
    input: &nalgebra::SMatrix<f64, 6, C>,
    state: &mut [nalgebra::SMatrix<f64, 6, C>; 3],
) {
    let [out, previous, momentum_error] = state;
    let mid = (input + *previous) * 0.5;
    *previous = *input;
    for i in 0..6 {
        for j in 0..C {
            match response {
                Response::FirstOrder { gain, midpoint } => {
                    let u = if *midpoint {
                        mid[(i, j)]
                    } else {
                        input[(i, j)]
                    };
                    out[(i, j)] += (u - out[(i, j)]) * gain[i];
                }
                Response::Momentum {
                    momentum_gain,
                    force_gain,
                    dt_s,
                } => {
                    let e = momentum_error[(i, j)] + (mid[(i, j)] - out[(i, j)]) * *dt_s;
                    out[(i, j)] += e * force_gain[i];
                    momentum_error[(i, j)] = e * (1.0 - momentum_gain[i]);
                }
            }
        }
    }
}

/// Runs `wrench`'s leg forces through the leg filter of `response` and the map alongside; the
/// largest error of the mapped wrench over the last half, N: with the map, with the exact map
/// (`F(J^-T)^-1`) and with the sample's `J^T`.
fn errors(response: &Response, dt: f64) -> (f64, f64, f64) {
    let model = common::reference();
    let mut data = model.data();
    let wrench = Wrench::new(100.0, 0.0, -50.0, 0.0, 30.0, 0.0);
    let mut map = WrenchMap::new();
    let mut legs_state = [nalgebra::SMatrix::<f64, 6, 1>::zeros(); 3];
    let mut rows_state = [Matrix6::zeros(); 3];
    let (mut with_map, mut exact, mut with_jt) = (0.0_f64, 0.0_f64, 0.0_f64);
    let n = (8.0 / dt) as usize;
    for k in 0..n {
        update_position(&model, &mut data, &pose(&model, k, dt));
        let legs = wrench_to_leg_forces(&data, &wrench).unwrap();
        let rows = factor_jacobian(&mut data).unwrap().inverse().transpose();
        if k == 0 {
            legs_state = [legs, legs, PerLeg::zeros()];
            rows_state = [rows, rows, Matrix6::zeros()];
        } else {
            filter(response, &legs, &mut legs_state);
            filter(response, &rows, &mut rows_state);
        }
        map.follow(&data, Some(response));
        let filtered = legs_state[0];
        if k > n / 2 {
            with_map = with_map.max((map.wrench(&data, &filtered) - wrench).amax());
            let w = rows_state[0].lu().solve(&filtered).unwrap();
            exact = exact.max((w - wrench).amax());
            with_jt = with_jt.max((leg_forces_to_wrench(&data, &filtered) - wrench).amax());
        }
    }
    (with_map, exact, with_jt)
}

#[test]
fn regression_a_constant_push_on_a_moving_platform_read_wrong_through_the_legs_filters() {
    for dt in [0.02, 0.001] {
        for (k, response) in responses(dt).iter().enumerate() {
            let (with_map, exact, with_jt) = errors(response, dt);
            // The test's own filter of J^-T, inverted, is the exact map.
            assert!(exact < 1e-9, "dt {dt}, {response:?}: exact {exact} N");
            if dt == 0.02 {
                assert!(with_jt > 0.3, "dt {dt}, {response:?}: J^T {with_jt} N");
            }
            // The map is first order in the pose's change over the lag: with one filter on
            // every leg (measured: 0.06-1.1 % of J^T's error left), what is left is second
            // order; with filters that differ from leg to leg by up to 50 % (k = 1), about a
            // quarter (measured 23 %).
            let share = if k == 1 { 0.3 } else { 0.02 };
            assert!(
                with_map < share * with_jt,
                "dt {dt}, {response:?}: {with_map} vs J^T {with_jt} N"
            );
        }
    }
}

#[test]
fn at_a_standing_pose_and_before_it_starts_the_map_is_the_jacobian_transpose() {
    let model = common::reference();
    let mut data = model.data();
    update_position(&model, &mut data, &pose(&model, 3, 0.02));
    let legs = PerLeg::from_fn(|i, _| 10.0 * i as f64 - 20.0);
    let mut map = WrenchMap::new();
    assert_eq!(map.wrench(&data, &legs), leg_forces_to_wrench(&data, &legs));
    for response in responses(0.02) {
        map.restart();
        for _ in 0..50 {
            map.follow(&data, Some(&response));
        }
        let d = (map.wrench(&data, &legs) - leg_forces_to_wrench(&data, &legs)).amax();
        assert!(d < 1e-9, "{response:?}: {d}");
    }
    // No estimate this sample: the map starts again (at steady state) when there is one.
    map.follow(&data, None);
    assert_eq!(map.wrench(&data, &legs), leg_forces_to_wrench(&data, &legs));
}
