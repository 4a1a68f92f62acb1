//! The `stance` command line: a thin layer over the library.

use anyhow::Result;
use clap::{Parser, Subcommand};
use std::io::IsTerminal;
use std::path::PathBuf;
use std::process::ExitCode;

#[derive(Parser)]
#[command(
    name = "stance",
    version,
    about = "Reproduces and extends two papers on humanoid standing balance (TMSR and ATR/UTR).",
    after_help = "Examples:\n  \
        stance study studies/*.toml                 run every study into output/\n  \
        stance study studies/tmsr_table1.toml --quick --out /tmp/o\n  \
        stance reduce --a A.csv --b B.csv --c C.csv --out reduced/\n  \
        stance pendulum bounds --pose 0.1,0.2,0.3 --strategies lqr,atr,utr\n  \
        stance pendulum pose --y-com 0.76 --criterion sse"
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Run study files (TOML) and write CSV, SVG, summary.json and index.html.
    Study {
        /// Study files, e.g. studies/*.toml.
        #[arg(required = true)]
        files: Vec<PathBuf>,
        /// Output folder.
        #[arg(long, default_value = "output")]
        out: PathBuf,
        /// Worker threads (default: one per core). Results do not depend on it.
        #[arg(long)]
        jobs: Option<usize>,
        /// Use each study's [quick] settings (coarse grids, short horizons).
        #[arg(long)]
        quick: bool,
        /// Recompute every point instead of reusing cached results.
        #[arg(long)]
        fresh: bool,
    },
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    match run(cli) {
        Ok(code) => code,
        Err(e) => {
            eprintln!("error: {e:#}");
            ExitCode::FAILURE
        }
    }
}

fn run(cli: Cli) -> Result<ExitCode> {
    match cli.command {
        Command::Study {
            files,
            out,
            jobs,
            quick,
            fresh,
        } => {
            let opts = stance::study::RunOptions {
                out: out.clone(),
                quick,
                jobs,
                fresh,
                progress: std::io::stderr().is_terminal(),
            };
            let outcomes = stance::study::run_files(&files, &opts)?;
            let mut failed = 0;
            for o in &outcomes {
                match &o.error {
                    None => eprintln!("{:>28}  done in {:.1} s", o.name, o.seconds),
                    Some(e) => {
                        failed += 1;
                        eprintln!("{:>28}  FAILED: {e:#}", o.name);
                    }
                }
            }
            eprintln!("report: {}", out.join("index.html").display());
            Ok(if failed == 0 {
                ExitCode::SUCCESS
            } else {
                ExitCode::FAILURE
            })
        }
    }
}
