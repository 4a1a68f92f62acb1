//! The trace player in headless Chromium: it opens with no console errors, its slider (driven
//! through the page's `#t=` link, which fires the slider's own `input` event) moves the figure,
//! and two screenshots at different times differ. Skips loudly where Chromium is missing.

#[path = "common/browser.rs"]
mod browser;
#[path = "common/png.rs"]
mod png;

use nalgebra::Vector3;
use stance::humanoid::Robot;
use stance::rbd::Data;
use stance::report::player::{Track, player_html};
use stance::report::stick_figure::{ContactLoad, Sole, StickFigure};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

const SOLE: Sole = Sole {
    front: 0.16,
    back: -0.06,
    half_width: 0.05,
};

/// One second of a synthetic arm swing (shoulder pitch 0 to -2 rad) on humanoid34, every
/// 20 ms, with each sole's four corners carrying a quarter of the weight; "fails" at 0.5 s.
fn track() -> Track {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("studies/models/humanoid34.urdf");
    let robot =
        Robot::from_urdf(&path, &["l_sole".into(), "r_sole".into()], &BTreeMap::new()).unwrap();
    let m = &robot.model;
    let shoulder = m.joints[m.joint_id("r_shoulder_pitch").unwrap()].idx_q;
    let weight = m.mass() * 9.81;
    let loads: Vec<ContactLoad> = (0..2)
        .flat_map(|foot| {
            SOLE.corners().map(|offset| ContactLoad {
                foot,
                offset,
                force: Vector3::new(0.0, 0.0, weight / 8.0),
            })
        })
        .collect();
    let mut data = Data::new(m);
    let frames = (0..=50)
        .map(|k| {
            let t = k as f64 * 0.02;
            let mut q = robot.q0.clone();
            q[shoulder] = -2.0 * t;
            (
                t,
                StickFigure::new(m, &mut data, &q, &robot.feet, &SOLE, &loads),
            )
        })
        .collect();
    Track {
        name: "swing".into(),
        title: "synthetic arm swing".into(),
        failure: Some((0.5, "r_sole heel edge lifted 5.0 mm".into())),
        frames,
    }
}

fn page() -> PathBuf {
    let dir = std::env::temp_dir().join(format!("stance-player-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let page = dir.join("player.html");
    std::fs::write(&page, player_html("test", &[track()], 1e-3, Some(0.005))).unwrap();
    page
}

#[test]
fn the_player_runs_without_errors_and_its_slider_moves_the_figure() {
    if browser::chromium().is_none() {
        return;
    }
    let page = page();
    let dir = page.parent().unwrap().to_path_buf();
    let probe = r##"({
        frames: DATA.tracks[0].frames.length,
        slider: Number(document.getElementById("slider").value),
        max: Number(document.getElementById("slider").max),
        time: document.getElementById("time").textContent,
        lines: document.querySelectorAll("#side line").length,
        failed: document.getElementById("side").classList.contains("failed"),
        speeds: [...document.querySelectorAll("#speed option")].map((o) => Number(o.value))
    })"##;
    let at0 = browser::run_page(&page, None, probe, 300).unwrap();
    assert!(at0.console_errors.is_empty(), "{:?}", at0.console_errors);
    let v: serde_json::Value = serde_json::from_str(&at0.probe).unwrap();
    assert_eq!(v["frames"], 51, "{v}");
    assert_eq!(
        (v["slider"].as_i64(), v["max"].as_i64()),
        (Some(0), Some(50)),
        "{v}"
    );
    assert_eq!(v["time"], "t = 0.000 s", "{v}");
    assert_eq!(v["failed"], false, "{v}");
    assert_eq!(
        v["speeds"],
        serde_json::json!([0.25, 0.5, 1, 1.5, 2]),
        "{v}"
    );
    // Ground + one per link + force arrows.
    assert!(v["lines"].as_i64().unwrap() > 30, "{v}");

    let at08 = browser::run_page(&page, Some("track=swing&t=0.8"), probe, 300).unwrap();
    assert!(at08.console_errors.is_empty(), "{:?}", at08.console_errors);
    let v: serde_json::Value = serde_json::from_str(&at08.probe).unwrap();
    assert_eq!(v["slider"], 40, "{v}");
    assert_eq!(v["time"], "t = 0.800 s", "{v}");
    assert_eq!(
        v["failed"], true,
        "past the failure the views turn red: {v}"
    );

    let (a, b) = (dir.join("t0.png"), dir.join("t08.png"));
    browser::screenshot(&page, None, &a, 1200, 760).unwrap();
    browser::screenshot(&page, Some("track=swing&t=0.8"), &b, 1200, 760).unwrap();
    let (pa, pb) = (png::load(&a).unwrap(), png::load(&b).unwrap());
    let moved = png::differing_pixels(&pa, &pb).unwrap();
    // The raised arm and the red frames: thousands of pixels, not a changed digit.
    assert!(
        moved > 2000,
        "only {moved} pixels differ between t = 0 and t = 0.8 s"
    );
    assert!(png::red_pixels(&pb) > png::red_pixels(&pa) + 500);
    std::fs::remove_dir_all(&dir).unwrap();
}
