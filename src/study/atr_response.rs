//! ATR/UTR Fig. 5: joint torques, CoP and CoM over time after a forward impulse at the
//! least-effort pose, for ATR and UTR (and LQR for reference).

use anyhow::Result;
use serde::{Deserialize, Serialize};

use super::StudyContext;
use super::atr_common::{ModelConfig, claim, model, verdict};
use crate::pendulum::bounds::run_impulse;
use crate::pendulum::pose::effort_pose;
use crate::pendulum::{Controller, Settings, SimOptions, SimResult, Strategy};
use crate::report::plot::{Figure, Panel, Series, Style};
use crate::report::{Claim, ClaimKind};

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Config {
    pub model: ModelConfig,
    pub response: Response,
    #[serde(default, deserialize_with = "super::atr_common::valid_settings")]
    pub settings: Settings,
    pub paper: Paper,
    #[serde(default)]
    pub variants: super::atr_common::Variants,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Response {
    /// CoM height of the least-effort pose (m).
    #[serde(deserialize_with = "super::config::value::positive")]
    pub y_com: f64,
    /// Impulses (kg m/s); the first is the paper's.
    #[serde(deserialize_with = "super::config::value::nonempty_finite")]
    pub impulses: Vec<f64>,
    #[serde(deserialize_with = "super::config::value::nonempty")]
    pub strategies: Vec<Strategy>,
    /// Keep every n-th RK4 step in the tables.
    #[serde(deserialize_with = "super::config::value::count_in_usize::<_, 1, 1000000>")]
    pub record_every: usize,
    /// Time between two snapshots of `snapshots_fig5_<strategy>_<impulse>.svg` (s).
    #[serde(
        default = "default_snapshot_interval",
        deserialize_with = "super::config::value::positive"
    )]
    pub snapshot_interval: f64,
}

fn default_snapshot_interval() -> f64 {
    0.2
}

/// More snapshots than this in one strip is a mistyped interval, not a figure.
const MAX_SNAPSHOTS: f64 = 100.0;

/// The paper's number (Sec. V, Fig. 5) that the claims compare with.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Paper {
    /// How much earlier (s) UTR hands back to LQR than ATR.
    #[serde(deserialize_with = "super::config::value::finite")]
    pub switch_back_earlier_s: f64,
    pub agreement: Agreement,
}

/// How close to the paper counts as reproduced (our choice).
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Agreement {
    /// Largest |CoP - RoT edge| (m) while adapting that still counts as "exactly at the edge".
    #[serde(deserialize_with = "super::config::value::finite_nonneg")]
    pub cop_edge_m: f64,
    /// Accepted error (s) of the switch-back time difference.
    #[serde(deserialize_with = "super::config::value::finite_nonneg")]
    pub switch_back_s: f64,
}

/// One recorded run: impulse (kg m/s), strategy, result.
type Run = (f64, Strategy, SimResult);

/// Every (impulse, strategy) run at the least-effort pose under `s`.
fn responses(
    m: &crate::pendulum::Model,
    theta: &[f64],
    s: &Settings,
    cfg: &Config,
) -> Result<Vec<Run>> {
    let opts = SimOptions {
        record: true,
        record_every: cfg.response.record_every.max(1),
    };
    let mut results: Vec<Run> = Vec::new();
    for &p in &cfg.response.impulses {
        for &st in &cfg.response.strategies {
            let ctrl = Controller::design(m, theta, st, s)?;
            results.push((p, st, run_impulse(m, &ctrl, s, p, opts)?));
        }
    }
    Ok(results)
}

/// No sweeps: nothing to shard, the report run computes everything (see [`super::stage`]).
pub fn stages(_: &Config, _: &super::Source) -> Result<Vec<super::Stage>> {
    Ok(Vec::new())
}

pub fn run(ctx: &mut StudyContext, cfg: &Config) -> Result<()> {
    let s = &cfg.settings;
    let m = model(&cfg.model.links, s)?;
    let variants = cfg.variants.settings(s)?;
    let pose = effort_pose(&m, cfg.response.y_com, s)?;
    let results = responses(&m, &pose.theta, s, cfg)?;
    ctx.write_table("fig5_response.csv", &rows(&results, &cfg.response.impulses))?;
    // The first impulse is the paper's (as for the claims); the others are ours.
    let paper_p = cfg.response.impulses.first().copied().unwrap_or(f64::NAN);
    let panels = cfg
        .response
        .impulses
        .iter()
        .flat_map(|&p| panels(&results, p, m.n(), s, paper_p))
        .collect();
    ctx.caption(
        "fig5_response.svg",
        &format!(
            "Joint torques (left) and CoP and x_com (right) of ATR and UTR after each impulse at \
             the least-effort pose, a cross where a run fails. The paper's Fig. 5 shows the \
             {} kg m/s push, in which both adapt with the CoP at the RoT edge and UTR hands back \
             to LQR {} s earlier than ATR.",
            paper_p, cfg.paper.switch_back_earlier_s
        ),
    );
    ctx.write_figure(
        "fig5_response.svg",
        &Figure::grid(
            format!(
                "Fig. 5: response at y_com = {} m (least-effort pose)",
                cfg.response.y_com
            ),
            2,
            panels,
        ),
    )?;
    let dt = cfg.response.snapshot_interval;
    if s.horizon / dt > MAX_SNAPSHOTS {
        anyhow::bail!(
            "[response] snapshot_interval = {dt} s gives {:.0} snapshots of a {} s run; at most \
             {MAX_SNAPSHOTS} make a readable strip",
            s.horizon / dt,
            s.horizon
        );
    }
    for (p, st, r) in &results {
        let outcome = match r.failure {
            Some(_) => format!("fails at {:.3} s", r.t_end),
            None => "recovers".to_string(),
        };
        let svg = super::pendulum_pictures::response_strip(
            &m,
            s,
            r,
            &format!("Fig. 5 run: {}, impulse {p} kg m/s - {outcome}", st.name()),
            dt,
        )?;
        let file = format!("snapshots_fig5_{}_{p}.svg", st.name());
        ctx.write_svg(&file, &svg)?;
        ctx.caption(
            &file,
            &format!(
                "The three-link pendulum every {dt} s after a {p} kg m/s impulse under {} \
                 ({outcome}): links, foot, CoP and the Region-of-Trust edges, the failure framed \
                 red; the paper's Fig. 5 plots these runs as curves.",
                st.name().to_uppercase()
            ),
        );
    }
    let fwd = ForwardBounds::at(&m, &pose.theta, s)?;
    let handbacks = handback_runs(&m, &pose.theta, s, &cfg.response.impulses, fwd.both())?;
    ctx.write_table("fig5_handback.csv", &handback_rows(&handbacks))?;
    let baseline = claims(&results, &handbacks, cfg);
    for c in &baseline {
        ctx.claim(c.clone());
    }
    if baseline
        .iter()
        .any(|c| c.id == "atr_fig5_recovery" && c.verdict != crate::report::Verdict::Reproduced)
    {
        ctx.explain("atr_fig5_recovery", &recovery_why(&results, fwd, cfg));
    }
    let mut by_variant = Vec::new();
    for (name, vs) in &variants {
        let pose = effort_pose(&m, cfg.response.y_com, vs)?;
        let results = responses(&m, &pose.theta, vs, cfg)?;
        let both = ForwardBounds::at(&m, &pose.theta, vs)?.both();
        let handbacks = handback_runs(&m, &pose.theta, vs, &cfg.response.impulses, both)?;
        by_variant.push((name.clone(), claims(&results, &handbacks, cfg)));
    }
    super::atr_common::write_variant_claims(ctx, &baseline, &by_variant)?;
    ctx.summary("pose_theta_rad", serde_json::to_value(&pose.theta)?);
    ctx.summary("pose_x_com_m", pose.x_com.into());
    Ok(())
}

#[derive(Serialize, Deserialize)]
struct ResponseRow {
    impulse_kgm_per_s: f64,
    strategy: Strategy,
    t_s: f64,
    #[serde(rename = "tau1_Nm")]
    tau1: f64,
    #[serde(rename = "tau2_Nm")]
    tau2: f64,
    #[serde(rename = "tau3_Nm")]
    tau3: f64,
    cop_m: f64,
    x_com_m: f64,
    adapted: bool,
}

/// Every recorded step of every run, grouped by impulse in the order of `impulses`.
fn rows(results: &[Run], impulses: &[f64]) -> Vec<ResponseRow> {
    let mut rows = Vec::new();
    for &p in impulses {
        for (_, st, r) in results.iter().filter(|r| r.0 == p) {
            let Some(tr) = &r.trajectory else { continue };
            for (i, &t) in tr.t.iter().enumerate() {
                let tau = |k: usize| tr.tau[i].get(k).copied().unwrap_or(f64::NAN);
                rows.push(ResponseRow {
                    impulse_kgm_per_s: p,
                    strategy: *st,
                    t_s: t,
                    tau1: tau(0),
                    tau2: tau(1),
                    tau3: tau(2),
                    cop_m: tr.cop[i],
                    x_com_m: tr.x_com[i],
                    adapted: tr.adapted[i],
                });
            }
        }
    }
    rows
}

/// Fig. 5a and 5b for impulse `p`: the reduction strategies' torques, CoP and CoM (LQR is in
/// the table only).
fn panels(results: &[Run], p: f64, n: usize, s: &Settings, paper_p: f64) -> [Panel; 2] {
    // Only the paper's impulse is the paper's figure.
    let (fig_a, fig_b) = if p == paper_p {
        ("Fig. 5a: ", "Fig. 5b: ")
    } else {
        ("", "")
    };
    let ours = if p == paper_p {
        ""
    } else {
        " (ours, not in the paper)"
    };
    let mut torques = Panel::new(
        format!("{fig_a}joint torques, p = {p} kg m/s{ours}"),
        "t (s)",
        "torque (N m)",
    );
    let mut cop = Panel::new(
        format!("{fig_b}CoP and x_com, p = {p} kg m/s{ours}"),
        "t (s)",
        "x (m)",
    );
    for (c, (_, st, r)) in results.iter().filter(|r| r.0 == p).enumerate() {
        let Some(tr) = &r.trajectory else { continue };
        if *st == Strategy::Lqr {
            continue;
        }
        let name = st.name().to_uppercase();
        let style = if c % 2 == 0 {
            Style::Line
        } else {
            Style::Dashed
        };
        for k in 0..n {
            let pts = tr.t.iter().zip(&tr.tau).map(|(t, u)| (*t, u[k])).collect();
            let series = Series::new(format!("{name} tau{}", k + 1), pts, style);
            torques = torques.series(series.color(k));
        }
        // A failed run's curves stop at its failure: mark it there.
        if !r.success()
            && let (Some(&t), Some(&x)) = (tr.t.last(), tr.x_com.last())
        {
            let label = format!("{name} fails at {t:.2} s");
            torques = torques.vline(t, label.clone());
            cop = cop.mark(t, x, label);
        }
        let over_t = |v: &[f64]| tr.t.iter().copied().zip(v.iter().copied()).collect();
        cop = cop
            .series(Series::line(format!("{name} CoP"), over_t(&tr.cop[..])).color(2 * c))
            .series(
                Series::dashed(format!("{name} x_com"), over_t(&tr.x_com[..])).color(2 * c + 1),
            );
    }
    let cop = cop.hline(s.rot[1], "RoT edge").hline(s.rot[0], "RoT edge");
    [torques, cop]
}

/// When a run adapted: every interval `[on, off]` (s) in which the reduction strategy was
/// active, at the resolution of the trajectory.
#[derive(Debug, Clone, PartialEq)]
struct Switching {
    recovered: bool,
    intervals: Vec<(f64, f64)>,
}

impl Switching {
    fn of(r: &SimResult) -> Self {
        let mut intervals = Vec::new();
        if let Some(tr) = &r.trajectory {
            let mut on: Option<f64> = None;
            for (i, &a) in tr.adapted.iter().enumerate() {
                match (a, on) {
                    (true, None) => on = Some(tr.t[i]),
                    (false, Some(t0)) => {
                        intervals.push((t0, tr.t[i]));
                        on = None;
                    }
                    _ => {}
                }
            }
            if let (Some(t0), Some(&t1)) = (on, tr.t.last()) {
                intervals.push((t0, t1));
            }
        }
        Switching {
            recovered: r.success(),
            intervals,
        }
    }

    /// The last hand-back to the default controller (s).
    fn hand_back(&self) -> Option<f64> {
        self.intervals.last().map(|i| i.1)
    }
}

/// ATR's and UTR's switching after one impulse.
#[derive(Debug, Clone)]
struct Handback {
    impulse: f64,
    /// The largest impulse both recover from (else one of the study's impulses).
    largest_both: bool,
    atr: Switching,
    utr: Switching,
}

/// The forward bound (kg m/s, bisected to `p_tol`) of each strategy at the pose.
#[derive(Debug, Clone, Copy)]
struct ForwardBounds {
    lqr: f64,
    atr: f64,
    utr: f64,
}

impl ForwardBounds {
    fn at(m: &crate::pendulum::Model, theta: &[f64], s: &Settings) -> Result<Self> {
        let of = |st: Strategy| -> Result<f64> {
            let ctrl = Controller::design(m, theta, st, s)?;
            Ok(crate::pendulum::bound(m, &ctrl, s, 1.0)?)
        };
        Ok(Self {
            lqr: of(Strategy::Lqr)?,
            atr: of(Strategy::Atr)?,
            utr: of(Strategy::Utr)?,
        })
    }

    /// The largest forward impulse both reduction strategies recover from.
    fn both(&self) -> f64 {
        self.atr.min(self.utr)
    }
}

/// ATR and UTR at `both`, the largest forward impulse both recover from, then at each of
/// `impulses`, recorded at every RK4 step so every switch is seen.
fn handback_runs(
    m: &crate::pendulum::Model,
    theta: &[f64],
    s: &Settings,
    impulses: &[f64],
    both: f64,
) -> Result<Vec<Handback>> {
    let atr = Controller::design(m, theta, Strategy::Atr, s)?;
    let utr = Controller::design(m, theta, Strategy::Utr, s)?;
    let opts = SimOptions {
        record: true,
        record_every: 1,
    };
    std::iter::once((both, true))
        .chain(impulses.iter().map(|&p| (p, false)))
        .map(|(p, largest_both)| {
            Ok(Handback {
                impulse: p,
                largest_both,
                atr: Switching::of(&run_impulse(m, &atr, s, p, opts)?),
                utr: Switching::of(&run_impulse(m, &utr, s, p, opts)?),
            })
        })
        .collect()
}

#[derive(Serialize, Deserialize)]
struct HandbackRow {
    impulse_kgm_per_s: f64,
    largest_both_recover: bool,
    strategy: Strategy,
    recovered: bool,
    switches_to_reduction: usize,
    /// Space-separated `on-off` intervals (s).
    adapting_s: String,
    hand_back_s: Option<f64>,
}

fn handback_rows(h: &[Handback]) -> Vec<HandbackRow> {
    h.iter()
        .flat_map(|h| {
            [(Strategy::Atr, &h.atr), (Strategy::Utr, &h.utr)].map(|(st, sw)| HandbackRow {
                impulse_kgm_per_s: h.impulse,
                largest_both_recover: h.largest_both,
                strategy: st,
                recovered: sw.recovered,
                switches_to_reduction: sw.intervals.len(),
                adapting_s: sw
                    .intervals
                    .iter()
                    .map(|(a, b)| format!("{a:.3}-{b:.3}"))
                    .collect::<Vec<_>>()
                    .join(" "),
                hand_back_s: sw.hand_back(),
            })
        })
        .collect()
}

/// "UTR switches back about 0.05 s earlier than ATR", at one impulse: compared only when both
/// runs recover (a failed run's last adaptation is its fall, not a hand-back).
fn switch_back_claim(h: &Handback, cfg: &Config) -> Claim {
    let (earlier, tol) = (
        cfg.paper.switch_back_earlier_s,
        cfg.paper.agreement.switch_back_s,
    );
    let id = if h.largest_both {
        "atr_fig5_switch_back".to_string()
    } else {
        format!("atr_fig5_switch_back_at_{}", h.impulse)
    };
    let at = if h.largest_both {
        format!(
            "{:.2} kg m/s, the largest impulse both recover from",
            h.impulse
        )
    } else {
        format!("{} kg m/s", h.impulse)
    };
    let describe = |name: &str, sw: &Switching| match sw.hand_back() {
        Some(t) if sw.recovered => format!(
            "{name} hands back at {t:.3} s after {} switch(es)",
            sw.intervals.len()
        ),
        _ if sw.recovered => format!("{name} never adapts"),
        _ => format!("{name} fails"),
    };
    let comparable = h.atr.recovered && h.utr.recovered;
    let (ours, v) = match (comparable, h.atr.hand_back(), h.utr.hand_back()) {
        (true, Some(a), Some(u)) => (
            format!(
                "UTR {:.3} s earlier ({}; {})",
                a - u,
                describe("ATR", &h.atr),
                describe("UTR", &h.utr)
            ),
            verdict(true, ((a - u) - earlier).abs() <= tol),
        ),
        _ => (
            format!(
                "not comparable: {}; {}",
                describe("ATR", &h.atr),
                describe("UTR", &h.utr)
            ),
            verdict(false, false),
        ),
    };
    claim(
        &id,
        &format!(
            "Fig. 5 at {at}: UTR switches back to LQR about {earlier} s earlier than ATR (last \
             hand-back of runs that recover; within {tol} s)"
        ),
        format!("{earlier} s earlier"),
        ours,
        v,
    )
    .kind(if h.largest_both {
        ClaimKind::Paper
    } else {
        ClaimKind::Derived
    })
    .table("fig5_handback.csv")
    .figure("fig5_response.svg")
}

/// The claims on the paper's impulse (the first one), then the hand-back comparisons.
fn claims(results: &[Run], handbacks: &[Handback], cfg: &Config) -> Vec<Claim> {
    let p0 = cfg.response.impulses.first().copied().unwrap_or(f64::NAN);
    let run_of = |st: Strategy| results.iter().find(|r| r.0 == p0 && r.1 == st);
    let outcome = |st: Strategy| run_of(st).map(|r| r.2.success());
    let (atr, utr, lqr) = (
        outcome(Strategy::Atr),
        outcome(Strategy::Utr),
        outcome(Strategy::Lqr),
    );
    let show = |o: Option<bool>| o.map_or("not run", |b| if b { "recovers" } else { "fails" });
    let recovery = claim(
        "atr_fig5_recovery",
        &format!(
            "At y_com = {} m (least-effort pose) ATR and UTR recover from {p0} kg m/s while LQR \
             fails",
            cfg.response.y_com
        ),
        "ATR recovers, UTR recovers, LQR fails",
        format!("ATR {}, UTR {}, LQR {}", show(atr), show(utr), show(lqr)),
        match (atr, utr, lqr) {
            (Some(a), Some(u), Some(l)) => verdict(true, a && u && !l),
            _ => verdict(false, false),
        },
    )
    .figure("fig5_response.svg")
    .table("fig5_response.csv");
    let rot = cfg.settings.rot;
    let edge_error = |st: Strategy| run_of(st).and_then(|r| edge_error_while_adapting(&r.2, rot));
    let (err_a, err_u) = (edge_error(Strategy::Atr), edge_error(Strategy::Utr));
    // While adapting, the CoP sits on the edge.
    let worst = err_a.unwrap_or(0.0).max(err_u.unwrap_or(0.0));
    let edge_tol = cfg.paper.agreement.cop_edge_m;
    let on_edge = claim(
        "atr_fig5_cop_on_edge",
        &format!(
            "While a reduction strategy is active the CoP is exactly at the RoT edge ({} m) \
             (|error| <= {edge_tol:e} m)",
            rot[1]
        ),
        "exactly at the edge",
        format!("max |CoP - edge| = {worst:.1e} m"),
        verdict(err_a.is_some() || err_u.is_some(), worst <= edge_tol),
    )
    .figure("fig5_response.svg")
    .table("fig5_response.csv");
    let mut out = vec![recovery, on_edge];
    out.extend(handbacks.iter().map(|h| switch_back_claim(h, cfg)));
    out
}

/// Why `atr_fig5_recovery` does not hold: each strategy's forward bound at the pose against
/// the paper's impulse, the range of impulses over which the claimed pattern (ATR and UTR
/// recover, LQR fails) does hold, and how the runs at the paper's impulse end.
fn recovery_why(results: &[Run], fwd: ForwardBounds, cfg: &Config) -> String {
    let p0 = cfg.response.impulses.first().copied().unwrap_or(f64::NAN);
    let end = |st: Strategy| {
        results
            .iter()
            .find(|r| r.0 == p0 && r.1 == st)
            .map_or("not run".to_string(), |r| match r.2.failure {
                Some(f) => format!("fails by {} at {:.3} s", f.name(), r.2.t_end),
                None => "recovers".to_string(),
            })
    };
    let beside = |b: f64| {
        if b <= 0.0 {
            return "above".to_string();
        }
        let r = 100.0 * (p0 - b) / b;
        format!(
            "{:.1}% {}",
            r.abs(),
            if r >= 0.0 { "above" } else { "below" }
        )
    };
    let pattern = if fwd.both() > fwd.lqr {
        format!(
            "the claimed pattern (ATR and UTR recover, LQR fails) holds at this pose for \
             impulses above {:.2} and up to {:.2} kg m/s",
            fwd.lqr,
            fwd.both()
        )
    } else {
        "the claimed pattern (ATR and UTR recover, LQR fails) holds at this pose for no \
         impulse"
            .to_string()
    };
    format!(
        "Our forward bounds at this pose are LQR {:.2}, ATR {:.2} and UTR {:.2} kg m/s: the \
         paper's {p0} kg m/s lies {} ATR's and {} UTR's, and {pattern}. At \
         {p0} kg m/s ATR {} and UTR {}.",
        fwd.lqr,
        fwd.atr,
        fwd.utr,
        beside(fwd.atr),
        beside(fwd.utr),
        end(Strategy::Atr),
        end(Strategy::Utr),
    )
}

/// The largest distance of a run's CoP from the nearer RoT edge while it adapted (`None`: it
/// never adapted, or was not recorded). When it adapted is [`Switching`]'s job.
fn edge_error_while_adapting(r: &SimResult, rot: [f64; 2]) -> Option<f64> {
    let tr = r.trajectory.as_ref()?;
    let mid = 0.5 * (rot[0] + rot[1]);
    (0..tr.t.len())
        .filter(|&i| tr.adapted[i])
        .map(|i| (tr.cop[i] - if tr.cop[i] > mid { rot[1] } else { rot[0] }).abs())
        .reduce(f64::max)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::pendulum::{Failure, Trajectory};
    use crate::report::Verdict;

    const FILE: &str = r#"
        [model]
        links = "atlas3"
        [response]
        y_com = 0.76
        impulses = [45.0]
        strategies = ["atr", "utr", "lqr"]
        record_every = 5
        [paper]
        switch_back_earlier_s = 0.05
        [paper.agreement]
        cop_edge_m = 1e-9
        switch_back_s = 0.05
    "#;

    fn config() -> Config {
        toml::from_str(FILE).unwrap()
    }

    #[test]
    fn config_parses_and_a_typo_is_an_error() {
        let cfg = config();
        assert_eq!(
            cfg.response.strategies,
            [Strategy::Atr, Strategy::Utr, Strategy::Lqr]
        );
        assert_eq!(cfg.paper.agreement.cop_edge_m, 1e-9);
        let err = toml::from_str::<Config>(&FILE.replace("cop_edge_m", "cop_edge"))
            .unwrap_err()
            .to_string();
        assert!(err.contains("cop_edge"), "{err}");
        assert!(toml::from_str::<Config>(&FILE.replace("\"utr\"", "\"ut\"")).is_err());
    }

    /// A run adapting with the CoP at `cop` from t = 0 to `until` (s).
    fn run(st: Strategy, ok: bool, cop: f64, until: f64) -> Run {
        let t: Vec<f64> = (0..100).map(|i| 0.01 * i as f64).collect();
        let adapted: Vec<bool> = t.iter().map(|&x| x <= until).collect();
        let trajectory = Trajectory {
            tau: vec![vec![0.0; 3]; t.len()],
            cop: vec![cop; t.len()],
            x_com: vec![0.0; t.len()],
            theta: vec![vec![0.0; 3]; t.len()],
            thetadot: vec![vec![0.0; 3]; t.len()],
            adapted,
            t,
        };
        let result = SimResult {
            failure: (!ok).then_some(Failure::CopOutsideRot),
            t_end: 1.0,
            effort_total: 0.0,
            recovery_time: 0.0,
            effort_recovery: 0.0,
            max_abs_tau1: 0.0,
            trajectory: Some(trajectory),
        };
        (45.0, st, result)
    }

    #[test]
    fn the_recovery_why_gives_the_bounds_and_where_the_pattern_holds() {
        let cfg = config();
        let runs = [
            run(Strategy::Atr, false, 0.18, 0.3),
            run(Strategy::Utr, false, 0.18, 0.3),
        ];
        let fwd = ForwardBounds {
            lqr: 25.0,
            atr: 44.0,
            utr: 40.0,
        };
        let why = recovery_why(&runs, fwd, &cfg);
        assert!(why.contains("LQR 25.00, ATR 44.00 and UTR 40.00"), "{why}");
        // 45 against 44 and 40.
        assert!(
            why.contains("lies 2.3% above ATR's and 12.5% above UTR's"),
            "{why}"
        );
        assert!(
            why.contains("for impulses above 25.00 and up to 40.00 kg m/s"),
            "{why}"
        );
        assert!(
            why.contains("ATR fails by cop_outside_rot at 1.000 s"),
            "{why}"
        );
        let none = ForwardBounds { lqr: 41.0, ..fwd };
        assert!(recovery_why(&runs, none, &cfg).contains("for no impulse"));
        let above = ForwardBounds { atr: 50.0, ..fwd };
        assert!(recovery_why(&runs, above, &cfg).contains("10.0% below ATR's"));
        // A pose that fails unpushed has bound 0: no percentage of it.
        let zero = ForwardBounds { atr: 0.0, ..fwd };
        assert!(recovery_why(&runs, zero, &cfg).contains("lies above ATR's"));
    }

    #[test]
    fn every_adaptation_interval_is_counted() {
        let mut r = run(Strategy::Atr, true, 0.18, 0.2).2;
        let tr = r.trajectory.as_mut().unwrap();
        for (i, a) in tr.adapted.iter_mut().enumerate() {
            *a = (5..10).contains(&i) || (30..31).contains(&i);
        }
        let sw = Switching::of(&r);
        assert_eq!(sw.intervals.len(), 2);
        assert!(
            (sw.intervals[0].0 - 0.05).abs() < 1e-12 && (sw.intervals[0].1 - 0.10).abs() < 1e-12
        );
        assert!((sw.hand_back().unwrap() - 0.31).abs() < 1e-12);
    }

    #[test]
    fn the_edge_error_is_read_only_while_adapting_and_from_the_nearer_edge() {
        let rot = [-0.1, 0.2];
        let mut r = run(Strategy::Atr, true, 0.19, 0.2).2;
        assert!((edge_error_while_adapting(&r, rot).unwrap() - 0.01).abs() < 1e-15);
        // Far from the edge, but not adapting: ignored.
        let tr = r.trajectory.as_mut().unwrap();
        tr.cop[50] = 0.0;
        assert!((edge_error_while_adapting(&r, rot).unwrap() - 0.01).abs() < 1e-15);
        // At the back edge while adapting: measured from the back edge.
        let tr = r.trajectory.as_mut().unwrap();
        tr.cop[3] = -0.07;
        assert!((edge_error_while_adapting(&r, rot).unwrap() - 0.03).abs() < 1e-15);
        let never = run(Strategy::Lqr, true, 0.19, -1.0).2;
        assert_eq!(edge_error_while_adapting(&never, rot), None);
    }

    #[test]
    fn claims_follow_the_synthetic_runs() {
        let cfg = config();
        // The hand-back is measured on the same two runs, as the largest impulse both survive.
        let verdicts = |runs: &[Run]| -> Vec<Verdict> {
            let of = |st: Strategy| runs.iter().find(|r| r.1 == st).map(|r| Switching::of(&r.2));
            let handbacks: Vec<Handback> = match (of(Strategy::Atr), of(Strategy::Utr)) {
                (Some(atr), Some(utr)) => vec![Handback {
                    impulse: 45.0,
                    largest_both: true,
                    atr,
                    utr,
                }],
                _ => vec![],
            };
            claims(runs, &handbacks, &cfg)
                .iter()
                .map(|c| c.verdict)
                .collect()
        };
        let paper_like = [
            run(Strategy::Atr, true, 0.18, 0.455),
            run(Strategy::Utr, true, 0.18, 0.405),
            run(Strategy::Lqr, false, 0.0, -1.0),
        ];
        assert_eq!(verdicts(&paper_like), [Verdict::Reproduced; 3]);
        let off_edge = [
            run(Strategy::Atr, true, 0.17, 0.455),
            run(Strategy::Utr, false, 0.18, 0.855),
            run(Strategy::Lqr, false, 0.0, -1.0),
        ];
        // A failed run's last adaptation is its fall: the hand-back is not comparable.
        assert_eq!(
            verdicts(&off_edge),
            [Verdict::Differs, Verdict::Differs, Verdict::NotRun]
        );
        assert_eq!(verdicts(&[]), [Verdict::NotRun; 2]);
    }
}
