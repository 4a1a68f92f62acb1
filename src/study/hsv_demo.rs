//! `hsv_demo`: the engine's smallest real study. A chain of masses whose first mass sits on a
//! negative spring (an unstable, inverted-pendulum-like mode) is reduced by MSR for several task
//! outputs and FBR regularisations; the table gives `r_min`, the figure the normalised Hankel
//! singular values of the stabilised system.

use crate::linalg::Mat;
use crate::lti::{self, MsrOptions, StateSpace};
use crate::report::plot::{Figure, Panel, Scale, Series};
use crate::report::{Claim, ClaimKind, Verdict};
use anyhow::{Context, Result, bail};
use serde::{Deserialize, Serialize};

use super::StudyContext;

#[derive(Clone, Debug, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct Chain {
    /// Number of masses (states = 2 x masses).
    #[serde(deserialize_with = "super::config::value::count_in_usize::<_, 1, 200>")]
    pub masses: usize,
    /// Mass of each body [kg].
    #[serde(deserialize_with = "super::config::value::positive")]
    pub mass: f64,
    /// Stiffness between neighbours [N/m].
    #[serde(deserialize_with = "super::config::value::finite")]
    pub stiffness: f64,
    /// Stiffness of the first mass to the ground [N/m]; negative makes the chain unstable.
    #[serde(deserialize_with = "super::config::value::finite")]
    pub ground_stiffness: f64,
    /// Viscous damping between neighbours [N s/m].
    #[serde(deserialize_with = "super::config::value::finite_nonneg")]
    pub damping: f64,
    /// Indices (0-based) of the actuated masses.
    #[serde(deserialize_with = "super::config::value::nonempty")]
    pub actuated: Vec<usize>,
}

#[derive(Clone, Debug, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct Sweep {
    /// FBR Riccati regularisation `eps` values.
    #[serde(deserialize_with = "super::config::value::nonempty_nonneg")]
    pub regularizations: Vec<f64>,
    /// Task outputs: `first` (position and velocity of mass 0), `last` (of the last mass),
    /// `positions` (every position), `all_states` (C = I).
    #[serde(deserialize_with = "super::config::value::nonempty")]
    pub tasks: Vec<String>,
    /// Required decay rates: MSR stops at the first `r` whose closed loop has every pole with
    /// `Re < -margin` (0 is the paper's criterion, "no pole with positive real part").
    #[serde(
        default = "default_margins",
        deserialize_with = "super::config::value::nonempty_nonneg"
    )]
    pub stability_margins: Vec<f64>,
}

fn default_margins() -> Vec<f64> {
    vec![0.0]
}

#[derive(Clone, Debug, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct MsrSettings {
    /// MSR's pole tolerance (step 6).
    #[serde(
        default = "default_pole_tol",
        deserialize_with = "super::config::value::positive"
    )]
    pub pole_tol: f64,
    /// Regularisation whose HSVs the figure shows (the nearest swept value).
    #[serde(
        default = "default_reg",
        deserialize_with = "super::config::value::finite_nonneg"
    )]
    pub figure_regularization: f64,
}

impl Default for MsrSettings {
    fn default() -> Self {
        MsrSettings {
            pole_tol: default_pole_tol(),
            figure_regularization: default_reg(),
        }
    }
}

#[derive(Clone, Debug, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct Config {
    pub system: Chain,
    pub sweep: Sweep,
    #[serde(default)]
    pub msr: MsrSettings,
}

fn default_pole_tol() -> f64 {
    1e-9
}
fn default_reg() -> f64 {
    1e-8
}

const TASKS: [&str; 4] = ["first", "last", "positions", "all_states"];

impl Chain {
    /// `x = [positions; velocities]`, `M xdd + D xd + K x = F u`.
    pub fn system(&self, task: &str) -> Result<StateSpace> {
        let n = self.masses;
        if n == 0 || self.mass <= 0.0 {
            bail!("system: `masses` must be at least 1 and `mass` positive");
        }
        if let Some(&bad) = self.actuated.iter().find(|&&i| i >= n) {
            bail!(
                "system.actuated: mass index {bad} is out of range 0..{}",
                n - 1
            );
        }
        let mut k = Mat::zeros(n, n);
        let mut d = Mat::zeros(n, n);
        k[(0, 0)] += self.ground_stiffness;
        for i in 0..n.saturating_sub(1) {
            for (mat, v) in [(&mut k, self.stiffness), (&mut d, self.damping)] {
                mat[(i, i)] += v;
                mat[(i + 1, i + 1)] += v;
                mat[(i, i + 1)] -= v;
                mat[(i + 1, i)] -= v;
            }
        }
        let a = Mat::from_fn(2 * n, 2 * n, |i, j| match (i < n, j < n) {
            (true, false) => f64::from(u8::from(j - n == i)),
            (false, true) => -k[(i - n, j)] / self.mass,
            (false, false) => -d[(i - n, j - n)] / self.mass,
            (true, true) => 0.0,
        });
        let b = Mat::from_fn(2 * n, self.actuated.len(), |i, j| {
            if i >= n && self.actuated[j] == i - n {
                1.0 / self.mass
            } else {
                0.0
            }
        });
        let rows: Vec<usize> = match task {
            "first" => vec![0, n],
            "last" => vec![n - 1, 2 * n - 1],
            "positions" => (0..n).collect(),
            "all_states" => (0..2 * n).collect(),
            other => bail!(
                "sweep.tasks: unknown task `{other}`; expected one of {}",
                TASKS.join(", ")
            ),
        };
        let c = Mat::from_fn(rows.len(), 2 * n, |i, j| f64::from(u8::from(rows[i] == j)));
        Ok(StateSpace::new(a, b, c)?)
    }
}

#[derive(Clone, Debug, Serialize)]
struct Point {
    system: Chain,
    task: String,
    regularization: f64,
    stability_margin: f64,
    pole_tol: f64,
}

#[derive(Clone, Debug, Serialize, Deserialize)]
struct PointResult {
    n: usize,
    unstable: usize,
    stable: usize,
    marginal: usize,
    /// `None` when no order up to `n` meets the required margin.
    r_min: Option<usize>,
    hsv: Vec<f64>,
    closed_loop_abscissa: f64,
}

fn reduce(p: &Point) -> Result<PointResult> {
    let sys = p.system.system(&p.task)?;
    let opts = MsrOptions {
        pole_tol: p.pole_tol,
        fbr_regularization: p.regularization,
        stability_margin: p.stability_margin,
        // This study reports r_min, not whether rounding could move it.
        rounding_runs: 0,
        ..MsrOptions::default()
    };
    let r = match lti::msr(&sys, &opts) {
        Ok(r) => r,
        // A margin the full-order LQR cannot reach is a result, not a failure of the study.
        Err(lti::LtiError::MsrNotStabilised { n, best_abscissa }) => {
            let counts = sys.pole_counts(p.pole_tol)?;
            return Ok(PointResult {
                n,
                unstable: counts.unstable,
                stable: counts.stable,
                marginal: counts.marginal,
                r_min: None,
                hsv: Vec::new(),
                closed_loop_abscissa: best_abscissa,
            });
        }
        Err(e) => return Err(e).context("minimum stable reduction"),
    };
    Ok(PointResult {
        n: r.n,
        unstable: r.open_loop.unstable,
        stable: r.open_loop.stable,
        marginal: r.open_loop.marginal,
        r_min: Some(r.r_min),
        hsv: r.hsv,
        closed_loop_abscissa: lti::abscissa_of(&r.closed_loop_poles),
    })
}

/// One sweep, so one stage (see [`super::stage`]).
pub fn stages(_: &Config, _: &super::Source) -> Result<Vec<super::Stage>> {
    Ok(vec![super::Stage::first("msr")])
}

pub fn run(ctx: &mut StudyContext, cfg: &Config) -> Result<()> {
    let points = points(cfg)?;
    let results = ctx.sweep("msr", &points, reduce)?;
    let rows: Vec<MsrRow> = points
        .iter()
        .zip(&results)
        .map(|(p, r)| MsrRow {
            task: p.task.clone(),
            regularization: p.regularization,
            stability_margin_1_per_s: p.stability_margin,
            n: r.n,
            unstable: r.unstable,
            stable: r.stable,
            marginal: r.marginal,
            r_min: r.r_min,
            hsv_max: r.hsv.first().copied().unwrap_or(f64::NAN),
            closed_loop_abscissa_1_per_s: r.closed_loop_abscissa,
        })
        .collect();
    ctx.write_table("msr.csv", &rows)?;
    write_hsv(ctx, cfg, &points, &results)?;
    for c in claims(cfg, &points, &results) {
        ctx.claim(c);
    }
    ctx.summary("points", serde_json::json!(results.len()));
    Ok(())
}

/// Every (task, regularisation, margin), task-major.
fn points(cfg: &Config) -> Result<Vec<Point>> {
    for t in &cfg.sweep.tasks {
        if !TASKS.contains(&t.as_str()) {
            bail!(
                "sweep.tasks: unknown task `{t}`; expected one of {}",
                TASKS.join(", ")
            );
        }
    }
    Ok(cfg
        .sweep
        .tasks
        .iter()
        .flat_map(|t| {
            cfg.sweep.regularizations.iter().flat_map(move |&eps| {
                cfg.sweep
                    .stability_margins
                    .iter()
                    .map(move |&margin| Point {
                        system: cfg.system.clone(),
                        task: t.clone(),
                        regularization: eps,
                        stability_margin: margin,
                        pole_tol: cfg.msr.pole_tol,
                    })
            })
        })
        .collect())
}

#[derive(Serialize, Deserialize)]
struct MsrRow {
    task: String,
    regularization: f64,
    stability_margin_1_per_s: f64,
    n: usize,
    unstable: usize,
    stable: usize,
    marginal: usize,
    #[serde(serialize_with = "order_or_none")]
    r_min: Option<usize>,
    hsv_max: f64,
    closed_loop_abscissa_1_per_s: f64,
}

/// `none` where no order meets the margin (an empty cell would read as "not computed").
fn order_or_none<S: serde::Serializer>(v: &Option<usize>, s: S) -> Result<S::Ok, S::Error> {
    match v {
        Some(r) => s.serialize_u64(*r as u64),
        None => s.serialize_str("none"),
    }
}

#[derive(Serialize, Deserialize)]
struct HsvRow {
    task: String,
    index: usize,
    hsv_normalised: f64,
}

/// `hsv.csv` and the figure: normalised HSVs and r_min against the margin, at the swept
/// regularisation nearest to `msr.figure_regularization`.
fn write_hsv(
    ctx: &mut StudyContext,
    cfg: &Config,
    points: &[Point],
    results: &[PointResult],
) -> Result<()> {
    let shown_eps = cfg
        .sweep
        .regularizations
        .iter()
        .copied()
        .min_by(|a, b| {
            let d = |e: f64| (e.ln() - cfg.msr.figure_regularization.ln()).abs();
            d(*a).total_cmp(&d(*b))
        })
        .unwrap_or(cfg.msr.figure_regularization);
    let first_margin = cfg.sweep.stability_margins.first().copied().unwrap_or(0.0);
    let mut hsv_panel = Panel::new(
        format!("Normalised HSVs of the stabilised system (eps = {shown_eps:e})"),
        "balanced state index",
        "HSV / max HSV",
    )
    .y_scale(Scale::Log10)
    .integer_x();
    let mut rmin_panel = Panel::new(
        format!("Minimum stable order (eps = {shown_eps:e})"),
        "required decay rate (stability margin) [1/s]",
        "r_min",
    )
    .integer_y();
    let mut hsv_rows = Vec::new();
    for (ti, task) in cfg.sweep.tasks.iter().enumerate() {
        let of_task = || {
            points
                .iter()
                .zip(results)
                .filter(move |(p, _)| &p.task == task && p.regularization == shown_eps)
        };
        let pts = of_task()
            .filter_map(|(p, r)| Some((p.stability_margin, r.r_min? as f64)))
            .collect();
        // An order between two margins means nothing: markers, no line.
        rmin_panel = rmin_panel.series(Series::points(task.clone(), pts).color(ti));
        let shown =
            of_task().find(|(p, r)| p.stability_margin == first_margin && r.r_min.is_some());
        if let Some((_, r)) = shown {
            let top = r.hsv.first().copied().unwrap_or(1.0);
            let pts: Vec<(f64, f64)> = r
                .hsv
                .iter()
                .enumerate()
                .map(|(i, h)| ((i + 1) as f64, h / top))
                .collect();
            hsv_rows.extend(pts.iter().map(|&(i, h)| HsvRow {
                task: task.clone(),
                index: i as usize,
                hsv_normalised: h,
            }));
            let name = format!("{task} (r_min = {})", r.r_min.unwrap_or(0));
            hsv_panel = hsv_panel.series(Series::line_points(name, pts).color(ti));
        }
    }
    ctx.write_table("hsv.csv", &hsv_rows)?;
    ctx.caption(
        "hsv.svg",
        "Normalised Hankel singular values of the stabilised mass chain per task (left) and the \
         minimum stable order against the required decay rate (right). Not a figure of either \
         paper: a check of MSR on a system small enough to read.",
    );
    ctx.write_figure(
        "hsv.svg",
        &Figure::grid(
            "MSR on an unstable mass chain",
            2,
            vec![hsv_panel, rmin_panel],
        ),
    )
}

/// At the paper's criterion (margin 0) MSR must always succeed and stabilise; and r_min is
/// never below the number of unstable poles.
fn claims(cfg: &Config, points: &[Point], results: &[PointResult]) -> Vec<Claim> {
    let at_zero: Vec<&PointResult> = points
        .iter()
        .zip(results)
        .filter(|(p, _)| p.stability_margin == 0.0)
        .map(|(_, r)| r)
        .collect();
    let all_stable = !at_zero.is_empty()
        && at_zero
            .iter()
            .all(|r| r.r_min.is_some() && r.closed_loop_abscissa <= cfg.msr.pole_tol);
    let worst = at_zero
        .iter()
        .map(|r| r.closed_loop_abscissa)
        .fold(f64::NEG_INFINITY, f64::max);
    let excess: Vec<i64> = results
        .iter()
        .filter_map(|r| Some(r.r_min? as i64 - r.unstable as i64))
        .collect();
    let claim = |id: &str, claim: &str, paper_value: &str, ours: String, holds: bool| {
        Claim::new(
            id,
            "TMSR",
            claim,
            paper_value,
            ours,
            Verdict::from_bool(holds),
        )
    };
    vec![
        claim(
            "msr_stabilises",
            "MSR's reduced-order LQR stabilises the full system (Algorithm 3), on a demo chain",
            "every closed-loop pole with Re <= 0",
            format!(
                "largest closed-loop real part {worst:.3e} 1/s over {} runs",
                at_zero.len()
            ),
            all_stable,
        )
        .kind(ClaimKind::Check)
        .figure("hsv.svg")
        .table("msr.csv"),
        claim(
            "msr_at_least_unstable",
            "r_min is at least the number of unstable open-loop poles",
            "r_min >= unstable",
            format!(
                "r_min - unstable in [{}, {}]",
                excess.iter().min().unwrap_or(&0),
                excess.iter().max().unwrap_or(&0)
            ),
            excess.iter().all(|&d| d >= 0),
        )
        .kind(ClaimKind::Check)
        .figure("hsv.svg")
        .table("msr.csv"),
    ]
}

#[cfg(test)]
mod tests {
    use super::*;

    const FILE: &str = r#"
        [system]
        masses = 3
        mass = 1.0
        stiffness = 30.0
        ground_stiffness = -60.0
        damping = 0.05
        actuated = [0, 2]
        [sweep]
        regularizations = [1e-8]
        tasks = ["first", "all_states"]
        stability_margins = [0.0, 0.5]
    "#;

    #[test]
    fn config_parses_and_a_typo_is_an_error() {
        let cfg: Config = toml::from_str(FILE).unwrap();
        assert_eq!(cfg.msr.pole_tol, 1e-9);
        assert_eq!(points(&cfg).unwrap().len(), 4);
        let err = toml::from_str::<Config>(&FILE.replace("damping", "dampng"))
            .unwrap_err()
            .to_string();
        assert!(err.contains("dampng"), "{err}");
        let bad: Config = toml::from_str(&FILE.replace("\"first\"", "\"frist\"")).unwrap();
        let err = points(&bad).unwrap_err().to_string();
        assert!(err.contains("frist") && err.contains("first"), "{err}");
    }

    #[test]
    fn the_chain_reduces_to_its_unstable_mode_and_the_claims_hold() {
        let cfg: Config = toml::from_str(FILE).unwrap();
        let points = points(&cfg).unwrap();
        let results: Vec<PointResult> = points.iter().map(|p| reduce(p).unwrap()).collect();
        for r in &results {
            assert_eq!((r.n, r.unstable), (6, 1));
        }
        let verdicts: Vec<Verdict> = claims(&cfg, &points, &results)
            .into_iter()
            .map(|c| c.verdict)
            .collect();
        assert_eq!(verdicts, [Verdict::Reproduced; 2]);
    }

    #[test]
    fn an_order_that_no_margin_meets_prints_none() {
        let row = |r_min| MsrRow {
            task: "first".into(),
            regularization: 1e-8,
            stability_margin_1_per_s: 0.5,
            n: 6,
            unstable: 1,
            stable: 5,
            marginal: 0,
            r_min,
            hsv_max: 1e-5,
            closed_loop_abscissa_1_per_s: f64::NAN,
        };
        let text = crate::report::table::table_bytes(&[row(None), row(Some(2))]).unwrap();
        let text = String::from_utf8(text).unwrap();
        let lines: Vec<&str> = text.lines().collect();
        assert_eq!(lines[1], "first,1e-8,0.5,6,1,5,0,none,1e-5,NaN");
        assert_eq!(lines[2], "first,1e-8,0.5,6,1,5,0,2,1e-5,NaN");
    }
}
