//! Plain comma-separated matrix files (no header, one row per line), read with errors that name
//! the file, the line and the problem, and written atomically with round-trip precision.

use crate::linalg::Mat;
use faer::MatRef;
use std::io::Write;
use std::path::{Path, PathBuf};

/// Why a matrix file could not be read.
#[derive(Debug, thiserror::Error)]
pub enum MatrixFileError {
    #[error("{}: cannot read: {source}", path.display())]
    Io {
        path: PathBuf,
        #[source]
        source: std::io::Error,
    },
    #[error("{}: the file has no matrix rows (expected comma-separated numbers, one row per line)", path.display())]
    Empty { path: PathBuf },
    #[error("{}:{line}: row has {got} entries, expected {expected} like the first row", path.display())]
    Ragged {
        path: PathBuf,
        line: usize,
        expected: usize,
        got: usize,
    },
    #[error("{}:{line}: entry {column} is {text:?}, expected a number", path.display())]
    NonNumeric {
        path: PathBuf,
        line: usize,
        column: usize,
        text: String,
    },
    #[error("{}:{line}: entry {column} is {text:?}, expected a finite number (no NaN or infinity)", path.display())]
    NonFinite {
        path: PathBuf,
        line: usize,
        column: usize,
        text: String,
    },
}

/// Reads a matrix from a comma-separated file without header. Blank lines are ignored;
/// whitespace around entries is allowed. Every row must have as many entries as the first.
pub fn read_matrix_csv(path: &Path) -> Result<Mat, MatrixFileError> {
    let text = std::fs::read_to_string(path).map_err(|source| MatrixFileError::Io {
        path: path.to_path_buf(),
        source,
    })?;
    parse_matrix_csv(&text, path)
}

/// [`read_matrix_csv`] on text already in memory (`path` only labels errors).
pub fn parse_matrix_csv(text: &str, path: &Path) -> Result<Mat, MatrixFileError> {
    let mut rows: Vec<Vec<f64>> = Vec::new();
    for (idx, raw) in text.lines().enumerate() {
        let line = idx + 1;
        if raw.trim().is_empty() {
            continue;
        }
        let mut row = Vec::new();
        for (col, field) in raw.split(',').enumerate() {
            let t = field.trim();
            let v: f64 = t.parse().map_err(|_| MatrixFileError::NonNumeric {
                path: path.to_path_buf(),
                line,
                column: col + 1,
                text: t.to_string(),
            })?;
            if !v.is_finite() {
                return Err(MatrixFileError::NonFinite {
                    path: path.to_path_buf(),
                    line,
                    column: col + 1,
                    text: t.to_string(),
                });
            }
            row.push(v);
        }
        if let Some(first) = rows.first()
            && first.len() != row.len()
        {
            return Err(MatrixFileError::Ragged {
                path: path.to_path_buf(),
                line,
                expected: first.len(),
                got: row.len(),
            });
        }
        rows.push(row);
    }
    if rows.is_empty() {
        return Err(MatrixFileError::Empty {
            path: path.to_path_buf(),
        });
    }
    Ok(Mat::from_fn(rows.len(), rows[0].len(), |i, j| rows[i][j]))
}

/// Writes `m` as comma-separated rows with the shortest representation that reads back to the
/// identical `f64` (Rust's `{:e}`), to a temporary file in the same directory that is then
/// renamed, so readers never see a half-written file. Non-finite entries are refused
/// (`InvalidInput`) because [`read_matrix_csv`] would reject the file.
pub fn write_matrix_csv(path: &Path, m: MatRef<'_, f64>) -> std::io::Result<()> {
    let mut text = String::with_capacity(m.nrows() * m.ncols() * 24);
    for i in 0..m.nrows() {
        for j in 0..m.ncols() {
            let v = m[(i, j)];
            if !v.is_finite() {
                return Err(std::io::Error::new(
                    std::io::ErrorKind::InvalidInput,
                    format!("{}: entry ({i}, {j}) is {v}, not finite", path.display()),
                ));
            }
            if j > 0 {
                text.push(',');
            }
            text.push_str(&format!("{v:e}"));
        }
        text.push('\n');
    }
    let file_name = path.file_name().ok_or_else(|| {
        std::io::Error::new(
            std::io::ErrorKind::InvalidInput,
            format!("{}: not a file path", path.display()),
        )
    })?;
    let tmp = path.with_file_name(format!(
        ".{}.tmp{}",
        file_name.to_string_lossy(),
        std::process::id()
    ));
    let result = (|| {
        let mut f = std::fs::File::create(&tmp)?;
        f.write_all(text.as_bytes())?;
        f.sync_all()?;
        std::fs::rename(&tmp, path)
    })();
    if result.is_err() {
        let _ = std::fs::remove_file(&tmp);
    }
    result
}
