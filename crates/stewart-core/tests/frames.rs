//! Named frames (`frames`): any chain round-trips, and the twist maps are the derivatives of
//! the pose maps (central differences).

mod common;

use nalgebra::{Rotation3, Vector3};
use proptest::prelude::*;
use stewart_core::frames::{compose, inverse, Frames};
use stewart_core::pose::six;
use stewart_core::Pose;

fn pose_of(v: [f64; 6]) -> Pose {
    Pose::new(
        Vector3::new(v[0], v[1], v[2]),
        Rotation3::new(Vector3::new(v[3], v[4], v[5])),
    )
}

fn close(a: &Pose, b: &Pose, tol: f64) -> bool {
    (a.position_base - b.position_base).norm() < tol
        && (a.rotation.matrix() - b.rotation.matrix()).amax() < tol
}

proptest! {
    #[test]
    fn any_chain_of_frames_round_trips(
        w in proptest::array::uniform6(-1.0..1.0f64),
        t in proptest::array::uniform6(-0.5..0.5f64),
        x in proptest::array::uniform6(-1.0..1.0f64),
        chain in proptest::collection::vec(proptest::array::uniform6(-1.0..1.0f64), 1..6),
    ) {
        let f = Frames { work_base: pose_of(w), tool_platform: pose_of(t) };
        let tool = pose_of(x);
        prop_assert!(close(&f.tool_pose(&f.platform_pose(&tool)), &tool, 1e-12));
        // A chain composed, then undone by its inverses in reverse order, is the identity.
        let poses: Vec<Pose> = chain.iter().map(|&v| pose_of(v)).collect();
        let mut all = poses[0];
        for p in &poses[1..] {
            all = compose(&all, p);
        }
        for p in poses.iter().rev() {
            all = compose(&all, &inverse(p));
        }
        let identity = Pose::new(Vector3::zeros(), Rotation3::identity());
        prop_assert!(close(&all, &identity, 1e-12));
    }

    #[test]
    fn the_platform_twist_is_the_derivative_of_the_platform_pose(
        w in proptest::array::uniform6(-1.0..1.0f64),
        t in proptest::array::uniform6(-0.5..0.5f64),
        x0 in proptest::array::uniform6(-1.0..1.0f64),
        v in proptest::array::uniform6(-0.5..0.5f64),
        a in proptest::array::uniform6(-0.5..0.5f64),
    ) {
        let f = Frames { work_base: pose_of(w), tool_platform: pose_of(t) };
        let (v, a) = (six(&Vector3::new(v[0], v[1], v[2]), &Vector3::new(v[3], v[4], v[5])),
                      six(&Vector3::new(a[0], a[1], a[2]), &Vector3::new(a[3], a[4], a[5])));
        // The tool on a path with constant acceleration in W (linear and angular about fixed
        // axes: the rotation as exp of a vector quadratic in time, whose rate is exact only
        // when omega and alpha are parallel, so turn about one axis).
        let axis = Vector3::new(v[3], v[4], v[5]);
        let (w0, al) = (axis, axis * 0.7);
        let tool = |s: f64| {
            Pose::new(
                Vector3::new(x0[0], x0[1], x0[2]) + Vector3::new(v[0], v[1], v[2]) * s
                    + Vector3::new(a[0], a[1], a[2]) * (0.5 * s * s),
                Rotation3::new(w0 * s + al * (0.5 * s * s)) * Rotation3::new(Vector3::new(x0[3], x0[4], x0[5])),
            )
        };
        let s0 = 0.2;
        let tool_twist = six(&(Vector3::new(v[0], v[1], v[2]) + Vector3::new(a[0], a[1], a[2]) * s0), &(w0 + al * s0));
        let tool_rate = six(&Vector3::new(a[0], a[1], a[2]), &al);
        let p0 = f.platform_pose(&tool(s0));
        let twist = f.platform_twist(&p0, &tool_twist);
        // (scaled_axis of a rotation difference loses digits below ~1e-4 rad.)
        let h = 1e-4;
        let twist_of = |s: f64| {
            let (pa, pb) = (f.platform_pose(&tool(s - h)), f.platform_pose(&tool(s + h)));
            six(&((pb.position_base - pa.position_base) / (2.0 * h)),
                &((pb.rotation * pa.rotation.inverse()).scaled_axis() / (2.0 * h)))
        };
        prop_assert!((twist - twist_of(s0)).amax() < 1e-6, "{twist} {}", twist_of(s0));
        let rate = f.platform_twist_rate(&p0, &twist, &tool_rate);
        // The rate from the exact twist map at neighbouring instants (the pose differences'
        // own round-off, divided twice by a small step, would swamp it).
        let big = 1e-4;
        let twist_at = |s: f64| {
            let tw = six(&(Vector3::new(v[0], v[1], v[2]) + Vector3::new(a[0], a[1], a[2]) * s), &(w0 + al * s));
            f.platform_twist(&f.platform_pose(&tool(s)), &tw)
        };
        let fd = (twist_at(s0 + big) - twist_at(s0 - big)) / (2.0 * big);
        prop_assert!((rate - fd).amax() < 1e-6, "{rate} {fd}");
    }
}

#[test]
fn frames_come_from_the_platform_file_and_bad_ones_are_refused_by_name() {
    use stewart_core::platform_file::model_from_toml;
    let text = format!(
        "{}\n[frames]\nwork = {{ position = [0.5, 0.0, 0.0], euler_zxz = [1.5707963267948966, 0.0, 0.0] }}\ntool = {{ position = [0.0, 0.0, 0.3], euler_zxz = [0.0, 0.0, 0.0] }}\n",
        common::REFERENCE_TOML
    );
    let model = model_from_toml(&text).unwrap();
    let f = Frames::from_params(&model.params.frames).unwrap();
    assert!((f.tool_platform.position_base.z - 0.3).abs() < 1e-15);
    // The tool at the work frame's (0, 0, 1.9) puts the platform origin 0.3 m below it.
    let x = Pose::new(Vector3::new(0.0, 0.0, 1.9), Rotation3::identity());
    let p = f.platform_pose(&x);
    assert!((p.position_base - Vector3::new(0.5, 0.0, 1.6)).norm() < 1e-12);
    let bad = text.replace("position = [0.0, 0.0, 0.3]", "position = [0.0, nan, 0.3]");
    let err = model_from_toml(&bad).unwrap_err().to_string();
    assert!(err.contains("frames.tool"), "{err}");
}
