//! Writes the minimal foot-constrained TALOS system at the zero pose (feet `left_sole_link`,
//! `right_sole_link`; task `whole`: all full states as outputs, mapped to the minimal states)
//! as `A.csv`, `B.csv`, `C.csv`, the input of `stance reduce` and `tools/msr_scipy.py`.
//! The URDF comes from `make models` (not committed), so the matrices are generated, not stored.
//!
//! `cargo run --release --example talos_system -- DIR [URDF]`

use stance::humanoid::{LinearizeOptions, Robot, linearize, minimal_realization};
use stance::lti::write_matrix_csv;
use std::collections::BTreeMap;
use std::path::PathBuf;

fn main() -> anyhow::Result<()> {
    let mut args = std::env::args().skip(1);
    let dir = PathBuf::from(args.next().unwrap_or_else(|| "talos_system".to_string()));
    let urdf = args
        .next()
        .unwrap_or_else(|| ".models/talos/talos_reduced.urdf".to_string());
    let feet = ["left_sole_link".to_string(), "right_sole_link".to_string()];
    let robot = Robot::from_urdf(urdf.as_ref(), &feet, &BTreeMap::new())?;
    let lin = linearize(&robot, &LinearizeOptions::default())?;
    let min = minimal_realization(&lin)?;
    // Task `whole`: C = I on the full state, C_m = Um^T.
    let c = min.um.transpose().to_owned();
    std::fs::create_dir_all(&dir)?;
    for (name, m) in [("A.csv", &min.a), ("B.csv", &min.b), ("C.csv", &c)] {
        write_matrix_csv(&dir.join(name), m.as_ref())?;
    }
    eprintln!(
        "{}: n = {}, m = {}, p = {} (full state {})",
        dir.display(),
        min.a.nrows(),
        min.b.ncols(),
        c.nrows(),
        lin.a.nrows()
    );
    Ok(())
}
