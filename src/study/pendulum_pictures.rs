//! Snapshot strips of the ATR/UTR runs (Fig. 5): the sagittal chain's links from the pendulum
//! model's own joint positions, the flat foot, the CoM with its ground point, the CoP and the
//! Region-of-Trust edges, drawn with the report's sketch strip (one scale, equal axes), the
//! failure instant in red.

use crate::pendulum::{Model, Settings, SimResult};
use crate::report::sketch::{self, Bounds, Ink, Shape, Snapshot, StripStyle, View};

/// Height (m) of the drawn foot plate and of the RoT edge marks: drawing sizes only.
const FOOT_PLATE_M: f64 = 0.015;
const EDGE_MARK_M: f64 = 0.05;

/// The chain at `theta` with the CoP at `cop` (m), in the paper's plane (x forward, y up).
fn shapes(m: &Model, s: &Settings, theta: &[f64], cop: f64) -> anyhow::Result<Vec<Shape>> {
    let [fa, fb] = s.foot;
    let mut out = vec![
        Shape::Segment {
            a: [fa - 0.2, 0.0],
            b: [fb + 0.2, 0.0],
            ink: Ink::Ground,
        },
        Shape::Polygon {
            points: vec![[fa, 0.0], [fb, 0.0], [fb, FOOT_PLATE_M], [fa, FOOT_PLATE_M]],
            ink: Ink::Sole,
        },
    ];
    for x in s.rot {
        out.push(Shape::Segment {
            a: [x, -EDGE_MARK_M / 2.0],
            b: [x, EDGE_MARK_M],
            ink: Ink::Edge,
        });
    }
    let joints = m.joint_positions(theta)?;
    for w in joints.windows(2) {
        out.push(Shape::Segment {
            a: [w[0].x, w[0].y],
            b: [w[1].x, w[1].y],
            ink: Ink::Link,
        });
    }
    for j in &joints {
        out.push(Shape::Dot {
            at: [j.x, j.y],
            ink: Ink::Joint,
        });
    }
    let c = m.com(theta)?;
    out.push(Shape::Segment {
        a: [c.x, c.y],
        b: [c.x, 0.0],
        ink: Ink::ComProjection,
    });
    out.push(Shape::Dot {
        at: [c.x, 0.0],
        ink: Ink::ComProjection,
    });
    out.push(Shape::Dot {
        at: [c.x, c.y],
        ink: Ink::Com,
    });
    if cop.is_finite() {
        out.push(Shape::Dot {
            at: [cop, 0.0],
            ink: Ink::Cop,
        });
    }
    Ok(out)
}

/// The strip of one recorded run: every `interval` of its trajectory and its end if it failed.
pub fn response_strip(
    m: &Model,
    s: &Settings,
    run: &SimResult,
    title: &str,
    interval: f64,
) -> anyhow::Result<String> {
    let Some(tr) = &run.trajectory else {
        anyhow::bail!("{title}: the run was not recorded");
    };
    let failed_at = run.failure.map(|_| run.t_end);
    let picks = sketch::snapshot_samples(&tr.t, interval, failed_at);
    let [fa, fb] = s.foot;
    let window = Bounds {
        min: [fa - 0.03, -0.03],
        max: [fb + 0.03, 0.06],
    };
    let mut snaps = Vec::with_capacity(picks.len());
    for (k, failed) in picks {
        let shapes = shapes(m, s, &tr.theta[k], tr.cop[k])?;
        snaps.push(Snapshot {
            caption: format!("t = {:.2} s", tr.t[k]),
            alert: run.failure.filter(|_| failed).map(|f| {
                // The rule's name as the tables print it (`cop_outside_rot`), in words.
                let name = serde_json::to_string(&f).unwrap_or_default();
                format!("fails: {}", name.trim_matches('"').replace('_', " "))
            }),
            notes: vec![format!(
                "CoP {:.3} m{}",
                tr.cop[k],
                if tr.adapted[k] { ", adapting" } else { "" }
            )],
            warn: tr.cop[k] < s.rot[0] || tr.cop[k] > s.rot[1],
            views: vec![
                View::new("side (x-y)", shapes.clone()),
                View::new("foot (x4)", shapes).close_up(window, 4.0),
            ],
        });
    }
    Ok(sketch::strip(
        title,
        "links blue, foot green, RoT edges cyan, CoP red dot, CoM orange with its ground point; \
         one scale, equal axes; the foot magnified x4",
        &snaps,
        &StripStyle {
            row_height_px: 260.0,
            columns: 8,
        },
    )
    .svg)
}
