//! Study kind `tmsr`: Table I of the TMSR paper (Sec. IV) on a URDF humanoid. Builds the
//! foot-constrained linear model and its minimal realisation, runs MSR with each task's output
//! matrix, and writes the table, the HSV figures (Figs. 2b and 3), the pole map, the closed-loop
//! spectral abscissa against the reduced order, and `r_min` for several stability margins.

use super::StudyContext;
use super::humanoid_common::{
    ModelConfig, ModelKey, MsrConfig, load_model, msr_options, task_system,
};
use crate::humanoid::{LinearModel, LinearizeOptions, MinimalModel, TaskSpec};
use crate::linalg::Mat;
use crate::lti::{self, StateSpace};
use crate::report::plot::{Figure, Panel, Scale, Series};
use crate::report::{Cell, Claim, ClaimKind, Verdict};
use anyhow::{Result, bail};
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::time::Instant;

/// The paper's numbers for the claims (absent for robots the paper did not use).
#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct PaperConfig {
    pub n_minimal: usize,
    pub unstable: usize,
    pub stable: usize,
    pub marginal: usize,
    /// Task name -> the paper's r_min.
    pub r_min: BTreeMap<String, usize>,
    /// Task order that the paper's r_min grows along.
    pub order: Vec<String>,
}

#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Config {
    pub model: ModelConfig,
    #[serde(default)]
    pub linearize: LinearizeOptions,
    #[serde(default)]
    pub msr: MsrConfig,
    /// Extra settings at which r_min is reported: `[sweep]`.
    #[serde(default)]
    pub sweep: SweepConfig,
    /// How the report counts poles and orders tasks: `[report]`.
    #[serde(default)]
    pub report: ReportConfig,
    /// Task name -> outputs.
    pub tasks: BTreeMap<String, TaskSpec>,
    #[serde(default)]
    pub paper: Option<PaperConfig>,
}

/// The orders and tolerances beyond the `[msr]` setting at which r_min is reported.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct SweepConfig {
    /// Extra stability margins for which r_min is reported.
    #[serde(deserialize_with = "super::config::value::list_nonneg")]
    pub stability_margins: Vec<f64>,
    /// Extra pole tolerances (margin 0) for which r_min is reported: the paper gives none, so
    /// the study shows where each r_min is decided and what it is there.
    #[serde(deserialize_with = "super::config::value::list_nonneg")]
    pub pole_tols: Vec<f64>,
    /// Evaluate every order r up to n for the abscissa-vs-r figure.
    pub scan_all: bool,
}

impl Default for SweepConfig {
    fn default() -> Self {
        SweepConfig {
            stability_margins: Vec::new(),
            pole_tols: Vec::new(),
            scan_all: true,
        }
    }
}

#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ReportConfig {
    /// Pole tolerance for counting poles in the report (Fig. 2b).
    #[serde(deserialize_with = "super::config::value::finite_nonneg")]
    pub pole_tol: f64,
    /// Task order in tables and figures (default: the table's order).
    pub task_order: Vec<String>,
}

impl Default for ReportConfig {
    fn default() -> Self {
        ReportConfig {
            pole_tol: 1e-6,
            task_order: Vec::new(),
        }
    }
}

/// A tolerance or margin as the claims and findings print it ("0", not "0e0").
fn sci(v: f64) -> String {
    if v == 0.0 {
        "0".to_string()
    } else {
        format!("{v:e}")
    }
}

/// MSR's answer under one extra margin or pole tolerance.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct Criterion {
    /// The margin or pole tolerance.
    pub value: f64,
    pub r_min: Option<usize>,
    /// r_min decided by the eigenvalue bounds and by the rounding check.
    pub decided: bool,
    /// Each rerun of the rounding check: its r_min and whether its own bounds decided it
    /// (empty: not run).
    pub reruns: Vec<lti::Rerun>,
}

impl Criterion {
    fn of(value: f64, res: &Result<lti::MsrResult, lti::LtiError>) -> Self {
        match res {
            Ok(r) => Criterion {
                value,
                r_min: Some(r.r_min),
                decided: r.decided,
                reruns: r.rounding_reruns.clone(),
            },
            Err(_) => Criterion {
                value,
                r_min: None,
                decided: false,
                reruns: Vec::new(),
            },
        }
    }

    /// Decided, with an answer.
    fn settled(&self) -> bool {
        self.r_min.is_some() && self.decided
    }
}

/// The reruns' r_min as a table cell: "14 14 15 14", with "?" after an r_min its rerun's own
/// bounds did not decide ("14 14?"), "none" for a rerun with no answer, and "not run" when the
/// check did not run. The list ends at the first rerun that does not agree.
fn reruns_cell(reruns: &[lti::Rerun]) -> String {
    if reruns.is_empty() {
        return "not run".to_string();
    }
    reruns
        .iter()
        .map(|k| match k.r_min {
            None => "none".to_string(),
            Some(r) if k.decided => r.to_string(),
            Some(r) => format!("{r}?"),
        })
        .collect::<Vec<_>>()
        .join(" ")
}

/// The list of a task's answers under one kind of criterion.
type CriterionList = fn(&TaskResult) -> &[Criterion];

/// One task's MSR run (the cached sweep point result).
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct TaskResult {
    pub task: String,
    pub outputs: usize,
    pub r_min: Option<usize>,
    pub error: Option<String>,
    /// HSVs of the stabilised system `{A + BK, B, [C; K]}` (descending).
    pub hsv: Vec<f64>,
    /// `(r, max Re eig(A - B Kr Tr))`.
    pub abscissa: Vec<(usize, f64)>,
    /// `(r, error bound of that abscissa)` (NaN where no reduced LQR existed).
    #[serde(default)]
    pub abscissa_bound: Vec<(usize, f64)>,
    /// True when r_min was decided by the numbers (proven stable at r_min, proven unstable
    /// below, and the same in every rerun of the rounding check), false when rounding decided it.
    #[serde(default)]
    pub decided: bool,
    /// Decided by the eigenvalue bounds of this run alone.
    #[serde(default)]
    pub decided_by_bounds: bool,
    /// Each rerun of the rounding check: its r_min and whether its own bounds decided it
    /// (empty: not run).
    #[serde(default)]
    pub reruns: Vec<lti::Rerun>,
    /// `(abscissa, bound)` of the closed loop at r_min and at r_min - 1.
    #[serde(default)]
    pub at_r_min: Option<(f64, f64)>,
    #[serde(default)]
    pub below_r_min: Option<(f64, f64)>,
    /// `(margin, r_min, decided)` for each extra stability margin.
    pub margins: Vec<Criterion>,
    /// `(pole_tol, r_min, decided)` for each extra pole tolerance.
    #[serde(default)]
    pub tols: Vec<Criterion>,
    pub seconds: f64,
}

impl TaskResult {
    /// A task with no answer yet.
    fn new(task: &str, outputs: usize) -> Self {
        TaskResult {
            task: task.to_string(),
            outputs,
            r_min: None,
            error: None,
            hsv: Vec::new(),
            abscissa: Vec::new(),
            abscissa_bound: Vec::new(),
            decided: false,
            decided_by_bounds: false,
            reruns: Vec::new(),
            at_r_min: None,
            below_r_min: None,
            margins: Vec::new(),
            tols: Vec::new(),
            seconds: 0.0,
        }
    }
}

#[derive(Serialize)]
struct Point<'a> {
    task: &'a str,
    spec: &'a TaskSpec,
    model: &'a ModelKey<'a>,
    msr: &'a MsrConfig,
    margins: &'a [f64],
    pole_tols: &'a [f64],
    scan_all: bool,
}

/// What MSR is run for beyond the main setting: extra margins and tolerances, and whether
/// every order is scanned.
#[derive(Clone, Copy)]
pub struct Extra<'a> {
    pub margins: &'a [f64],
    pub pole_tols: &'a [f64],
    pub scan_all: bool,
}

/// MSR of one task on the minimal system.
pub fn run_task(
    lin: &LinearModel,
    min: &MinimalModel,
    name: &str,
    spec: &TaskSpec,
    cfg: &MsrConfig,
    extra: &Extra<'_>,
) -> Result<TaskResult> {
    let Extra {
        margins,
        pole_tols,
        scan_all,
    } = *extra;
    let start = Instant::now();
    let sys = task_system(lin, min, name, spec)?;
    let (n, m) = (sys.n(), sys.m());
    // One sweep for the main answer and every margin and tolerance: the FBR, the reduced
    // LQRs and the closed loops' spectra (and the rounding check's reruns) are computed once.
    let sweep = lti::MsrSweep::new(
        &sys,
        &msr_options(cfg, n, m, cfg.stability_margin, scan_all),
    );
    let run = |pole_tol: f64, margin: f64, all: bool| {
        sweep
            .as_ref()
            .map_err(Clone::clone)
            .and_then(|s| s.run(pole_tol, margin, all))
    };
    let main = run(cfg.pole_tol, cfg.stability_margin, scan_all);
    let mut res = TaskResult::new(name, sys.p());
    match main {
        Ok(r) => {
            let pair = |k: usize| r.check_at(k).map(|s| (s.abscissa, s.abscissa_bound));
            res.r_min = Some(r.r_min);
            res.decided = r.decided;
            res.decided_by_bounds = r.decided_by_bounds;
            res.reruns = r.rounding_reruns.clone();
            res.at_r_min = pair(r.r_min);
            res.below_r_min = r.r_min.checked_sub(1).and_then(pair);
            res.abscissa_bound = r
                .checks
                .iter()
                .map(|(k, s)| (*k, s.map_or(f64::NAN, |s| s.abscissa_bound)))
                .collect();
            res.hsv = r.hsv;
            res.abscissa = r.abscissa;
        }
        Err(e) => res.error = Some(e.to_string()),
    }
    for &mg in margins {
        res.margins
            .push(Criterion::of(mg, &run(cfg.pole_tol, mg, false)));
    }
    for &tol in pole_tols {
        res.tols.push(Criterion::of(tol, &run(tol, 0.0, false)));
    }
    res.seconds = start.elapsed().as_secs_f64();
    Ok(res)
}

/// One sweep, so one stage (see [`super::stage`]); none when the robot is not installed, since
/// `run` then sweeps nothing.
pub fn stages(cfg: &Config, study: &super::Source) -> Result<Vec<super::Stage>> {
    if !study.resolve(&cfg.model.urdf).exists() {
        return Ok(Vec::new());
    }
    Ok(vec![super::Stage::first("tasks")])
}

pub fn run(ctx: &mut StudyContext, cfg: &Config) -> Result<()> {
    let urdf = ctx.resolve(&cfg.model.urdf);
    if !urdf.exists() {
        if let Some(hint) = &cfg.model.missing_hint {
            eprintln!(
                "{}: skipped: {} is not installed ({hint})",
                ctx.name(),
                urdf.display()
            );
            ctx.claim(
                Claim::new(
                    "tmsr_urdf_available",
                    "TMSR",
                    "the robot's URDF is installed",
                    "-",
                    format!("missing: {}", urdf.display()),
                    Verdict::NotRun,
                )
                .kind(ClaimKind::Check),
            );
            return Ok(());
        }
        bail!("{}: URDF {} not found", ctx.name(), urdf.display());
    }
    let build = Instant::now();
    let loaded = load_model(&urdf, &cfg.model, &cfg.linearize)?;
    let (robot, lin, min) = (&loaded.robot, &loaded.lin, &loaded.min);
    let build_seconds = build.elapsed().as_secs_f64();
    // Fig. 2a: the model standing, side and front. The tmsr kind simulates nothing, so the
    // soles are the simulator's default rectangle (the one tmsr_sim uses for this robot).
    let sole = super::sim_pictures::sole_of(&crate::humanoid::sim::ContactSettings::default());
    let fig2a = super::sim_pictures::standing_strip(
        robot,
        &sole,
        &format!("Fig. 2a: {} in its standing pose", robot.model.name),
    );
    ctx.write_svg("fig2a_model.svg", &fig2a.svg)?;
    ctx.caption(
        "fig2a_model.svg",
        "The robot in the study's standing pose, side and front, with its CoM and ground point \
         between the feet; the paper's Fig. 2a draws its 34-DOF model.",
    );

    let order: Vec<String> = if cfg.report.task_order.is_empty() {
        cfg.tasks.keys().cloned().collect()
    } else {
        for t in &cfg.report.task_order {
            if !cfg.tasks.contains_key(t) {
                bail!("task_order names '{t}', which is not a [tasks.{t}] table");
            }
        }
        cfg.report.task_order.clone()
    };
    let points: Vec<Point> = order
        .iter()
        .map(|t| Point {
            task: t,
            spec: &cfg.tasks[t],
            model: &loaded.key,
            msr: &cfg.msr,
            margins: &cfg.sweep.stability_margins,
            pole_tols: &cfg.sweep.pole_tols,
            scan_all: cfg.sweep.scan_all,
        })
        .collect();
    let results: Vec<TaskResult> = ctx.sweep("tasks", &points, |p| {
        let extra = Extra {
            margins: p.margins,
            pole_tols: p.pole_tols,
            scan_all: p.scan_all,
        };
        run_task(lin, min, p.task, p.spec, p.msr, &extra)
    })?;

    // Open-loop poles of the minimal system (same for every task).
    let poles = lti::eig_bounded(min.a.as_ref())?;
    let counts = lti::pole_counts(&poles, cfg.report.pole_tol);
    let n_full = lin.a.nrows();
    let n_min = min.n();

    write_table1(ctx, cfg, &results, counts, n_full, n_min)?;
    write_pole_outputs(ctx, &poles, cfg.report.pole_tol)?;
    write_minimal_hsv(ctx, min, &poles, cfg.report.pole_tol)?;
    write_task_figures(ctx, &results, cfg)?;

    write_criterion_tables(ctx, cfg, &results)?;

    ctx.summary(
        "model",
        serde_json::json!({
            "urdf": urdf.display().to_string(),
            "nv": lin.nv, "na": lin.na, "n_full": n_full, "n_minimal": n_min,
            "mass_kg": robot.model.mass(),
            "com_m": lin.com,
            "equilibrium_residual": lin.equilibrium_residual,
            "build_seconds": build_seconds,
            "poles": {"unstable": counts.unstable, "stable": counts.stable, "marginal": counts.marginal, "undecided": counts.undecided},
        }),
    );
    ctx.summary(
        "tasks",
        serde_json::to_value(
            results
                .iter()
                .map(|r| {
                    serde_json::json!({"task": r.task, "outputs": r.outputs, "r_min": r.r_min,
                    "decided": r.decided, "decided_by_bounds": r.decided_by_bounds,
                    "rounding_reruns": r.reruns, "at_r_min": r.at_r_min, "below_r_min": r.below_r_min,
                    "error": r.error, "margins": r.margins, "pole_tols": r.tols,
                    "seconds": r.seconds})
                })
                .collect::<Vec<_>>(),
        )?,
    );
    add_claims(ctx, cfg, &results, n_min, counts);
    for r in &results {
        if let Some(e) = &r.error {
            eprintln!("{}: task {}: {e}", ctx.name(), r.task);
        }
    }
    Ok(())
}

/// `table1.csv`: Table I.
fn write_table1(
    ctx: &mut StudyContext,
    cfg: &Config,
    results: &[TaskResult],
    counts: lti::PoleCounts,
    n_full: usize,
    n_min: usize,
) -> Result<()> {
    let none_or = |v: Option<f64>| v.map_or(Cell::from("none"), Cell::from);
    let rows: Vec<Table1Row> = results
        .iter()
        .map(|r| Table1Row {
            task: r.task.clone(),
            outputs: r.outputs,
            n_full,
            n_minimal: n_min,
            unstable: counts.unstable,
            stable: counts.stable,
            marginal: counts.marginal,
            undecided: counts.undecided,
            r_min: r.r_min.map_or(Cell::from("none"), Cell::from),
            paper_r_min: cfg
                .paper
                .as_ref()
                .and_then(|p| p.r_min.get(&r.task))
                .map_or(Cell::from("none"), |k| Cell::from(*k)),
            abscissa_r_min_per_s: none_or(r.at_r_min.map(|v| v.0)),
            abscissa_r_min_bound_per_s: none_or(r.at_r_min.map(|v| v.1)),
            abscissa_below_per_s: none_or(r.below_r_min.map(|v| v.0)),
            abscissa_below_bound_per_s: none_or(r.below_r_min.map(|v| v.1)),
            decided: is_decided(r),
            decided_by_bounds: r.r_min.is_some() && r.decided_by_bounds,
            r_min_reruns: reruns_cell(&r.reruns),
        })
        .collect();
    ctx.write_table("table1.csv", &rows)
}

/// r_min against the margin and the pole tolerance, and the strict `Re <= 0` reading.
fn write_criterion_tables(
    ctx: &mut StudyContext,
    cfg: &Config,
    results: &[TaskResult],
) -> Result<()> {
    let criterion_rows = |list: CriterionList| -> Vec<CriterionRow> {
        results
            .iter()
            .flat_map(|r| {
                list(r).iter().map(|c| CriterionRow {
                    task: r.task.clone(),
                    value: c.value,
                    r_min: c.r_min.map_or(Cell::from("none"), Cell::from),
                    decided: c.settled(),
                    r_min_reruns: reruns_cell(&c.reruns),
                })
            })
            .collect()
    };
    let by_margin: Vec<MarginRow> = criterion_rows(margins_of)
        .into_iter()
        .map(MarginRow::from)
        .collect();
    ctx.write_table("r_min_vs_margin.csv", &by_margin)?;
    let by_tol: Vec<PoleTolRow> = criterion_rows(tols_of)
        .into_iter()
        .map(PoleTolRow::from)
        .collect();
    ctx.write_table("r_min_vs_pole_tol.csv", &by_tol)?;

    // MATLAB-style strict test `Re > 0` (no tolerance) read off the same scan: undamped
    // closed-loop modes sit at Re = +-1e-13 by rounding, so this order depends on the sign of
    // rounding errors; it shows how fragile a zero-tolerance criterion is.
    let strict_rows: Vec<StrictRow> = results
        .iter()
        .map(|r| StrictRow {
            task: r.task.clone(),
            r_min_pole_tol: r.r_min.map_or(Cell::from("none"), Cell::from),
            r_min_strict_re_le_0: if cfg.sweep.scan_all {
                r.abscissa
                    .iter()
                    .find(|(_, a)| *a <= 0.0)
                    .map_or(Cell::from("none"), |(k, _)| Cell::from(*k))
            } else {
                Cell::from("not scanned")
            },
        })
        .collect();
    ctx.write_table("r_min_strict.csv", &strict_rows)
}

fn class(p: &lti::Pole, tol: f64) -> &'static str {
    match p.class(tol) {
        lti::PoleClass::Unstable => "unstable",
        lti::PoleClass::Stable => "stable",
        lti::PoleClass::Marginal => "marginal",
        lti::PoleClass::Undecided => "undecided",
    }
}

fn write_pole_outputs(ctx: &mut StudyContext, poles: &[lti::Pole], tol: f64) -> Result<()> {
    let rows: Vec<PoleRow> = poles
        .iter()
        .map(|p| PoleRow {
            re_per_s: p.value.re,
            im_rad_per_s: p.value.im,
            error_bound_per_s: p.bound,
            condition: p.cond,
            multiplicity: p.multiplicity,
            class: class(p, tol).to_string(),
        })
        .collect();
    ctx.write_table("poles_minimal.csv", &rows)?;
    let mut panel = Panel::new("Poles of the minimal system", "Re (1/s)", "Im (rad/s)");
    for (i, c) in ["unstable", "stable", "marginal", "undecided"]
        .iter()
        .enumerate()
    {
        let members: Vec<&lti::Pole> = poles.iter().filter(|p| class(p, tol) == *c).collect();
        // Count eigenvalues, as Table I does: a merged defective ring is one point but
        // `multiplicity` poles.
        let count: usize = members.iter().map(|p| p.multiplicity).sum();
        let pts = members.iter().map(|p| (p.value.re, p.value.im)).collect();
        panel = panel.series(Series::points(format!("{c} ({count})"), pts).color(i));
    }
    ctx.caption(
        "poles_minimal.svg",
        "Poles of the minimal realisation in the complex plane, by class (count in the legend). \
         The paper gives no pole plot; Table I gives 14 unstable, 14 stable and 16 marginal poles \
         for its robot.",
    );
    ctx.write_figure("poles_minimal.svg", &Figure::single(panel))
}

/// Fig. 2b: HSVs of the minimal system with all states as outputs; the unstable and marginal
/// modes have infinite HSVs (as MATLAB's `hsvd`), drawn above the finite ones.
fn write_minimal_hsv(
    ctx: &mut StudyContext,
    min: &MinimalModel,
    poles: &[lti::Pole],
    tol: f64,
) -> Result<()> {
    let n = min.n();
    let sys = StateSpace::new(min.a.clone(), min.b.clone(), Mat::identity(n, n))?;
    let slowest_stable = poles
        .iter()
        .filter(|p| p.class(tol) == lti::PoleClass::Stable)
        .map(|p| -p.value.re)
        .fold(f64::INFINITY, f64::min);
    let finite: Vec<f64> = if slowest_stable.is_finite() {
        let s = lti::stable_part(&sys, 0.5 * slowest_stable)?;
        lti::hsvd(&s)?
    } else {
        Vec::new()
    };
    let n_inf = n - finite.len();
    let rows: Vec<HsvRow> = (0..n_inf)
        .map(|_| f64::INFINITY)
        .chain(finite.iter().copied())
        .enumerate()
        .map(|(i, hsv)| HsvRow { index: i + 1, hsv })
        .collect();
    ctx.write_table("hsv_minimal.csv", &rows)?;
    let top = finite.iter().copied().fold(1.0, f64::max) * 10.0;
    let inf_pts: Vec<(f64, f64)> = (0..n_inf).map(|i| ((i + 1) as f64, top)).collect();
    let fin_pts: Vec<(f64, f64)> = finite
        .iter()
        .enumerate()
        .filter(|(_, h)| **h > 0.0)
        .map(|(i, h)| ((n_inf + i + 1) as f64, *h))
        .collect();
    let panel = Panel::new(
        format!("Fig. 2b: HSVs of the minimal system ({n} states, C = I)"),
        "index",
        "Hankel singular value",
    )
    .y_scale(Scale::Log10)
    .integer_x()
    .series(Series::points(
        format!("infinite: unstable + marginal modes ({n_inf}), drawn at the top"),
        inf_pts,
    ))
    .series(Series::line_points(
        format!("stable part ({})", finite.len()),
        fin_pts,
    ));
    ctx.caption(
        "fig2b_hsv_minimal.svg",
        &format!(
            "Hankel singular values of the {n}-state minimal system with all states as outputs; \
             the {n_inf} infinite ones (unstable and marginal modes) are drawn at the top. The \
             paper's Fig. 2b shows the same plot for its 44-state system."
        ),
    );
    ctx.write_figure("fig2b_hsv_minimal.svg", &Figure::single(panel))
}

fn write_task_figures(ctx: &mut StudyContext, results: &[TaskResult], cfg: &Config) -> Result<()> {
    let mut rows = Vec::new();
    let mut panel = Panel::new(
        "Fig. 3: normalised HSVs of each task's stabilised system",
        "index",
        "HSV / max HSV",
    )
    .y_scale(Scale::Log10)
    .integer_x();
    for (i, r) in results.iter().enumerate() {
        let h0 = r.hsv.first().copied().unwrap_or(1.0);
        let pts: Vec<(f64, f64)> = r
            .hsv
            .iter()
            .enumerate()
            .filter(|(_, h)| **h > 0.0)
            .map(|(k, h)| ((k + 1) as f64, h / h0))
            .collect();
        for (k, h) in r.hsv.iter().enumerate() {
            rows.push(TaskHsvRow {
                task: r.task.clone(),
                index: k + 1,
                hsv: *h,
                hsv_normalised: h / h0,
            });
        }
        panel = panel.series(Series::line(r.task.clone(), pts).color(i));
    }
    // One marker per distinct r_min, naming every task that has it (labels would overlap).
    let mut by_r: BTreeMap<usize, Vec<&str>> = BTreeMap::new();
    for r in results {
        if let Some(k) = r.r_min {
            by_r.entry(k).or_default().push(&r.task);
        }
    }
    for (k, names) in by_r {
        panel = panel.vline(k as f64, format!("r_min = {k} ({})", names.join(", ")));
    }
    // The paper's orders (Table I), one line per distinct value as for ours.
    let mut paper_by_r: BTreeMap<usize, Vec<&str>> = BTreeMap::new();
    for (task, r) in cfg.paper.iter().flat_map(|p| &p.r_min) {
        paper_by_r.entry(*r).or_default().push(task);
    }
    for (k, names) in &paper_by_r {
        panel = panel.paper_vline(*k as f64, format!("paper {k} ({})", names.join(", ")));
    }
    ctx.write_table("hsv_stabilised.csv", &rows)?;
    ctx.caption(
        "fig3_hsv_tasks.svg",
        &if paper_by_r.is_empty() {
            "Normalised HSVs of each task's stabilised system, with our r_min per task (grey). \
             The paper's Fig. 3 shows these curves for its robot."
                .to_string()
        } else {
            format!(
                "Normalised HSVs of each task's stabilised system, with our r_min per task (grey) \
                 and the paper's (black). The paper's Fig. 3 shows these curves with r_min {}.",
                cfg.paper
                    .iter()
                    .flat_map(|p| p
                        .order
                        .iter()
                        .map(|t| format!("{t} {}", p.r_min.get(t).copied().unwrap_or(0))))
                    .collect::<Vec<_>>()
                    .join(", ")
            )
        },
    );
    ctx.write_figure("fig3_hsv_tasks.svg", &Figure::single(panel))?;

    let mut rows = Vec::new();
    let mut panel = Panel::new(
        "Spectral abscissa of A - B Kr Tr against the reduced order",
        "reduced order r",
        "max Re eig (1/s)",
    )
    .integer_x()
    .y_scale(Scale::symlog_below(
        results
            .iter()
            .flat_map(|r| r.abscissa.iter().map(|(_, a)| *a))
            .chain([cfg.msr.pole_tol]),
    ))
    .hline(
        cfg.msr.pole_tol,
        format!("pole_tol = {:e}", cfg.msr.pole_tol),
    )
    .hline(0.0, "0 (the paper's criterion)");
    for (i, r) in results.iter().enumerate() {
        for (k, a) in &r.abscissa {
            let bound = r
                .abscissa_bound
                .iter()
                .find(|(j, _)| j == k)
                .map_or(f64::NAN, |(_, b)| *b);
            rows.push(AbscissaRow {
                task: r.task.clone(),
                r: *k,
                abscissa_per_s: *a,
                abscissa_bound_per_s: bound,
            });
        }
        let pts = r
            .abscissa
            .iter()
            .filter(|(_, a)| a.is_finite())
            .map(|(k, a)| (*k as f64, *a))
            .collect();
        panel = panel.series(Series::line_points(r.task.clone(), pts).color(i));
    }
    ctx.write_table("abscissa_vs_r.csv", &rows)?;
    ctx.caption(
        "abscissa_vs_r.svg",
        "The largest real part of the closed-loop poles against the reduced order, per task, on \
         a symmetric-log axis whose linear band lies below every value, so that abscissae of \
         +-1e-13 stand apart from 0 and from each other. The paper has no such figure: it reads \
         r_min as the first order with no pole right of 0.",
    );
    ctx.write_figure("abscissa_vs_r.svg", &Figure::single(panel))
}

/// The smallest value in one of a task's criterion lists (`margins` or `tols`) under which
/// every task's r_min is decided (None when none is).
fn deciding(results: &[TaskResult], list: CriterionList) -> Option<f64> {
    let mut values: Vec<f64> = results
        .iter()
        .flat_map(|r| list(r).iter().map(|c| c.value))
        .collect();
    values.sort_by(f64::total_cmp);
    values.dedup();
    values.into_iter().find(|m| {
        results
            .iter()
            .all(|r| list(r).iter().any(|c| c.value == *m && c.settled()))
    })
}

fn margins_of(r: &TaskResult) -> &[Criterion] {
    &r.margins
}
fn tols_of(r: &TaskResult) -> &[Criterion] {
    &r.tols
}

/// Our r_min as the claims show it: the number when decided, otherwise "undecided" with the
/// r_min of the smallest pole tolerance (else stability margin) that decides this task.
fn shown_r_min(r: &TaskResult, tol: f64) -> String {
    match undecided_r_min(r) {
        None => r.r_min.map_or("none".to_string(), |k| k.to_string()),
        Some((why, alt)) => format!("undecided at pole_tol = {} ({why}); {alt}", sci(tol)),
    }
}

/// The same answer in a list of tasks (the tolerance named once for the whole list): the
/// number when decided, else `undecided (why; what decides it)`.
fn shown_r_min_short(r: &TaskResult) -> String {
    match undecided_r_min(r) {
        None => r.r_min.map_or("none".to_string(), |k| k.to_string()),
        Some((why, alt)) => format!("undecided ({why}; {alt})"),
    }
}

/// For an r_min that is found but not decided: why not, and which configured pole_tol or
/// stability margin decides it (the smallest that does).
fn undecided_r_min(r: &TaskResult) -> Option<(String, String)> {
    let smallest = |list: &[Criterion]| {
        list.iter()
            .filter(|c| c.settled())
            .min_by(|x, y| x.value.total_cmp(&y.value))
            .map(|c| (c.value, c.r_min.unwrap_or(0)))
    };
    let k = r.r_min.filter(|_| !r.decided)?;
    let alt = if let Some((t, rm)) = smallest(&r.tols) {
        format!("r_min = {rm} at pole_tol = {} (decided)", sci(t))
    } else if let Some((m, rm)) = smallest(&r.margins) {
        format!("r_min = {rm} at stability margin {} (decided)", sci(m))
    } else {
        "no configured pole_tol or margin decides it".to_string()
    };
    let why = if r.decided_by_bounds {
        format!(
            "its bounds prove {k}, but reruns on rounding-level perturbations of A give {} \
             ('?': not decided by the rerun's own bounds)",
            reruns_cell(&r.reruns)
        )
    } else {
        format!("rounding picks {k}")
    };
    Some((why, alt))
}

/// Why an r_min that the eigenvalue bounds did not decide is undecided at `tol`: the orders
/// below it whose rightmost closed-loop pole has an error disc containing the tolerance, and
/// what the configured tolerances above those bounds decide. None for a decided answer, and
/// for one the rounding check moved (its "ours" says how).
fn undecided_why(r: &TaskResult, tol: f64) -> Option<String> {
    let k = r.r_min.filter(|_| !r.decided && !r.decided_by_bounds)?;
    let bound = |o: usize| {
        r.abscissa_bound
            .iter()
            .find(|(q, _)| *q == o)
            .map_or(f64::NAN, |(_, b)| *b)
    };
    let below: Vec<(usize, f64, f64)> = r
        .abscissa
        .iter()
        .filter(|(o, a)| *o < k && !a.is_nan())
        .map(|&(o, a)| (o, a, bound(o)))
        .collect();
    let straddling: Vec<(usize, f64, f64)> = below
        .iter()
        .copied()
        .filter(|&(_, a, b)| a - b <= tol && a + b > tol)
        .collect();
    let Some(&(first, _, _)) = straddling.first() else {
        return Some(format!(
            "At pole_tol = {}, some order tried below {k} has a pole whose error disc contains \
             the tolerance, though not its rightmost pole (abscissa_vs_r.csv gives the \
             rightmost only).",
            sci(tol)
        ));
    };
    let last = straddling[straddling.len() - 1].0;
    let orders = if straddling.len() == below.len() && last - first + 1 == straddling.len() {
        format!("every order tried below {k} ({first}-{last}) has")
    } else {
        format!(
            "{} of the {} orders tried below {k} ({}) {}",
            straddling.len(),
            below.len(),
            straddling
                .iter()
                .map(|(o, _, _)| o.to_string())
                .collect::<Vec<_>>()
                .join(", "),
            if straddling.len() == 1 { "has" } else { "have" }
        )
    };
    let fold = |f: fn(f64, f64) -> f64, init: f64, g: fn(&(usize, f64, f64)) -> f64| {
        straddling.iter().map(g).fold(init, f)
    };
    let far = fold(f64::max, 0.0, |x| x.1.abs());
    let (b_lo, b_hi) = (
        fold(f64::min, f64::INFINITY, |x| x.2),
        fold(f64::max, 0.0, |x| x.2),
    );
    let bounds = if format!("{b_lo:.1e}") == format!("{b_hi:.1e}") {
        format!("{b_hi:.1e}")
    } else {
        format!("{b_lo:.1e} to {b_hi:.1e}")
    };
    let at_k = r
        .abscissa
        .iter()
        .find(|(o, _)| *o == k)
        .map_or(String::new(), |(_, a)| {
            format!(" (its rightmost at {a:.2e} 1/s)")
        });
    // What the configured tolerances above every one of those bounds decide.
    let mut above: Vec<&Criterion> = r.tols.iter().filter(|c| c.value > b_hi).collect();
    above.sort_by(|x, y| x.value.total_cmp(&y.value));
    let decides = match above.as_slice() {
        [] => "No configured pole_tol lies above those bounds (r_min_vs_pole_tol.csv).".to_string(),
        [one, ..] if above.iter().all(|c| c.settled() && c.r_min == one.r_min) => format!(
            "Every configured pole_tol above those bounds ({} to {}) decides r_min = {} \
             (r_min_vs_pole_tol.csv).",
            sci(one.value),
            sci(above[above.len() - 1].value),
            one.r_min.unwrap_or(0)
        ),
        _ => format!(
            "Above those bounds the configured pole_tols give {} ('?': not decided; \
             r_min_vs_pole_tol.csv).",
            above
                .iter()
                .map(|c| format!(
                    "{}{} at {}",
                    c.r_min.map_or("none".to_string(), |k| k.to_string()),
                    if c.settled() { "" } else { "?" },
                    sci(c.value)
                ))
                .collect::<Vec<_>>()
                .join(", ")
        ),
    };
    // Below the tolerance no other pole of those orders can lie wholly right of it either.
    let neither = if far < tol {
        "so those orders are neither proven stable nor proven unstable"
    } else {
        "so the bounds do not prove those orders stable"
    };
    Some(format!(
        "At pole_tol = {}, {orders} a rightmost closed-loop pole within {far:.1e} 1/s of \
         the imaginary axis whose error disc (radius {bounds} 1/s) contains the tolerance: the \
         bounds cannot place it on either side, {neither}, and {k} is only the first order \
         whose poles lie wholly left of the tolerance{at_k}. Which side such a pole falls on \
         is rounding's call. {decides}",
        sci(tol)
    ))
}

fn add_claims(
    ctx: &mut StudyContext,
    cfg: &Config,
    results: &[TaskResult],
    n_min: usize,
    counts: lti::PoleCounts,
) {
    let tol = cfg.msr.pole_tol;
    add_findings(ctx, results, tol);
    let by_name: BTreeMap<&str, &TaskResult> =
        results.iter().map(|r| (r.task.as_str(), r)).collect();
    if let Some(com) = by_name.get("com") {
        ctx.claim(
            Claim::new(
                "tmsr_rmin_com_is_unstable_count",
                "TMSR",
                "r_min of the balancing (CoM) task equals the number of unstable poles",
                "r_min(com) = #unstable (14 on the paper's robot)",
                format!(
                    "r_min(com) = {}, #unstable = {}",
                    shown_r_min(com, tol),
                    counts.unstable
                ),
                if is_decided(com) && counts.undecided == 0 {
                    Verdict::from_bool(com.r_min == Some(counts.unstable))
                } else {
                    Verdict::Undecided
                },
            )
            .table("table1.csv")
            .figure("fig3_hsv_tasks.svg")
            // The paper's statement on its robot; on another robot, a check of ours.
            .kind(if cfg.paper.is_some() {
                ClaimKind::Paper
            } else {
                ClaimKind::Check
            }),
        );
    }
    if let Some(paper) = &cfg.paper {
        add_paper_claims(ctx, paper, &by_name, n_min, counts, tol);
    }
    // Each claim on an undecided r_min says why it is undecided.
    let whys: BTreeMap<&str, String> = results
        .iter()
        .filter_map(|r| Some((r.task.as_str(), undecided_why(r, tol)?)))
        .collect();
    for (task, why) in &whys {
        ctx.explain(&format!("tmsr_rmin_{task}"), why);
        if *task == "com" {
            ctx.explain("tmsr_rmin_com_is_unstable_count", why);
        }
    }
    if let Some(paper) = &cfg.paper {
        let undecided: Vec<&str> = paper
            .order
            .iter()
            .map(String::as_str)
            .filter(|t| whys.contains_key(t))
            .collect();
        if !undecided.is_empty() {
            let deciding = deciding(results, tols_of).map_or(
                "No configured pole_tol decides every task.".to_string(),
                |t| {
                    format!(
                        "At pole_tol = {}, the smallest configured one that decides every task: \
                         {}.",
                        sci(t),
                        paper
                            .order
                            .iter()
                            .map(|task| format!(
                                "{task} {}",
                                by_name
                                    .get(task.as_str())
                                    .and_then(|r| r.tols.iter().find(|c| c.value == t))
                                    .and_then(|c| c.r_min)
                                    .map_or("none".to_string(), |k| k.to_string())
                            ))
                            .collect::<Vec<_>>()
                            .join(", ")
                    )
                },
            );
            ctx.explain(
                "tmsr_rmin_grows_with_task",
                &format!(
                    "At pole_tol = {}, {} {} undecided: orders below the r_min rounding picks \
                     keep a rightmost pole whose error disc contains the tolerance (each task's \
                     own claim gives the orders and bounds). {deciding}",
                    sci(tol),
                    undecided.join(", "),
                    if undecided.len() == 1 { "is" } else { "are" }
                ),
            );
        }
    }
}

/// An r_min that rounding cannot move.
fn is_decided(r: &TaskResult) -> bool {
    r.r_min.is_some() && r.decided
}

/// The study's own statements: which tolerance and margin decide every task, and there what.
fn add_findings(ctx: &mut StudyContext, results: &[TaskResult], tol: f64) {
    let decided = is_decided;
    let (dm, dt) = (deciding(results, margins_of), deciding(results, tols_of));
    ctx.summary("smallest_deciding_margin_per_s", serde_json::json!(dm));
    ctx.summary("smallest_deciding_pole_tol_per_s", serde_json::json!(dt));
    let at = |v: f64, list: CriterionList| {
        results
            .iter()
            .map(|r| {
                let k = list(r).iter().find(|c| c.value == v).and_then(|c| c.r_min);
                format!("{} {}", r.task, k.map_or("none".into(), |k| k.to_string()))
            })
            .collect::<Vec<_>>()
            .join(", ")
    };
    let undecided = |by_bounds: bool| -> Vec<&str> {
        results
            .iter()
            .filter(|r| !decided(r) && r.r_min.is_some() && r.decided_by_bounds == by_bounds)
            .map(|r| r.task.as_str())
            .collect()
    };
    let (straddling, moved) = (undecided(false), undecided(true));
    let unanswered: Vec<&str> = results
        .iter()
        .filter(|r| r.r_min.is_none())
        .map(|r| r.task.as_str())
        .collect();
    let mut findings = vec![
        if straddling.is_empty() && moved.is_empty() && unanswered.is_empty() {
            format!(
                "Every task's r_min is decided at MSR's pole_tol = {}.",
                sci(tol)
            )
        } else {
            let mut why = Vec::new();
            if !straddling.is_empty() {
                why.push(format!(
                    "{} (a closed-loop pole's error bound straddles the tolerance)",
                    straddling.join(", ")
                ));
            }
            if !moved.is_empty() {
                why.push(format!(
                    "{} (proven by its bounds, but reruns on rounding-level perturbations of A \
                 do not all prove the same r_min)",
                    moved.join(", ")
                ));
            }
            if !unanswered.is_empty() {
                why.push(format!("{} (no order stabilises)", unanswered.join(", ")));
            }
            format!(
                "At MSR's pole_tol = {} rounding decides r_min of: {}.",
                sci(tol),
                why.join("; ")
            )
        },
    ];
    findings.push(match dt {
        Some(t) => format!(
            "Smallest configured pole_tol that decides every task: {} (r_min: {}).",
            sci(t),
            at(t, tols_of)
        ),
        None => "No configured pole_tol decides every task.".to_string(),
    });
    findings.push(match dm {
        Some(m) => format!(
            "Smallest configured stability margin that decides every task: {} (r_min: {}).",
            sci(m),
            at(m, margins_of)
        ),
        None => "No configured stability margin decides every task.".to_string(),
    });
    ctx.summary("findings", serde_json::json!(findings));
}

/// The claims of Table I and the text around it, against `[paper]`.
fn add_paper_claims(
    ctx: &mut StudyContext,
    paper: &PaperConfig,
    by_name: &BTreeMap<&str, &TaskResult>,
    n_min: usize,
    counts: lti::PoleCounts,
    tol: f64,
) {
    let decided = is_decided;
    ctx.claim(
        Claim::new(
            "tmsr_minimal_order",
            "TMSR",
            "the minimal realisation of the 34-DOF robot with 12 foot constraints has 44 states",
            paper.n_minimal,
            n_min,
            Verdict::from_bool(n_min == paper.n_minimal),
        )
        .table("poles_minimal.csv")
        .figure("fig2b_hsv_minimal.svg"),
    );
    ctx.claim(
        Claim::new(
            "tmsr_pole_split",
            "TMSR",
            "poles of the minimal system: unstable / stable / marginal",
            format!("{} / {} / {}", paper.unstable, paper.stable, paper.marginal),
            format!(
                "{} / {} / {}{}",
                counts.unstable,
                counts.stable,
                counts.marginal,
                if counts.undecided > 0 {
                    format!(" (+ {} undecided)", counts.undecided)
                } else {
                    String::new()
                }
            ),
            if counts.undecided > 0 {
                Verdict::Undecided
            } else {
                Verdict::from_bool(
                    (counts.unstable, counts.stable, counts.marginal)
                        == (paper.unstable, paper.stable, paper.marginal),
                )
            },
        )
        .table("poles_minimal.csv")
        .figure("fig2b_hsv_minimal.svg"),
    );
    for (task, &pv) in &paper.r_min {
        let res = by_name.get(task.as_str());
        ctx.claim(
            Claim::new(
                &format!("tmsr_rmin_{task}"),
                "TMSR",
                &format!("Table I: minimum stable reduced order of task '{task}'"),
                pv,
                res.map_or("not run".to_string(), |r| shown_r_min(r, tol)),
                match res {
                    None => Verdict::NotRun,
                    Some(r) if decided(r) => Verdict::from_bool(r.r_min == Some(pv)),
                    Some(_) => Verdict::Undecided,
                },
            )
            .table("table1.csv")
            .figure("fig3_hsv_tasks.svg"),
        );
    }
    let seq: Vec<Option<&&TaskResult>> = paper
        .order
        .iter()
        .map(|t| by_name.get(t.as_str()))
        .collect();
    let all_decided = seq.iter().all(|r| r.is_some_and(|r| decided(r)));
    let values: Vec<Option<usize>> = seq.iter().map(|r| r.and_then(|r| r.r_min)).collect();
    let increasing = values.iter().all(Option::is_some) && values.windows(2).all(|w| w[0] < w[1]);
    ctx.claim(
        Claim::new(
            "tmsr_rmin_grows_with_task",
            "TMSR",
            &format!("r_min grows strictly along {}", paper.order.join(" < ")),
            paper
                .order
                .iter()
                .map(|t| paper.r_min.get(t).map_or("?".into(), |v| v.to_string()))
                .collect::<Vec<_>>()
                .join(" < "),
            format!(
                "at pole_tol = {}: {}",
                sci(tol),
                paper
                    .order
                    .iter()
                    .zip(&seq)
                    .map(|(t, r)| format!(
                        "{t} {}",
                        r.map_or("not run".to_string(), |r| shown_r_min_short(r))
                    ))
                    .collect::<Vec<_>>()
                    .join(", ")
            ),
            if all_decided {
                Verdict::from_bool(increasing)
            } else {
                Verdict::Undecided
            },
        )
        .table("table1.csv")
        .figure("fig3_hsv_tasks.svg"),
    );
}

/// `table1.csv`: Table I, one row per task. "none" where a task has no answer. Wall times
/// are in `summary.json` (`tasks[].seconds`), so the table is the same bytes on every run.
#[derive(Serialize, Deserialize)]
struct Table1Row {
    task: String,
    outputs: usize,
    n_full: usize,
    n_minimal: usize,
    unstable: usize,
    stable: usize,
    marginal: usize,
    undecided: usize,
    r_min: Cell,
    paper_r_min: Cell,
    abscissa_r_min_per_s: Cell,
    abscissa_r_min_bound_per_s: Cell,
    abscissa_below_per_s: Cell,
    abscissa_below_bound_per_s: Cell,
    decided: bool,
    /// The eigenvalue bounds of this run alone decided r_min.
    decided_by_bounds: bool,
    /// r_min of each rerun of the rounding check.
    r_min_reruns: String,
}

/// r_min under one criterion value (a margin or a pole tolerance).
struct CriterionRow {
    task: String,
    value: f64,
    r_min: Cell,
    decided: bool,
    r_min_reruns: String,
}

/// `r_min_vs_margin.csv`.
#[derive(Serialize, Deserialize)]
struct MarginRow {
    task: String,
    stability_margin_per_s: f64,
    r_min: Cell,
    decided: bool,
    r_min_reruns: String,
}

impl From<CriterionRow> for MarginRow {
    fn from(c: CriterionRow) -> Self {
        MarginRow {
            task: c.task,
            stability_margin_per_s: c.value,
            r_min: c.r_min,
            decided: c.decided,
            r_min_reruns: c.r_min_reruns,
        }
    }
}

/// `r_min_vs_pole_tol.csv`.
#[derive(Serialize, Deserialize)]
struct PoleTolRow {
    task: String,
    pole_tol_per_s: f64,
    r_min: Cell,
    decided: bool,
    r_min_reruns: String,
}

impl From<CriterionRow> for PoleTolRow {
    fn from(c: CriterionRow) -> Self {
        PoleTolRow {
            task: c.task,
            pole_tol_per_s: c.value,
            r_min: c.r_min,
            decided: c.decided,
            r_min_reruns: c.r_min_reruns,
        }
    }
}

/// `r_min_strict.csv`: r_min at the pole tolerance against MATLAB's strict `Re <= 0`.
#[derive(Serialize, Deserialize)]
struct StrictRow {
    task: String,
    r_min_pole_tol: Cell,
    r_min_strict_re_le_0: Cell,
}

/// `poles_minimal.csv`.
#[derive(Serialize, Deserialize)]
struct PoleRow {
    re_per_s: f64,
    im_rad_per_s: f64,
    error_bound_per_s: f64,
    condition: f64,
    multiplicity: usize,
    class: String,
}

/// `hsv_minimal.csv`.
#[derive(Serialize, Deserialize)]
struct HsvRow {
    index: usize,
    hsv: f64,
}

/// `hsv_stabilised.csv`.
#[derive(Serialize, Deserialize)]
struct TaskHsvRow {
    task: String,
    index: usize,
    hsv: f64,
    hsv_normalised: f64,
}

/// `abscissa_vs_r.csv`.
#[derive(Serialize, Deserialize)]
struct AbscissaRow {
    task: String,
    r: usize,
    abscissa_per_s: f64,
    abscissa_bound_per_s: f64,
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn an_undecided_r_min_is_explained_by_the_orders_whose_disc_holds_the_tolerance() {
        let criterion = |value, r_min, decided| Criterion {
            value,
            r_min: Some(r_min),
            decided,
            reruns: Vec::new(),
        };
        let mut r = TaskResult::new("com", 6);
        r.r_min = Some(17);
        // Orders 14-16 keep a pole at the origin to rounding, with bounds 1.2e-9-3.1e-9 above
        // the 1e-9 tolerance; 17 is stable.
        r.abscissa = vec![(14, 3.2e-13), (15, -7.1e-14), (16, 2.0e-14), (17, -5.1e-5)];
        r.abscissa_bound = vec![(14, 3.1e-9), (15, 1.2e-9), (16, 3.1e-9), (17, 3.1e-9)];
        r.tols = vec![
            criterion(1e-9, 17, false),
            criterion(1e-8, 14, true),
            criterion(1e-6, 14, true),
        ];
        assert_eq!(
            undecided_why(&r, 1e-9).unwrap(),
            "At pole_tol = 1e-9, every order tried below 17 (14-16) has a rightmost closed-loop \
             pole within 3.2e-13 1/s of the imaginary axis whose error disc (radius 1.2e-9 to \
             3.1e-9 1/s) contains the tolerance: the bounds cannot place it on either side, so \
             those orders are neither proven stable nor proven unstable, and 17 is only the \
             first order whose poles lie wholly left of the tolerance (its rightmost at \
             -5.10e-5 1/s). Which side such a pole falls on is rounding's call. Every \
             configured pole_tol above those bounds (1e-8 to 1e-6) decides r_min = 14 \
             (r_min_vs_pole_tol.csv)."
        );
        // An order proven unstable is not among them, and tolerances above the bounds that
        // disagree are listed.
        r.abscissa[1] = (15, 2e-3);
        r.tols[2] = criterion(1e-6, 15, false);
        let why = undecided_why(&r, 1e-9).unwrap();
        assert!(
            why.contains("2 of the 3 orders tried below 17 (14, 16) have a rightmost")
                && why.contains("radius 3.1e-9 1/s")
                && why.ends_with(
                    "Above those bounds the configured pole_tols give 14 at 1e-8, 15? at 1e-6 \
                     ('?': not decided; r_min_vs_pole_tol.csv)."
                ),
            "{why}"
        );
        // A straddling pole right of the tolerance: another pole could still prove the order
        // unstable, so the Why claims only that it is not proven stable.
        r.abscissa[0] = (14, 2e-9);
        let why = undecided_why(&r, 1e-9).unwrap();
        assert!(
            why.contains("within 2.0e-9 1/s")
                && why.contains("so the bounds do not prove those orders stable,"),
            "{why}"
        );
        // A decided answer, or one the rounding check moved, has no such Why.
        r.decided_by_bounds = true;
        assert_eq!(undecided_why(&r, 1e-9), None);
        r.decided = true;
        assert_eq!(undecided_why(&r, 1e-9), None);
    }

    #[test]
    fn the_reruns_cell_marks_what_a_rerun_did_not_decide() {
        let rerun = |r_min, decided| lti::Rerun { r_min, decided };
        assert_eq!(reruns_cell(&[]), "not run");
        assert_eq!(
            reruns_cell(&[rerun(Some(14), true), rerun(Some(15), true)]),
            "14 15"
        );
        assert_eq!(
            reruns_cell(&[rerun(Some(14), true), rerun(Some(14), false)]),
            "14 14?"
        );
        assert_eq!(reruns_cell(&[rerun(None, false)]), "none");
    }

    #[test]
    fn an_undecided_r_min_names_what_decides_it_in_both_forms() {
        let criterion = |value, r_min, decided| Criterion {
            value,
            r_min,
            decided,
            reruns: Vec::new(),
        };
        let mut r = TaskResult {
            r_min: Some(27),
            margins: vec![criterion(1e-6, Some(15), true)],
            // The smallest settled tolerance is the one named; an undecided one is skipped.
            tols: vec![
                criterion(3e-9, Some(20), false),
                criterion(1e-7, Some(14), true),
                criterion(1e-8, Some(14), true),
            ],
            ..TaskResult::new("com", 3)
        };
        assert_eq!(
            shown_r_min(&r, 1e-9),
            "undecided at pole_tol = 1e-9 (rounding picks 27); r_min = 14 at pole_tol = 1e-8 \
             (decided)"
        );
        assert_eq!(
            shown_r_min_short(&r),
            "undecided (rounding picks 27; r_min = 14 at pole_tol = 1e-8 (decided))"
        );
        r.tols.clear();
        assert_eq!(
            shown_r_min_short(&r),
            "undecided (rounding picks 27; r_min = 15 at stability margin 1e-6 (decided))"
        );
        r.margins.clear();
        assert_eq!(
            shown_r_min_short(&r),
            "undecided (rounding picks 27; no configured pole_tol or margin decides it)"
        );
        r.decided = true;
        assert_eq!(shown_r_min(&r, 1e-9), "27");
        assert_eq!(shown_r_min_short(&r), "27");
        r.r_min = None;
        assert_eq!(shown_r_min_short(&r), "none");
    }
}
