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
//! So the rows of `J^-T` go through each leg's filter too (the same recursion as the
//! adaptation's regressors, [`Response`]): `G = F(J^-T)` row by row, and the wrench is
//! `W = G^-1 f`, exact for any constant wrench and any linear filter, and `J^T f` when the
//! pose stands still (`G = J^-T`). Allocation-free: 6x6 matrices on the stack.

use super::adaptation::Response;
use crate::kinematics::{factor_jacobian, Lu6};
use crate::pose::{PerLeg, Wrench};
use crate::Data;
use nalgebra::Matrix6;

/// The filtered inverse transposed Jacobian, row `i` through leg `i`'s filter.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct WrenchMap {
    /// `G = F(J^-T)`, rows per leg, 1/m and 1 (a leg force per unit wrench component).
    filtered: Matrix6<f64>,
    /// The previous sample's `J^-T` (the interval's start, for the filters that take its mean).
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

    /// One sample of the estimate's filter at the pose whose Jacobian `data` holds: its
    /// `J^-T`'s rows through `response` (`None`: the method gave no estimate; the map starts
    /// again when it does). A Jacobian that cannot be inverted restarts the map.
    pub fn follow(&mut self, data: &mut Data, response: Option<&Response>) {
        let Some(response) = response else {
            self.started = false;
            return;
        };
        let rows = match factor_jacobian(data) {
            Ok(lu) => lu.inverse().transpose(),
            Err(_) => {
                self.started = false;
                return;
            }
        };
        if !rows.iter().all(|x| x.is_finite()) {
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
        match response {
            Response::FirstOrder { gain, midpoint } => {
                let u = if *midpoint { &mid } else { &rows };
                for i in 0..6 {
                    let g = gain[i].clamp(0.0, 1.0);
                    for j in 0..6 {
                        self.filtered[(i, j)] += (u[(i, j)] - self.filtered[(i, j)]) * g;
                    }
                }
            }
            Response::Momentum {
                momentum_gain,
                force_gain,
                dt_s,
            } => {
                for i in 0..6 {
                    for j in 0..6 {
                        let e = self.momentum_error[(i, j)]
                            + (mid[(i, j)] - self.filtered[(i, j)]) * *dt_s;
                        self.filtered[(i, j)] += e * force_gain[i];
                        self.momentum_error[(i, j)] = e * (1.0 - momentum_gain[i]);
                    }
                }
            }
        }
    }

    /// The wrench (N and N m, base frame, about the platform origin) whose leg forces, through
    /// the estimate's filter, read `leg_forces_n` (N): `G^-1 f`. `J^T f` at the pose `data`
    /// holds until the map has started, or if `G` cannot be inverted.
    pub fn wrench(&self, data: &Data, leg_forces_n: &PerLeg) -> Wrench {
        if self.started {
            if let Some(lu) = Lu6::new(&self.filtered) {
                let w = lu.solve(leg_forces_n);
                if w.iter().all(|x| x.is_finite()) {
                    return w;
                }
            }
        }
        crate::kinematics::leg_forces_to_wrench(data, leg_forces_n)
    }
}
