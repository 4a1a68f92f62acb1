//! A robot's pose as a stick figure in the world frame, from the rbd model's own forward
//! kinematics: every link as a segment between joint origins (and out to the frames rigidly on
//! its body: soles, hands, head), the feet as their sole rectangles, the CoM and its ground
//! projection, and the contact forces at the contact points. Projected to a side view (x-z,
//! seen from the robot's right, forward to the right) and a front view (y-z, seen from the
//! front, the robot's left on the right).

use super::sketch::{Bounds, Ink, P2, Shape, View};
use crate::rbd::{self, Data, Model};
use nalgebra::{DVector, Vector3};

/// A sole rectangle in its foot frame (m): from `back` to `front` along x, `+-half_width`
/// along y.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Sole {
    pub front: f64,
    pub back: f64,
    pub half_width: f64,
}

impl Sole {
    /// The corners in the foot frame: heel outer... in the order back-right, front-right,
    /// front-left, back-left (a closed outline).
    pub fn corners(&self) -> [Vector3<f64>; 4] {
        let (f, b, w) = (self.front, self.back, self.half_width);
        [
            Vector3::new(b, -w, 0.0),
            Vector3::new(f, -w, 0.0),
            Vector3::new(f, w, 0.0),
            Vector3::new(b, w, 0.0),
        ]
    }
}

/// A contact point: which foot (index into the feet given), where on it (foot frame, m), and
/// the force the ground puts on it (world, N).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ContactLoad {
    pub foot: usize,
    pub offset: Vector3<f64>,
    pub force: Vector3<f64>,
}

/// One drawn contact point, in the world.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct DrawnContact {
    pub at: Vector3<f64>,
    pub force: Vector3<f64>,
}

/// The stick figure of one configuration, world coordinates (m).
#[derive(Clone, Debug, PartialEq)]
pub struct StickFigure {
    /// The origin of every joint (model order, the first `joints` points), then the frames
    /// away from their joint's origin (soles, hands, head).
    pub points: Vec<Vector3<f64>>,
    pub joints: usize,
    /// Segments between points: parent joint to child joint, and joint to each frame on its
    /// body. The same for every configuration of a model.
    pub links: Vec<[usize; 2]>,
    /// The four sole corners of every foot (world), in [`Sole::corners`] order.
    pub soles: Vec<[Vector3<f64>; 4]>,
    pub com: Vector3<f64>,
    pub contacts: Vec<DrawnContact>,
}

/// Frames closer than this to their joint's origin add no segment (URDF link frames of
/// revolute joints sit exactly on it).
const FRAME_MIN_OFFSET_M: f64 = 1e-6;

impl StickFigure {
    /// The figure of `q`, with `feet` (frame indices) drawn as `sole` rectangles and the
    /// contact points of `contacts` (empty: none drawn).
    pub fn new(
        model: &Model,
        data: &mut Data,
        q: &DVector<f64>,
        feet: &[usize],
        sole: &Sole,
        contacts: &[ContactLoad],
    ) -> Self {
        rbd::forward_kinematics(model, data, q);
        let mut points: Vec<Vector3<f64>> = data.o_m_i.iter().map(|m| m.translation).collect();
        let mut links: Vec<[usize; 2]> = model
            .joints
            .iter()
            .enumerate()
            .filter_map(|(i, j)| j.parent.map(|p| [p, i]))
            .collect();
        // Frames on a body, by their offset from the joint (not by where they are now), so
        // that every configuration of the model gets the same segments.
        let mut ends: Vec<(usize, Vector3<f64>)> = Vec::new();
        for (f, frame) in model.frames.iter().enumerate() {
            if let Some(j) = frame.parent_joint {
                let off = frame.placement.translation;
                let seen = ends
                    .iter()
                    .any(|(k, o)| *k == j && (o - off).norm() < FRAME_MIN_OFFSET_M);
                if off.norm() > FRAME_MIN_OFFSET_M && !seen {
                    ends.push((j, off));
                    links.push([j, points.len()]);
                    points.push(rbd::frame_placement(model, data, f).translation);
                }
            }
        }
        let joints = model.joints.len();
        let soles = feet
            .iter()
            .map(|&f| {
                let m = rbd::frame_placement(model, data, f);
                sole.corners().map(|c| m.act_point(&c))
            })
            .collect();
        let contacts = contacts
            .iter()
            .map(|c| DrawnContact {
                at: rbd::frame_placement(model, data, feet[c.foot]).act_point(&c.offset),
                force: c.force,
            })
            .collect();
        let com = rbd::center_of_mass(model, data, q);
        StickFigure {
            points,
            joints,
            links,
            soles,
            com,
            contacts,
        }
    }

    /// Side view: world (x, z).
    pub fn side(&self, metres_per_newton: f64) -> View {
        View::new("side (x-z)", self.shapes([0, 2], metres_per_newton))
    }

    /// Front view: world (y, z).
    pub fn front(&self, metres_per_newton: f64) -> View {
        View::new("front (y-z)", self.shapes([1, 2], metres_per_newton))
    }

    /// The feet only, `magnify` times larger, in the side (`front = false`) or front view:
    /// `window` is the part of that view's plane shown (see [`StickFigure::feet_window`]).
    pub fn feet_close_up(
        &self,
        front: bool,
        window: Bounds,
        magnify: f64,
        metres_per_newton: f64,
    ) -> View {
        let (view, name) = if front {
            (self.front(metres_per_newton), "front")
        } else {
            (self.side(metres_per_newton), "side")
        };
        let mut v = view.close_up(window, magnify);
        v.title = format!("feet, {name} (x{magnify})");
        v
    }

    /// The drawing, projected on world axes `axes` (horizontal, up).
    pub fn shapes(&self, axes: [usize; 2], metres_per_newton: f64) -> Vec<Shape> {
        let p = |v: &Vector3<f64>| -> P2 { [v[axes[0]], v[axes[1]]] };
        let mut out = Vec::new();
        let mut ground = Bounds {
            min: [f64::INFINITY; 2],
            max: [f64::NEG_INFINITY; 2],
        };
        for v in self.points.iter().chain(self.soles.iter().flatten()) {
            ground.min[0] = ground.min[0].min(v[axes[0]]);
            ground.max[0] = ground.max[0].max(v[axes[0]]);
        }
        out.push(Shape::Segment {
            a: [ground.min[0] - 0.1, 0.0],
            b: [ground.max[0] + 0.1, 0.0],
            ink: Ink::Ground,
        });
        for s in &self.soles {
            out.push(Shape::Polygon {
                points: s.iter().map(p).collect(),
                ink: Ink::Sole,
            });
        }
        for l in &self.links {
            out.push(Shape::Segment {
                a: p(&self.points[l[0]]),
                b: p(&self.points[l[1]]),
                ink: Ink::Link,
            });
        }
        for j in &self.points[..self.joints] {
            out.push(Shape::Dot {
                at: p(j),
                ink: Ink::Joint,
            });
        }
        let floor = Vector3::new(self.com.x, self.com.y, 0.0);
        out.push(Shape::Segment {
            a: p(&self.com),
            b: p(&floor),
            ink: Ink::ComProjection,
        });
        out.push(Shape::Dot {
            at: p(&floor),
            ink: Ink::ComProjection,
        });
        out.push(Shape::Dot {
            at: p(&self.com),
            ink: Ink::Com,
        });
        // Points in the air first: where a view puts a loaded point in front of a lifted one
        // (the heel behind the toe, seen from the front), the loaded dot sits inside the red
        // ring and both stay visible.
        for c in self.contacts.iter().filter(|c| c.force.z <= 0.0) {
            out.push(Shape::Dot {
                at: p(&c.at),
                ink: Ink::Lifted,
            });
        }
        for c in self.contacts.iter().filter(|c| c.force.z > 0.0) {
            out.push(Shape::Arrow {
                from: p(&c.at),
                to: p(&(c.at + c.force * metres_per_newton)),
                ink: Ink::Force,
            });
            out.push(Shape::Dot {
                at: p(&c.at),
                ink: Ink::Contact,
            });
        }
        out
    }

    /// A box around the soles in the side (`front = false`: x, z) or front view (y, z), with
    /// `margin` (m) around them and up to `up` above the ground: a close-up's window.
    pub fn feet_window(&self, front: bool, margin: f64, up: f64) -> Bounds {
        let axis = usize::from(front);
        let xs = self.soles.iter().flatten().map(|c| c[axis]);
        let lo = xs.clone().fold(f64::INFINITY, f64::min);
        let hi = xs.fold(f64::NEG_INFINITY, f64::max);
        Bounds {
            min: [lo - margin, -margin / 2.0],
            max: [hi + margin, up],
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::humanoid::Robot;
    use std::collections::BTreeMap;

    fn robot() -> Robot {
        let path =
            std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("studies/models/humanoid34.urdf");
        let pose: BTreeMap<String, f64> = [
            ("l_hip_pitch", -0.3),
            ("l_knee_pitch", 0.6),
            ("r_hip_roll", 0.1),
            ("l_shoulder_pitch", -0.8),
        ]
        .iter()
        .map(|(k, v)| (k.to_string(), *v))
        .collect();
        Robot::from_urdf(&path, &["l_sole".into(), "r_sole".into()], &pose).unwrap()
    }

    const SOLE: Sole = Sole {
        front: 0.16,
        back: -0.06,
        half_width: 0.05,
    };

    #[test]
    fn drawn_foot_corners_are_the_rbd_frame_positions() {
        let r = robot();
        let mut data = Data::new(&r.model);
        let fig = StickFigure::new(&r.model, &mut data, &r.q0, &r.feet, &SOLE, &[]);
        let side = fig.side(1e-3);
        let front = fig.front(1e-3);
        // Independent reference: the frame's placement from a fresh forward-kinematics pass
        // and the corner offsets written out by hand.
        let mut d2 = Data::new(&r.model);
        rbd::forward_kinematics(&r.model, &mut d2, &r.q0);
        let offsets = [(-0.06, -0.05), (0.16, -0.05), (0.16, 0.05), (-0.06, 0.05)];
        let polys = |v: &View| -> Vec<Vec<P2>> {
            v.shapes
                .iter()
                .filter_map(|s| match s {
                    Shape::Polygon { points, .. } => Some(points.clone()),
                    _ => None,
                })
                .collect()
        };
        let (ps, pf) = (polys(&side), polys(&front));
        assert_eq!(ps.len(), 2);
        for (k, &f) in r.feet.iter().enumerate() {
            let m = rbd::frame_placement(&r.model, &d2, f);
            for (c, &(x, y)) in offsets.iter().enumerate() {
                let w = m.rotation * Vector3::new(x, y, 0.0) + m.translation;
                let err = (ps[k][c][0] - w.x)
                    .abs()
                    .max((ps[k][c][1] - w.z).abs())
                    .max((pf[k][c][0] - w.y).abs())
                    .max((pf[k][c][1] - w.z).abs());
                assert!(err < 1e-9, "foot {k} corner {c}: {err}");
            }
        }
    }

    #[test]
    fn a_standing_robots_com_projection_lies_between_its_feet() {
        let path =
            std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("studies/models/humanoid34.urdf");
        let r =
            Robot::from_urdf(&path, &["l_sole".into(), "r_sole".into()], &BTreeMap::new()).unwrap();
        let mut data = Data::new(&r.model);
        let fig = StickFigure::new(&r.model, &mut data, &r.q0, &r.feet, &SOLE, &[]);
        let (l, rr) = (&fig.soles[0], &fig.soles[1]);
        let cy = |s: &[Vector3<f64>; 4]| s.iter().map(|c| c.y).sum::<f64>() / 4.0;
        let (yl, yr) = (cy(l), cy(rr));
        let c = fig.com;
        assert!(
            c.y > yl.min(yr) && c.y < yl.max(yr),
            "CoM y {} not between the feet {yl} {yr}",
            c.y
        );
        let xs: Vec<f64> = l.iter().chain(rr).map(|c| c.x).collect();
        let (lo, hi) = (
            xs.iter().copied().fold(f64::INFINITY, f64::min),
            xs.iter().copied().fold(f64::NEG_INFINITY, f64::max),
        );
        assert!(
            c.x > lo && c.x < hi,
            "CoM x {} outside the soles {lo}..{hi}",
            c.x
        );
        // And the drawn projection is that point on the ground.
        let side = fig.side(1e-3);
        assert!(side.shapes.iter().any(|s| matches!(s,
            Shape::Dot { at, ink: Ink::ComProjection } if (at[0] - c.x).abs() < 1e-12 && at[1] == 0.0)));
    }

    #[test]
    fn every_joint_is_drawn_and_each_non_root_joint_hangs_from_its_parent() {
        let r = robot();
        let mut data = Data::new(&r.model);
        let fig = StickFigure::new(&r.model, &mut data, &r.q0, &r.feet, &SOLE, &[]);
        assert_eq!(fig.joints, r.model.joints.len());
        for (i, j) in r.model.joints.iter().enumerate().skip(1) {
            let p = j.parent.unwrap();
            assert!(
                fig.links.contains(&[p, i]),
                "joint {} not hung from its parent",
                j.name
            );
        }
        // The sole frame is the end of a segment from the joint that carries it.
        let sole = rbd::frame_placement(&r.model, &data, r.feet[0]).translation;
        let carrier = r.model.frames[r.feet[0]].parent_joint.unwrap();
        assert!(
            fig.links
                .iter()
                .any(|l| l[0] == carrier && (fig.points[l[1]] - sole).norm() < 1e-12)
        );
    }

    #[test]
    fn loaded_contacts_get_arrows_and_lifted_ones_red_rings() {
        let r = robot();
        let mut data = Data::new(&r.model);
        let contacts = [
            ContactLoad {
                foot: 0,
                offset: Vector3::new(0.16, 0.05, 0.0),
                force: Vector3::new(0.0, 0.0, 100.0),
            },
            ContactLoad {
                foot: 0,
                offset: Vector3::new(-0.06, 0.05, 0.0),
                force: Vector3::zeros(),
            },
        ];
        let fig = StickFigure::new(&r.model, &mut data, &r.q0, &r.feet, &SOLE, &contacts);
        let side = fig.side(2e-3);
        let arrows: Vec<_> = side
            .shapes
            .iter()
            .filter_map(|s| match s {
                Shape::Arrow { from, to, .. } => Some((*from, *to)),
                _ => None,
            })
            .collect();
        assert_eq!(arrows.len(), 1);
        assert!((arrows[0].1[1] - arrows[0].0[1] - 0.2).abs() < 1e-12);
        assert!(side.shapes.iter().any(|s| matches!(
            s,
            Shape::Dot {
                ink: Ink::Lifted,
                ..
            }
        )));
    }
}
