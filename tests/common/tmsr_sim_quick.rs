//! The shipped `tmsr_sim` study run quick from a test, with the file edited first: shared by
//! the lift-sweep and contact-sweep tests.

use std::path::{Path, PathBuf};

/// The shipped study file with its URDF made absolute and `edit` applied, run quick into
/// `dir/out`; returns the study's output folder.
pub fn quick_study(dir: &Path, edit: impl FnOnce(String) -> String) -> PathBuf {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let mut text = std::fs::read_to_string(root.join("studies/tmsr_sim.toml")).unwrap();
    let urdf = root.join("studies/models/humanoid34.urdf");
    text = text.replace(
        "urdf = \"models/humanoid34.urdf\"",
        &format!("urdf = {:?}", urdf.to_str().unwrap()),
    );
    std::fs::create_dir_all(dir).unwrap();
    let file = dir.join("tmsr_sim.toml");
    std::fs::write(&file, edit(text)).unwrap();
    let opts = stance::study::RunOptions {
        out: dir.join("out"),
        quick: true,
        jobs: Some(2),
        fresh: true,
        ..Default::default()
    };
    let outcomes = stance::study::run_files(&[file], &opts).unwrap();
    assert!(outcomes[0].error.is_none(), "{:?}", outcomes[0].error);
    dir.join("out/tmsr_sim")
}
