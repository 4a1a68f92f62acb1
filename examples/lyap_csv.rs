//! Solves `A X + X A^T + W = 0` with stance's Lyapunov solver (`lti::lyap`) for matrices given
//! as CSV files, and writes `X.csv`: the stance half of `tools/gramian_check.py`.
//!
//! `cargo run --release --example lyap_csv -- A.csv W.csv X.csv`

use stance::lti::{lyap, read_matrix_csv, write_matrix_csv};
use std::path::Path;

fn main() -> anyhow::Result<()> {
    faer::set_global_parallelism(faer::Par::Seq);
    let args: Vec<String> = std::env::args().skip(1).collect();
    let [a, w, x] = args.as_slice() else {
        anyhow::bail!("usage: lyap_csv A.csv W.csv X.csv");
    };
    let (a, w) = (
        read_matrix_csv(Path::new(a))?,
        read_matrix_csv(Path::new(w))?,
    );
    let sol = lyap(a.as_ref(), w.as_ref())?;
    write_matrix_csv(Path::new(x), sol.as_ref())?;
    Ok(())
}
