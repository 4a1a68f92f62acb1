//! Writes the minimal system of one TMSR task of a study file (its robot, feet, pose and task
//! definition) as `A.csv`, `B.csv`, `C.csv`: the input of `stance reduce` and of the scipy
//! cross-checks (`tools/fbr_scipy.py`).
//!
//! `cargo run --release --example task_system -- STUDY.toml TASK DIR`

use anyhow::{Context, bail};
use stance::humanoid::{
    LinearizeOptions, Robot, TaskSpec, linearize, minimal_realization, task_output,
};
use stance::lti::write_matrix_csv;
use std::collections::BTreeMap;
use std::path::PathBuf;

fn main() -> anyhow::Result<()> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let [study, task, dir] = args.as_slice() else {
        bail!("usage: task_system STUDY.toml TASK DIR");
    };
    let study = PathBuf::from(study);
    let doc: toml::Value = toml::from_str(&std::fs::read_to_string(&study)?)?;
    let model = doc.get("model").context("no [model]")?;
    let urdf = study
        .parent()
        .unwrap_or(std::path::Path::new("."))
        .join(model["urdf"].as_str().context("model.urdf")?);
    let feet: Vec<String> = model["feet"].clone().try_into()?;
    let pose: BTreeMap<String, f64> = match model.get("pose") {
        Some(p) => p.clone().try_into()?,
        None => BTreeMap::new(),
    };
    let spec: TaskSpec = doc
        .get("tasks")
        .and_then(|t| t.get(task.as_str()))
        .with_context(|| format!("no [tasks.{task}]"))?
        .clone()
        .try_into()?;
    let robot = Robot::from_urdf(&urdf, &feet, &pose)?;
    let lin = linearize(&robot, &LinearizeOptions::default())?;
    let min = minimal_realization(&lin)?;
    let out = task_output(&lin, task, &spec)?;
    let c = min.output(&out.c);
    let dir = PathBuf::from(dir);
    std::fs::create_dir_all(&dir)?;
    for (name, m) in [("A.csv", &min.a), ("B.csv", &min.b), ("C.csv", &c)] {
        write_matrix_csv(&dir.join(name), m.as_ref())?;
    }
    eprintln!(
        "{}: n = {}, m = {}, p = {}",
        dir.display(),
        min.a.nrows(),
        min.b.ncols(),
        c.nrows()
    );
    Ok(())
}
