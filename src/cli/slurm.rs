//! `stance slurm`: hands studies to a Slurm cluster as job arrays, one array per stage, chained
//! with `--dependency=afterok`, and a last job per study that runs the ordinary `stance study`,
//! which finds every point in the shared cache and writes the report.
//!
//! stance grows no scheduler of its own: the scripts are plain sbatch files under
//! `<out>/<study>/slurm/`, which a user can read, edit and submit by hand.

use crate::study::{self, Stage};
use anyhow::{Context, Result, anyhow, bail};
use std::path::{Path, PathBuf};
use std::process::Command;

/// The command line of `stance slurm` (parsed by clap in main.rs, built directly by tests).
#[derive(Clone, Debug, clap::Args)]
pub struct SlurmArgs {
    /// Study files.
    #[arg(required = true)]
    pub files: Vec<PathBuf>,
    /// Output folder; it must be on a filesystem every compute node mounts.
    #[arg(long, default_value = "output")]
    pub out: PathBuf,
    /// Use each study's [quick] settings.
    #[arg(long)]
    pub quick: bool,
    /// Array tasks per stage.
    #[arg(long, default_value_t = 4)]
    pub array: u32,
    /// Slurm partition (default: the cluster's default partition).
    #[arg(long)]
    pub partition: Option<String>,
    /// Time limit of every job, as sbatch --time takes it (e.g. 30:00, 2:00:00).
    #[arg(long)]
    pub time: Option<String>,
    /// Cores per array task; also the --jobs of each task's stance.
    #[arg(long, default_value_t = 1)]
    pub cpus: u32,
    /// Write the scripts but submit nothing.
    #[arg(long)]
    pub dry_run: bool,
    /// Accept an --out under /tmp (only one machine can see it: a one-node cluster).
    #[arg(long)]
    pub allow_local: bool,
}

/// One written (and, unless a dry run, submitted) script.
#[derive(Clone, Debug)]
pub struct Job {
    pub study: String,
    /// `None` for the report job.
    pub stage: Option<String>,
    pub script: PathBuf,
    /// The job it waits for.
    pub after: Option<String>,
    /// The Slurm job id; `None` in a dry run.
    pub id: Option<String>,
}

/// Writes every script, then submits them unless `dry_run`; `exe` is the stance binary the
/// jobs run (the cache keys carry its fingerprint, so every job must run this same file).
pub fn slurm(args: &SlurmArgs, exe: &Path) -> Result<Vec<Job>> {
    check_args(args)?;
    let mut studies = Vec::new();
    let mut names = std::collections::HashSet::new();
    for f in &args.files {
        let (src, stages) = study::list_stages(f, args.quick)?;
        if !names.insert(src.name.clone()) {
            bail!(
                "two study files are named `{}`; their outputs would collide",
                src.name
            );
        }
        studies.push((f.clone(), src.name, stages));
    }
    std::fs::create_dir_all(&args.out)
        .with_context(|| format!("creating --out {}", args.out.display()))?;
    let out_abs = args
        .out
        .canonicalize()
        .with_context(|| format!("--out {}", args.out.display()))?;
    if let Some(local) = local_only(&out_abs)
        && !args.allow_local
    {
        bail!(
            "--out {} is under {local}, which each machine has for itself: the compute nodes \
             would cache their points where the report job cannot find them. Choose a folder \
             on a filesystem every node mounts (home or project space), or pass --allow-local \
             on a one-node cluster",
            args.out.display()
        );
    }
    let cwd = std::env::current_dir().context("reading the current folder")?;
    if !args.dry_run {
        sbatch_present()?;
    }
    let mut jobs = Vec::new();
    for (file, name, stages) in &studies {
        let dir = args.out.join(name).join("slurm");
        clear_scripts(&dir)?;
        std::fs::create_dir_all(dir.join("logs"))
            .with_context(|| format!("creating {}", dir.join("logs").display()))?;
        let logs = out_abs.join(name).join("slurm").join("logs");
        let ctx = ScriptContext {
            args,
            exe,
            cwd: &cwd,
            file,
            study: name,
            logs: &logs,
        };
        for (i, stage) in stages.iter().enumerate() {
            let script = dir.join(format!("{:02}-{}.sbatch", i + 1, file_safe(&stage.name)));
            let text = ctx.stage_script(i, stages, stage);
            write_script(&script, &text)?;
            jobs.push(Job {
                study: name.clone(),
                stage: Some(stage.name.clone()),
                script,
                after: None,
                id: None,
            });
        }
        let script = dir.join("report.sbatch");
        write_script(&script, &ctx.report_script(stages.len()))?;
        jobs.push(Job {
            study: name.clone(),
            stage: None,
            script,
            after: None,
            id: None,
        });
    }
    if args.dry_run {
        return Ok(jobs);
    }
    // Each study is one chain: stage 1 -> stage 2 -> ... -> report.
    let mut previous: Option<(String, String)> = None;
    for i in 0..jobs.len() {
        let after = previous
            .as_ref()
            .filter(|(study, _)| *study == jobs[i].study)
            .map(|(_, id)| id.clone());
        let id = submit(&jobs[i].script, after.as_deref()).map_err(|e| {
            let done: Vec<&str> = jobs[..i].iter().filter_map(|j| j.id.as_deref()).collect();
            if done.is_empty() {
                e
            } else {
                e.context(format!(
                    "jobs {} were submitted before this failure; `scancel {}` removes them",
                    done.join(","),
                    done.join(" ")
                ))
            }
        })?;
        jobs[i].after = after;
        jobs[i].id = Some(id.clone());
        previous = Some((jobs[i].study.clone(), id));
    }
    Ok(jobs)
}

fn check_args(args: &SlurmArgs) -> Result<()> {
    if args.files.is_empty() {
        bail!("no study files given; e.g. `stance slurm studies/atr_poses.toml`");
    }
    if args.array == 0 {
        bail!("--array 0: expected at least one array task per stage");
    }
    if args.cpus == 0 {
        bail!("--cpus 0: expected at least one core per task");
    }
    // These go into `#SBATCH` lines verbatim: one word of the characters Slurm uses.
    for (flag, value) in [("--partition", &args.partition), ("--time", &args.time)] {
        if let Some(v) = value
            && (v.is_empty()
                || !v
                    .chars()
                    .all(|c| c.is_ascii_alphanumeric() || "-_.:,".contains(c)))
        {
            bail!(
                "{flag} `{v}`: expected one word of letters, digits and - _ . : , \
                 (e.g. --partition short, --time 2:00:00)"
            );
        }
    }
    Ok(())
}

/// The machine-local folder `p` lies in, if any.
fn local_only(p: &Path) -> Option<String> {
    let mut local = vec![
        PathBuf::from("/tmp"),
        PathBuf::from("/var/tmp"),
        PathBuf::from("/dev/shm"),
    ];
    local.extend(std::env::temp_dir().canonicalize().ok());
    local
        .into_iter()
        .find(|l| p.starts_with(l))
        .map(|l| l.display().to_string())
}

fn sbatch_present() -> Result<()> {
    match Command::new("sbatch").arg("--version").output() {
        Ok(o) if o.status.success() => Ok(()),
        Ok(o) => bail!(
            "`sbatch --version` failed: {}",
            String::from_utf8_lossy(&o.stderr).trim()
        ),
        Err(e) => bail!(
            "cannot run sbatch ({e}): is this a Slurm login node? `--dry-run` writes the \
             scripts without submitting them"
        ),
    }
}

/// Submits one script, after `after` if given, and returns its job id.
fn submit(script: &Path, after: Option<&str>) -> Result<String> {
    let mut cmd = Command::new("sbatch");
    cmd.arg("--parsable");
    if let Some(a) = after {
        cmd.arg(format!("--dependency=afterok:{a}"));
    }
    cmd.arg(script);
    let o = cmd
        .output()
        .with_context(|| format!("running sbatch {}", script.display()))?;
    let stdout = String::from_utf8_lossy(&o.stdout);
    if !o.status.success() {
        bail!(
            "sbatch {} failed: {}",
            script.display(),
            String::from_utf8_lossy(&o.stderr).trim()
        );
    }
    // `--parsable` prints `id` or `id;cluster`.
    let id = stdout.trim().split(';').next().unwrap_or_default();
    if id.is_empty() || !id.chars().all(|c| c.is_ascii_digit()) {
        return Err(anyhow!(
            "sbatch {}: expected a job id, got `{}`",
            script.display(),
            stdout.trim()
        ));
    }
    Ok(id.to_string())
}

/// Removes the scripts an earlier `stance slurm` wrote, so a changed stage list leaves no
/// stale stage behind. Logs are kept.
fn clear_scripts(dir: &Path) -> Result<()> {
    let Ok(entries) = std::fs::read_dir(dir) else {
        return Ok(());
    };
    for e in entries.flatten() {
        let p = e.path();
        if p.extension().is_some_and(|x| x == "sbatch") && p.is_file() {
            std::fs::remove_file(&p).with_context(|| format!("removing {}", p.display()))?;
        }
    }
    Ok(())
}

fn write_script(path: &Path, text: &str) -> Result<()> {
    crate::report::write_atomic(path, text.as_bytes())
        .with_context(|| format!("writing {}", path.display()))?;
    #[cfg(unix)]
    {
        use std::os::unix::fs::PermissionsExt;
        std::fs::set_permissions(path, std::fs::Permissions::from_mode(0o755))
            .with_context(|| format!("making {} executable", path.display()))?;
    }
    Ok(())
}

/// A stage name as part of a file name (`utr_feedback/poses` -> `utr_feedback-poses`).
fn file_safe(name: &str) -> String {
    name.chars()
        .map(|c| {
            if c.is_ascii_alphanumeric() || c == '_' || c == '-' {
                c
            } else {
                '-'
            }
        })
        .collect()
}

/// A word for bash, in single quotes unless it needs none.
fn quote(s: &str) -> String {
    if !s.is_empty()
        && s.chars()
            .all(|c| c.is_ascii_alphanumeric() || "/._-+=:,%".contains(c))
    {
        s.to_string()
    } else {
        format!("'{}'", s.replace('\'', r"'\''"))
    }
}

struct ScriptContext<'a> {
    args: &'a SlurmArgs,
    exe: &'a Path,
    cwd: &'a Path,
    file: &'a Path,
    study: &'a str,
    logs: &'a Path,
}

impl ScriptContext<'_> {
    /// The `#SBATCH` lines every job of the study shares.
    fn directives(&self, job_name: &str, log: &str) -> String {
        let mut s = format!("#SBATCH --job-name={}\n", quote(job_name));
        if let Some(p) = &self.args.partition {
            s += &format!("#SBATCH --partition={p}\n");
        }
        if let Some(t) = &self.args.time {
            s += &format!("#SBATCH --time={t}\n");
        }
        s += &format!("#SBATCH --cpus-per-task={}\n", self.args.cpus);
        s += &format!(
            "#SBATCH --chdir={}\n",
            quote(&self.cwd.display().to_string())
        );
        s += &format!(
            "#SBATCH --output={}\n",
            quote(&self.logs.join(log).display().to_string())
        );
        s
    }

    /// `stance study FILE --out OUT [--quick] --jobs C`, quoted for bash.
    fn study_command(&self) -> String {
        let mut s = format!(
            "{} study {} --out {}",
            quote(&self.exe.display().to_string()),
            quote(&self.file.display().to_string()),
            quote(&self.args.out.display().to_string()),
        );
        if self.args.quick {
            s += " --quick";
        }
        s += &format!(" --jobs {}", self.args.cpus);
        s
    }

    fn stage_script(&self, i: usize, stages: &[Stage], stage: &Stage) -> String {
        let n = self.args.array;
        let wait = if i == 0 {
            "# It waits for nothing.".to_string()
        } else {
            format!(
                "# `stance slurm` submits it with --dependency=afterok:<job id of stage {}>:\n\
                 # its points are built from the results of the stages before it.",
                stages[i - 1].name
            )
        };
        format!(
            "#!/bin/bash\n\
             # Stage {} of {} of study {} ({}): sweep `{}`.\n\
             # Written by `stance slurm`; read and edit freely.\n\
             {wait}\n\
             # Array task K computes share K/{n} of the stage's points (chosen by each point's\n\
             # cache key) into {}.\n\
             # Cached points are skipped, so resubmitting is safe.\n\
             {}#SBATCH --array=0-{}\n\
             set -euo pipefail\n\
             exec {} --stage {} --shard \"${{SLURM_ARRAY_TASK_ID}}/{n}\"\n",
            i + 1,
            stages.len(),
            self.study,
            self.file.display(),
            stage.label,
            self.args.out.join(self.study).join("cache").display(),
            self.directives(
                &format!(
                    "stance-{}-{:02}-{}",
                    self.study,
                    i + 1,
                    file_safe(&stage.name)
                ),
                "%x-%A_%a.out"
            ),
            n - 1,
            self.study_command(),
            quote(&stage.name),
        )
    }

    fn report_script(&self, stages: usize) -> String {
        let wait = if stages == 0 {
            "# The study has no sweeps to spread, so this job computes it whole.".to_string()
        } else {
            "# `stance slurm` submits it with --dependency=afterok:<job id of the last stage>:\n\
             # every point is then in the cache, and this run only reads them."
                .to_string()
        };
        let lock = self.args.out.join(".stance-report.lock");
        format!(
            "#!/bin/bash\n\
             # The report of study {} ({}): the ordinary `stance study`,\n\
             # which writes the CSV tables, figures, summary.json and index.html.\n\
             # Written by `stance slurm`; read and edit freely.\n\
             {wait}\n\
             # The lock keeps report jobs of several studies from rebuilding index.html at once.\n\
             {}set -euo pipefail\n\
             exec flock {} {}\n",
            self.study,
            self.file.display(),
            self.directives(&format!("stance-{}-report", self.study), "%x-%j.out"),
            quote(&lock.display().to_string()),
            self.study_command(),
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn words_are_quoted_only_when_bash_needs_it() {
        assert_eq!(quote("studies/a.toml"), "studies/a.toml");
        assert_eq!(quote("my dir"), "'my dir'");
        assert_eq!(quote("it's"), r"'it'\''s'");
        assert_eq!(quote(""), "''");
    }

    #[test]
    fn tmp_is_local_and_home_is_not() {
        assert!(local_only(Path::new("/tmp/x")).is_some());
        assert!(local_only(Path::new("/dev/shm/x")).is_some());
        assert!(local_only(Path::new("/home/u/output")).is_none());
    }
}
