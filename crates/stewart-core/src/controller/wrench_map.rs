//! The map from the estimated leg forces to the platform's wrench, through the estimate's own
//! filter.
//!
//! Every method filters along the legs: leg `i`'s estimate is its filter's answer `F_i` to the
//! leg force an external wrench `W` (constant in the base frame) makes there,
//! `f_i = r_i(J^-T) W`, with `r_i(J^-T)` row `i` of the inverse transposed Jacobian at each
//! sample's pose (equation 20). While the pose changes, those rows change, and the filter
//! passes them late: `F(J^-T W) = F(J^-T) W`, not `J^-T W`. Mapped back with the Jacobian of
//! the sample, `J^T F(J^-T W)`, a constant push reads wrong in proportion to its size, the
//! speed and the filter's lag (measured at 50 Hz on the paper's scenario, without noise or
//! friction error: -0.9 N of a 100 N push along x while z follows its sine, -1.1 N at the
//! push's end, where the sine is fastest).
//!
//! The exact map is `F(J^-T)^-1`. To first order in the change of `J` over the filter's lag
//! it is the map with each leg's row of `J` through that leg's filter, `W = F(J)^T f`: a
//! filter that passes a slowly changing signal late by `d` passes `J^-T` as `J^-T(t - d)`,
//! whose inverse is `J^T(t - d)`, which is what it passes `J` as. So leg `i`'s row of `J`
//! goes through leg `i`'s filter (the same recursion as the adaptation's regressors,
//! [`Response`]), with no inverse and no factorization a sample (the exact map cost 2.5k
//! instructions a tick, this one about 0.2k). What is left is second order when every leg has
//! the same filter (the methods' filters differ between legs only through a per-leg force per
//! ampere): measured on the paper's sine with a tilt (`crates/stewart-core/tests/wrench_map.rs`),
//! 0.06-1.1 % of the error `J^T` makes (at 50 Hz 0.012 of 1.02 N); with gains that differ by
//! half from leg to leg, 23 %. `J^T f` when the pose stands still. Allocation-free: 6x6
//! matrices on the stack.

use super::adaptation::Response;
use crate::pose::{PerLeg, Wrench};
use crate::Data;
use nalgebra::Matrix6;

/// The leg Jacobian with row `i` through leg `i`'s filter.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct WrenchMap {
    /// `F(J)`, rows per leg (leg rate per unit twist component: 1 and m).
    filtered: Matrix6<f64>,
    /// The previous sample's `J` (the interval's start, for the filters that take its mean).
    previous: Matrix6<f64>,
    /// For [`Response::Momentum`]: the momentum error's share of each row.
    momentum_error: Matrix6<f64>,
    /// Whether the rows are in the filter (false: the next sample starts at steady state).
    started: bool,
}

impl Default for WrenchMap {
    fn default() -> Self {
        Self::new()
    }
}

impl WrenchMap {
    /// A map that starts at steady state on its first sample.
    pub fn new() -> Self {
        Self {
            filtered: Matrix6::zeros(),
            previous: Matrix6::zeros(),
            momentum_error: Matrix6::zeros(),
            started: false,
        }
    }

    /// The estimate's filter starts again (the method reset, or no estimate this sample): the
    /// map starts again at steady state.
    pub fn restart(&mut self) {
        self.started = false;
    }

    /// The estimate's filter re-anchored its momentum to the measured one (a resync of the
    /// kalman method): the momentum error's share starts again from zero.
    pub fn resync_response(&mut self) {
        self.momentum_error = Matrix6::zeros();
    }

    /// One sample of the estimate's filter at the pose whose Jacobian `data` holds: its rows
    /// through `response` (`None`: the method gave no estimate; the map starts again when it
    /// does). A Jacobian that is not finite restarts the map.
    pub fn follow(&mut self, data: &Data, response: Option<&Response>) {
        let Some(response) = response else {
            self.started = false;
            return;
        };
        let rows = data.jacobian;
        if !rows.as_slice().iter().all(|x| x.is_finite()) {
            self.started = false;
            return;
        }
        if !self.started {
            self.filtered = rows;
            self.previous = rows;
            self.momentum_error = Matrix6::zeros();
            self.started = true;
            return;
        }
        let mid = (rows + self.previous) * 0.5;
        self.previous = rows;
        // Leg i's row through leg i's filter (the recursion the adaptation's regressors take).
        for i in 0..6 {
            let mut y = self.filtered.row(i).into_owned();
            let mut e = self.momentum_error.row(i).into_owned();
            response.step(
                i,
                rows.row(i).into_owned(),
                mid.row(i).into_owned(),
                &mut y,
                &mut e,
            );
            self.filtered.set_row(i, &y);
            self.momentum_error.set_row(i, &e);
        }
    }

    /// The wrench (N and N m, base frame, about the platform origin) whose leg forces, through
    /// the estimate's filter, read `leg_forces_n` (N): `F(J)^T f`. `J^T f` at the pose `data`
    /// holds until the map has started.
    pub fn wrench(&self, data: &Data, leg_forces_n: &PerLeg) -> Wrench {
        if self.started {
            self.filtered.transpose() * leg_forces_n
        } else {
            crate::kinematics::leg_forces_to_wrench(data, leg_forces_n)
        }
    }
}
