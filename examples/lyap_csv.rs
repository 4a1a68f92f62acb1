//! Solves `A X + X A^T + W = 0` (or, with `--transposed`, `A^T X + X A + W = 0` from the same
//! factorisation of `A`, as the observability gramian of balanced truncation is solved) with
//! stance's Lyapunov solver, for matrices given as CSV files, and writes `X.csv`: the stance
//! half of `tools/gramian_check.py`.
//!
//! `cargo run --release --example lyap_csv -- A.csv W.csv X.csv [--transposed]`

use stance::lti::{LyapSolver, read_matrix_csv, write_matrix_csv};
use std::path::Path;

fn main() -> anyhow::Result<()> {
    faer::set_global_parallelism(faer::Par::Seq);
    let args: Vec<String> = std::env::args().skip(1).collect();
    let (files, transposed) = match args.as_slice() {
        [a, w, x] => ([a, w, x], false),
        [a, w, x, flag] if flag == "--transposed" => ([a, w, x], true),
        _ => anyhow::bail!("usage: lyap_csv A.csv W.csv X.csv [--transposed]"),
    };
    let a = read_matrix_csv(Path::new(files[0]))?;
    let w = read_matrix_csv(Path::new(files[1]))?;
    let solver = LyapSolver::new(a.as_ref())?;
    let sol = if transposed {
        solver.solve_transposed(w.as_ref())?
    } else {
        solver.solve(w.as_ref())?
    };
    write_matrix_csv(Path::new(files[2]), sol.as_ref())?;
    Ok(())
}
