//! Solves the FBR Riccati equation `A^T N + N A - N B B^T N + C^T C + eps I = 0` with stance's
//! `care` for matrices given as CSV files and writes `N.csv`: the stance half of
//! `tools/riccati_check.py`.
//!
//! `cargo run --release --example care_csv -- A.csv B.csv C.csv N.csv [eps]` (eps 1e-8)

use stance::linalg::Mat;
use stance::lti::{care, read_matrix_csv, write_matrix_csv};
use std::path::Path;

fn main() -> anyhow::Result<()> {
    faer::set_global_parallelism(faer::Par::Seq);
    let args: Vec<String> = std::env::args().skip(1).collect();
    let (files, eps) = match args.as_slice() {
        [a, b, c, n] => ([a, b, c, n], 1e-8),
        [a, b, c, n, eps] => ([a, b, c, n], eps.parse::<f64>()?),
        _ => anyhow::bail!("usage: care_csv A.csv B.csv C.csv N.csv [eps]"),
    };
    let a = read_matrix_csv(Path::new(files[0]))?;
    let b = read_matrix_csv(Path::new(files[1]))?;
    let c = read_matrix_csv(Path::new(files[2]))?;
    let mut q = c.transpose() * &c;
    for i in 0..q.nrows() {
        q[(i, i)] += eps;
    }
    let r = Mat::identity(b.ncols(), b.ncols());
    let n = care(a.as_ref(), b.as_ref(), q.as_ref(), r.as_ref())?;
    write_matrix_csv(Path::new(files[3]), n.as_ref())?;
    Ok(())
}
