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
        stance slurm studies/atr_poses.toml --array 8 --time 1:00:00\n  \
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
        /// Keep the cache entries of other builds of stance. By default a study run removes
        /// them from <out>/<study>/cache/, as no other build can read them.
        #[arg(long)]
        keep_other_builds: bool,
        /// Print the stages each study runs in (one sweep each, in order) and exit.
        #[arg(long, conflicts_with_all = ["shard", "stage", "fresh"])]
        list_stages: bool,
        /// Run one stage (see --list-stages): earlier stages must be in the cache under --out;
        /// writes cache entries only, no report.
        #[arg(long, value_name = "STAGE")]
        stage: Option<String>,
        /// Compute only share K of N (0 <= K < N, e.g. $SLURM_ARRAY_TASK_ID/4) of the stage's
        /// points, chosen by each point's cache key; writes cache entries only, no report.
        #[arg(long, value_name = "K/N")]
        shard: Option<stance::study::Shard>,
    },
    /// Submit studies to a Slurm cluster: one job array per stage, chained, then a job that
    /// runs the ordinary `stance study` and writes the report.
    #[command(
        after_help = "Writes plain sbatch scripts under <out>/<study>/slurm/, submits them with\n\
        sbatch --dependency=afterok:<id>, and prints the job ids and the squeue / sacct commands\n\
        that watch them. Rerunning the same command resubmits everything; cached points are\n\
        skipped, so only what failed is computed again.\n\nExample:\n  \
        stance slurm studies/atr_poses.toml --array 8 --partition short --time 1:00:00"
    )]
    Slurm(stance::cli::slurm::SlurmArgs),
    /// Minimum stable reduction (MSR) of a system given as CSV matrices (no header).
    #[command(
        after_help = "Prints one JSON line {\"r_min\",\"decided\",\"decided_by_bounds\",\"rounding_reruns\",\"n\",\"unstable\",\"stable\",\"marginal\",\"unobservable_unstable\",\"warnings\",...}\n(warnings also go to stderr) and writes Ar.csv Br.csv Cr.csv Tr.csv hsv.csv into --out.\n\nExample:\n  stance reduce --a A.csv --b B.csv --c C.csv --out reduced/"
    )]
    Reduce {
        #[arg(long)]
        a: PathBuf,
        #[arg(long)]
        b: PathBuf,
        #[arg(long)]
        c: PathBuf,
        /// LQR state weight on the system's states (default I).
        #[arg(long)]
        q: Option<PathBuf>,
        /// LQR input weight (default I).
        #[arg(long)]
        r: Option<PathBuf>,
        /// Output folder for the reduced matrices.
        #[arg(long)]
        out: PathBuf,
        /// Poles with Re > tol are unstable (MSR step 6).
        #[arg(long, default_value_t = 1e-9)]
        pole_tol: f64,
        /// eps in the FBR Riccati equation A'N + NA - NBB'N + C'C + eps I = 0.
        #[arg(long, default_value_t = 1e-8)]
        regularization: f64,
        /// Ask every closed-loop pole for Re < -margin (0: the paper's criterion).
        #[arg(long, default_value_t = 0.0)]
        stability_margin: f64,
        /// Reruns on rounding-level perturbations of A that must reach the same decided r_min
        /// before "decided" is true (0: the eigenvalue bounds alone decide).
        #[arg(long, default_value_t = 8)]
        rounding_runs: usize,
        /// Relative size of those perturbations (each entry of A times 1 + rho xi, xi in [-1, 1)).
        #[arg(long, default_value_t = 1e-14)]
        rounding_perturbation: f64,
        /// Run MSR this many times in this process: "msr_seconds" is then the fastest (a warm
        /// process, as tools/msr_scipy.py times scipy), "msr_seconds_each" lists every run.
        #[arg(long, default_value_t = 1, value_parser = clap::value_parser!(u64).range(1..))]
        repeat: u64,
    },
    /// The sagittal n-link model of the ATR/UTR paper.
    Pendulum {
        #[command(subcommand)]
        command: PendulumCommand,
    },
}

#[derive(Subcommand)]
enum PendulumCommand {
    /// Impulse bounds p+ and p- (kg m/s) at a pose, one JSON line per strategy.
    #[command(
        after_help = "Example:\n  stance pendulum bounds --pose 0.2,0.5,0.6 --strategies lqr,atr,utr"
    )]
    Bounds {
        /// Joint angles theta1..thetan in rad (shank from vertical, knee, hip).
        #[arg(long, value_delimiter = ',', allow_hyphen_values = true)]
        pose: Vec<f64>,
        /// Comma-separated strategies: lqr, atr, utr.
        #[arg(long, default_value = "lqr,atr,utr")]
        strategies: String,
        /// Link set: atlas3 (the paper's Table I, the only built-in set).
        #[arg(long, default_value = "atlas3")]
        links: String,
    },
    /// The optimal pose for a CoM height, as one JSON line.
    #[command(after_help = "Example:\n  stance pendulum pose --y-com 0.76 --criterion atr")]
    Pose {
        /// Desired CoM height in m.
        #[arg(long)]
        y_com: f64,
        /// sse (least steady-state effort) or lqr|atr|utr (most symmetric impulse bounds).
        #[arg(long, default_value = "sse")]
        criterion: String,
        #[arg(long, default_value = "atlas3")]
        links: String,
    },
}

fn main() -> ExitCode {
    keep_freed_memory();
    let cli = Cli::parse();
    match run(cli) {
        Ok(code) => code,
        Err(e) => {
            eprintln!("error: {e:#}");
            ExitCode::FAILURE
        }
    }
}

/// glibc returns freed memory at the top of the heap to the kernel once 128 KiB are free, and
/// serves blocks above 128 KiB by mmap until its dynamic threshold has learnt the program's
/// sizes; either way the next allocation is fresh zeroed pages. MSR's sign iterations free and
/// reallocate their iterates every step, so a short `stance reduce` spent about a sixth of its
/// time in page faults (TALOS, 1250 faults in 19 ms). Keeping up to 512 MiB costs nothing on
/// the machines this runs on.
fn keep_freed_memory() {
    #[cfg(all(target_os = "linux", target_env = "gnu"))]
    // SAFETY: mallopt only sets allocator parameters; it is called before any thread starts.
    unsafe {
        libc::mallopt(libc::M_MMAP_THRESHOLD, 64 << 20);
        libc::mallopt(libc::M_TRIM_THRESHOLD, 512 << 20);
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
            keep_other_builds,
            list_stages,
            stage,
            shard,
        } => {
            let opts = stance::study::RunOptions {
                out: out.clone(),
                quick,
                jobs,
                fresh,
                progress: std::io::stderr().is_terminal(),
                keep_other_builds,
            };
            if list_stages {
                for f in &files {
                    let (src, stages) = stance::study::list_stages(f, quick)?;
                    println!("{}: {} stages", src.name, stages.len());
                    for (i, s) in stages.iter().enumerate() {
                        println!("  {:>2}  {:<36} sweep `{}`", i + 1, s.name, s.label);
                    }
                }
                return Ok(ExitCode::SUCCESS);
            }
            if stage.is_some() || shard.is_some() {
                let [file] = files.as_slice() else {
                    anyhow::bail!(
                        "--stage and --shard run one study file, got {}",
                        files.len()
                    );
                };
                let shard = shard.unwrap_or(stance::study::Shard::ALL);
                let o = stance::study::run_stage(file, &opts, stage.as_deref(), shard)?;
                if let Some(s) = &o.stage {
                    eprintln!(
                        "{:>28}  stage `{s}` shard {} done in {:.1} s",
                        o.study, o.shard, o.seconds
                    );
                }
                return Ok(ExitCode::SUCCESS);
            }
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
        Command::Slurm(args) => {
            let out = args.out.clone();
            let exe = std::env::current_exe()
                .and_then(|p| p.canonicalize())
                .map_err(|e| anyhow::anyhow!("finding the stance executable: {e}"))?;
            let jobs = stance::cli::slurm::slurm(&args, &exe)?;
            for j in &jobs {
                let what = match &j.stage {
                    Some(s) => format!("{} stage {s}", j.study),
                    None => format!("{} report", j.study),
                };
                match &j.id {
                    Some(id) => println!("submitted {id} {what}: {}", j.script.display()),
                    None => println!("wrote {what}: {}", j.script.display()),
                }
            }
            let ids: Vec<&str> = jobs.iter().filter_map(|j| j.id.as_deref()).collect();
            if ids.is_empty() {
                println!(
                    "--dry-run: nothing submitted. Submit each study's scripts in order, each \
                     with --dependency=afterok:<id of the one before>, or rerun without --dry-run."
                );
            } else {
                let ids = ids.join(",");
                println!("watch:  squeue -j {ids}");
                println!("        sacct -j {ids} --format=JobID,JobName%40,State,Elapsed,ExitCode");
                println!(
                    "report: {} (when the report jobs are done)",
                    out.join("index.html").display()
                );
            }
            Ok(ExitCode::SUCCESS)
        }
        Command::Reduce {
            a,
            b,
            c,
            q,
            r,
            out,
            pole_tol,
            regularization,
            stability_margin,
            rounding_runs,
            rounding_perturbation,
            repeat,
        } => {
            let args = stance::cli::reduce::ReduceArgs {
                a,
                b,
                c,
                q,
                r,
                out,
                pole_tol,
                regularization,
                stability_margin,
                rounding_runs,
                rounding_perturbation,
                repeat: usize::try_from(repeat).unwrap_or(usize::MAX),
            };
            let summary = stance::cli::reduce::reduce(&args)?;
            for w in summary["warnings"].as_array().into_iter().flatten() {
                eprintln!("warning: {}", w.as_str().unwrap_or_default());
            }
            println!("{summary}");
            Ok(ExitCode::SUCCESS)
        }
        Command::Pendulum { command } => {
            use stance::pendulum::{cli, settings::Settings};
            let settings = Settings::default();
            match command {
                PendulumCommand::Bounds {
                    pose,
                    strategies,
                    links,
                } => {
                    let strategies = cli::parse_strategies(&strategies)?;
                    for line in cli::bounds_json(&pose, &strategies, &links, &settings)? {
                        println!("{line}");
                    }
                }
                PendulumCommand::Pose {
                    y_com,
                    criterion,
                    links,
                } => println!("{}", cli::pose_json(y_com, &criterion, &links, &settings)?),
            }
            Ok(ExitCode::SUCCESS)
        }
    }
}
