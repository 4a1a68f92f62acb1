//! Matrix CSV files: exact round trip, and error messages that name file, line and problem.

use stance::linalg::Mat;
use stance::lti::{MatrixFileError, read_matrix_csv, write_matrix_csv};
use std::path::PathBuf;

fn tmpdir(tag: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("stance_lti_io_{tag}_{}", std::process::id()));
    std::fs::create_dir_all(&d).unwrap();
    d
}

#[test]
fn round_trip_is_bit_exact() {
    let d = tmpdir("rt");
    let m = Mat::from_fn(3, 4, |i, j| {
        [
            0.1,
            -1.0 / 3.0,
            1e-300,
            6.02214076e23,
            -0.0,
            std::f64::consts::PI,
        ][(i * 4 + j) % 6]
            * (1.0 + i as f64)
    });
    let p = d.join("m.csv");
    write_matrix_csv(&p, m.as_ref()).unwrap();
    let back = read_matrix_csv(&p).unwrap();
    assert_eq!((back.nrows(), back.ncols()), (3, 4));
    for i in 0..3 {
        for j in 0..4 {
            assert_eq!(back[(i, j)].to_bits(), m[(i, j)].to_bits(), "({i},{j})");
        }
    }
    // No temporary file is left behind.
    let names: Vec<_> = std::fs::read_dir(&d)
        .unwrap()
        .map(|e| e.unwrap().file_name())
        .collect();
    assert_eq!(names.len(), 1, "{names:?}");
    let mut bad = Mat::zeros(1, 1);
    bad[(0, 0)] = f64::NAN;
    assert!(write_matrix_csv(&d.join("nan.csv"), bad.as_ref()).is_err());
    std::fs::remove_dir_all(&d).unwrap();
}

#[test]
fn errors_name_the_file_the_line_and_the_problem() {
    let d = tmpdir("err");
    let cases: [(&str, &str, &str); 4] = [
        (
            "ragged.csv",
            "1,2,3\n4,5\n",
            ":2: row has 2 entries, expected 3",
        ),
        (
            "text.csv",
            "1,2\n\n3,abc\n",
            ":3: entry 2 is \"abc\", expected a number",
        ),
        (
            "nan.csv",
            "1,NaN\n",
            ":1: entry 2 is \"NaN\", expected a finite number",
        ),
        ("empty.csv", "\n  \n", "has no matrix rows"),
    ];
    for (name, body, expect) in cases {
        let p = d.join(name);
        std::fs::write(&p, body).unwrap();
        let e = read_matrix_csv(&p).unwrap_err();
        let msg = e.to_string();
        assert!(msg.contains(name) && msg.contains(expect), "{name}: {msg}");
    }
    let e = read_matrix_csv(&d.join("missing.csv")).unwrap_err();
    assert!(matches!(e, MatrixFileError::Io { .. }));
    assert!(e.to_string().contains("missing.csv"));
    // Whitespace and blank lines are tolerated.
    let p = d.join("ws.csv");
    std::fs::write(&p, " 1 , 2\n\n3,4 \n").unwrap();
    let m = read_matrix_csv(&p).unwrap();
    assert_eq!(m[(1, 0)], 3.0);
    std::fs::remove_dir_all(&d).unwrap();
}
