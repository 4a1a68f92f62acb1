//! Most symmetric-robust poses: `min (p+ + p-)^2` per strategy (ties: least steady-state
//! effort), found by a search that is global by construction.
//!
//! At a fixed CoM height the poses form a family of dimension `n - 1`. It is parametrised by
//! `u = (x_com, phi_3..phi_n)`: the CoM's forward position (inside the RoT, as Eq. 15 requires)
//! and the absolute angles of the links above the thigh; the shank and thigh angles then follow
//! from a two-link inverse kinematics of the remaining first mass moment, on the knee branch
//! `+1` (shank ahead of the thigh) or `-1`. In these coordinates the admissible set fills most
//! of a box, where a grid over `theta2..n` met it in a thin curved band. The search
//! 1. evaluates every feasible cell of a `robust_grid^(n-1)` grid over that box (both branches)
//!    with bisections to the coarse tolerance `grid_p_tol`, for every strategy at once (one pose
//!    grid, three strategies' bounds on it; [`family_grid`]);
//! 2. refines the `robust_starts` best cells, any continuation starts (a neighbouring height's
//!    optimum) and the least-effort pose by Nelder-Mead at the fine tolerance `p_tol`
//!    ([`robust_pose`]).
//!
//! A bound set by the convergence rule at the horizon, rather than by a fall, is checked with
//! twice the horizon ([`crate::pendulum::bounds::horizon_limited`]): a pose whose bound moves
//! is `horizon_limited`, and the search never chooses it while another pose is left. Such poses
//! look symmetric because their weaker bound is an artefact of the horizon.
//!
//! Every stage's result is independent of the thread count: rows of the grid warm-start their
//! bisections along the row in a fixed order, and the local runs are memoised per run.

use rayon::prelude::*;
use serde::{Deserialize, Serialize};

use super::bounds::{Bounds, BoundsDetail, bounds_detail, horizon_limited};
use super::model::Model;
use super::pose::{Pose, complete, effort, unreachable, violation};
use super::settings::Settings;
use super::strategy::{Controller, Strategy};
use super::{PendulumError, Result};

/// A pose of the family at one height: the knee branch (+1: shank ahead of the thigh) and
/// `u = (x_com, phi_3..phi_n)` (m, rad). For one link, `u` is empty and the branch is the side
/// of the ankle the CoM is on.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct FamilyCell {
    pub branch: f64,
    pub u: Vec<f64>,
}

impl FamilyCell {
    /// The cell of a full pose.
    pub fn of(model: &Model, theta: &[f64]) -> Self {
        let mut phi = vec![0.0; theta.len()];
        model.absolute(theta, &mut phi);
        let x = model.com_phi(&phi).x;
        if theta.len() == 1 {
            return Self {
                branch: if x >= 0.0 { 1.0 } else { -1.0 },
                u: Vec::new(),
            };
        }
        let mut u = vec![x];
        u.extend_from_slice(&phi[2..]);
        Self {
            branch: if phi[0] >= phi[1] { 1.0 } else { -1.0 },
            u,
        }
    }

    fn key(&self) -> Vec<u64> {
        std::iter::once(self.branch)
            .chain(self.u.iter().copied())
            .map(f64::to_bits)
            .collect()
    }
}

/// The joint angles of a family cell at CoM height `y_des`, or how far (m) out of reach it is.
pub fn family_pose(
    model: &Model,
    y_des: f64,
    cell: &FamilyCell,
) -> std::result::Result<Vec<f64>, f64> {
    let n = model.n();
    if n == 1 {
        return complete(model, &[], y_des, cell.branch);
    }
    if cell.u.len() != n - 1 {
        return Err(f64::INFINITY);
    }
    let h = model.mass_moments();
    let m = model.total_mass();
    let mut phi = vec![0.0; n];
    let (mut vx, mut vy) = (m * cell.u[0], m * y_des);
    for k in 2..n {
        phi[k] = cell.u[k - 1];
        vx -= h[k] * phi[k].sin();
        vy -= h[k] * phi[k].cos();
    }
    // Shank and thigh carry the first mass moment v: h1 e(phi1) + h2 e(phi2) = v.
    let r = vx.hypot(vy);
    let (h1, h2) = (h[0], h[1]);
    let c = (h1 * h1 + r * r - h2 * h2) / (2.0 * h1 * r);
    // NaN (r = 0) is out of reach too.
    if c.is_nan() || c.abs() > 1.0 {
        let miss = (r - (h1 + h2)).max((h1 - h2).abs() - r).max(0.0) / m;
        return Err(if miss.is_finite() {
            miss
        } else {
            f64::INFINITY
        });
    }
    phi[0] = vx.atan2(vy) + cell.branch * c.acos();
    phi[1] = (vx - h1 * phi[0].sin()).atan2(vy - h1 * phi[0].cos());
    let mut theta = vec![0.0; n];
    model.relative(&phi, &mut theta);
    Ok(theta)
}

/// The box of `u` searched at this height: `x_com` over the RoT, the last link's angle in
/// `[0, limit]` (it must not lean back), any link between in `[-limit, limit]`, where `limit`
/// is `max_link_angle - link_margin`.
pub fn family_box(model: &Model, settings: &Settings) -> (Vec<f64>, Vec<f64>) {
    let n = model.n();
    if n == 1 {
        return (Vec::new(), Vec::new());
    }
    let limit = settings.max_link_angle - settings.pose.link_margin;
    let mut lo = vec![settings.rot[0]];
    let mut hi = vec![settings.rot[1]];
    for k in 2..n {
        lo.push(if k == n - 1 { 0.0 } else { -limit });
        hi.push(limit);
    }
    (lo, hi)
}

/// The bounds of one strategy at one pose, with what limits them.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Evaluation {
    pub detail: BoundsDetail,
    /// A convergence-limited bound moved by more than `2 p_tol` with twice the horizon.
    pub horizon_limited: bool,
}

impl Evaluation {
    pub fn bounds(&self) -> Bounds {
        self.detail.bounds
    }
}

/// The robust cost with ties: `excess^2 + tie_weight * effort`, where the excess is the
/// asymmetry `|p+ + p-|` beyond the bisection's resolution `2 p_tol` (kg^2 m^2 / s^2).
pub fn score(b: &Bounds, effort: f64, p_tol: f64, tie_weight: f64) -> f64 {
    let excess = ((b.p_plus + b.p_minus).abs() - 2.0 * p_tol).max(0.0);
    excess * excess + tie_weight * effort
}

/// Bounds of `strategy` at `theta` to `settings.p_tol`, with the horizon check; `None` if no
/// controller or no bisection exists there.
pub fn evaluate(
    model: &Model,
    theta: &[f64],
    strategy: Strategy,
    settings: &Settings,
    guess: Option<Bounds>,
) -> Option<Evaluation> {
    let ctrl = Controller::design(model, theta, strategy, settings).ok()?;
    let detail = bounds_detail(model, &ctrl, settings, guess).ok()?;
    let limited = horizon_limited(model, &ctrl, settings, &detail).ok()?;
    Some(Evaluation {
        detail,
        horizon_limited: limited,
    })
}

/// Every feasible pose of the family at `y_des` on a `per_dim^(n-1)` grid over
/// [`family_box`], knee branch +1 first, then -1; grouped in rows along `x_com` (a row shares
/// the link angles).
pub fn family_rows(
    model: &Model,
    y_des: f64,
    settings: &Settings,
    per_dim: usize,
) -> Vec<Vec<FamilyCell>> {
    let d = model.n() - 1;
    let per_dim = per_dim.max(2);
    let (lo, hi) = family_box(model, settings);
    let row_len = if d == 0 { 1 } else { per_dim };
    let total = per_dim.pow(d as u32);
    let mut rows = Vec::new();
    for branch in [1.0, -1.0] {
        for start in (0..total).step_by(row_len) {
            let row: Vec<FamilyCell> = (start..start + row_len)
                .filter_map(|idx| {
                    let mut i = idx;
                    let u: Vec<f64> = (0..d)
                        .map(|j| {
                            let k = i % per_dim;
                            i /= per_dim;
                            lo[j] + (hi[j] - lo[j]) * k as f64 / (per_dim - 1) as f64
                        })
                        .collect();
                    let cell = FamilyCell { branch, u };
                    let theta = family_pose(model, y_des, &cell).ok()?;
                    (violation(model, &theta, settings) == 0.0).then_some(cell)
                })
                .collect();
            if !row.is_empty() {
                rows.push(row);
            }
        }
    }
    rows
}

/// The family grid at one height with every strategy's coarse evaluation.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct FamilyGrid {
    pub y_com: f64,
    /// Grid points per dimension.
    pub per_dim: usize,
    /// The tolerance of its bisections (kg m/s).
    pub p_tol: f64,
    pub strategies: Vec<Strategy>,
    pub cells: Vec<FamilyCell>,
    /// Per cell, per strategy in `strategies` order (`None`: no controller there).
    pub evals: Vec<Vec<Option<Evaluation>>>,
}

impl FamilyGrid {
    fn column(&self, strategy: Strategy) -> Option<usize> {
        self.strategies.iter().position(|s| *s == strategy)
    }

    /// How many cells are horizon-limited for `strategy`.
    pub fn horizon_limited(&self, strategy: Strategy) -> usize {
        self.column(strategy).map_or(0, |k| {
            self.evals
                .iter()
                .filter(|e| e[k].is_some_and(|v| v.horizon_limited))
                .count()
        })
    }
}

/// Evaluates every feasible cell of the family at `y_des` for every strategy, bisecting to
/// `p_tol` (`per_dim` cells per dimension). Along a row each bisection starts from the previous
/// cell's bounds; rows and strategies run in parallel.
pub fn family_grid(
    model: &Model,
    y_des: f64,
    strategies: &[Strategy],
    settings: &Settings,
    per_dim: usize,
    p_tol: f64,
) -> Result<FamilyGrid> {
    settings.validate()?;
    let coarse = Settings {
        p_tol,
        ..settings.clone()
    };
    coarse.validate()?;
    let rows = family_rows(model, y_des, settings, per_dim);
    if rows.is_empty() {
        return Err(unreachable(model, y_des, settings));
    }
    let jobs: Vec<(usize, Strategy)> = (0..rows.len())
        .flat_map(|r| strategies.iter().map(move |s| (r, *s)))
        .collect();
    let evaluated: Vec<Vec<Option<Evaluation>>> = jobs
        .par_iter()
        .map(|&(r, st)| {
            let mut last: Option<Bounds> = None;
            rows[r]
                .iter()
                .map(|cell| {
                    let theta = family_pose(model, y_des, cell).ok()?;
                    let e = evaluate(model, &theta, st, &coarse, last);
                    if let Some(e) = e {
                        last = Some(e.bounds());
                    }
                    e
                })
                .collect()
        })
        .collect();
    let ns = strategies.len();
    let mut cells = Vec::new();
    let mut evals = Vec::new();
    for (r, row) in rows.into_iter().enumerate() {
        for (i, cell) in row.into_iter().enumerate() {
            cells.push(cell);
            evals.push((0..ns).map(|k| evaluated[r * ns + k][i]).collect());
        }
    }
    Ok(FamilyGrid {
        y_com: y_des,
        per_dim: per_dim.max(2),
        p_tol,
        strategies: strategies.to_vec(),
        cells,
        evals,
    })
}

/// The continuation starts worth a local search at one height: each neighbouring height's
/// optimum in turn, unless its posture (`u[1..]`, in family-grid cells of
/// [`family_box`]) is within `pose.continuation_radius` of the height's own first-pass
/// optimum `own` or of a start already kept, on the same knee branch. The search along
/// `x_com` finds the symmetric pose of a posture from any `x_com`, so `x_com` is not compared.
/// With one link there is no posture and every distinct neighbour is kept.
pub fn continuation_starts(
    model: &Model,
    settings: &Settings,
    own: Option<&FamilyCell>,
    neighbours: &[FamilyCell],
) -> Vec<FamilyCell> {
    let (lo, hi) = family_box(model, settings);
    let cells = (settings.pose.robust_grid.max(2) - 1) as f64;
    let radius = settings.pose.continuation_radius;
    let near = |a: &FamilyCell, b: &FamilyCell| {
        if a.branch != b.branch || a.u.len() != b.u.len() {
            return false;
        }
        if a.u.len() <= 1 {
            return a.key() == b.key();
        }
        (1..a.u.len()).all(|j| {
            let width = (hi[j] - lo[j]) / cells;
            (a.u[j] - b.u[j]).abs() <= radius * width
        }) && (radius > 0.0 || a.key() == b.key())
    };
    let mut kept: Vec<FamilyCell> = Vec::new();
    for c in neighbours {
        if own.is_some_and(|o| near(o, c)) || kept.iter().any(|k| near(k, c)) {
            continue;
        }
        kept.push(c.clone());
    }
    kept
}

/// A robust pose with its bounds and cost.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RobustPose {
    pub pose: Pose,
    pub strategy: Strategy,
    pub evaluation: Evaluation,
    /// `(p+ + p-)^2` (kg^2 m^2 / s^2).
    pub cost: f64,
    /// [`score`] at the fine tolerance: what the search minimised.
    pub score: f64,
    /// Fine evaluations (each two bisections, plus two more for a horizon check).
    pub evaluations: usize,
    /// Fine evaluations found horizon-limited (never chosen while another pose is left).
    pub horizon_limited_evaluations: usize,
}

impl RobustPose {
    pub fn bounds(&self) -> Bounds {
        self.evaluation.bounds()
    }
}

/// Fine evaluations of one local run, in the order they were made.
type Evals = Vec<(FamilyCell, Option<Evaluation>)>;

const INFEASIBLE: f64 = 1e12;

/// Secant steps of one root search along `x_com`.
const MAX_ROOT_STEPS: usize = 8;

/// The asymmetry `p+ + p-` (kg m/s): positive when the forward bound is the larger.
fn asymmetry(b: &Bounds) -> f64 {
    b.p_plus + b.p_minus
}

struct Problem<'a> {
    model: &'a Model,
    y_des: f64,
    strategy: Strategy,
    settings: &'a Settings,
}

/// A place to start a local search: a cell, the asymmetry's slope along `x_com` there (kg m/s
/// per m) and the bounds expected there (a bisection guess).
#[derive(Debug, Clone)]
struct Start {
    cell: FamilyCell,
    slope: f64,
    guess: Option<Bounds>,
}

impl Problem<'_> {
    fn theta(&self, cell: &FamilyCell) -> std::result::Result<Vec<f64>, f64> {
        family_pose(self.model, self.y_des, cell)
    }

    fn eval(&self, cell: &FamilyCell, guess: Option<Bounds>) -> Option<Evaluation> {
        let theta = self.theta(cell).ok()?;
        if violation(self.model, &theta, self.settings) > 0.0 {
            return None;
        }
        evaluate(self.model, &theta, self.strategy, self.settings, guess)
    }

    fn effort(&self, cell: &FamilyCell) -> f64 {
        self.theta(cell)
            .ok()
            .and_then(|t| effort(self.model, &t).ok())
            .unwrap_or(f64::INFINITY)
    }

    fn score_of(&self, cell: &FamilyCell, e: &Evaluation) -> f64 {
        score(
            &e.bounds(),
            self.effort(cell),
            self.settings.p_tol,
            self.settings.pose.tie_weight,
        )
    }

    /// The symmetric pose along `x_com` at the posture of `start`: secant steps on the
    /// asymmetry from `start`'s `x_com` and slope, at the fine tolerance, until the asymmetry is
    /// within the resolution `2 p_tol` (at most [`MAX_ROOT_STEPS`] evaluations, all kept in
    /// `evals`). Returns the score of the best evaluation (a penalty if none is admissible) and
    /// the `x_com` and slope to start the next posture from.
    fn symmetric_at(&self, start: &Start, evals: &mut Evals) -> (f64, f64, f64) {
        let (lo, hi) = family_box(self.model, self.settings);
        let tol = 2.0 * self.settings.p_tol;
        let (mut x, mut slope, mut guess) = (start.cell.u[0], start.slope, start.guess);
        let mut prev: Option<(f64, f64)> = None;
        // The last admissible evaluation that was not horizon-limited: where to back off to when
        // a step lands on a horizon-limited pose (the symmetric pose may lie among them, and the
        // best admissible one is then at the edge of that region).
        let mut last_ok: Option<f64> = None;
        let mut best = (INFEASIBLE, x);
        for _ in 0..MAX_ROOT_STEPS {
            let mut cell = start.cell.clone();
            cell.u[0] = x.clamp(lo[0], hi[0]);
            let e = self.eval(&cell, guess);
            evals.push((cell.clone(), e));
            let Some(e) = e else {
                best.0 = best.0.min(self.penalty(&cell));
                match last_ok {
                    Some(ok) if (ok - cell.u[0]).abs() > 1e-6 => {
                        x = 0.5 * (ok + cell.u[0]);
                        continue;
                    }
                    _ => break,
                }
            };
            guess = Some(e.bounds());
            if e.horizon_limited {
                match last_ok {
                    Some(ok) if (ok - cell.u[0]).abs() > 1e-6 => {
                        x = 0.5 * (ok + cell.u[0]);
                        continue;
                    }
                    _ => break,
                }
            }
            let a = asymmetry(&e.bounds());
            let sc = self.score_of(&cell, &e);
            if sc < best.0 {
                best = (sc, cell.u[0]);
            }
            last_ok = Some(cell.u[0]);
            if a.abs() <= tol {
                break;
            }
            if let Some((xp, ap)) = prev
                && (cell.u[0] - xp).abs() > 0.0
                && a != ap
            {
                slope = (a - ap) / (cell.u[0] - xp);
            }
            if !(slope.is_finite() && slope != 0.0) {
                break;
            }
            prev = Some((cell.u[0], a));
            let next = (cell.u[0] - a / slope).clamp(lo[0], hi[0]);
            if next == cell.u[0] {
                break;
            }
            x = next;
        }
        (best.0, best.1, slope)
    }

    fn penalty(&self, cell: &FamilyCell) -> f64 {
        match self.theta(cell) {
            Ok(theta) => INFEASIBLE * (1.0 + violation(self.model, &theta, self.settings)),
            Err(miss) => INFEASIBLE * (2.0 + miss),
        }
    }

    /// One local search from `start`: Nelder-Mead over the posture coordinates `u[1..]`
    /// (normalised by the family box; the first simplex spans half a grid cell), each posture
    /// scored by its symmetric pose along `x_com` ([`Problem::symmetric_at`], started from the
    /// previous posture's root). With no posture coordinates (two links), one root search.
    fn local_run(&self, start: &Start) -> Evals {
        let mut evals: Evals = Vec::new();
        let (lo, hi) = family_box(self.model, self.settings);
        let d = start.cell.u.len();
        if d <= 1 {
            if d == 1 {
                self.symmetric_at(start, &mut evals);
            } else if let Some(e) = self.eval(&start.cell, start.guess) {
                evals.push((start.cell.clone(), Some(e)));
            }
            return evals;
        }
        let z0: Vec<f64> = (1..d)
            .map(|j| (start.cell.u[j] - lo[j]) / (hi[j] - lo[j]))
            .collect();
        let mut state = (start.cell.u[0], start.slope, start.guess);
        let cost = |z: &[f64]| {
            let mut cell = start.cell.clone();
            for (j, zj) in z.iter().enumerate() {
                cell.u[j + 1] = lo[j + 1] + zj * (hi[j + 1] - lo[j + 1]);
            }
            cell.u[0] = state.0;
            let from = Start {
                cell,
                slope: state.1,
                guess: state.2,
            };
            let before = evals.len();
            let (sc, x, slope) = self.symmetric_at(&from, &mut evals);
            if sc < INFEASIBLE {
                let last = evals[before..].iter().rev().find_map(|(_, e)| *e);
                state = (x, slope, last.map(|e| e.bounds()).or(state.2));
            }
            sc
        };
        let ps = &self.settings.pose;
        let half_cell = 0.5 / (ps.robust_grid.max(2) - 1) as f64;
        // Step inwards at the upper edge so the first simplex stays in the box.
        let step = if z0.iter().any(|z| z + half_cell > 1.0) {
            -half_cell
        } else {
            half_cell
        };
        super::neldermead::minimize(cost, &z0, step, ps.robust_iters, 0.0);
        evals
    }
}

/// The candidate with the least score among those not horizon-limited whose smaller bound is
/// at least `weak_fraction` of the strongest such candidate's (falling back to every candidate
/// when none is left), ties broken by the cell's coordinates so the answer does not depend on
/// any hash order.
fn least_score(
    cands: &[(FamilyCell, Evaluation, f64)],
    weak_fraction: f64,
) -> Option<&(FamilyCell, Evaluation, f64)> {
    let usable: Vec<&(FamilyCell, Evaluation, f64)> = {
        let fine: Vec<_> = cands.iter().filter(|c| !c.1.horizon_limited).collect();
        if fine.is_empty() {
            cands.iter().collect()
        } else {
            fine
        }
    };
    let strongest = usable
        .iter()
        .map(|c| c.1.bounds().min_magnitude())
        .fold(0.0, f64::max);
    usable
        .into_iter()
        .filter(|c| c.1.bounds().min_magnitude() >= weak_fraction * strongest)
        .min_by(|a, b| {
            a.2.total_cmp(&b.2)
                .then_with(|| a.0.branch.total_cmp(&b.0.branch))
                .then_with(|| {
                    a.0.u
                        .partial_cmp(&b.0.u)
                        .unwrap_or(std::cmp::Ordering::Equal)
                })
        })
}

/// The grid's cells for `strategy` as candidates `(cell, evaluation, score)` at the grid's
/// tolerance.
fn grid_candidates(
    model: &Model,
    grid: &FamilyGrid,
    strategy: Strategy,
    settings: &Settings,
) -> Vec<(FamilyCell, Evaluation, f64)> {
    let Some(k) = grid.column(strategy) else {
        return Vec::new();
    };
    grid.cells
        .iter()
        .zip(&grid.evals)
        .filter_map(|(cell, e)| {
            let e = e[k]?;
            let theta = family_pose(model, grid.y_com, cell).ok()?;
            let eff = effort(model, &theta).ok()?;
            let s = score(&e.bounds(), eff, grid.p_tol, settings.pose.tie_weight);
            Some((cell.clone(), e, s))
        })
        .collect()
}

/// The best cell of a grid by the same rule as the search (weak and horizon-limited poses left
/// out), with its evaluation and score at the grid's tolerance.
pub fn grid_optimum(
    model: &Model,
    grid: &FamilyGrid,
    strategy: Strategy,
    settings: &Settings,
) -> Option<(FamilyCell, Evaluation, f64)> {
    let cands = grid_candidates(model, grid, strategy, settings);
    least_score(&cands, settings.pose.weak_fraction).cloned()
}

/// Where the grid's rows cross symmetry: for every pair of neighbouring cells along `x_com`
/// (both evaluated, neither horizon-limited) whose asymmetries bracket 0, the interpolated
/// crossing as a [`Start`], with the steady-state effort there; least effort first. Crossings
/// whose interpolated smaller bound is below `weak_fraction` of the grid's strongest are left
/// out.
fn crossings(prob: &Problem, grid: &FamilyGrid, k: usize) -> Vec<(f64, Start)> {
    let usable = |e: &Option<Evaluation>| e.filter(|e| !e.horizon_limited);
    let strongest = grid
        .evals
        .iter()
        .filter_map(|e| usable(&e[k]))
        .map(|e| e.bounds().min_magnitude())
        .fold(0.0, f64::max);
    let weak = prob.settings.pose.weak_fraction * strongest;
    let mut out = Vec::new();
    for i in 1..grid.cells.len() {
        let (c0, c1) = (&grid.cells[i - 1], &grid.cells[i]);
        // A two-link family has only x_com (u of length 1): its one row is the whole grid.
        let same_row = c0.branch == c1.branch && !c0.u.is_empty() && c0.u[1..] == c1.u[1..];
        let (Some(e0), Some(e1)) = (usable(&grid.evals[i - 1][k]), usable(&grid.evals[i][k]))
        else {
            continue;
        };
        let (a0, a1) = (asymmetry(&e0.bounds()), asymmetry(&e1.bounds()));
        if !same_row || a0 * a1 > 0.0 || a0 == a1 {
            continue;
        }
        let t = a0 / (a0 - a1);
        let lerp = |p: f64, q: f64| p + t * (q - p);
        let mut cell = c0.clone();
        cell.u[0] = lerp(c0.u[0], c1.u[0]);
        let (b0, b1) = (e0.bounds(), e1.bounds());
        let guess = Bounds {
            p_plus: lerp(b0.p_plus, b1.p_plus),
            p_minus: lerp(b0.p_minus, b1.p_minus),
        };
        if guess.min_magnitude() < weak {
            continue;
        }
        let slope = (a1 - a0) / (c1.u[0] - c0.u[0]);
        let effort = prob.effort(&cell);
        out.push((
            effort,
            Start {
                cell,
                slope,
                guess: Some(guess),
            },
        ));
    }
    out.sort_by(|a, b| a.0.total_cmp(&b.0));
    out
}

/// The most symmetric-robust pose of `strategy` at `y_des`, ties by least effort.
///
/// The grid's rows locate where symmetry is crossed ([`crossings`]); from the `robust_starts`
/// least-effort crossings and from every `continuation` cell (a neighbouring height's optimum,
/// same `x_com` and posture) a local search walks the posture while keeping the pose symmetric
/// by secant steps along `x_com` at the fine tolerance. The answer is the least-score fine
/// evaluation, horizon-limited and weak poses left out (see [`grid_optimum`] for the rule).
pub fn robust_pose(
    model: &Model,
    y_des: f64,
    strategy: Strategy,
    settings: &Settings,
    grid: &FamilyGrid,
    continuation: &[FamilyCell],
) -> Result<RobustPose> {
    settings.validate()?;
    if grid.y_com.to_bits() != y_des.to_bits() {
        return Err(PendulumError::Settings(format!(
            "the family grid is for y_com = {} m, not {y_des} m",
            grid.y_com
        )));
    }
    let k = grid.column(strategy).ok_or_else(|| {
        PendulumError::Settings(format!("the family grid has no {strategy} bounds"))
    })?;
    let prob = Problem {
        model,
        y_des,
        strategy,
        settings,
    };
    let ps = &settings.pose;
    let cross = crossings(&prob, grid, k);
    // A typical slope for starts off the grid (continuation), from the crossings found.
    let slope = cross.first().map_or(-200.0, |c| c.1.slope);
    let mut starts: Vec<Start> = cross
        .iter()
        .take(ps.robust_starts)
        .map(|c| c.1.clone())
        .collect();
    starts.extend(continuation.iter().map(|c| Start {
        cell: c.clone(),
        slope,
        guess: None,
    }));
    if starts.is_empty() {
        // No row crosses symmetry: start from the grid's least-score cell.
        if let Some((cell, e, _)) = grid_optimum(model, grid, strategy, settings) {
            starts.push(Start {
                cell,
                slope,
                guess: Some(e.bounds()),
            });
        }
    }
    let mut seen = std::collections::HashSet::new();
    starts.retain(|s| seen.insert(s.cell.key()));
    let runs: Vec<Evals> = starts.par_iter().map(|s| prob.local_run(s)).collect();
    let mut fine: Vec<(FamilyCell, Evaluation, f64)> = Vec::new();
    let mut keys = std::collections::HashSet::new();
    for (cell, e) in runs.iter().flatten() {
        if let Some(e) = e
            && keys.insert(cell.key())
        {
            fine.push((cell.clone(), *e, prob.score_of(cell, e)));
        }
    }
    let limited = fine.iter().filter(|c| c.1.horizon_limited).count();
    let (cell, e, s) = least_score(&fine, ps.weak_fraction)
        .cloned()
        .ok_or_else(|| unreachable(model, y_des, settings))?;
    let theta = prob
        .theta(&cell)
        .map_err(|_| unreachable(model, y_des, settings))?;
    Ok(RobustPose {
        pose: Pose::new(model, &theta)?,
        strategy,
        evaluation: e,
        cost: e.bounds().asymmetry_cost(),
        score: s,
        evaluations: fine.len(),
        horizon_limited_evaluations: limited,
    })
}

/// [`robust_pose`] with its own family grid (`robust_grid` per dimension, `grid_p_tol`) and no
/// continuation: what the command line and a single height need.
pub fn robust_pose_alone(
    model: &Model,
    y_des: f64,
    strategy: Strategy,
    settings: &Settings,
) -> Result<RobustPose> {
    let ps = &settings.pose;
    let grid = family_grid(
        model,
        y_des,
        &[strategy],
        settings,
        ps.robust_grid,
        ps.grid_p_tol,
    )?;
    robust_pose(model, y_des, strategy, settings, &grid, &[])
}

#[cfg(test)]
mod tests {
    use super::*;

    fn evaluation(p: f64, m: f64, limited: bool) -> Evaluation {
        Evaluation {
            detail: BoundsDetail {
                bounds: Bounds {
                    p_plus: p,
                    p_minus: m,
                },
                limit_plus: None,
                limit_minus: None,
            },
            horizon_limited: limited,
        }
    }

    fn cell(u: f64) -> FamilyCell {
        FamilyCell {
            branch: 1.0,
            u: vec![u],
        }
    }

    fn cand(rest: f64, p: f64, m: f64, s: f64, limited: bool) -> (FamilyCell, Evaluation, f64) {
        (cell(rest), evaluation(p, m, limited), s)
    }

    #[test]
    fn the_choice_skips_horizon_limited_and_weak_poses() {
        let cands = vec![
            cand(0.1, 30.0, -30.0, 0.0, true), // symmetric, but only by the horizon
            cand(0.2, 5.0, -5.0, 0.0, false),  // symmetric and weak
            cand(0.3, 40.0, -38.0, 1.0, false),
            cand(0.4, 40.0, -30.0, 50.0, false),
        ];
        let best = least_score(&cands, 0.6).unwrap();
        assert_eq!(best.0.u, vec![0.3]);
        // With only limited poses left, the least score among them.
        let only = vec![cands[0].clone()];
        assert_eq!(least_score(&only, 0.6).unwrap().0.u, vec![0.1]);
    }

    #[test]
    fn the_score_ignores_asymmetry_within_the_resolution() {
        let b = Bounds {
            p_plus: 20.0,
            p_minus: -19.985,
        };
        assert_eq!(score(&b, 100.0, 0.01, 0.0), 0.0);
        let b = Bounds {
            p_plus: 20.0,
            p_minus: -19.0,
        };
        assert!((score(&b, 100.0, 0.01, 1e-3) - (0.98f64.powi(2) + 0.1)).abs() < 1e-12);
    }

    #[test]
    fn family_cells_round_trip_and_meet_the_height() {
        let model = Model::from_name("atlas3", 9.81).unwrap();
        let s = Settings::default();
        let rows = family_rows(&model, 0.76, &s, 12);
        let cells: usize = rows.iter().map(Vec::len).sum();
        // The box parametrisation is mostly admissible (a theta grid met 6 of 512 cells).
        assert!(cells > 60, "{cells} feasible cells");
        for row in &rows {
            for c in row {
                let th = family_pose(&model, 0.76, c).unwrap();
                assert_eq!(violation(&model, &th, &s), 0.0);
                let com = model.com(&th).unwrap();
                assert!((com.y - 0.76).abs() < 1e-12 && (com.x - c.u[0]).abs() < 1e-12);
                let back = FamilyCell::of(&model, &th);
                assert_eq!(back.branch, c.branch);
                assert!(back.u.iter().zip(&c.u).all(|(a, b)| (a - b).abs() < 1e-12));
            }
            // A row shares the torso angle.
            assert!(row.iter().all(|c| c.u[1] == row[0].u[1]));
        }
    }
    #[test]
    fn a_two_link_family_row_crosses_symmetry() {
        // Shank and thigh of Atlas: u = (x_com) alone, so every cell of a branch is one row.
        let atlas = Model::atlas3(9.81).unwrap();
        let model = Model::new(atlas.links()[..2].to_vec(), 9.81).unwrap();
        let s = Settings::default();
        let prob = Problem {
            model: &model,
            y_des: 0.5,
            strategy: Strategy::Lqr,
            settings: &s,
        };
        let eval = |p, m| Some(evaluation(p, m, false));
        let grid = FamilyGrid {
            y_com: 0.5,
            per_dim: 3,
            p_tol: 0.5,
            strategies: vec![Strategy::Lqr],
            cells: vec![cell(-0.02), cell(0.0), cell(0.02)],
            evals: vec![
                vec![eval(30.0, -20.0)],
                vec![eval(26.0, -24.0)],
                vec![eval(20.0, -30.0)],
            ],
        };
        let cross = crossings(&prob, &grid, 0);
        assert_eq!(cross.len(), 1, "one sign change of p+ + p- along x_com");
        let start = &cross[0].1;
        // Asymmetry +2 at 0.0 and -10 at 0.02: the crossing is a sixth of the way along.
        assert!((start.cell.u[0] - 0.02 / 6.0).abs() < 1e-12);
        assert!((start.slope - (-600.0)).abs() < 1e-9);
    }

    #[test]
    fn continuation_skips_neighbours_in_a_searched_basin_only() {
        let model = Model::atlas3(9.81).unwrap();
        let mut settings = Settings::default();
        settings.pose.robust_grid = 8;
        let (lo, hi) = family_box(&model, &settings);
        let cell_width = (hi[1] - lo[1]) / 7.0;
        let at = |branch: f64, x: f64, phi3: f64| FamilyCell {
            branch,
            u: vec![x, phi3],
        };
        let own = at(1.0, 0.05, 0.3);
        let neighbours = [
            // Same posture, another x_com: the root search along x_com lands on own.
            at(1.0, 0.12, 0.3 + 0.4 * cell_width),
            // Beyond half a cell: a basin not yet searched.
            at(1.0, 0.05, 0.3 + 0.6 * cell_width),
            // The other knee branch is always another basin.
            at(-1.0, 0.05, 0.3),
        ];
        let kept = continuation_starts(&model, &settings, Some(&own), &neighbours);
        assert_eq!(kept, neighbours[1..].to_vec());
        // Without a first-pass optimum, the second start is within half a cell of the first.
        let kept = continuation_starts(&model, &settings, None, &neighbours);
        assert_eq!(kept, vec![neighbours[0].clone(), neighbours[2].clone()]);
        // Radius 0: every distinct neighbour is a start; an identical one is not.
        settings.pose.continuation_radius = 0.0;
        let twice = [neighbours[0].clone(), neighbours[0].clone()];
        assert_eq!(
            continuation_starts(&model, &settings, Some(&own), &twice).len(),
            1
        );
        let kept = continuation_starts(&model, &settings, Some(&own), &neighbours);
        assert_eq!(kept, neighbours.to_vec());
    }
}
