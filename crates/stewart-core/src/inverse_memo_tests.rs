//! The workspace's memo of `J^-1` (forward kinematics' condition bound computes `U^-1 L^-1` at
//! its solution and keeps it with the factors, `kinematics::condition_bound_afresh`; the
//! momentum-type observers take `J^-1` from there at the next sample) against the inverse
//! formed from a fresh factorization (`Lu6::inverse`), bit for bit, and against `J` itself
//! (`J J^-1 = I` to rounding), over random poses up to near-singular ones and over matrices
//! whose pivots come from every row.

use crate::dynamics::{joint_space_terms, joint_space_terms_inverted};
use crate::forward_kinematics::{forward_kinematics, FkSettings};
use crate::kinematics::{
    condition_bound, condition_bound_afresh, factor_and_invert_jacobian, update_position, Lu6,
};
use crate::model::Model;
use crate::pose::{Pose, Twist};
use nalgebra::{Matrix6, Rotation3, Vector3};
use proptest::prelude::*;

fn reference() -> Model {
    crate::platform_file::model_from_toml(include_str!("../../../presets/reference.toml")).unwrap()
}

/// Home moved by `dp` (m), tilted by the rotation vector `tilt` (rad) and twisted about the
/// base z axis by `twist` rad (near 1.2-1.6 rad the reference platform nears its rotational
/// singularity: condition numbers up to 1e8).
fn pose_at(model: &Model, dp: [f64; 3], tilt: [f64; 3], twist: f64) -> Pose {
    Pose::new(
        model.home.position_base + Vector3::from(dp),
        Rotation3::new(Vector3::from(tilt))
            * Rotation3::new(Vector3::new(0.0, 0.0, twist))
            * model.home.rotation,
    )
}

/// Equal bit for bit, entry by entry.
fn same_bits(a: &Matrix6<f64>, b: &Matrix6<f64>) -> bool {
    a.iter()
        .zip(b.iter())
        .all(|(x, y)| x.to_bits() == y.to_bits())
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(1000))]

    /// At a pose whose condition bound was computed afresh (what forward kinematics does at
    /// its solution), the memo's `J^-1` is the formed inverse bit for bit, and inverts `J`; the
    /// bound itself is the one computed without keeping anything.
    #[test]
    fn the_memo_inverse_is_the_formed_inverse_bit_for_bit(
        dp in proptest::array::uniform3(-0.15..0.15f64),
        tilt in proptest::array::uniform3(-0.35..0.35f64),
        twist in 0.0..1.5f64,
    ) {
        let model = reference();
        let pose = pose_at(&model, dp, tilt, twist);
        let mut data = model.data();
        update_position(&model, &mut data, &pose);
        let plain = condition_bound(&model, &data);
        let bound = condition_bound_afresh(&model, &mut data);
        prop_assert_eq!(bound.to_bits(), plain.to_bits());
        prop_assume!(bound < 1e8);
        let (lu, inv) = factor_and_invert_jacobian(&mut data).unwrap();
        let fresh = Lu6::new(&data.jacobian).unwrap();
        prop_assert_eq!(lu, fresh);
        prop_assert!(same_bits(&inv, &fresh.inverse()), "memo {inv} formed {}", fresh.inverse());
        // Independently of the factors: J J^-1 = I to the rounding of a condition `bound`.
        let err = (data.jacobian * inv - Matrix6::identity()).amax();
        prop_assert!(err <= 1e-13 * bound.max(1.0), "|J J^-1 - I| = {err}, bound {bound}");
    }

    /// The permutation on matrices whose pivots come from every row (rows scaled apart, so the
    /// swaps differ from case to case): `Y P` from the bound's `Y = U^-1 L^-1` is `A^-1` as
    /// `Lu6::inverse` forms it, bit for bit.
    #[test]
    fn the_unpermuted_inverse_permuted_is_the_inverse_whatever_the_pivots(
        twist in 0.0..1.2f64,
        scale in proptest::array::uniform6(0.01..100.0f64),
    ) {
        let model = reference();
        let mut data = model.data();
        update_position(&model, &mut data, &pose_at(&model, [0.0; 3], [0.0; 3], twist));
        let mut a = data.jacobian;
        for (i, s) in scale.iter().enumerate() {
            a.row_mut(i).scale_mut(*s);
        }
        let lu = Lu6::new(&a).unwrap();
        let mut y = [[f64::NAN; 6]; 6];
        let norm = lu.inverse_unpermuted_into(&[1.0; 6], &mut y);
        prop_assert_eq!(norm.to_bits(), lu.inverse_frobenius_norm().to_bits());
        prop_assert!(same_bits(&lu.inverse_from_unpermuted(&y), &lu.inverse()));
    }

    /// Through forward kinematics, as the controller runs it: the joint-space terms at its
    /// solution from the memo's `J^-1` are those of a fresh workspace (`joint_space_terms`:
    /// its own factorization and inverse), bit for bit.
    #[test]
    fn the_joint_space_terms_from_forward_kinematics_memo_are_the_fresh_ones(
        dp in proptest::array::uniform3(-0.1..0.1f64),
        tilt in proptest::array::uniform3(-0.25..0.25f64),
        v in proptest::array::uniform6(-0.5..0.5f64),
    ) {
        let model = reference();
        let target = pose_at(&model, dp, tilt, 0.0);
        let mut data = model.data();
        update_position(&model, &mut data, &target);
        let lengths = data.leg_lengths_m;
        let fk = forward_kinematics(
            &model, &mut data, &lengths, &model.home, &FkSettings::default(),
        );
        prop_assume!(fk.is_ok());
        let twist = Twist::from(v);
        let (_, inv) = factor_and_invert_jacobian(&mut data).unwrap();
        let memo = joint_space_terms_inverted(&model, &mut data, &inv, &twist).unwrap();
        let pose = data.pose;
        let fresh = joint_space_terms(&model, &mut model.data(), &pose, &twist).unwrap();
        prop_assert!(same_bits(&memo.mass_kg, &fresh.mass_kg));
        for (x, y) in memo.velocity_n.iter().zip(fresh.velocity_n.iter()) {
            prop_assert_eq!(x.to_bits(), y.to_bits());
        }
        for (x, y) in memo.gravity_n.iter().zip(fresh.gravity_n.iter()) {
            prop_assert_eq!(x.to_bits(), y.to_bits());
        }
    }
}

/// A workspace whose factors were kept without the inverse (`factor_jacobian`), or whose
/// Jacobian has changed since, gives the formed inverse too: the memo is looked up by the
/// matrix, bit for bit.
#[test]
fn the_inverse_of_a_changed_or_plainly_factored_jacobian_is_formed_afresh() {
    let model = reference();
    let mut data = model.data();
    let a = pose_at(&model, [0.02, -0.01, 0.03], [0.05, 0.0, -0.04], 0.2);
    let b = pose_at(&model, [-0.03, 0.02, -0.02], [0.0, 0.06, 0.03], -0.1);
    update_position(&model, &mut data, &a);
    condition_bound_afresh(&model, &mut data);
    update_position(&model, &mut data, &b);
    let (_, inv_b) = factor_and_invert_jacobian(&mut data).unwrap();
    assert!(same_bits(
        &inv_b,
        &Lu6::new(&data.jacobian).unwrap().inverse()
    ));
    // Back at `a`: its slot (with the inverse) is still held.
    update_position(&model, &mut data, &a);
    let (_, inv_a) = factor_and_invert_jacobian(&mut data).unwrap();
    assert!(same_bits(
        &inv_a,
        &Lu6::new(&data.jacobian).unwrap().inverse()
    ));
    assert!(!same_bits(&inv_a, &inv_b));
}
