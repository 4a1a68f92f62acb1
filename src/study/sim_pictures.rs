//! Pictures of the humanoid studies' robot: the snapshot strip of a simulated run (evenly
//! spaced instants plus the failure instant in red), the trace player's track, and Fig. 2a's
//! standing pose. The geometry is the report's stick figure (rbd kinematics); this file only
//! picks the instants and writes the captions.

use crate::humanoid::Robot;
use crate::humanoid::closed_loop::Outcome;
use crate::humanoid::sim::{ContactSettings, Simulator};
use crate::rbd::Data;
use crate::report::player::Track;
use crate::report::sketch::{self, Ink, Shape, Snapshot, StripStyle};
use crate::report::stick_figure::{ContactLoad, Sole, StickFigure};
use nalgebra::{DVector, Vector3};

/// Magnification of the feet close-ups: at the strip's scale (a 1.8 m robot in 240 px) a 5 mm
/// lift, the default threshold, is about 5 px, next to the threshold's dashed line.
const FEET_MAGNIFIED: f64 = 8.0;
/// The close-ups' window: this far around the soles, and up to this height (m). Lifts past a
/// few centimetres are a fall, which the full views show.
const FEET_MARGIN_M: f64 = 0.02;
const FEET_UP_M: f64 = 0.04;

/// What one run's pictures need besides the trace: the robot, its sole rectangle and the
/// simulator's contact points (foot, offset), in the simulator's order.
pub struct RobotDrawing<'a> {
    pub robot: &'a Robot,
    pub sole: Sole,
    pub points: Vec<(usize, Vector3<f64>)>,
    /// Arrow length per newton (m/N): 1 m per robot weight.
    pub metres_per_newton: f64,
}

impl<'a> RobotDrawing<'a> {
    /// The drawing of `robot` with the simulator's soles and contact points under `contact`.
    pub fn new(robot: &'a Robot, sim: &crate::humanoid::sim::SimSettings) -> anyhow::Result<Self> {
        let s = Simulator::new(robot, sim)?;
        let weight = robot.model.mass() * robot.model.gravity.norm();
        Ok(RobotDrawing {
            robot,
            sole: sole_of(&sim.contact),
            points: s.points.iter().map(|p| (p.foot, p.offset)).collect(),
            metres_per_newton: 1.0 / weight,
        })
    }

    /// The figure of trace sample `k`.
    fn figure(&self, data: &mut Data, o: &Outcome, k: usize) -> StickFigure {
        let tr = &o.trace;
        let q = DVector::from_column_slice(&tr.q[k]);
        let loads: Vec<ContactLoad> = self
            .points
            .iter()
            .zip(&tr.point_force[k])
            .map(|(&(foot, offset), f)| ContactLoad {
                foot,
                offset,
                force: Vector3::from(*f),
            })
            .collect();
        StickFigure::new(
            &self.robot.model,
            data,
            &q,
            &self.robot.feet,
            &self.sole,
            &loads,
        )
    }
}

pub fn sole_of(c: &ContactSettings) -> Sole {
    Sole {
        front: c.sole_front,
        back: c.sole_back,
        half_width: c.sole_half_width,
    }
}

/// The snapshot strip of one run: side, front and a magnified side view of the feet at every
/// `interval` and at the failure (red, with the rule that fired).
pub fn run_strip(
    d: &RobotDrawing,
    o: &Outcome,
    title: &str,
    interval: f64,
    lift_rule: &str,
    lift_height: f64,
) -> sketch::Strip {
    let tr = &o.trace;
    let mut data = Data::new(&d.robot.model);
    let picks = sketch::snapshot_samples(&tr.t, interval, o.failure_time);
    let figures: Vec<StickFigure> = picks
        .iter()
        .map(|&(k, _)| d.figure(&mut data, o, k))
        .collect();
    // The close-ups look where the feet stand at the first snapshot, in every snapshot: a
    // foot that slides away after a failure leaves the window instead of widening every cell.
    let windows = figures.first().map_or(
        [sketch::Bounds {
            min: [0.0; 2],
            max: [1.0; 2],
        }; 2],
        |f| [false, true].map(|front| f.feet_window(front, FEET_MARGIN_M, FEET_UP_M)),
    );
    let snaps: Vec<Snapshot> = picks
        .iter()
        .zip(&figures)
        .map(|(&(k, failed), fig)| {
            let close_up = |front: bool| {
                let w = windows[usize::from(front)];
                let mut v = fig.feet_close_up(front, w, FEET_MAGNIFIED, d.metres_per_newton);
                v.shapes.push(Shape::Segment {
                    a: [w.min[0], lift_height],
                    b: [w.max[0], lift_height],
                    ink: Ink::Threshold,
                });
                v
            };
            let lift: Vec<String> = d
                .robot
                .foot_names
                .iter()
                .zip(&tr.foot_max_height[k])
                .map(|(n, h)| format!("{n} {:.1} mm", h * 1e3))
                .collect();
            let after = !failed && o.failure_time.is_some_and(|tf| tr.t[k] > tf + 1e-9);
            let lifted = tr.foot_max_height[k].iter().any(|&h| h > lift_height);
            Snapshot {
                caption: format!(
                    "t = {:.2} s{}",
                    tr.t[k],
                    if after { " (after)" } else { "" }
                ),
                alert: failed.then(|| {
                    format!(
                        "fails: {} ({lift_rule} rule)",
                        o.failure.as_ref().map_or(String::new(), |f| f.to_string())
                    )
                }),
                notes: vec![format!("highest sole point: {}", lift.join(", "))],
                warn: lifted,
                views: vec![
                    fig.side(d.metres_per_newton),
                    fig.front(d.metres_per_newton),
                    close_up(false),
                    close_up(true),
                ],
            }
        })
        .collect();
    let subtitle = format!(
        "side and front at one scale, equal axes; the feet magnified x{FEET_MAGNIFIED} below \
         them (a heel, toe or side that lifts tilts its sole; the red dashed line is the \
         {lift_rule} rule's {:.1} mm); soles green, CoM orange with its ground point, contact \
         forces purple (1 m per body weight), contact points in the air as red rings",
        lift_height * 1e3
    );
    sketch::strip(
        title,
        &subtitle,
        &snaps,
        &StripStyle {
            row_height_px: 240.0,
            columns: 6,
        },
    )
}

/// The player's track of one run: a frame every `interval` of the trace (at least every
/// sample).
pub fn run_track(d: &RobotDrawing, o: &Outcome, name: &str, title: &str, interval: f64) -> Track {
    let tr = &o.trace;
    let mut data = Data::new(&d.robot.model);
    let mut frames = Vec::new();
    let mut next = f64::NEG_INFINITY;
    for k in 0..tr.t.len() {
        if tr.t[k] >= next - 1e-9 || k + 1 == tr.t.len() {
            frames.push((tr.t[k], d.figure(&mut data, o, k)));
            next = tr.t[k] + interval;
        }
    }
    Track {
        name: name.to_string(),
        title: title.to_string(),
        failure: o
            .failure_time
            .zip(o.failure.as_ref().map(|f| f.to_string())),
        frames,
    }
}

/// Fig. 2a: the standing pose, side and front, with `sole` rectangles under the feet.
pub fn standing_strip(robot: &Robot, sole: &Sole, title: &str) -> sketch::Strip {
    let mut data = Data::new(&robot.model);
    let fig = StickFigure::new(&robot.model, &mut data, &robot.q0, &robot.feet, sole, &[]);
    // Side and front next to each other: two snapshots of one view each, at one scale.
    let mut side = fig.side(0.0);
    side.title = String::new();
    let mut front = fig.front(0.0);
    front.title = String::new();
    let snaps = [("side (x-z)", side), ("front (y-z)", front)].map(|(name, view)| Snapshot {
        caption: name.to_string(),
        alert: None,
        notes: vec![],
        warn: false,
        views: vec![view],
    });
    let subtitle = format!(
        "{}: {} actuated joints, {:.1} kg, CoM {:.3} m high; links between joint origins, soles \
         (the simulator's sole rectangle) green, CoM orange with its ground point; equal axes",
        robot.model.name,
        robot.na(),
        robot.model.mass(),
        fig.com.z
    );
    sketch::strip(
        title,
        &subtitle,
        &snaps,
        &StripStyle {
            row_height_px: 480.0,
            columns: 2,
        },
    )
}
