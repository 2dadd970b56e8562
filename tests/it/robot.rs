//! URDF loading, `robot info`, proxies, kinematics and Jacobians.

use std::path::{Path, PathBuf};

use nalgebra::{Isometry3, Point3, Translation3, UnitQuaternion, Vector3};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use safehri::robot::kinematics::rapier_forward_kinematics;
use safehri::robot::urdf::GeometrySource;
use safehri::robot::{
    JointKind, Kinematics, LoadOptions, ProxyShape, RobotModel, UrdfError, compute_proxies,
    load_urdf,
};

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

fn fixture(name: &str) -> PathBuf {
    root().join("tests/fixtures/urdf").join(name)
}

fn no_ros() -> LoadOptions {
    LoadOptions {
        use_ros_package_path: false,
        ..Default::default()
    }
}

fn load(path: &Path) -> RobotModel {
    load_urdf(path, &no_ros()).unwrap_or_else(|e| panic!("{e}"))
}

fn vendor() -> PathBuf {
    fixture("vendor/acme_description/urdf/acme_arm.urdf")
}

#[test]
fn valid_fixture_loads_with_joints_links_and_chain() {
    let m = load(&fixture("two_link.urdf"));
    assert_eq!(m.name, "two_link");
    assert_eq!(m.dof(), 2);
    assert_eq!(m.links.len(), 4);
    let chain: Vec<&str> = m.chain.iter().map(|&l| m.links[l].name.as_str()).collect();
    assert_eq!(chain, ["base", "upper", "lower", "tip"]);
    let j1 = &m.joints[m.joint_index("joint1").unwrap()];
    assert_eq!(j1.kind, JointKind::Revolute);
    assert_eq!(
        (j1.lower, j1.upper, j1.velocity, j1.effort),
        (-2.9, 2.9, 2.0, 80.0)
    );
    assert_eq!(m.links[m.link_index("lower").unwrap()].colliders.len(), 2);
}

#[test]
fn malformed_xml_is_a_parse_error_naming_the_file() {
    let e = load_urdf(&fixture("malformed.urdf"), &no_ros()).unwrap_err();
    assert!(matches!(e, UrdfError::Parse { .. }), "{e:?}");
    assert!(e.to_string().contains("malformed.urdf"), "{e}");
}

#[test]
fn missing_mesh_names_the_link_and_the_file() {
    let e = load_urdf(&fixture("missing_mesh.urdf"), &no_ros()).unwrap_err();
    match &e {
        UrdfError::Mesh {
            link, uri, problem, ..
        } => {
            assert_eq!(link, "upper");
            assert_eq!(uri, "meshes/does_not_exist.stl");
            assert!(problem.contains("not found"), "{problem}");
        }
        other => panic!("expected a mesh error, got {other:?}"),
    }
    let text = e.to_string();
    assert!(
        text.contains("missing_mesh.urdf")
            && text.contains("upper")
            && text.contains("does_not_exist.stl"),
        "{text}"
    );
}

#[test]
fn unknown_package_names_the_package_and_the_search_path() {
    let e = load_urdf(&fixture("unknown_package.urdf"), &no_ros()).unwrap_err();
    match &e {
        UrdfError::UnknownPackage {
            package,
            link,
            searched,
            ..
        } => {
            assert_eq!(package, "no_such_package_xyz");
            assert_eq!(link, "upper");
            assert!(!searched.is_empty());
        }
        other => panic!("expected an unknown-package error, got {other:?}"),
    }
    assert!(e.to_string().contains("robot.package_paths"), "{e}");
    assert!(!e.to_string().contains("--package-path"), "{e}");
}

#[test]
fn joint_cycle_is_refused() {
    let e = load_urdf(&fixture("joint_cycle.urdf"), &no_ros()).unwrap_err();
    assert!(matches!(e, UrdfError::Structure { .. }), "{e:?}");
    assert!(e.to_string().contains("cycle"), "{e}");
}

#[test]
fn no_movable_joint_is_refused_for_an_arm_but_fine_for_an_environment() {
    let e = load_urdf(&fixture("no_movable_joint.urdf"), &no_ros()).unwrap_err();
    assert!(e.to_string().contains("no movable joint"), "{e}");
    let env = load_urdf(
        &fixture("no_movable_joint.urdf"),
        &LoadOptions {
            require_movable_joint: false,
            ..no_ros()
        },
    )
    .unwrap();
    assert_eq!(env.dof(), 0);
    let table = load_urdf(
        &root().join("robots/table.urdf"),
        &LoadOptions {
            require_movable_joint: false,
            ..no_ros()
        },
    )
    .unwrap();
    assert_eq!(table.links[0].colliders.len(), 5);
}

#[test]
fn floating_base_is_refused_with_a_clear_error() {
    let e = load_urdf(&fixture("floating_base.urdf"), &no_ros()).unwrap_err();
    let t = e.to_string();
    assert!(t.contains("\"float\"") && t.contains("floating"), "{t}");
}

#[test]
fn vendor_urdf_resolves_package_meshes_fixed_tool_gripper_and_mimic() {
    let m = load(&vendor());
    // 4 arm joints + 1 independent finger; the second finger mimics the first.
    assert_eq!(m.dof(), 5);
    let right = &m.joints[m.joint_index("right_finger_joint").unwrap()];
    let left = m.joint_index("left_finger_joint").unwrap();
    assert_eq!(right.mimic.as_ref().map(|x| x.leader), Some(left));
    assert_eq!(right.dof, None);
    assert_eq!(
        m.joints[m.joint_index("wrist_joint").unwrap()].kind,
        JointKind::Continuous
    );
    assert_eq!(m.links[m.tip()].name, "tcp");
    let meshes_dir = fixture("vendor/acme_description/meshes")
        .canonicalize()
        .unwrap();
    for name in ["base_link", "link1", "link3", "left_finger"] {
        let l = &m.links[m.link_index(name).unwrap()];
        assert!(!l.colliders.is_empty(), "{name}");
        match &l.colliders[0].source {
            GeometrySource::Mesh(p) => {
                assert!(p.starts_with(&meshes_dir), "{name}: {}", p.display())
            }
            other => panic!("{name}: {other:?}"),
        }
    }
    // What was ignored is reported.
    let notes = m.notes.join("\n");
    assert!(
        notes.contains("<dynamics>")
            && notes.contains("<safety_controller>")
            && notes.contains("mimics"),
        "{notes}"
    );
    // Mimic law in the joint values.
    let mut q = vec![0.0; 5];
    q[m.joints[left].dof.unwrap()] = 0.03;
    let v = m.joint_values(&q);
    assert!((v[m.joint_index("right_finger_joint").unwrap()] - 0.03).abs() < 1e-12);
}

#[test]
fn package_path_option_finds_a_package_outside_the_urdf_tree() {
    let dir = tempfile::tempdir().unwrap();
    let copy = dir.path().join("arm.urdf");
    // Only package:// meshes may remain: drop the relative one.
    let text = std::fs::read_to_string(vendor()).unwrap().replace(
        "../meshes/link.stl",
        "package://acme_description/meshes/link.stl",
    );
    std::fs::write(&copy, text).unwrap();
    let e = load_urdf(&copy, &no_ros()).unwrap_err();
    assert!(matches!(e, UrdfError::UnknownPackage { .. }), "{e:?}");
    let opts = LoadOptions {
        package_paths: vec![fixture("vendor")],
        ..no_ros()
    };
    let m = load_urdf(&copy, &opts).unwrap();
    assert_eq!(m.dof(), 5);
}

#[test]
fn shipped_arms_carry_the_makers_limits() {
    let p = load(&root().join("robots/panda_like.urdf"));
    assert_eq!(p.dof(), 7);
    let j4 = &p.joints[p.joint_index("panda_joint4").unwrap()];
    assert_eq!((j4.lower, j4.upper), (-3.0718, -0.0698));
    let efforts: Vec<f64> = p.dof_joints.iter().map(|&j| p.joints[j].effort).collect();
    assert_eq!(efforts, [87.0, 87.0, 87.0, 87.0, 12.0, 12.0, 12.0]);
    let vel: Vec<f64> = p.dof_joints.iter().map(|&j| p.joints[j].velocity).collect();
    assert_eq!(vel, [2.175, 2.175, 2.175, 2.175, 2.61, 2.61, 2.61]);
    let u = load(&root().join("robots/ur5e_like.urdf"));
    assert_eq!(u.dof(), 6);
    let efforts: Vec<f64> = u.dof_joints.iter().map(|&j| u.joints[j].effort).collect();
    assert_eq!(efforts, [150.0, 150.0, 150.0, 28.0, 28.0, 28.0]);
    assert_eq!(u.links[u.tip()].name, "tool0");
    // Only primitives.
    for m in [&p, &u] {
        for l in &m.links {
            for c in &l.colliders {
                assert!(
                    matches!(c.source, GeometrySource::Primitive(_)),
                    "{}",
                    l.name
                );
            }
        }
    }
}

#[test]
fn zero_pose_flanges_match_the_makers_dh_tables() {
    let p = load(&root().join("robots/panda_like.urdf"));
    let k = Kinematics::new(&p, Isometry3::identity());
    let fk = k.forward(&[0.0; 7]);
    let hand = fk.links[p.link_index("panda_hand").unwrap()]
        .translation
        .vector;
    assert!(
        (hand - Vector3::new(0.088, 0.0, 0.926)).norm() < 1e-6,
        "{hand}"
    );
    let u = load(&root().join("robots/ur5e_like.urdf"));
    let k = Kinematics::new(&u, Isometry3::identity());
    let fk = k.forward(&[0.0; 6]);
    let tool = fk.links[u.link_index("tool0").unwrap()].translation.vector;
    assert!(
        (tool - Vector3::new(-0.8172, -0.2329, 0.0628)).norm() < 1e-6,
        "{tool}"
    );
}

fn random_q(m: &RobotModel, rng: &mut ChaCha8Rng) -> Vec<f64> {
    m.dof_limits()
        .iter()
        .map(|&(lo, hi)| {
            let (lo, hi) = (lo.max(-3.0), hi.min(3.0));
            rng.random_range(lo..=hi)
        })
        .collect()
}

#[test]
fn kinematics_match_rapier_multibody_forward_kinematics() {
    let mut rng = ChaCha8Rng::seed_from_u64(7);
    let base = Isometry3::from_parts(
        Translation3::new(0.3, -0.2, 0.1),
        UnitQuaternion::from_euler_angles(0.0, 0.0, 0.7),
    );
    for path in [
        root().join("robots/panda_like.urdf"),
        root().join("robots/ur5e_like.urdf"),
        vendor(),
    ] {
        let m = load(&path);
        let k = Kinematics::new(&m, base);
        let mut compared = 0;
        for _ in 0..25 {
            let q = random_q(&m, &mut rng);
            let ours = k.forward(&q);
            let theirs = rapier_forward_kinematics(&m, &base, &q);
            for (li, t) in theirs.iter().enumerate() {
                let Some(t) = t else { continue };
                let o = ours.links[li];
                let dp = (o.translation.vector - t.translation.vector).norm();
                let dr = o.rotation.angle_to(&t.rotation);
                assert!(
                    dp < 1e-5,
                    "{}: link {} differs by {dp} m",
                    m.name,
                    m.links[li].name
                );
                assert!(
                    dr < 1e-4,
                    "{}: link {} rotation differs by {dr} rad",
                    m.name,
                    m.links[li].name
                );
                compared += 1;
            }
        }
        assert!(
            compared >= 25 * (m.dof() + 1),
            "{}: only {compared} link poses compared",
            m.name
        );
    }
}

#[test]
fn proxy_jacobians_match_finite_differences() {
    let mut rng = ChaCha8Rng::seed_from_u64(11);
    for path in [
        root().join("robots/panda_like.urdf"),
        root().join("robots/ur5e_like.urdf"),
        vendor(),
    ] {
        let m = load(&path);
        let proxies = compute_proxies(&m);
        let k = Kinematics::new(&m, Isometry3::identity());
        for _ in 0..5 {
            let q = random_q(&m, &mut rng);
            let states = k.proxies(&q, &proxies);
            let h = 1e-6;
            for d in 0..m.dof() {
                let mut qp = q.clone();
                let mut qm = q.clone();
                qp[d] += h;
                qm[d] -= h;
                let sp = k.proxies(&qp, &proxies);
                let sm = k.proxies(&qm, &proxies);
                for (i, s) in states.iter().enumerate() {
                    let fd_a = (sp[i].a - sm[i].a) / (2.0 * h);
                    let fd_b = (sp[i].b - sm[i].b) / (2.0 * h);
                    let err = (s.ja.column(d) - fd_a)
                        .norm()
                        .max((s.jb.column(d) - fd_b).norm());
                    assert!(err < 1e-6, "{}: proxy {i} column {d}: error {err}", m.name);
                }
            }
        }
    }
}

#[test]
fn proxies_cover_their_links_geometry() {
    let mut rng = ChaCha8Rng::seed_from_u64(3);
    for path in [
        root().join("robots/panda_like.urdf"),
        root().join("robots/ur5e_like.urdf"),
        fixture("two_link.urdf"),
        vendor(),
    ] {
        let m = load(&path);
        let proxies = compute_proxies(&m);
        let total: usize = m.links.iter().map(|l| l.colliders.len()).sum();
        assert_eq!(proxies.len(), total);
        for px in &proxies {
            let c = &m.links[px.link].colliders[px.collider];
            assert!(
                px.volume_ratio >= 0.999 && px.volume_ratio < 20.0,
                "{}: ratio {}",
                m.links[px.link].name,
                px.volume_ratio
            );
            let iso = safehri::robot::pose::to_pose(&c.local);
            let aabb = c.shape.compute_aabb(&iso);
            let mut inside = 0;
            for _ in 0..4000 {
                let p = Point3::new(
                    rng.random_range(aabb.mins.x..=aabb.maxs.x) as f64,
                    rng.random_range(aabb.mins.y..=aabb.maxs.y) as f64,
                    rng.random_range(aabb.mins.z..=aabb.maxs.z) as f64,
                );
                let local = c.local.inverse() * p;
                let lp =
                    rapier3d::math::Vector::new(local.x as f32, local.y as f32, local.z as f32);
                let is_mesh = matches!(c.source, GeometrySource::Mesh(_));
                let contained = if is_mesh {
                    // Meshes: the AABB of a box mesh is the mesh.
                    true
                } else {
                    c.shape.contains_local_point(lp)
                };
                if contained {
                    inside += 1;
                    assert!(
                        px.shape.signed_distance(&p) <= 1e-6,
                        "{}: point {p} outside its proxy",
                        m.links[px.link].name
                    );
                }
            }
            assert!(
                inside > 100,
                "too few samples inside {}",
                m.links[px.link].name
            );
        }
        // Spheres and capsules are taken exactly.
        for px in &proxies {
            if matches!(
                m.links[px.link].colliders[px.collider].source,
                GeometrySource::Primitive("capsule" | "sphere")
            ) {
                assert!((px.volume_ratio - 1.0).abs() < 1e-3, "{}", px.volume_ratio);
            }
        }
    }
}

fn panda_mesh() -> PathBuf {
    root().join("robots/panda_mesh/urdf/panda.urdf")
}

#[test]
fn a_grippers_hand_is_the_tool_and_its_fingers_are_held() {
    let m = load(&panda_mesh());
    assert_eq!(m.dof(), 8);
    assert_eq!(m.links[m.tip()].name, "panda_hand");
    assert!(
        m.tool_reason.contains("panda_finger_joint1") && m.tool_reason.contains("prismatic"),
        "{}",
        m.tool_reason
    );
    let finger = m.joints[m.joint_index("panda_finger_joint1").unwrap()]
        .dof
        .unwrap();
    assert!(m.is_held(finger));
    assert!((0..m.dof()).filter(|&d| d != finger).all(|d| !m.is_held(d)));
    assert_eq!(m.dof_limits()[finger], (0.0, 0.0));
    assert_eq!(
        safehri::robot::JointLimits::from_model(&m).upper[finger],
        0.0
    );
    // A chain that already ends in a fixed TCP link keeps it.
    let like = load(&root().join("robots/panda_like.urdf"));
    assert_eq!(like.links[like.tip()].name, "panda_tcp");
    assert!(like.tool_reason.contains("tip of the main chain"));
    // A scenario may name the tool link; the finger then is on its chain.
    let named = load_urdf(
        &panda_mesh(),
        &LoadOptions {
            tool_link: Some("panda_leftfinger".into()),
            ..no_ros()
        },
    )
    .unwrap();
    assert_eq!(named.links[named.tip()].name, "panda_leftfinger");
    assert!(!named.is_held(finger));
    let e = load_urdf(
        &panda_mesh(),
        &LoadOptions {
            tool_link: Some("gripper_tip".into()),
            ..no_ros()
        },
    )
    .unwrap_err()
    .to_string();
    assert!(
        e.contains("panda.urdf") && e.contains("robot.tool_link") && e.contains("panda_hand"),
        "{e}"
    );
    // The offset puts the tool point along the hand's axis.
    let tcp = load_urdf(
        &panda_mesh(),
        &LoadOptions {
            tool_offset: [0.0, 0.0, 0.1034],
            ..no_ros()
        },
    )
    .unwrap();
    let fk = Kinematics::new(&tcp, Isometry3::identity()).forward(&tcp.neutral());
    let hand = &fk.links[tcp.tip()];
    let p = tcp.tool_point(&fk.links);
    assert!(((p - Point3::from(hand.translation.vector)).norm() - 0.1034).abs() < 1e-12);
    assert!((hand.inverse() * p - Point3::new(0.0, 0.0, 0.1034)).norm() < 1e-12);
}

#[test]
fn a_collision_mesh_becomes_the_convex_hulls_of_its_pieces() {
    let m = load(&panda_mesh());
    // gen_panda_mesh.py writes each link's primitives as separate closed
    // pieces of one OBJ object: one hull per piece.
    let pieces = |name: &str| m.links[m.link_index(name).unwrap()].colliders.len();
    assert_eq!(pieces("panda_link0"), 2);
    assert_eq!(pieces("panda_link1"), 1);
    assert_eq!(pieces("panda_link3"), 2);
    assert_eq!(pieces("panda_hand"), 1);
    let proxies = compute_proxies(&m);
    for link in &m.links {
        for c in &link.colliders {
            let rapier3d::geometry::TypedShape::ConvexPolyhedron(hull) = c.shape.as_typed_shape()
            else {
                panic!("{}: not a hull", link.name);
            };
            assert!(matches!(c.source, GeometrySource::Mesh(_)));
            // Each hull is covered by its proxy.
            let li = m.link_index(&link.name).unwrap();
            let own: Vec<_> = proxies.iter().filter(|p| p.link == li).collect();
            for p in hull.points() {
                let x = c.local * Point3::new(p.x as f64, p.y as f64, p.z as f64);
                assert!(
                    own.iter().any(|o| o.shape.signed_distance(&x) <= 1e-6),
                    "{}",
                    link.name
                );
            }
        }
    }
    // The hulls' proxies are about as tight as the primitive arm's.
    let ratio = |m: &RobotModel| {
        let px = compute_proxies(m);
        let v: f64 = px.iter().map(|p| p.shape.volume()).sum();
        let c: f64 = m
            .links
            .iter()
            .flat_map(|l| &l.colliders)
            .map(safehri::robot::proxies::collider_volume)
            .sum();
        v / c
    };
    let mesh = ratio(&m);
    let like = ratio(&load(&root().join("robots/panda_like.urdf")));
    assert!(
        mesh < 1.5 && (mesh - like).abs() < 0.1,
        "{mesh} against {like}"
    );
}

#[test]
fn a_box_is_covered_by_a_capsule_along_its_long_axis() {
    let m = load(&fixture("two_link.urdf"));
    let px = compute_proxies(&m);
    let lower = m.link_index("lower").unwrap();
    let p = px
        .iter()
        .find(|p| p.link == lower && p.collider == 0)
        .unwrap();
    match p.shape {
        ProxyShape::Capsule { a, b, radius } => {
            assert!((b - a).normalize().z.abs() > 0.999, "axis {:?}", b - a);
            // The half diagonal of the 0.06 x 0.06 section.
            assert!(
                (radius - (0.03f64 * 0.03 * 2.0).sqrt()).abs() < 1e-6,
                "{radius}"
            );
        }
        other => panic!("expected a capsule, got {other:?}"),
    }
}

fn bin() -> &'static str {
    env!("CARGO_BIN_EXE_safehri")
}

#[test]
fn robot_info_json_lists_joints_links_and_proxies() {
    let out = super::common::succeed(
        std::process::Command::new(bin())
            .args(["robot", "info", "--json"])
            .arg(root().join("robots/panda_like.urdf")),
    );
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(v["name"], "panda_like");
    assert_eq!(v["dof"], 7);
    let joints = v["joints"].as_array().unwrap();
    let j1 = joints.iter().find(|j| j["name"] == "panda_joint1").unwrap();
    assert_eq!(j1["type"], "revolute");
    assert_eq!(j1["lower"], -2.8973);
    assert_eq!(j1["upper"], 2.8973);
    assert_eq!(j1["velocity"], 2.175);
    assert_eq!(j1["effort"], 87.0);
    assert!(
        v["links"]
            .as_array()
            .unwrap()
            .iter()
            .any(|l| l["name"] == "panda_link4")
    );
    let proxies = v["proxies"].as_array().unwrap();
    assert!(!proxies.is_empty());
    for p in proxies {
        assert!(p["kind"] == "sphere" || p["kind"] == "capsule");
        assert!(p["link"].is_string());
    }
    assert_eq!(v["chain"].as_array().unwrap().last().unwrap(), "panda_tcp");
    // Text output too.
    let out = std::process::Command::new(bin())
        .args(["robot", "info"])
        .arg(vendor())
        .output()
        .unwrap();
    assert!(out.status.success());
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(
        text.contains("right_finger_joint") && text.contains("mimics left_finger_joint"),
        "{text}"
    );
}

#[test]
fn robot_info_on_a_bad_urdf_exits_non_zero_with_the_reason() {
    for (name, needle) in [
        ("missing_mesh.urdf", "does_not_exist.stl"),
        ("malformed.urdf", "malformed.urdf"),
        ("joint_cycle.urdf", "cycle"),
        ("unknown_package.urdf", "no_such_package_xyz"),
    ] {
        let out = std::process::Command::new(bin())
            .args(["robot", "info"])
            .arg(fixture(name))
            .output()
            .unwrap();
        assert!(!out.status.success(), "{name} should fail");
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(err.contains(needle), "{name}: {err}");
        assert!(!err.contains("panicked"), "{name}: {err}");
    }
}
