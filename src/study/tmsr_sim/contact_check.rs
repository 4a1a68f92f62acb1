//! `[contact_sweep] integrator_check`: the study's step (the 1 ms implicit one) was checked
//! against its reference only at the study's own contact (`[integrator_check]`). The contact
//! sweep changes the contact's stiffness tenfold each way and the sole's size, so each sole and
//! stiffness of its grid is run again under the reference integrator and step, at one damping
//! and one friction, and the report says where the two steps disagree: there a run's outcome
//! is the step's, not the contact's.

use super::contact::{
    SETTING_COLUMNS, Setting, StepReference, at_runs, fails_before_motion, setting_cells,
};
use super::{
    COMPARED_COLUMNS, Config, Point, StudyContext, compared_cells, integrator_text, outcome_word,
    run_experiments,
};
use crate::humanoid::closed_loop::{Outcome, Plant, RunSettings};
use crate::report::{Cell, Claim, ClaimKind, Verdict};
use anyhow::Result;

/// Where the reference was run and what it found.
pub(super) struct Checked {
    /// Per sole and stiffness of the grid: whether every checked run there ended as under
    /// the reference.
    pub pairs: Vec<Pair>,
    /// The reference's integrator and step, and the finer step's, as prose.
    pub reference: String,
    pub finer: Option<String>,
    /// Failures before the motion starts under the study's step among the checked runs, and
    /// how many of them the reference also fails before the motion.
    pub standing: (usize, usize),
}

/// One sole and stiffness of the grid.
#[derive(Clone, Debug, PartialEq)]
pub(super) struct Pair {
    pub sole_scale: f64,
    pub stiffness_scale: f64,
    /// Runs checked, and how many ended differently under the reference.
    pub runs: usize,
    pub differ: usize,
    /// Of those that differ: the study's step fails and the reference succeeds.
    pub only_ours_fail: usize,
    /// Of those that differ, rerun at the check's finer step (`confirm_dt`): how many it ends
    /// as the study's step does, so that there the reference had not converged.
    pub reference_wrong: usize,
}

impl Checked {
    /// Whether the reference agrees at this setting's sole and stiffness, or the finer step
    /// sides with the study's on every run where it does not (true where the grid has no
    /// check, which cannot happen: every pair is checked).
    pub fn trusted(&self, s: &Setting) -> bool {
        self.pairs
            .iter()
            .find(|p| p.sole_scale == s.sole_scale && p.stiffness_scale == s.stiffness_scale)
            .is_none_or(|p| p.differ == p.reference_wrong)
    }
}

/// The settings the check runs: every sole and stiffness at `damping` and `friction`.
pub(super) fn checked_settings(settings: &[Setting], damping: f64, friction: f64) -> Vec<usize> {
    (0..settings.len())
        .filter(|&k| settings[k].damping_scale == damping && settings[k].friction == friction)
        .collect()
}

/// The damping scale and friction the check runs at: x1 and the study's friction where the grid
/// has them, else the grid's first.
pub(super) fn check_point(settings: &[Setting], friction0: f64) -> (f64, f64) {
    let damping = if settings.iter().any(|s| s.damping_scale == 1.0) {
        1.0
    } else {
        settings[0].damping_scale
    };
    let friction = if settings.iter().any(|s| s.friction == friction0) {
        friction0
    } else {
        settings[0].friction
    };
    (damping, friction)
}

/// One checked setting's sole and stiffness, with each experiment's success under the study's
/// step, under the reference and, where the two differ and the check has a finer step, under
/// that (`success`).
pub(super) fn pair(
    s: &Setting,
    success: impl IntoIterator<Item = (bool, bool, Option<bool>)>,
) -> Pair {
    let mut p = Pair {
        sole_scale: s.sole_scale,
        stiffness_scale: s.stiffness_scale,
        runs: 0,
        differ: 0,
        only_ours_fail: 0,
        reference_wrong: 0,
    };
    for (a, b, finer) in success {
        p.runs += 1;
        if a != b {
            p.differ += 1;
            if b {
                p.only_ours_fail += 1;
            }
            if finer == Some(a) {
                p.reference_wrong += 1;
            }
        }
    }
    p
}

/// The disagreements as prose, grouped by stiffness: "stiffness x0.3: sole x1 5 of 15, ...";
/// `finer` names the check's finer step, when it has one.
pub(super) fn disagreement_text(pairs: &[Pair], finer: Option<&str>) -> String {
    let mut stiffnesses: Vec<f64> = pairs.iter().map(|p| p.stiffness_scale).collect();
    stiffnesses.sort_by(f64::total_cmp);
    stiffnesses.dedup();
    let mut parts = Vec::new();
    for k in stiffnesses {
        let at: Vec<&Pair> = pairs
            .iter()
            .filter(|p| p.stiffness_scale == k && p.differ > 0)
            .collect();
        if at.is_empty() {
            continue;
        }
        let d: usize = at.iter().map(|p| p.differ).sum();
        let ours: usize = at.iter().map(|p| p.only_ours_fail).sum();
        let soles: Vec<String> = at
            .iter()
            .map(|p| format!("sole x{} {} of {}", p.sole_scale, p.differ, p.runs))
            .collect();
        let decided = finer.map_or(String::new(), |f| {
            let wrong: usize = at.iter().map(|p| p.reference_wrong).sum();
            format!("; {f} ends {wrong} of the {d} as the study's step does")
        });
        parts.push(format!(
            "stiffness x{k}: {} ({ours} of these {d} fail under the study's step and succeed \
             under the reference{decided})",
            soles.join(", ")
        ));
    }
    parts.join("; ")
}

/// Runs the check, writes `contact_sweep_integrator_check.csv` and its claim.
#[allow(clippy::too_many_arguments)]
pub(super) fn run(
    ctx: &mut StudyContext,
    cfg: &Config,
    reference: &StepReference,
    settings: &[Setting],
    runs: &[RunSettings],
    per_setting: &[&[Outcome]],
    points: &[Point],
    (plant, models): (&Plant, &super::Models),
    friction0: f64,
) -> Result<Checked> {
    let (damping, friction) = check_point(settings, friction0);
    let at = checked_settings(settings, damping, friction);
    let refs: Vec<RunSettings> = at
        .iter()
        .map(|&k| {
            let mut run = runs[k].clone();
            run.sim.integrator = reference.integrator;
            run.sim.dt = reference.dt;
            run
        })
        .collect();
    let results = run_experiments(
        ctx,
        "contact_sweep_integrator_check",
        &at_runs(&refs, points),
        plant,
        models,
    )?;
    let ne = cfg.experiments.len();
    let theirs: Vec<&[Outcome]> = results.chunks(ne).collect();
    let ours: Vec<&[Outcome]> = at.iter().map(|&k| per_setting[k]).collect();

    // Each disagreement once more at the finer step.
    let mut finer: Vec<Vec<Option<Outcome>>> = vec![vec![None; ne]; at.len()];
    let mut finer_text = None;
    if let Some(confirm_dt) = reference.confirm_dt {
        let fine: Vec<RunSettings> = refs
            .iter()
            .map(|r| {
                let mut run = r.clone();
                run.sim.dt = confirm_dt;
                run
            })
            .collect();
        let disagree: Vec<(usize, usize)> = (0..at.len())
            .flat_map(|j| (0..ne).map(move |i| (j, i)))
            .filter(|&(j, i)| ours[j][i].success != theirs[j][i].success)
            .collect();
        let confirm_points: Vec<Point> = disagree
            .iter()
            .map(|&(j, i)| Point {
                run: &fine[j],
                ..points[i]
            })
            .collect();
        let outcomes = run_experiments(
            ctx,
            "contact_sweep_integrator_confirm",
            &confirm_points,
            plant,
            models,
        )?;
        for (&(j, i), o) in disagree.iter().zip(outcomes) {
            finer[j][i] = Some(o);
        }
        finer_text = Some(integrator_text(&fine[0]));
    }

    let mut rows = Vec::new();
    let mut standing = (0, 0);
    // One damping and one friction: each checked setting is its own sole and stiffness.
    let mut pairs = Vec::with_capacity(at.len());
    for (j, &k) in at.iter().enumerate() {
        let c = &runs[k].sim.contact;
        pairs.push(pair(
            &settings[k],
            (0..ne).map(|i| {
                (
                    ours[j][i].success,
                    theirs[j][i].success,
                    finer[j][i].as_ref().map(|o| o.success),
                )
            }),
        ));
        for (i, ((e, a), b)) in cfg
            .experiments
            .iter()
            .zip(ours[j])
            .zip(theirs[j])
            .enumerate()
        {
            let (fa, fb) = (fails_before_motion(e, a), fails_before_motion(e, b));
            if fa {
                standing.0 += 1;
                if fb {
                    standing.1 += 1;
                }
            }
            let mut row = setting_cells(&settings[k], c);
            row.push(Cell::from(e.name.as_str()));
            row.extend(compared_cells(a, b));
            row.extend([
                Cell::from(a.success == b.success),
                Cell::from(fa),
                Cell::from(fb),
            ]);
            let f = finer[j][i].as_ref();
            row.extend([
                f.map_or(Cell::from(""), |o| Cell::from(outcome_word(o.success))),
                f.and_then(|o| o.failure_time)
                    .map_or(Cell::from(""), Cell::from),
            ]);
            rows.push(row);
        }
    }
    ctx.write_csv(
        "contact_sweep_integrator_check.csv",
        &[
            SETTING_COLUMNS.as_slice(),
            &["experiment"],
            &COMPARED_COLUMNS,
            &[
                "same_outcome",
                "fails_before_motion",
                "reference_fails_before_motion",
                "finer_outcome",
                "finer_failure_time_s",
            ],
        ]
        .concat(),
        &rows,
    )?;

    let (ours_text, theirs_text) = (integrator_text(&cfg.run), integrator_text(&refs[0]));
    let n: usize = pairs.iter().map(|p| p.runs).sum();
    let d: usize = pairs.iter().map(|p| p.differ).sum();
    let wrong: usize = pairs.iter().map(|p| p.reference_wrong).sum();
    let bad = pairs.iter().filter(|p| p.differ > 0).count();
    let claim = Claim::new(
        "tmsr_sim_contact_sweep_integrator",
        "TMSR",
        &format!(
            "every run of the contact sweep ends the same with the study's step ({ours_text}) as \
             with the reference ({theirs_text}{}), at each sole and stiffness of the grid \
             (damping x{damping}, friction {friction}; our check of the simulator, not a claim \
             of the paper)",
            finer_text.as_ref().map_or(String::new(), |f| format!(
                "; where the two disagree, a run at {f} decides which one had not converged"
            ))
        ),
        "-",
        format!(
            "{}{}",
            if d == 0 {
                format!("{n} of {n} agree, at {} soles and stiffnesses", pairs.len())
            } else {
                format!(
                    "{d} of {n} differ, at {bad} of {} soles and stiffnesses: {}{}",
                    pairs.len(),
                    disagreement_text(&pairs, finer_text.as_deref()),
                    finer_text.as_ref().map_or(String::new(), |f| format!(
                        "; at {f}, {wrong} of the {d} end as under the study's step (the \
                         reference's error) and {} as under the reference",
                        d - wrong
                    ))
                )
            },
            // A run that fails standing under one step and later under the other ends the
            // same, but not for the same reason.
            if standing.0 > 0 {
                format!(
                    "; of the {} checked runs that fail before their motion starts under the \
                     study's step, the reference fails {} before it",
                    standing.0, standing.1
                )
            } else {
                String::new()
            }
        ),
        // A disagreement the finer step settles in the study's favour is the reference's.
        Verdict::from_bool(d == wrong),
    )
    .kind(ClaimKind::Check)
    .table("contact_sweep_integrator_check.csv");
    ctx.claim(claim);
    ctx.summary(
        "contact_sweep_integrator_check",
        serde_json::json!({
            "reference": theirs_text,
            "damping_scale": damping,
            "friction": friction,
            "runs": n,
            "differ": d,
            "finer": finer_text,
            "reference_wrong": wrong,
        }),
    );
    Ok(Checked {
        pairs,
        reference: theirs_text,
        finer: finer_text,
        standing,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn setting(sole_scale: f64, stiffness_scale: f64, damping_scale: f64) -> Setting {
        Setting {
            sole_scale,
            stiffness_scale,
            damping_scale,
            friction: 0.8,
        }
    }

    #[test]
    fn the_check_runs_each_sole_and_stiffness_once_at_unit_damping_and_the_study_friction() {
        let mut settings = Vec::new();
        for sole in [1.0, 1.5] {
            for k in [0.3, 1.0] {
                for d in [0.5, 1.0] {
                    for f in [0.5, 0.8] {
                        settings.push(Setting {
                            friction: f,
                            ..setting(sole, k, d)
                        });
                    }
                }
            }
        }
        let (d, f) = check_point(&settings, 0.8);
        assert_eq!((d, f), (1.0, 0.8));
        let at = checked_settings(&settings, d, f);
        assert_eq!(at.len(), 4, "two soles x two stiffnesses");
        assert!(
            at.iter()
                .all(|&k| settings[k].damping_scale == 1.0 && settings[k].friction == 0.8)
        );
        // Without x1 or the study's friction on the grid, the grid's first of each.
        let only_half: Vec<Setting> = settings
            .iter()
            .copied()
            .filter(|s| s.damping_scale == 0.5 && s.friction == 0.5)
            .collect();
        assert_eq!(check_point(&only_half, 0.8), (0.5, 0.5));
    }

    #[test]
    fn disagreements_are_counted_per_sole_and_stiffness_with_their_direction() {
        // (study's step, reference, finer step where the two differ) per experiment.
        let p = vec![
            pair(
                &setting(1.0, 0.3, 1.0),
                [
                    (false, true, Some(false)),
                    (false, false, None),
                    (true, true, None),
                ],
            ),
            pair(
                &setting(1.0, 1.0, 1.0),
                [(true, true, None), (false, false, None), (true, true, None)],
            ),
            pair(
                &setting(1.5, 0.3, 1.0),
                [
                    (false, true, Some(true)),
                    (true, true, None),
                    (true, false, Some(true)),
                ],
            ),
        ];
        assert_eq!(p.len(), 3);
        assert_eq!(
            (
                p[0].runs,
                p[0].differ,
                p[0].only_ours_fail,
                p[0].reference_wrong
            ),
            (3, 1, 1, 1)
        );
        assert_eq!((p[1].differ, p[1].only_ours_fail), (0, 0));
        assert_eq!(
            (p[2].differ, p[2].only_ours_fail, p[2].reference_wrong),
            (2, 1, 1),
            "the finer step sides with the study's step on the second"
        );
        assert_eq!(
            disagreement_text(&p, None),
            "stiffness x0.3: sole x1 1 of 3, sole x1.5 2 of 3 (2 of these 3 fail under the \
             study's step and succeed under the reference)"
        );
        assert_eq!(
            disagreement_text(&p, Some("explicit 0.05 ms")),
            "stiffness x0.3: sole x1 1 of 3, sole x1.5 2 of 3 (2 of these 3 fail under the \
             study's step and succeed under the reference; explicit 0.05 ms ends 2 of the 3 as \
             the study's step does)"
        );
        let checked = Checked {
            pairs: p,
            reference: "explicit 0.1 ms".into(),
            finer: Some("explicit 0.05 ms".into()),
            standing: (0, 0),
        };
        // Sole x1 at x0.3: its one disagreement the finer step settles for the study's step.
        assert!(checked.trusted(&setting(1.0, 0.3, 2.0)), "any damping");
        assert!(checked.trusted(&setting(1.0, 1.0, 0.5)));
        assert!(
            !checked.trusted(&setting(1.5, 0.3, 1.0)),
            "one of its two the finer step ends as the reference does"
        );
    }
}
