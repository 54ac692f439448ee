//! The mutable workspace of the kinematic and dynamic algorithms.

use crate::kinematics::Lu6;
use crate::pose::{PerLeg, Pose, Twist};
use nalgebra::{Matrix6, Vector3};

/// Workspace filled by the algorithms, stage by stage (as Pinocchio's `Data`).
///
/// [`crate::kinematics::update_position`] fills the position stage,
/// [`crate::kinematics::update_velocity`] the position and velocity stages. Fixed size, on the
/// stack or inside a controller; built once with [`crate::Model::data`].
#[derive(Debug, Clone, PartialEq)]
pub struct Data {
    /// Pose of the position stage.
    pub pose: Pose,
    /// Arms `r_i = R a_i` from the platform origin to the upper joints, base frame, m.
    pub arms_base: [Vector3<f64>; 6],
    /// Leg vectors `L_i = p + R a_i - b_i`, base frame, m.
    pub leg_vectors_base: [Vector3<f64>; 6],
    /// Leg lengths `l_i = |L_i|`, joint centre to joint centre, m.
    pub leg_lengths_m: PerLeg,
    /// Unit vectors `n_i = L_i / l_i` along the legs (base to platform), base frame.
    pub unit_vectors_base: [Vector3<f64>; 6],
    /// Leg Jacobian (the paper's `J1^-1`, equation 2): `l_dot = J [v; omega]`, row i is
    /// `[n_i^T, (r_i x n_i)^T]`; its transpose maps leg forces (N) to the wrench on the platform
    /// (equation 20).
    pub jacobian: Matrix6<f64>,
    /// Twist of the velocity stage, base frame.
    pub twist: Twist,
    /// Velocities of the upper joints `v + omega x r_i`, base frame, m/s.
    pub joint_velocities_base: [Vector3<f64>; 6],
    /// Leg rates `l_dot_i`, m/s.
    pub leg_rates_m_s: PerLeg,
    /// Angular velocities of the legs (rod and cylinder together) `n_i x v_ai / l_i`, base
    /// frame, rad/s; perpendicular to the leg (no spin about its axis).
    pub leg_angular_velocities_base: [Vector3<f64>; 6],
    /// The last two factorizations of a Jacobian made on this workspace, each with its matrix
    /// ([`crate::kinematics::factor_jacobian`]).
    pub(crate) factors: JacobianFactors,
}

/// A memo of Jacobian factorizations: the last two, each with the matrix it factors, so that
/// solves at a pose seen again reuse them (the estimators solve at the last sample's pose,
/// where the last forward kinematics checked the condition). A factorization is a function of
/// the matrix alone, compared bit for bit, so the memo never changes a result. A slot may also
/// hold `U^-1 L^-1`, the inverse before its columns are permuted, which forward kinematics'
/// condition bound computes anyway ([`crate::kinematics::Lu6::inverse_unpermuted_into`]): the
/// momentum-type observers' `J^-1` at that pose, bit for bit [`Lu6::inverse`]'s.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct JacobianFactors {
    slots: [Option<Factored>; 2],
    /// The slot the next factorization replaces (the older).
    next: usize,
}

/// One slot of [`JacobianFactors`]: a matrix, its factors and, if computed, `U^-1 L^-1`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct Factored {
    matrix: Matrix6<f64>,
    /// The factors of `matrix`.
    pub(crate) lu: Lu6,
    /// `U^-1 L^-1` of `lu`, row-major (`A^-1 = U^-1 L^-1 P`), when computed.
    pub(crate) inverse_unpermuted: Option<[[f64; 6]; 6]>,
}

impl JacobianFactors {
    const fn new() -> Self {
        Self {
            slots: [None, None],
            next: 0,
        }
    }

    /// The slot holding the factors of `j`, if held.
    pub(crate) fn find(&self, j: &Matrix6<f64>) -> Option<&Factored> {
        self.slots
            .iter()
            .flatten()
            .find(|f| f.matrix.as_slice() == j.as_slice())
    }

    /// The factors of `j`, if held.
    pub(crate) fn get(&self, j: &Matrix6<f64>) -> Option<Lu6> {
        self.find(j).map(|f| f.lu)
    }

    /// Keeps the factors `lu` of `j`, in place of the older held; the slot, to add the
    /// inverse to.
    pub(crate) fn put(&mut self, j: &Matrix6<f64>, lu: Lu6) -> &mut Factored {
        let k = self.next;
        self.next = 1 - k;
        self.slots[k].insert(Factored {
            matrix: *j,
            lu,
            inverse_unpermuted: None,
        })
    }
}

impl Data {
    pub(crate) fn new() -> Self {
        Self {
            pose: Pose::new(Vector3::zeros(), nalgebra::Rotation3::identity()),
            arms_base: [Vector3::zeros(); 6],
            leg_vectors_base: [Vector3::zeros(); 6],
            leg_lengths_m: PerLeg::zeros(),
            unit_vectors_base: [Vector3::zeros(); 6],
            jacobian: Matrix6::zeros(),
            twist: Twist::zeros(),
            joint_velocities_base: [Vector3::zeros(); 6],
            leg_rates_m_s: PerLeg::zeros(),
            leg_angular_velocities_base: [Vector3::zeros(); 6],
            factors: JacobianFactors::new(),
        }
    }
}
