//! `stance reduce`: MSR on matrices given as plain CSV files.

use crate::linalg::Mat;
use crate::lti::{self, MsrOptions, StateSpace};
use anyhow::{Context, Result, bail};
use std::path::{Path, PathBuf};
use std::time::Instant;

/// Inputs of `stance reduce`.
#[derive(Clone, Debug)]
pub struct ReduceArgs {
    pub a: PathBuf,
    pub b: PathBuf,
    pub c: PathBuf,
    pub q: Option<PathBuf>,
    pub r: Option<PathBuf>,
    pub out: PathBuf,
    pub pole_tol: f64,
    pub regularization: f64,
    pub stability_margin: f64,
    pub rounding_runs: usize,
    pub rounding_perturbation: f64,
    /// How many times MSR runs in this process (at least 1): `msr_seconds` is the fastest,
    /// `msr_seconds_each` every one, the first being a cold start (caches, thread pool).
    pub repeat: usize,
}

fn expect_shape(path: &Path, m: &Mat, rows: usize, cols: usize, why: &str) -> Result<()> {
    if m.nrows() != rows || m.ncols() != cols {
        bail!(
            "{}: matrix is {}x{}, expected {rows}x{cols} ({why})",
            path.display(),
            m.nrows(),
            m.ncols()
        );
    }
    Ok(())
}

fn expect_symmetric(path: &Path, m: &Mat) -> Result<()> {
    let n = m.nrows();
    let scale = crate::linalg::max_abs(m.as_ref()).max(1.0);
    for i in 0..n {
        for j in 0..i {
            if (m[(i, j)] - m[(j, i)]).abs() > 1e-12 * scale {
                bail!(
                    "{}: weight matrix is not symmetric (entries ({},{}) and ({},{}) differ)",
                    path.display(),
                    i + 1,
                    j + 1,
                    j + 1,
                    i + 1
                );
            }
        }
    }
    Ok(())
}

/// Reads the matrices, runs MSR, writes `Ar.csv Br.csv Cr.csv Tr.csv hsv.csv` into `out` and
/// returns the JSON summary line. Every input is checked, and the reduction done, before the
/// first file is written, so bad input writes nothing.
pub fn reduce(args: &ReduceArgs) -> Result<serde_json::Value> {
    let start = Instant::now();
    let a = lti::read_matrix_csv(&args.a)?;
    let b = lti::read_matrix_csv(&args.b)?;
    let c = lti::read_matrix_csv(&args.c)?;
    let n = a.nrows();
    expect_shape(&args.a, &a, n, n, "A must be square")?;
    expect_shape(
        &args.b,
        &b,
        n,
        b.ncols(),
        &format!("B needs one row per state, A is {n}x{n}"),
    )?;
    expect_shape(
        &args.c,
        &c,
        c.nrows(),
        n,
        &format!("C needs one column per state, A is {n}x{n}"),
    )?;
    let m = b.ncols();
    let q = match &args.q {
        Some(p) => {
            let q = lti::read_matrix_csv(p)?;
            expect_shape(p, &q, n, n, "Q weights the states")?;
            expect_symmetric(p, &q)?;
            lti::util::check_psd("Q", q.as_ref()).with_context(|| format!("{}", p.display()))?;
            Some(q)
        }
        None => None,
    };
    let r = match &args.r {
        Some(p) => {
            let r = lti::read_matrix_csv(p)?;
            expect_shape(p, &r, m, m, "R weights the inputs")?;
            expect_symmetric(p, &r)?;
            lti::util::check_spd("R", r.as_ref()).with_context(|| format!("{}", p.display()))?;
            Some(r)
        }
        None => None,
    };
    let sys = StateSpace::new(a, b, c)?;
    let opts = MsrOptions {
        q,
        r,
        pole_tol: args.pole_tol,
        fbr_regularization: args.regularization,
        stability_margin: args.stability_margin,
        rounding_runs: args.rounding_runs,
        rounding_perturbation: args.rounding_perturbation,
        ..MsrOptions::default()
    };
    // faer's threads pay off only on large systems; below a few hundred states they cost
    // more than they gain (humanoid, n = 44: 14 ms threaded, 6 ms sequential).
    if sys.n() < 300 {
        faer::set_global_parallelism(faer::Par::Seq);
    }
    if args.repeat == 0 {
        bail!("--repeat must be at least 1");
    }
    // Repeated runs give the same answer bit for bit (MSR is deterministic); they are for
    // timing a warm process, as scipy's loop is timed (tools/msr_scipy.py: fastest of 3).
    let mut each = Vec::with_capacity(args.repeat);
    let mut first = None;
    for _ in 0..args.repeat {
        let msr_start = Instant::now();
        let res = lti::msr(&sys, &opts).with_context(|| {
            format!(
                "minimum stable reduction of the system in {}, {}, {}",
                args.a.display(),
                args.b.display(),
                args.c.display()
            )
        })?;
        each.push(msr_start.elapsed().as_secs_f64());
        first.get_or_insert(res);
    }
    let res = first.expect("at least one run");
    let msr_seconds = each.iter().copied().fold(f64::INFINITY, f64::min);
    let hidden = hidden_unstable_modes(&sys, &res.open_loop_poles, args.pole_tol)?;
    let seconds = start.elapsed().as_secs_f64();
    let hsv = Mat::from_fn(res.hsv.len(), 1, |i, _| res.hsv[i]);
    write_all_or_none(
        &args.out,
        &[
            ("Ar.csv", &res.ar),
            ("Br.csv", &res.br),
            ("Cr.csv", &res.cr),
            ("Tr.csv", &res.tr),
            ("hsv.csv", &hsv),
        ],
    )?;
    let at = |r: Option<usize>| {
        r.and_then(|k| res.check_at(k)).map(
            |s| serde_json::json!({"abscissa_per_s": s.abscissa, "bound_per_s": s.abscissa_bound}),
        )
    };
    Ok(serde_json::json!({
        "r_min": res.r_min,
        "decided": res.decided,
        "decided_by_bounds": res.decided_by_bounds,
        "rounding_reruns": res.rounding_reruns,
        "rounding_perturbation": args.rounding_perturbation,
        "abscissa_r_min": at(Some(res.r_min)),
        "abscissa_below": at(res.r_min.checked_sub(1)),
        "n": res.n,
        "unstable": res.open_loop.unstable,
        "stable": res.open_loop.stable,
        "marginal": res.open_loop.marginal,
        "undecided": res.open_loop.undecided,
        "unobservable_unstable": hidden.iter().map(|l| serde_json::json!({"re": l.re, "im": l.im})).collect::<Vec<_>>(),
        "warnings": unobservable_warning(&hidden, args.regularization).into_iter().collect::<Vec<_>>(),
        "seconds": seconds,
        "msr_seconds": msr_seconds,
        "msr_seconds_each": each,
    }))
}

/// The open loop's unstable poles that C cannot see (PBH, relative tolerance 1e-8).
fn hidden_unstable_modes(
    sys: &StateSpace,
    open_loop: &[lti::Pole],
    pole_tol: f64,
) -> Result<Vec<crate::linalg::C64>> {
    let unstable: Vec<_> = open_loop
        .iter()
        .filter(|p| p.class(pole_tol) == lti::PoleClass::Unstable)
        .map(|p| p.value)
        .collect();
    Ok(lti::pbh_unobservable(
        sys.a.as_ref(),
        sys.c.as_ref(),
        &unstable,
        1e-8,
    )?)
}

/// Why an answer over hidden unstable modes needs a second look.
fn unobservable_warning(hidden: &[crate::linalg::C64], eps: f64) -> Option<String> {
    if hidden.is_empty() {
        return None;
    }
    let list: Vec<String> = hidden
        .iter()
        .map(|l| match l.im {
            0.0 => format!("{:+.4e}", l.re),
            im => format!(
                "{:+.4e} {} {:.4e}i",
                l.re,
                if im < 0.0 { '-' } else { '+' },
                im.abs()
            ),
        })
        .collect();
    Some(format!(
        "{} unstable open-loop pole(s) cannot be seen by C ({}): the balanced reduction ranks \
         them only through the regularisation eps = {eps:e} of FBR's Riccati equation, so r_min \
         says nothing about how the task output weighs them; add outputs that see them, or check \
         the reduced controller on the full system",
        hidden.len(),
        list.join(", ")
    ))
}

/// Writes every matrix under a temporary name first and renames them only when all were
/// written, so a failure (a full disk, a non-finite entry) leaves none of them behind.
fn write_all_or_none(out: &Path, files: &[(&str, &Mat)]) -> Result<()> {
    std::fs::create_dir_all(out)
        .with_context(|| format!("creating output folder {}", out.display()))?;
    if let Some((name, _)) = files.iter().find(|(name, _)| out.join(name).is_dir()) {
        bail!(
            "{} is a directory; cannot write the reduced matrix there",
            out.join(name).display()
        );
    }
    let mut staged = Vec::new();
    let written = files.iter().try_for_each(|(name, mat)| {
        let tmp = out.join(format!(".{name}.{}.staged", std::process::id()));
        staged.push(tmp.clone());
        lti::write_matrix_csv(&tmp, mat.as_ref())
            .with_context(|| format!("writing {}", out.join(name).display()))
    });
    if let Err(e) = written {
        for t in &staged {
            let _ = std::fs::remove_file(t);
        }
        return Err(e);
    }
    for (tmp, (name, _)) in staged.iter().zip(files) {
        let dst = out.join(name);
        std::fs::rename(tmp, &dst).with_context(|| format!("writing {}", dst.display()))?;
    }
    Ok(())
}
