//! Every study under `studies/` runs with its `[quick]` settings and writes what the report
//! promises: a summary with computed verdicts, complete CSV tables and SVG figures, an index.

use std::path::{Path, PathBuf};

fn study_files() -> Vec<PathBuf> {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("studies");
    let mut v: Vec<PathBuf> = std::fs::read_dir(&dir)
        .expect("studies/ exists")
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|e| e == "toml"))
        .collect();
    v.sort();
    v
}

#[test]
fn every_study_runs_quick_and_writes_its_outputs() {
    let out = std::env::temp_dir().join(format!("stance-quick-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&out);
    let files = study_files();
    assert!(!files.is_empty());
    let opts = stance::study::RunOptions {
        out: out.clone(),
        quick: true,
        jobs: Some(2),
        fresh: true,
        ..Default::default()
    };
    let outcomes = stance::study::run_files(&files, &opts).expect("study files load");
    for o in &outcomes {
        assert!(
            o.error.is_none(),
            "{} failed: {:#}",
            o.name,
            o.error.as_ref().unwrap()
        );
        // A staged run (`--stage`, `stance slurm`) relies on the kind's declared stages.
        assert_eq!(o.stage_mismatch, None, "{}", o.name);
        let dir = out.join(&o.name);
        let summary: serde_json::Value =
            serde_json::from_slice(&std::fs::read(dir.join("summary.json")).unwrap()).unwrap();
        assert_eq!(summary["study"], o.name.as_str());
        assert_eq!(summary["quick"], true);
        for c in summary["claims"].as_array().unwrap() {
            let v = c["verdict"].as_str().unwrap();
            assert!(
                ["reproduced", "differs", "not_run", "undecided"].contains(&v),
                "{v}"
            );
            for k in ["id", "paper", "claim", "paper_value", "ours"] {
                assert!(c[k].is_string(), "claim field {k} in {}", o.name);
            }
        }
        for t in summary["tables"].as_array().unwrap() {
            let mut r = csv::Reader::from_path(dir.join(t.as_str().unwrap())).unwrap();
            let width = r.headers().unwrap().len();
            for rec in r.records() {
                assert_eq!(rec.unwrap().len(), width, "ragged CSV {t} in {}", o.name);
            }
        }
        for f in summary["figures"].as_array().unwrap() {
            let svg = std::fs::read_to_string(dir.join(f.as_str().unwrap())).unwrap();
            assert!(
                svg.starts_with("<svg") && svg.trim_end().ends_with("</svg>"),
                "{f}"
            );
        }
        variant_whys_match_the_verdicts(&dir, &summary);
        // No temporary files are left behind.
        for e in std::fs::read_dir(&dir).unwrap() {
            let name = e.unwrap().file_name().into_string().unwrap();
            assert!(!name.ends_with(".tmp"), "left {name} behind");
        }
    }
    // tmsr_sim's quick profile bisects one push bound and scans 50 N and 100 N: the scan's
    // rows agree with its summary.
    let sim = out.join("tmsr_sim");
    let mut scan = csv::Reader::from_path(sim.join("push_scan.csv")).unwrap();
    let pushes: Vec<f64> = scan
        .records()
        .map(|r| r.unwrap()[3].parse().unwrap())
        .collect();
    assert_eq!(pushes, [50.0, 100.0]);
    let summary: serde_json::Value =
        serde_json::from_slice(&std::fs::read(sim.join("summary.json")).unwrap()).unwrap();
    assert_eq!(summary["push_scan"]["step_n"], 50.0);
    // The quick success maps: 3 models x a 2 x 2 grid x 2 lift rules, and a claim per motion.
    for motion in ["hip_rock", "arm_swing"] {
        let mut map =
            csv::Reader::from_path(sim.join(format!("success_map_{motion}.csv"))).unwrap();
        let rules: Vec<String> = map.records().map(|r| r.unwrap()[6].to_string()).collect();
        assert_eq!(rules.len(), 24, "{motion}");
        assert_eq!(
            rules.iter().filter(|r| *r == "edge").count(),
            12,
            "{motion}"
        );
        let id = format!("tmsr_sim_map_{motion}_msr");
        assert!(
            summary["claims"]
                .as_array()
                .unwrap()
                .iter()
                .any(|c| c["id"] == id.as_str()),
            "{id}"
        );
    }
    map_whys_match_the_maps(&sim, &summary);
    assert!(summary["push_scan"]["interval_everywhere"].is_boolean());
    // The integrator check compares a push bound only where the scan found the survived pushes
    // an interval (elsewhere the bisection's edge follows rounding), and its claim says which
    // it left out.
    let mut check = csv::Reader::from_path(sim.join("integrator_check_push_bounds.csv")).unwrap();
    let col = check
        .headers()
        .unwrap()
        .iter()
        .position(|h| h == "survived_pushes_an_interval")
        .unwrap();
    let interval: Vec<String> = check
        .records()
        .map(|r| r.unwrap()[col].to_string())
        .collect();
    let everywhere = summary["push_scan"]["interval_everywhere"]
        .as_bool()
        .unwrap();
    assert_eq!(interval, [everywhere.to_string()]);
    let claim = summary["claims"]
        .as_array()
        .unwrap()
        .iter()
        .find(|c| c["id"] == "tmsr_sim_integrator_push_bounds")
        .unwrap();
    let ours = claim["ours"].as_str().unwrap();
    assert_eq!(ours.contains("not compared"), !everywhere, "{ours}");
    if !everywhere {
        assert_eq!(claim["verdict"], "not_run", "{ours}");
    }
    pictures_and_traces(&out, &summary);
    // Table I's numbers against stored references: the paper's pole split 14 / 14 / 16 with
    // nothing undecided, and every task's r_min decided at pole_tol = 1e-8 (the smallest that
    // decides them all on humanoid34) equal to the 14 unstable poles.
    let t1 = out.join("tmsr_table1");
    let mut table = csv::Reader::from_path(t1.join("table1.csv")).unwrap();
    let head = table.headers().unwrap().clone();
    let col = |name: &str| head.iter().position(|h| h == name).unwrap();
    for rec in table.records() {
        let rec = rec.unwrap();
        let split: Vec<&str> = ["unstable", "stable", "marginal", "undecided"]
            .iter()
            .map(|c| &rec[col(c)])
            .collect();
        assert_eq!(split, ["14", "14", "16", "0"], "{rec:?}");
    }
    let mut tols = csv::Reader::from_path(t1.join("r_min_vs_pole_tol.csv")).unwrap();
    let at_1e8: Vec<(String, String, String)> = tols
        .records()
        .map(|r| r.unwrap())
        .filter(|r| r[1].parse::<f64>().unwrap() == 1e-8)
        .map(|r| (r[0].to_string(), r[2].to_string(), r[3].to_string()))
        .collect();
    assert_eq!(at_1e8.len(), 4, "{at_1e8:?}");
    for (task, r_min, decided) in &at_1e8 {
        assert_eq!((r_min.as_str(), decided.as_str()), ("14", "true"), "{task}");
    }
    undecided_whys_match_the_abscissae(&t1);
    stored_references_hold(&out);
    figures_render(&out, &outcomes);
    let index = std::fs::read_to_string(out.join("index.html")).unwrap();
    for o in &outcomes {
        assert!(index.contains(&format!("id=\"{}\"", o.name)));
    }
    std::fs::remove_dir_all(&out).unwrap();
}

/// Each undecided Table I claim's `why` names the orders that `abscissa_vs_r.csv` shows with a
/// rightmost pole whose error disc contains MSR's tolerance (1e-9), below the r_min that
/// `table1.csv` gives.
fn undecided_whys_match_the_abscissae(t1: &Path) {
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(t1.join("summary.json")).unwrap()).unwrap();
    let mut picked = std::collections::BTreeMap::new();
    for rec in csv::Reader::from_path(t1.join("table1.csv"))
        .unwrap()
        .deserialize::<std::collections::BTreeMap<String, String>>()
    {
        let rec = rec.unwrap();
        picked.insert(
            rec["task"].clone(),
            (rec["r_min"].clone(), rec["decided"].clone()),
        );
    }
    let abscissae: Vec<(String, usize, f64, f64)> =
        csv::Reader::from_path(t1.join("abscissa_vs_r.csv"))
            .unwrap()
            .records()
            .map(|r| {
                let r = r.unwrap();
                (
                    r[0].to_string(),
                    r[1].parse().unwrap(),
                    r[2].parse().unwrap(),
                    r[3].parse().unwrap(),
                )
            })
            .collect();
    let mut checked = 0;
    for (task, (r_min, decided)) in &picked {
        let claim = summary["claims"]
            .as_array()
            .unwrap()
            .iter()
            .find(|c| c["id"] == format!("tmsr_rmin_{task}"))
            .unwrap();
        let why = claim["why"].as_str().unwrap_or("");
        if decided == "true" {
            assert!(why.is_empty(), "{task}: {why}");
            continue;
        }
        assert_eq!(claim["verdict"], "undecided");
        let k: usize = r_min.parse().unwrap();
        let below: Vec<usize> = abscissae
            .iter()
            .filter(|(t, r, a, _)| t == task && *r < k && !a.is_nan())
            .map(|x| x.1)
            .collect();
        let straddling: Vec<usize> = abscissae
            .iter()
            .filter(|(t, r, a, b)| t == task && *r < k && a - b <= 1e-9 && a + b > 1e-9)
            .map(|x| x.1)
            .collect();
        assert!(
            !straddling.is_empty(),
            "{task}: nothing straddles below {k}"
        );
        let expect = if straddling == below {
            format!(
                "every order tried below {k} ({}-{}) has",
                straddling[0],
                straddling[straddling.len() - 1]
            )
        } else {
            format!(
                "{} of the {} orders tried below {k}",
                straddling.len(),
                below.len()
            )
        };
        assert!(
            why.starts_with("At pole_tol = 1e-9, ") && why.contains(&expect),
            "{task}: {why:?}, expected {expect:?}"
        );
        checked += 1;
    }
    // humanoid34 at MSR's 1e-9: every task is undecided (README, Table I).
    assert_eq!(checked, 4);
}

/// Where a study ran variants, each claim's `why` says what `claims_by_variant.csv` shows: the
/// readings under which a claim that fails in the baseline holds, or that none does; or the
/// readings under which a claim that holds in the baseline does not.
fn variant_whys_match_the_verdicts(dir: &Path, summary: &serde_json::Value) {
    let Ok(mut table) = csv::Reader::from_path(dir.join("claims_by_variant.csv")) else {
        return;
    };
    for row in table.records().map(|r| r.unwrap()) {
        let claim = summary["claims"]
            .as_array()
            .unwrap()
            .iter()
            .find(|c| c["id"] == row[0])
            .unwrap();
        let why = claim["why"].as_str().unwrap_or("");
        let variants: Vec<&str> = row.iter().skip(2).filter(|v| *v != "absent").collect();
        let held = variants.iter().filter(|v| **v == "reproduced").count();
        let expect = match (&row[1] == "reproduced", held) {
            (false, 0) if !variants.is_empty() => "Not reproduced under any",
            (false, n) if n > 0 => "Reproduced under",
            (true, n) if n < variants.len() => "Holds under the baseline reading",
            _ => "",
        };
        // A study may explain a claim from its own results first; the variants' sentence
        // follows.
        assert!(
            why.contains(expect),
            "{}: {why:?}, expected {expect:?}",
            &row[0]
        );
        if expect.is_empty() {
            assert!(!why.contains("[variants]"), "{}: {why}", &row[0]);
        }
    }
}

/// A claim's `why` that reads a success map ("R2 at MSR's order succeeds on k") counts what
/// the map's CSV holds for that model, order set and the study's lift rule (edge).
fn map_whys_match_the_maps(sim: &Path, summary: &serde_json::Value) {
    let mut read = 0;
    for c in summary["claims"].as_array().unwrap() {
        let Some(why) = c["why"].as_str() else {
            continue;
        };
        let Some((head, tail)) = why.split_once(" succeeds on ") else {
            continue;
        };
        let k: usize = tail
            .split(|ch: char| !ch.is_ascii_digit())
            .next()
            .unwrap()
            .parse()
            .unwrap();
        let (label, set) = if let Some(h) = head.strip_suffix(" at MSR's order") {
            (h.rsplit(' ').next().unwrap(), "msr")
        } else {
            let h = head.strip_suffix(" at the paper's order").expect(why);
            (h.rsplit(' ').next().unwrap(), "paper")
        };
        let motion = if why.contains("tmsr_sim_map_hip_rock_") {
            "hip_rock"
        } else {
            assert!(why.contains("tmsr_sim_map_arm_swing_"), "{why}");
            "arm_swing"
        };
        let mut map =
            csv::Reader::from_path(sim.join(format!("success_map_{motion}.csv"))).unwrap();
        let wins = map
            .records()
            .map(|r| r.unwrap())
            .filter(|r| &r[0] == label && &r[2] == set && &r[6] == "edge" && &r[7] == "success")
            .count();
        assert_eq!(wins, k, "{}: {why}", c["id"]);
        read += 1;
    }
    assert!(read > 0, "no claim's why reads a success map");
}

/// Every figure renders to a non-blank PNG of its own size (kept under the target directory to
/// look at), with its text inside the canvas, no font under 12 px and a caption; the run wrote
/// the contact sheet of them all.
fn figures_render(out: &Path, outcomes: &[stance::study::Outcome]) {
    use stance::report::raster;
    let pngs = Path::new(env!("CARGO_TARGET_TMPDIR")).join("figures-png");
    let fonts = raster::has_fonts();
    if !fonts {
        eprintln!("no sans-serif font found: text placement is not checked");
    }
    let mut count = 0;
    for o in outcomes {
        let dir = out.join(&o.name);
        let summary: serde_json::Value =
            serde_json::from_slice(&std::fs::read(dir.join("summary.json")).unwrap()).unwrap();
        for f in summary["figures"].as_array().unwrap() {
            let f = f.as_str().unwrap();
            let what = format!("{}/{f}", o.name);
            let caption = summary["captions"][f].as_str().unwrap_or("");
            assert!(caption.len() > 40, "{what}: no caption");
            let svg = std::fs::read_to_string(dir.join(f)).unwrap();
            let attr = |name: &str| -> f32 {
                let at = svg.find(&format!("{name}=\"")).unwrap() + name.len() + 2;
                svg[at..].split('"').next().unwrap().parse().unwrap()
            };
            let (w, h) = (attr("width"), attr("height"));
            for size in svg.split("font-size=\"").skip(1) {
                let px: f32 = size.split('"').next().unwrap().parse().unwrap();
                assert!(px >= 12.0, "{what}: a {px} px font");
            }
            let r = raster::render(&svg, 1.0).unwrap_or_else(|e| panic!("{what}: {e:#}"));
            assert_eq!(
                (r.pixmap.width() as f32, r.pixmap.height() as f32),
                (w.ceil(), h.ceil()),
                "{what}"
            );
            let inked = r.inked_pixels() as f32 / (w * h);
            assert!(inked > 0.02, "{what}: {:.1} % inked", 100.0 * inked);
            if fonts {
                assert!(
                    r.text_boxes.len() > 5,
                    "{what}: {} texts",
                    r.text_boxes.len()
                );
                for b in &r.text_boxes {
                    assert!(
                        b.0 >= -1.0 && b.1 >= -1.0 && b.2 <= w + 1.0 && b.3 <= h + 1.0,
                        "{what}: text at {b:?} outside {w} x {h}"
                    );
                }
            }
            let png = pngs.join(&o.name).join(f.replace(".svg", ".png"));
            std::fs::create_dir_all(png.parent().unwrap()).unwrap();
            std::fs::write(&png, r.png().unwrap()).unwrap();
            count += 1;
        }
    }
    assert!(count > 10, "{count} figures");
    let sheet = std::fs::read(out.join("figures.png")).expect("figures.png written");
    assert_eq!(&sheet[1..4], b"PNG");
    let width = u32::from_be_bytes(sheet[16..20].try_into().unwrap());
    let height = u32::from_be_bytes(sheet[20..24].try_into().unwrap());
    assert!(
        width > 1000 && height > 300 * count as u32 / 4,
        "{width} x {height}"
    );
}

/// Issue 15's outputs of the quick run: the traces share one header with the configuration in
/// SI units, every experiment has its snapshot strip and player link, Fig. 2a and the Fig. 5
/// strips exist, and the strips render to pictures with something drawn on them.
fn pictures_and_traces(out: &Path, summary: &serde_json::Value) {
    let sim = out.join("tmsr_sim");
    assert_eq!(summary["pages"], serde_json::json!(["player.html"]));
    let player = std::fs::read_to_string(sim.join("player.html")).unwrap();
    let figures: Vec<&str> = summary["figures"]
        .as_array()
        .unwrap()
        .iter()
        .map(|f| f.as_str().unwrap())
        .collect();
    let mut header: Option<csv::StringRecord> = None;
    for e in summary["experiments"].as_array().unwrap() {
        let name = e["name"].as_str().unwrap();
        assert!(
            figures.contains(&format!("snapshots_{name}.svg").as_str()),
            "{name}"
        );
        assert_eq!(e["player"], format!("player.html#track={name}").as_str());
        assert_eq!(
            summary["figure_pages"][format!("snapshots_{name}.svg")],
            format!("player.html#track={name}").as_str(),
            "the report links {name}'s strip to the player at that run"
        );
        assert!(
            player.contains(&format!("\"name\":\"{name}\"")),
            "{name} not in the player"
        );
        let mut r = csv::Reader::from_path(sim.join(format!("trace_{name}.csv"))).unwrap();
        let h = r.headers().unwrap().clone();
        match &header {
            None => header = Some(h),
            Some(first) => assert_eq!(first, &h, "trace_{name}.csv has other columns"),
        }
    }
    let h = header.unwrap();
    for col in [
        "l_sole_normal_force_N",
        "root_x_m",
        "root_yaw_rad",
        "l_knee_pitch_rad",
        "xr14",
    ] {
        assert!(h.iter().any(|c| c == col), "no column {col} in {h:?}");
    }
    assert!(!h.iter().any(|c| c.ends_with("_n")), "{h:?}");
    // The knee angle of the first sample is the study's pose (0.2 rad), from the configuration.
    let first = summary["experiments"][0]["name"].as_str().unwrap();
    let mut r = csv::Reader::from_path(sim.join(format!("trace_{first}.csv"))).unwrap();
    let knee = h.iter().position(|c| c == "l_knee_pitch_rad").unwrap();
    let row = r.records().next().unwrap().unwrap();
    let angle: f64 = row[knee].parse().unwrap();
    assert!((angle - 0.2).abs() < 0.05, "l_knee_pitch_rad = {angle}");
    for svg in [
        sim.join(format!("snapshots_{first}.svg")),
        out.join("tmsr_table1/fig2a_model.svg"),
        sim.join("fig2a_model.svg"),
        out.join("atr_response/snapshots_fig5_atr_45.svg"),
    ] {
        let text = std::fs::read_to_string(&svg).unwrap();
        let pic = stance::report::raster::render(&text, 1.0).unwrap().pixmap;
        let inked = pic
            .pixels()
            .iter()
            .filter(|p| p.demultiply().red() < 100)
            .count();
        assert!(inked > 500, "{}: only {inked} dark pixels", svg.display());
    }
}

/// The cell of `column` in the first row of `out/<file>` whose `keys` columns hold the given
/// values.
fn cell(out: &Path, file: &str, keys: &[(&str, &str)], column: &str) -> String {
    let mut r = csv::Reader::from_path(out.join(file)).unwrap();
    let head = r.headers().unwrap().clone();
    let col = |name: &str| {
        head.iter()
            .position(|h| h == name)
            .unwrap_or_else(|| panic!("{file} has no column {name}"))
    };
    r.records()
        .map(|rec| rec.unwrap())
        .find(|rec| keys.iter().all(|(k, v)| &rec[col(k)] == *v))
        .map(|rec| rec[col(column)].to_string())
        .unwrap_or_else(|| panic!("{file}: no row with {keys:?}"))
}

fn close(got: &str, want: f64, rtol: f64, what: &str) {
    let v: f64 = got
        .parse()
        .unwrap_or_else(|_| panic!("{what}: `{got}` is no number"));
    assert!(
        (v - want).abs() <= rtol * want.abs().max(1e-12),
        "{what}: {v} against the stored {want}"
    );
}

/// One number per study against the value this code gave when the numbers were checked (the
/// quick settings, session of 2026-12-13): a change of algorithm that moves a result shows here.
/// Bisection results sit on the bisection's grid, so they are compared exactly.
fn stored_references_hold(out: &Path) {
    let hsv = cell(
        out,
        "hsv_demo/msr.csv",
        &[
            ("task", "first"),
            ("regularization", "1e-8"),
            ("stability_margin_1_per_s", "0.0"),
        ],
        "closed_loop_abscissa_1_per_s",
    );
    close(&hsv, -0.0017557577167146565, 1e-6, "hsv_demo abscissa");
    let locked = cell(
        out,
        "atr_locked/fig7_locked.csv",
        &[("y_com_m", "0.66")],
        "locked_atr_p_plus_kgm_per_s",
    );
    close(&locked, 57.421875, 0.0, "atr_locked ATR p+ at 0.66 m");
    let bound = cell(
        out,
        "atr_poses/fig4_bounds.csv",
        &[
            ("pose_family", "sse"),
            ("strategy", "atr"),
            ("y_com_m", "0.66"),
        ],
        "p_plus_kgm_per_s",
    );
    close(&bound, 40.4296875, 0.0, "atr_poses ATR p+ at 0.66 m");
    let tau = cell(
        out,
        "atr_response/fig5_response.csv",
        &[("strategy", "atr"), ("t_s", "0.02")],
        "tau1_Nm",
    );
    close(
        &tau,
        -110.87720990688582,
        1e-6,
        "atr_response ATR ankle torque at 0.02 s",
    );
    let force = cell(
        out,
        "tmsr_sim/experiments.csv",
        &[("experiment", "push_direct_r4"), ("rule", "edge")],
        "peak_foot_force_N",
    );
    // The implicit 1 ms step since 2026-12-17; the explicit 0.1 ms step's value, stored on
    // 2026-12-13, still holds for the integrator check's reference run. Stored again on
    // 2026-12-24, when the implicit step began to decide its contacts at the step's end
    // (401.97365618989795 before, 0.02 % apart).
    close(
        &force,
        401.8937511888994,
        1e-6,
        "tmsr_sim push_direct_r4 peak foot force (implicit 1 ms)",
    );
    let reference = cell(
        out,
        "tmsr_sim/integrator_check_experiments.csv",
        &[("experiment", "push_direct_r4"), ("rule", "edge")],
        "reference_peak_foot_force_N",
    );
    close(
        &reference,
        403.3688622212111,
        1e-6,
        "tmsr_sim push_direct_r4 peak foot force (explicit 0.1 ms reference)",
    );
    let survived = cell(
        out,
        "tmsr_sim/push_bounds.csv",
        &[("controller", "direct"), ("task", "com")],
        "largest_survived_push_N",
    );
    close(&survived, 100.0, 0.0, "tmsr_sim direct R1 push bound");
    // TALOS is installed by `make models`; offline the study reports itself as not run.
    let talos = out.join("tmsr_urdf_example/table1.csv");
    if talos.exists() {
        let r = cell(
            out,
            "tmsr_urdf_example/table1.csv",
            &[("task", "com")],
            "r_min",
        );
        assert_eq!(r, "13", "TALOS com r_min");
        // Its eight reruns on rounding-level perturbations of A agree.
        let reruns = cell(
            out,
            "tmsr_urdf_example/table1.csv",
            &[("task", "com")],
            "r_min_reruns",
        );
        assert_eq!(reruns, "13 13 13 13 13 13 13 13", "TALOS com reruns");
        // HSVs 32-33 of the stabilised system against the reference of
        // `tools/riccati_check.py`: scipy's Riccati solution and gramians, each refined in long
        // double (0.60830 / 0.60481; the same refinement from our N gives values within 4e-5).
        // Before the double-double refinement of `lti::lyap` and `care` ours were 0.6094 /
        // 0.6059 (1.7e-3 off) and swapped places with HSVs 34-35 under rounding.
        for (index, reference) in [("32", 0.60830), ("33", 0.60481)] {
            let hsv = cell(
                out,
                "tmsr_urdf_example/hsv_stabilised.csv",
                &[("task", "com"), ("index", index)],
                "hsv",
            );
            close(&hsv, reference, 1e-4, &format!("TALOS com HSV {index}"));
        }
        // At margin 1e-3 order 34's loop has abscissa -1.0062e-3 +- 6.8e-6 (scipy on the same
        // matrices: -1.00593e-3): its bound straddles -1e-3, so r_min is 35, not decided, and
        // nothing is rerun.
        let at_margin = |column: &str| {
            cell(
                out,
                "tmsr_urdf_example/r_min_vs_margin.csv",
                &[("task", "com"), ("stability_margin_per_s", "0.001")],
                column,
            )
        };
        assert_eq!(at_margin("r_min"), "35", "TALOS com r_min at margin 1e-3");
        assert_eq!(at_margin("decided"), "false", "TALOS com at margin 1e-3");
        assert_eq!(
            at_margin("r_min_reruns"),
            "not run",
            "TALOS com reruns at margin 1e-3"
        );
    }
}

#[test]
fn a_bad_study_file_fails_before_anything_is_written() {
    let dir = std::env::temp_dir().join(format!("stance-bad-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    let bad = dir.join("bad.toml");
    std::fs::write(
        &bad,
        "[study]\nkind = \"hsv_demo\"\n\n[sweep]\nregularisations = [1e-8]\n",
    )
    .unwrap();
    let unknown = dir.join("unknown.toml");
    std::fs::write(&unknown, "[study]\nkind = \"no_such_kind\"\n").unwrap();
    let out = dir.join("out");
    let opts = stance::study::RunOptions {
        out: out.clone(),
        jobs: Some(1),
        fresh: true,
        ..Default::default()
    };
    let mut files = study_files();
    files.push(bad.clone());
    let err = stance::study::run_files(&files, &opts)
        .unwrap_err()
        .to_string();
    assert!(
        err.contains("bad.toml") && err.contains("line 5") && err.contains("regularisations"),
        "{err}"
    );
    let err = stance::study::run_files(&[unknown], &opts)
        .unwrap_err()
        .to_string();
    assert!(
        err.contains("unknown study kind `no_such_kind`") && err.contains("hsv_demo"),
        "{err}"
    );
    assert!(!out.exists(), "nothing may be written for a bad study file");
    std::fs::remove_dir_all(&dir).unwrap();
}
