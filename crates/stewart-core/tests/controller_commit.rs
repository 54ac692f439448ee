//! A controller update that fails leaves the controller's state as it was: the estimator,
//! updated in place, is put back (a failure after the estimator: a reference pose that gives
//! non-finite leg commands).

mod common;

use stewart_core::controller::observer::Method;
use stewart_core::controller::{Controller, ControllerOutputs, ControllerParams};

/// The outputs of a paper-1khz-like run of `n` samples with every method; with `fail_at`, an
/// update with a NaN reference pose before each of those samples (refused, its error checked).
fn outputs(method: Method, n: usize, fail_at: &[usize]) -> Vec<ControllerOutputs> {
    let model = common::reference();
    let mut data = model.data();
    let mut params = ControllerParams::paper(0.001);
    params.estimator.method = method;
    let mut ctl = Controller::new(model.clone(), params).unwrap();
    let mut out = Vec::with_capacity(n);
    for k in 0..n {
        let inputs = common::moving_machine_inputs(&model, &mut data, k, n, 0.001);
        if fail_at.contains(&k) {
            let mut bad = inputs;
            bad.pose_ref.position_base.x = f64::NAN;
            let err = ctl.update(&bad).expect_err("a NaN reference is refused");
            assert!(
                format!("{err}").contains("pose_ref"),
                "sample {k}: refused for the reference, not for {err}"
            );
        }
        out.push(ctl.update(&inputs).unwrap());
    }
    out
}

#[test]
fn a_refused_update_after_the_estimator_leaves_the_controller_as_it_was() {
    for method in common::every_method() {
        let n = 1500;
        // Failures while warming up, in the push (contact) and after it.
        let fails = [3, 400, 700, 1001, 1002, 1300];
        let clean = outputs(method, n, &[]);
        let with_failures = outputs(method, n, &fails);
        for k in 0..n {
            // Value for value, NaN (an output a method does not have) as NaN.
            assert_eq!(
                format!("{:?}", clean[k]),
                format!("{:?}", with_failures[k]),
                "{method:?}, sample {k}"
            );
        }
    }
}
