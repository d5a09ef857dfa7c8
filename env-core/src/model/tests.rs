//! The shipped humanoid against its documented facts, and tree checks of the loader.

use super::humanoid::{self, humanoid, Feet};
use super::*;

#[test]
fn humanoid_has_the_dissertation_shape_and_documented_soles() {
    for feet in [Feet::Flat, Feet::Geta] {
        let r = humanoid(feet);
        assert_eq!((r.nq, r.nv, r.joints.len()), (32, 31, 25));
        assert!((r.total_mass() - 65.0).abs() < 1e-9);
        // Fixed neck and wrists are merged: 26 bodies for 30 links.
        assert_eq!(r.bodies.len(), 26);
        assert!(r.links.len() > r.bodies.len());
        for name in humanoid::FEET_LINKS {
            let sole = r.sole(r.link_index(name).unwrap()).unwrap();
            let teeth = if feet == Feet::Geta {
                humanoid::TOOTH_HEIGHT
            } else {
                0.0
            };
            assert!((sole.ankle_to_heel - humanoid::ANKLE_TO_HEEL).abs() < 1e-9);
            assert!((sole.ankle_to_toe - humanoid::ANKLE_TO_TOE).abs() < 1e-9);
            assert!((sole.ankle_height - humanoid::ANKLE_HEIGHT - teeth).abs() < 1e-9);
            let width = sole.corners[1].y - sole.corners[0].y;
            assert!((width - humanoid::SOLE_WIDTH).abs() < 1e-9);
        }
    }
}

#[test]
fn spherical_joints_become_three_revolutes_and_fixed_links_merge() {
    let text = r#"<robot name="t">
      <link name="a"><inertial><mass value="1"/><inertia ixx="1" iyy="1" izz="1"/></inertial></link>
      <link name="b"><inertial><origin xyz="0 0 1"/><mass value="2"/><inertia ixx="1" iyy="1" izz="1"/></inertial></link>
      <link name="c"><inertial><mass value="3"/><inertia ixx="1" iyy="1" izz="1"/></inertial></link>
      <joint name="s" type="spherical"><parent link="a"/><child link="b"/></joint>
      <joint name="f" type="fixed"><parent link="b"/><child link="c"/><origin xyz="1 0 0"/></joint>
    </robot>"#;
    let r = Robot::from_urdf_str(text).unwrap();
    let names: Vec<&str> = r.joint_names().collect();
    assert_eq!(names, ["s_x", "s_y", "s_z"]);
    let b = &r.bodies[3];
    assert_eq!(b.inertia.mass, 5.0);
    // CoM of b (0,0,1) x 2 kg and c (1,0,0) x 3 kg.
    assert!((b.inertia.com - nalgebra::Vector3::new(0.6, 0.0, 0.4)).norm() < 1e-15);
    assert_eq!(r.links[r.link_index("c").unwrap()].body, 3);
}

#[test]
fn tree_errors_name_the_culprit() {
    let link = |n: &str| {
        format!(
            r#"<link name="{n}"><inertial><mass value="1"/><inertia ixx="1" iyy="1" izz="1"/></inertial></link>"#
        )
    };
    let joint = |n: &str, p: &str, c: &str| {
        format!(
            r#"<joint name="{n}" type="continuous"><parent link="{p}"/><child link="{c}"/></joint>"#
        )
    };
    let cycle = format!(
        "<robot>{}{}{}{}{}</robot>",
        link("r"),
        link("a"),
        link("b"),
        joint("ab", "a", "b"),
        joint("ba", "b", "a")
    );
    let e = Robot::from_urdf_str(&cycle).unwrap_err();
    assert!(matches!(e, ModelError::NotATree { .. }), "{e}");
    assert!(e.to_string().contains("cycle"), "{e}");
    let two_roots = format!("<robot>{}{}</robot>", link("a"), link("b"));
    let e = Robot::from_urdf_str(&two_roots).unwrap_err();
    assert!(e.to_string().contains("several root links"), "{e}");
}
