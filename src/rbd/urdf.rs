//! URDF -> [`Model`]: movable joints become tree joints, bodies behind `fixed` joints are merged
//! into their parent body (inertia carried over with the parallel-axis theorem), and every link
//! becomes a frame. The root link gets a free-flyer unless told to be fixed to the world; a
//! massless root link whose only child joint is `floating` (the `world -> base` idiom) hands
//! the free-flyer to that joint instead. `mimic` tags are ignored: mimic joints are independent.

use super::RbdError;
use super::model::{JointKind, Model};
use super::spatial::{Inertia, SE3};
use nalgebra::{Matrix3, SymmetricEigen, Vector3};
use std::collections::HashMap;
use std::path::Path;

/// How the URDF's root link is attached to the world.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum RootJoint {
    /// A 6-DOF free-flyer (named `root_joint`, as pinocchio does), unless the file has its own
    /// `floating` joint at the root.
    #[default]
    FreeFlyer,
    /// The root link is welded to the world (fixed-base manipulators, test chains).
    Fixed,
}

/// Loads a URDF file.
pub fn load_urdf(path: &Path, root: RootJoint) -> Result<Model, RbdError> {
    let text = std::fs::read_to_string(path).map_err(|e| RbdError::Urdf {
        file: path.display().to_string(),
        message: format!("cannot read the file: {e}"),
    })?;
    load_urdf_str(&text, &path.display().to_string(), root)
}

/// Loads URDF text; `source` names it in error messages.
pub fn load_urdf_str(text: &str, source: &str, root: RootJoint) -> Result<Model, RbdError> {
    let err = |message: String| RbdError::Urdf {
        file: source.to_string(),
        message,
    };
    let robot =
        urdf_rs::read_from_string(text).map_err(|e| err(format!("not a valid URDF: {e}")))?;
    if robot.links.is_empty() {
        return Err(err("the <robot> has no <link>".into()));
    }

    let mut link_index: HashMap<&str, usize> = HashMap::new();
    for (i, l) in robot.links.iter().enumerate() {
        if link_index.insert(l.name.as_str(), i).is_some() {
            return Err(err(format!("two <link> elements are named '{}'", l.name)));
        }
    }
    let inertias = robot
        .links
        .iter()
        .map(|l| link_inertia(l).map_err(&err))
        .collect::<Result<Vec<_>, _>>()?;

    let (children, root_link) = joint_tree(&robot, &link_index, &err)?;

    let mut model = Model::new(&robot.name);
    let mut visited = vec![false; robot.links.len()];

    let single_floating_child = match children[root_link].as_slice() {
        [ji] if robot.joints[*ji].joint_type == urdf_rs::JointType::Floating => Some(*ji),
        _ => None,
    };
    // The link the tree walk starts from and the joint it hangs on.
    let (start, body) =
        if let (Some(ji), true) = (single_floating_child, inertias[root_link].mass == 0.0) {
            // world -> (floating) -> base: the floating joint is the root free-flyer.
            model.add_frame(&robot.links[root_link].name, None, SE3::identity());
            visited[root_link] = true;
            let j = &robot.joints[ji];
            let c = link_index[j.child.link.as_str()];
            let id = model.add_joint(
                &j.name,
                JointKind::FreeFlyer,
                None,
                pose(&j.origin),
                inertias[c],
            )?;
            (c, Some(id))
        } else {
            let body = match root {
                RootJoint::FreeFlyer => Some(model.add_joint(
                    "root_joint",
                    JointKind::FreeFlyer,
                    None,
                    SE3::identity(),
                    inertias[root_link],
                )?),
                RootJoint::Fixed => None,
            };
            (root_link, body)
        };
    visit(
        &robot,
        &link_index,
        &inertias,
        &children,
        &mut model,
        &mut visited,
        start,
        body,
        SE3::identity(),
        &err,
    )?;

    let unreached: Vec<&str> = (0..robot.links.len())
        .filter(|&i| !visited[i])
        .map(|i| robot.links[i].name.as_str())
        .collect();
    if !unreached.is_empty() {
        return Err(err(format!(
            "links not connected to the root '{}': {} (their joints form a loop)",
            robot.links[root_link].name,
            unreached.join(", ")
        )));
    }
    Ok(model)
}

/// The joints under each link and the one root link, checking that the joints form a tree.
fn joint_tree(
    robot: &urdf_rs::Robot,
    link_index: &HashMap<&str, usize>,
    err: &dyn Fn(String) -> RbdError,
) -> Result<(Vec<Vec<usize>>, usize), RbdError> {
    let mut parent_joint: Vec<Option<usize>> = vec![None; robot.links.len()];
    let mut children: Vec<Vec<usize>> = vec![Vec::new(); robot.links.len()];
    for (ji, j) in robot.joints.iter().enumerate() {
        let p = *link_index.get(j.parent.link.as_str()).ok_or_else(|| {
            err(format!(
                "<joint name=\"{}\">: unknown parent link '{}' (no <link> of that name)",
                j.name, j.parent.link
            ))
        })?;
        let c = *link_index.get(j.child.link.as_str()).ok_or_else(|| {
            err(format!(
                "<joint name=\"{}\">: unknown child link '{}' (no <link> of that name)",
                j.name, j.child.link
            ))
        })?;
        if p == c {
            return Err(err(format!(
                "<joint name=\"{}\">: link '{}' is its own parent (a loop)",
                j.name, j.parent.link
            )));
        }
        if let Some(other) = parent_joint[c] {
            return Err(err(format!(
                "link '{}' is the child of both <joint name=\"{}\"> and <joint name=\"{}\">: \
                 the joints close a loop, but a URDF must be a tree",
                j.child.link, robot.joints[other].name, j.name
            )));
        }
        parent_joint[c] = Some(ji);
        children[p].push(ji);
    }
    let roots: Vec<usize> = (0..robot.links.len())
        .filter(|&i| parent_joint[i].is_none())
        .collect();
    let root_link = match roots.as_slice() {
        [r] => *r,
        [] => {
            return Err(err(
                "no root link: every link is the child of a joint, so the joints form a loop"
                    .into(),
            ));
        }
        many => {
            let names: Vec<&str> = many.iter().map(|&i| robot.links[i].name.as_str()).collect();
            return Err(err(format!(
                "{} root links ({}): a URDF needs exactly one link that is no joint's child",
                names.len(),
                names.join(", ")
            )));
        }
    };
    Ok((children, root_link))
}

/// Depth-first: adds the frame of `link`, then each child joint in file order.
#[allow(clippy::too_many_arguments)]
fn visit(
    robot: &urdf_rs::Robot,
    link_index: &HashMap<&str, usize>,
    inertias: &[Inertia],
    children: &[Vec<usize>],
    model: &mut Model,
    visited: &mut [bool],
    link: usize,
    body: Option<usize>,
    placement: SE3,
    err: &dyn Fn(String) -> RbdError,
) -> Result<(), RbdError> {
    visited[link] = true;
    model.add_frame(&robot.links[link].name, body, placement);
    for &ji in &children[link] {
        let j = &robot.joints[ji];
        let c = link_index[j.child.link.as_str()];
        let in_body = placement.compose(&pose(&j.origin));
        let axis = || -> Result<Vector3<f64>, RbdError> {
            let a = Vector3::new(j.axis.xyz[0], j.axis.xyz[1], j.axis.xyz[2]);
            let n = a.norm();
            if n.is_nan() || n <= 1e-12 || !n.is_finite() {
                return Err(err(format!(
                    "<joint name=\"{}\">: <axis xyz> must be a non-zero vector, got {:?}",
                    j.name, j.axis.xyz.0
                )));
            }
            Ok(a / n)
        };
        use urdf_rs::JointType as T;
        let kind = match j.joint_type {
            T::Fixed => None,
            T::Revolute | T::Continuous => Some(JointKind::Revolute { axis: axis()? }),
            T::Prismatic => Some(JointKind::Prismatic { axis: axis()? }),
            T::Floating => Some(JointKind::FreeFlyer),
            T::Planar | T::Spherical => {
                return Err(err(format!(
                    "<joint name=\"{}\" type=\"{:?}\">: unsupported joint type (use revolute, \
                     continuous, prismatic, fixed or floating)",
                    j.name, j.joint_type
                )));
            }
        };
        match kind {
            None => {
                if let Some(b) = body {
                    let merged = inertias[c].transformed(&in_body);
                    model.joints[b].inertia += merged;
                }
                visit(
                    robot, link_index, inertias, children, model, visited, c, body, in_body, err,
                )?;
            }
            Some(kind) => {
                let floating = kind == JointKind::FreeFlyer;
                let id = model.add_joint(&j.name, kind, body, in_body, inertias[c])?;
                // urdf-rs reads a missing effort as 0, which no motor means: no limit stated.
                let effort = j.limit.effort;
                if effort > 0.0 && effort.is_finite() && !floating {
                    model.joints[id].effort_limit = effort;
                }
                visit(
                    robot,
                    link_index,
                    inertias,
                    children,
                    model,
                    visited,
                    c,
                    Some(id),
                    SE3::identity(),
                    err,
                )?;
            }
        }
    }
    Ok(())
}

fn pose(p: &urdf_rs::Pose) -> SE3 {
    SE3::from_xyz_rpy(p.xyz.0, p.rpy.0)
}

/// The link's inertia in the link frame, checked for physical sense.
fn link_inertia(l: &urdf_rs::Link) -> Result<Inertia, String> {
    let i = &l.inertial;
    let m = i.mass.value;
    if !m.is_finite() || m < 0.0 {
        return Err(format!(
            "<link name=\"{}\"><inertial><mass value=\"{m}\">: the mass must be >= 0",
            l.name
        ));
    }
    let t = &i.inertia;
    let ic = Matrix3::new(
        t.ixx, t.ixy, t.ixz, t.ixy, t.iyy, t.iyz, t.ixz, t.iyz, t.izz,
    );
    if ic.iter().any(|x| !x.is_finite()) {
        return Err(format!(
            "<link name=\"{}\"><inertial><inertia>: entries must be finite numbers",
            l.name
        ));
    }
    let eig = SymmetricEigen::new(ic).eigenvalues;
    let scale = ic.diagonal().abs().max().max(f64::MIN_POSITIVE);
    let tol = 1e-9 * scale;
    let mut sorted: Vec<f64> = eig.iter().copied().collect();
    sorted.sort_by(f64::total_cmp);
    // Principal moments of a real body are >= 0 and obey the triangle inequality
    // (I1 + I2 >= I3); anything else is a typo in the file.
    if sorted[0] < -tol || sorted[0] + sorted[1] < sorted[2] - tol {
        return Err(format!(
            "<link name=\"{}\"><inertial><inertia>: not a physical inertia (principal moments \
             {:.4e}, {:.4e}, {:.4e}; they must be >= 0, i.e. the matrix positive \
             (semi)definite, and each at most the sum of the other two)",
            l.name, sorted[0], sorted[1], sorted[2]
        ));
    }
    let origin = pose(&i.origin);
    Ok(Inertia::new(
        m,
        origin.translation,
        origin.rotation * ic * origin.rotation.transpose(),
    ))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn effort_limits_are_read_and_a_missing_one_is_no_limit() {
        let text = r#"<robot name="r">
            <link name="a"><inertial><mass value="1"/><inertia ixx="1" iyy="1" izz="1" ixy="0" ixz="0" iyz="0"/></inertial></link>
            <link name="b"><inertial><mass value="1"/><inertia ixx="1" iyy="1" izz="1" ixy="0" ixz="0" iyz="0"/></inertial></link>
            <link name="c"><inertial><mass value="1"/><inertia ixx="1" iyy="1" izz="1" ixy="0" ixz="0" iyz="0"/></inertial></link>
            <joint name="j1" type="revolute"><parent link="a"/><child link="b"/><axis xyz="0 1 0"/>
              <limit lower="-1" upper="1" effort="42.5" velocity="3"/></joint>
            <joint name="j2" type="continuous"><parent link="b"/><child link="c"/><axis xyz="0 1 0"/></joint>
        </robot>"#;
        let m = load_urdf_str(text, "test", RootJoint::FreeFlyer).unwrap();
        let limit = |name: &str| m.joints[m.joint_id(name).unwrap()].effort_limit;
        assert_eq!(limit("j1"), 42.5);
        assert_eq!(limit("j2"), f64::INFINITY);
        assert_eq!(
            m.joints[0].effort_limit,
            f64::INFINITY,
            "the free-flyer root"
        );
    }
}
