//! Studies: TOML files under `studies/`, each naming a kind that sweeps its axes in parallel and
//! writes CSV tables, SVG figures and `summary.json` under `output/<study>/`.
//!
//! A study kind is a module with a `Config` (serde, `deny_unknown_fields`) and
//! `fn run(ctx: &mut StudyContext, cfg: &Config) -> anyhow::Result<()>`, registered in [`KINDS`].

pub mod atr_common;
pub mod atr_locked;
pub mod atr_poses;
pub mod atr_response;
pub mod cache;
pub mod config;
pub mod hsv_demo;
pub mod humanoid_common;
pub mod pendulum_pictures;
pub mod sim_pictures;
pub mod stage;
pub mod tmsr;
pub mod tmsr_sim;

use crate::report::plot::Figure;
use crate::report::{Cell, Claim, Verdict};
use anyhow::{Context, Result, anyhow, bail};
use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};
use rayon::prelude::*;
use serde::de::DeserializeOwned;
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::time::Instant;

pub use config::Source;
pub use stage::{Shard, Stage};

/// How a run is asked for on the command line.
#[derive(Clone, Debug)]
pub struct RunOptions {
    pub out: PathBuf,
    pub quick: bool,
    /// Worker threads for sweeps; `None` = rayon's default (one per core).
    pub jobs: Option<usize>,
    /// Ignore cached point results (they are still written).
    pub fresh: bool,
    /// Progress bars on a terminal.
    pub progress: bool,
    /// Keep the cache entries of other builds (by default a whole-study run removes them: no
    /// other build can read them).
    pub keep_other_builds: bool,
}

impl Default for RunOptions {
    fn default() -> Self {
        RunOptions {
            out: PathBuf::from("output"),
            quick: false,
            jobs: None,
            fresh: false,
            progress: false,
            keep_other_builds: false,
        }
    }
}

/// Which list of `summary.json` an output file belongs to.
#[derive(Clone, Copy)]
enum Listed {
    Table,
    Figure,
    Page,
}

/// Everything a study kind needs while it runs: its settings' origin, the sweep engine and the
/// writers for tables, figures, claims and summary entries.
pub struct StudyContext {
    source: Source,
    out_dir: PathBuf,
    quick: bool,
    progress: bool,
    cache_enabled: bool,
    claims: Vec<Claim>,
    figures: Vec<String>,
    tables: Vec<String>,
    captions: std::collections::BTreeMap<String, String>,
    /// Figure -> a page (with its fragment) that animates what the figure shows.
    figure_pages: std::collections::BTreeMap<String, String>,
    /// Extra HTML pages of the study (relative to its folder), `summary.json`'s `pages`.
    pages: Vec<String>,
    extra: serde_json::Map<String, serde_json::Value>,
    /// Per sweep label: how many points it had and how many were computed.
    cache_use: std::sync::Mutex<BTreeMap<String, CacheUse>>,
    /// A whole run, or one stage's share.
    mode: Mode,
    /// Every sweep call so far, as (label, occurrence): what the kind's stage list must match.
    reached: std::sync::Mutex<Vec<(String, usize)>>,
    /// Set once the stage of a staged run has computed its share.
    stage_done: std::sync::atomic::AtomicBool,
}

/// What a run computes.
enum Mode {
    /// Every point, then the report.
    Report,
    /// Only shard `shard` of stage `stages[index]`; earlier stages must be in the cache, and
    /// nothing of the report is written.
    Stage {
        stages: Vec<Stage>,
        index: usize,
        shard: Shard,
    },
}

/// What one sweep call does with its points.
enum Role<'a> {
    /// Computes whatever is not cached (a whole run).
    Compute,
    /// An earlier stage's sweep: read from the cache, never computed.
    Input(&'a str),
    /// The stage being run: computes this shard's points, then stops the study.
    Share(&'a str, Shard),
}

/// How a sweep's points were obtained, in `summary.json` under `cache`: a re-run after an edit
/// shows what the edit recomputed.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct CacheUse {
    pub points: usize,
    /// Points computed in this run; the others came from the cache (or are duplicates).
    pub computed: usize,
}

impl StudyContext {
    fn new(source: Source, opts: &RunOptions) -> Self {
        let out_dir = opts.out.join(&source.name);
        StudyContext {
            source,
            out_dir,
            quick: opts.quick,
            progress: opts.progress,
            cache_enabled: !opts.fresh,
            claims: Vec::new(),
            figures: Vec::new(),
            tables: Vec::new(),
            captions: Default::default(),
            figure_pages: Default::default(),
            pages: Vec::new(),
            extra: serde_json::Map::new(),
            cache_use: Default::default(),
            mode: Mode::Report,
            reached: Default::default(),
            stage_done: Default::default(),
        }
    }

    fn staged(&self) -> bool {
        matches!(self.mode, Mode::Stage { .. })
    }

    /// Records a sweep call and says what it does in this run.
    fn role(&self, label: &str) -> Result<Role<'_>> {
        let mut reached = self.reached.lock().unwrap_or_else(|e| e.into_inner());
        let occurrence = reached.iter().filter(|(l, _)| l == label).count();
        reached.push((label.to_string(), occurrence));
        drop(reached);
        let Mode::Stage {
            stages,
            index,
            shard,
        } = &self.mode
        else {
            return Ok(Role::Compute);
        };
        let Some(at) = stages
            .iter()
            .position(|s| s.label == label && s.occurrence == occurrence)
        else {
            bail!(
                "{}: sweep `{label}` (call {} of that label) is not one of the stages kind `{}` \
                 declares ({}); the stage list in src/study/{}.rs is out of date",
                self.name(),
                occurrence + 1,
                self.kind(),
                stage_names(stages),
                self.kind()
            );
        };
        let stage = &stages[*index];
        Ok(match at.cmp(index) {
            std::cmp::Ordering::Less => Role::Input(&stages[at].name),
            std::cmp::Ordering::Equal => Role::Share(&stage.name, *shard),
            std::cmp::Ordering::Greater => bail!(
                "{}: the study went on to stage `{}` without reaching stage `{}`; the stage \
                 list in src/study/{}.rs is out of date",
                self.name(),
                stages[at].name,
                stage.name,
                self.kind()
            ),
        })
    }

    /// The study's name (its file stem and output folder).
    pub fn name(&self) -> &str {
        &self.source.name
    }
    pub fn kind(&self) -> &str {
        &self.source.header.kind
    }
    pub fn quick(&self) -> bool {
        self.quick
    }
    /// The folder of the study file; relative paths in it are resolved from here.
    pub fn study_dir(&self) -> &Path {
        self.source.path.parent().unwrap_or(Path::new("."))
    }
    /// A path written in the study file, resolved against the study's folder.
    pub fn resolve(&self, p: &str) -> PathBuf {
        self.source.resolve(p)
    }
    pub fn study_file(&self) -> &Path {
        &self.source.path
    }
    pub fn out_dir(&self) -> &Path {
        &self.out_dir
    }

    /// Maps `f` over `points` in parallel (rayon), in the order given, caching each result on
    /// disk by a hash of the kind, `label` and the point's JSON. A point must therefore carry
    /// everything its result depends on (settings included): then a re-run after an edit
    /// recomputes only the points that changed, and an interrupted run resumes.
    pub fn sweep<P, R, F>(&self, label: &str, points: &[P], f: F) -> Result<Vec<R>>
    where
        P: Serialize + Sync,
        R: Serialize + DeserializeOwned + Send,
        F: Fn(&P) -> Result<R> + Sync,
    {
        let started = Instant::now();
        let cache = cache::Cache::new(
            self.out_dir
                .join("cache")
                .join(cache::build_dir())
                .join(sanitize(label)),
            self.cache_enabled,
        );
        let bar = if self.progress {
            let bar = ProgressBar::with_draw_target(
                Some(points.len() as u64),
                ProgressDrawTarget::stderr(),
            );
            bar.set_style(
                ProgressStyle::with_template(
                    "{prefix:>24} [{bar:30}] {pos}/{len} {elapsed_precise} eta {eta}",
                )
                .unwrap_or_else(|_| ProgressStyle::default_bar())
                .progress_chars("=> "),
            );
            bar.set_prefix(format!("{}/{}", self.name(), label));
            bar
        } else {
            ProgressBar::hidden()
        };
        let kind = self.kind().to_string();
        let keys: Vec<String> = points
            .iter()
            .map(|p| cache::key(&kind, label, p))
            .collect::<Result<_>>()?;
        // Identical points are computed once: they would race on one cache entry, and the
        // second is no new information.
        let mut first_of: std::collections::HashMap<&str, usize> = Default::default();
        let owner: Vec<usize> = keys
            .iter()
            .enumerate()
            .map(|(i, k)| *first_of.entry(k.as_str()).or_insert(i))
            .collect();
        let unique: Vec<usize> = (0..points.len()).filter(|&i| owner[i] == i).collect();
        let mut copies = vec![0u64; points.len()];
        for &o in &owner {
            copies[o] += 1;
        }
        let role = self.role(label)?;
        let computed = std::sync::atomic::AtomicUsize::new(0);
        // `None`: not available in this run (another shard's point, or an input missing).
        let results: Vec<Result<Option<R>>> = unique
            .par_iter()
            .map(|&i| {
                if let Role::Share(_, shard) = role
                    && !shard.owns(&keys[i])
                {
                    return Ok(None);
                }
                let r = match cache.get::<R>(&keys[i])? {
                    Some(r) => r,
                    // An earlier stage's point is never computed here: that would run on one
                    // node what the stage was meant to spread over many.
                    None if matches!(role, Role::Input(_)) => return Ok(None),
                    None => {
                        computed.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
                        let r = f(&points[i]).with_context(|| {
                            format!(
                                "{}: sweep `{label}`, point {} of {}: {}",
                                self.name(),
                                i + 1,
                                points.len(),
                                serde_json::to_string(&points[i]).unwrap_or_default()
                            )
                        })?;
                        cache.put(&keys[i], &r)?;
                        r
                    }
                };
                bar.inc(copies[i]);
                Ok(Some(r))
            })
            .collect();
        bar.finish_and_clear();
        let computed = computed.into_inner();
        let results: Vec<Option<R>> = results.into_iter().collect::<Result<_>>()?;
        let available = results.iter().filter(|r| r.is_some()).count();
        // One line per sweep, terminal or not: a long study run by `make study` into a log
        // must not be silent for minutes.
        let name = format!("{}/{label}", self.name());
        let secs = started.elapsed().as_secs_f64();
        if let Role::Share(stage, shard) = role {
            eprintln!(
                "{name:>28}  stage `{stage}` shard {shard}: {} of {} distinct points are this \
                 shard's ({computed} computed, {} from the cache) in {secs:.1} s",
                available,
                unique.len(),
                available - computed,
            );
            self.stage_done
                .store(true, std::sync::atomic::Ordering::Relaxed);
            return Err(anyhow::Error::new(stage::StageDone));
        }
        if let Role::Input(stage) = role
            && available < unique.len()
        {
            bail!(
                "{}: stage `{stage}` is not complete: {} of the {} distinct points of sweep \
                 `{label}` are missing from the cache {}; run `stance study {} --stage {stage}` \
                 with every shard first",
                self.name(),
                unique.len() - available,
                unique.len(),
                cache.dir().display(),
                self.source.path.display()
            );
        }
        eprintln!(
            "{name:>28}  {} points ({computed} computed, {} from the cache) in {secs:.1} s",
            points.len(),
            unique.len() - computed,
        );
        let mut usage = self.cache_use.lock().unwrap_or_else(|e| e.into_inner());
        let entry = usage.entry(label.to_string()).or_default();
        entry.points += points.len();
        entry.computed += computed;
        drop(usage);
        let mut slots: Vec<Option<R>> = (0..points.len()).map(|_| None).collect();
        for (&i, r) in unique.iter().zip(results) {
            slots[i] = r;
        }
        for i in 0..points.len() {
            if owner[i] != i {
                // A copy through JSON (R need not be Clone); a result JSON cannot carry (NaN
                // becomes null) is computed again.
                let copy = serde_json::to_vec(&slots[owner[i]])
                    .ok()
                    .and_then(|json| serde_json::from_slice::<Option<R>>(&json).ok())
                    .flatten();
                slots[i] = Some(match copy {
                    Some(r) => r,
                    None => f(&points[i])?,
                });
            }
        }
        Ok(slots.into_iter().flatten().collect())
    }

    /// Writes `output/<study>/<file>` as CSV (header row first, SI units in column names).
    pub fn write_csv(&mut self, file: &str, header: &[&str], rows: &[Vec<Cell>]) -> Result<()> {
        let bytes =
            crate::report::csv_bytes(header, rows).with_context(|| format!("table {file}"))?;
        self.put_output(file, &bytes, Listed::Table)
    }

    /// Writes `output/<study>/<file>` as CSV from typed rows: the header is the field names of
    /// `R` (see [`crate::report::table`]), so it cannot drift from the rows, and an empty table
    /// still gets it.
    pub fn write_table<R: Serialize + Deserialize<'static>>(
        &mut self,
        file: &str,
        rows: &[R],
    ) -> Result<()> {
        let bytes =
            crate::report::table::table_bytes(rows).with_context(|| format!("table {file}"))?;
        self.put_output(file, &bytes, Listed::Table)
    }

    /// Writes `output/<study>/<file>` as SVG.
    pub fn write_figure(&mut self, file: &str, fig: &Figure) -> Result<()> {
        // Checked here too so that a stage does not render what it will not write.
        if self.staged() {
            return Ok(());
        }
        let svg = fig.to_svg().with_context(|| format!("figure {file}"))?;
        self.put_output(file, svg.as_bytes(), Listed::Figure)
    }

    /// Writes `output/<study>/<file>`, an SVG drawn without plotters (the stick-figure
    /// strips), and lists it among the figures.
    pub fn write_svg(&mut self, file: &str, svg: &str) -> Result<()> {
        self.put_output(file, svg.as_bytes(), Listed::Figure)
    }

    /// Writes `output/<study>/<file>`, an extra HTML page of the study (the trace player),
    /// and lists it in `summary.json` under `pages` for the index to link.
    pub fn write_page(&mut self, file: &str, html: &str) -> Result<()> {
        self.put_output(file, html.as_bytes(), Listed::Page)
    }

    /// Every output file goes through here: written atomically and listed once in
    /// `summary.json`. A stage writes only cache entries: its array tasks would race on the
    /// outputs, and the report job rewrites them all.
    fn put_output(&mut self, file: &str, bytes: &[u8], listed: Listed) -> Result<()> {
        if self.staged() {
            return Ok(());
        }
        crate::report::write_atomic(&self.out_dir.join(file), bytes)
            .with_context(|| format!("writing {}", self.out_dir.join(file).display()))?;
        let list = match listed {
            Listed::Table => &mut self.tables,
            Listed::Figure => &mut self.figures,
            Listed::Page => &mut self.pages,
        };
        if !list.iter().any(|t| t == file) {
            list.push(file.to_string());
        }
        Ok(())
    }

    /// Records a paper claim (or a check of ours, [`Claim::kind`]) beside our value.
    pub fn claim(&mut self, c: Claim) {
        self.claims.push(c);
    }

    /// Adds a sentence to the `why` of the claim `id` recorded before (see [`Claim::why`]);
    /// nothing when no claim has that id.
    pub fn explain(&mut self, id: &str, text: &str) {
        if let Some(c) = self.claims.iter_mut().find(|c| c.id == id) {
            c.explain(text);
        }
    }

    /// Shorthand for [`claim`](Self::claim) with [`Claim::new`].
    pub fn claim_with(
        &mut self,
        id: &str,
        paper: &str,
        claim: &str,
        paper_value: impl ToString,
        ours: impl ToString,
        verdict: Verdict,
    ) {
        self.claim(Claim::new(id, paper, claim, paper_value, ours, verdict));
    }

    /// The caption of a figure in the report: what it shows and what the paper's figure showed
    /// (one or two sentences).
    pub fn caption(&mut self, figure: &str, text: &str) {
        self.captions.insert(figure.to_string(), text.to_string());
    }

    /// Links `figure` in the report to `page` (a page of this study, e.g.
    /// `player.html#track=push_qp_r1`): the same run, animated.
    pub fn figure_page(&mut self, figure: &str, page: &str) {
        self.figure_pages
            .insert(figure.to_string(), page.to_string());
    }

    /// An extra entry in `summary.json`.
    pub fn summary(&mut self, key: &str, value: serde_json::Value) {
        self.extra.insert(key.to_string(), value);
    }

    /// The entries every `summary.json` starts with: which study, from which file, how long.
    fn summary_head(&self, seconds: f64) -> serde_json::Map<String, serde_json::Value> {
        let h = &self.source.header;
        let mut m = serde_json::Map::new();
        m.insert("study".into(), self.name().into());
        m.insert("kind".into(), self.kind().into());
        let title = h.title.clone().unwrap_or_else(|| self.name().to_string());
        m.insert("title".into(), title.into());
        m.insert(
            "description".into(),
            h.description.clone().unwrap_or_default().into(),
        );
        m.insert("file".into(), self.source.path.display().to_string().into());
        m.insert("quick".into(), self.quick.into());
        m.insert("seconds".into(), seconds.into());
        m.insert("stance_version".into(), env!("CARGO_PKG_VERSION").into());
        m.insert("generated_utc".into(), crate::report::utc_now().into());
        if let Some(c) = crate::report::git_describe() {
            m.insert("commit".into(), c.into());
        }
        m
    }

    fn put_summary(&self, m: serde_json::Map<String, serde_json::Value>) -> Result<()> {
        let bytes = serde_json::to_vec_pretty(&serde_json::Value::Object(m))?;
        crate::report::write_atomic(&self.out_dir.join("summary.json"), &bytes)?;
        Ok(())
    }

    /// `summary.json` of a study that failed: its error and nothing that claims a result, so
    /// the index marks it FAILED instead of showing an earlier run's verdicts.
    fn write_failure(&self, seconds: f64, error: &anyhow::Error) -> Result<()> {
        let mut m = self.summary_head(seconds);
        m.insert("error".into(), format!("{error:#}").into());
        for empty in ["claims", "figures", "tables"] {
            m.insert(empty.into(), serde_json::Value::Array(Vec::new()));
        }
        self.put_summary(m)
    }

    fn write_summary(&self, seconds: f64) -> Result<()> {
        let mut m = self.summary_head(seconds);
        m.insert("claims".into(), serde_json::to_value(&self.claims)?);
        m.insert("figures".into(), serde_json::to_value(&self.figures)?);
        m.insert("tables".into(), serde_json::to_value(&self.tables)?);
        m.insert("captions".into(), serde_json::to_value(&self.captions)?);
        if !self.figure_pages.is_empty() {
            m.insert(
                "figure_pages".into(),
                serde_json::to_value(&self.figure_pages)?,
            );
        }
        if !self.pages.is_empty() {
            m.insert("pages".into(), serde_json::to_value(&self.pages)?);
        }
        let usage = self.cache_use.lock().unwrap_or_else(|e| e.into_inner());
        m.insert("cache".into(), serde_json::to_value(&*usage)?);
        for (k, v) in &self.extra {
            m.entry(k.clone()).or_insert_with(|| v.clone());
        }
        self.put_summary(m)
    }
}

fn sanitize(label: &str) -> String {
    label
        .chars()
        .map(|c| {
            if c.is_ascii_alphanumeric() || c == '-' || c == '_' {
                c
            } else {
                '_'
            }
        })
        .collect()
}

type Runner = fn(&mut StudyContext, &Source, bool) -> Result<()>;

fn runner<C: DeserializeOwned>(
    run: fn(&mut StudyContext, &C) -> Result<()>,
) -> impl Fn(&mut StudyContext, &Source, bool) -> Result<()> {
    move |ctx, src, quick| {
        let cfg: C = src.settings(quick)?;
        run(ctx, &cfg)
    }
}

/// Checks a study's settings without running it (so a typo fails before any output).
type Checker = fn(&Source, bool) -> Result<()>;

/// The stages a study runs in (see [`stage`]), from its settings.
type Stager = fn(&Source, bool) -> Result<Vec<Stage>>;

macro_rules! kinds {
    ($($name:literal => $module:ident),* $(,)?) => {
        /// Every study kind: its name in `[study] kind = ...`.
        pub const KINDS: &[&str] = &[$($name),*];

        fn dispatch(kind: &str) -> Option<(Checker, Runner, Stager)> {
            match kind {
                $($name => Some((
                    (|src: &Source, quick: bool| src.settings::<$module::Config>(quick).map(|_| ())) as Checker,
                    (|ctx: &mut StudyContext, src: &Source, quick: bool| runner::<$module::Config>($module::run)(ctx, src, quick)) as Runner,
                    (|src: &Source, quick: bool| $module::stages(&src.settings::<$module::Config>(quick)?, src)) as Stager,
                )),)*
                _ => None,
            }
        }
    };
}

kinds! {
    "hsv_demo" => hsv_demo,
    "tmsr" => tmsr,
    "atr_poses" => atr_poses,
    "atr_response" => atr_response,
    "atr_locked" => atr_locked,
    "tmsr_sim" => tmsr_sim,
}

/// Reads and checks a study file: its header, its kind and its settings (full and quick).
pub fn load(path: &Path) -> Result<Source> {
    let src = Source::read(path)?;
    let (check, _, _) = dispatch(&src.header.kind).ok_or_else(|| {
        anyhow!(
            "{}: unknown study kind `{}` in [study]; known kinds: {}",
            path.display(),
            src.header.kind,
            KINDS.join(", ")
        )
    })?;
    check(&src, false)?;
    check(&src, true)?;
    Ok(src)
}

/// The outcome of one study.
#[derive(Debug)]
pub struct Outcome {
    pub name: String,
    pub seconds: f64,
    pub error: Option<anyhow::Error>,
    /// Set when the sweeps the study made are not the stages its kind declares: a staged run
    /// of it would fail (a test asserts this stays `None` for every shipped study).
    pub stage_mismatch: Option<String>,
}

/// Runs study files: every file is read and checked first, so a bad file stops the run before
/// anything is written; then each study runs, and the HTML index is rebuilt from every
/// `summary.json` under the output folder.
pub fn run_files(paths: &[PathBuf], opts: &RunOptions) -> Result<Vec<Outcome>> {
    if paths.is_empty() {
        bail!("no study files given; e.g. `stance study studies/*.toml`");
    }
    let sources: Vec<Source> = paths.iter().map(|p| load(p)).collect::<Result<_>>()?;
    let mut names = std::collections::HashSet::new();
    for s in &sources {
        if !names.insert(s.name.clone()) {
            bail!(
                "two study files are named `{}`; their outputs would collide",
                s.name
            );
        }
    }
    let pool = worker_pool(opts)?;
    let mut outcomes = Vec::new();
    for src in sources {
        let (_, run, stager) = dispatch(&src.header.kind).expect("checked by load");
        let name = src.name.clone();
        let start = Instant::now();
        let mut ctx = StudyContext::new(src.clone(), opts);
        cache::remove_orphans(ctx.out_dir());
        if !opts.keep_other_builds {
            prune_cache(&name, ctx.out_dir());
        }
        let result = pool.install(|| run(&mut ctx, &src, opts.quick));
        let seconds = start.elapsed().as_secs_f64();
        let result = result.and_then(|()| ctx.write_summary(seconds));
        if let Err(e) = &result
            && let Err(w) = ctx.write_failure(seconds, e)
        {
            eprintln!("{name}: could not record the failure in summary.json: {w:#}");
        }
        let stage_mismatch = result
            .is_ok()
            .then(|| stage_mismatch(&ctx, stager(&src, opts.quick)))
            .flatten();
        if let Some(m) = &stage_mismatch {
            eprintln!("warning: {m}");
        }
        outcomes.push(Outcome {
            name,
            seconds,
            error: result.err(),
            stage_mismatch,
        });
    }
    // A failed index is one more failed outcome, so the studies' own lines are still reported.
    if let Err(e) = crate::report::html::write_index(&opts.out) {
        outcomes.push(Outcome {
            name: "index.html".into(),
            seconds: 0.0,
            error: Some(e),
            stage_mismatch: None,
        });
    }
    if let Err(e) = crate::report::raster::write_contact_sheet(&opts.out) {
        outcomes.push(Outcome {
            name: "figures.png".into(),
            seconds: 0.0,
            error: Some(e),
            stage_mismatch: None,
        });
    }
    Ok(outcomes)
}

/// Removes the other builds' cache entries of one study, saying on stderr what it freed.
/// Stage and shard runs do not prune: the report job that follows them does, with the same
/// build.
fn prune_cache(study: &str, out_dir: &Path) {
    let root = out_dir.join("cache");
    let (pruned, warnings) = cache::prune_other_builds(&root, cache::build_dir());
    for w in warnings {
        eprintln!("warning: {study}: cache: {w}");
    }
    if pruned.folders > 0 {
        eprintln!(
            "{study}: removed {} cache entries ({}) of earlier builds from {} \
             (--keep-other-builds keeps them)",
            pruned.entries,
            size_text(pruned.bytes),
            root.display()
        );
    }
}

fn size_text(bytes: u64) -> String {
    let b = bytes as f64;
    match bytes {
        0..1_000_000 => format!("{:.1} kB", b / 1e3),
        1_000_000..1_000_000_000 => format!("{:.1} MB", b / 1e6),
        _ => format!("{:.2} GB", b / 1e9),
    }
}

/// Parallelism lives at the level of sweep points. faer's own threads on the 44..100-state
/// matrices of these studies cost more than they gain (MSR of the humanoid: 14 ms with them,
/// 6 ms without) and would nest inside the sweep's workers.
fn worker_pool(opts: &RunOptions) -> Result<rayon::ThreadPool> {
    faer::set_global_parallelism(faer::Par::Seq);
    let mut b = rayon::ThreadPoolBuilder::new();
    if let Some(j) = opts.jobs {
        b = b.num_threads(j.max(1));
    }
    b.build().context("starting the worker threads")
}

fn stage_names(stages: &[Stage]) -> String {
    if stages.is_empty() {
        return "none".into();
    }
    stages
        .iter()
        .map(|s| s.name.as_str())
        .collect::<Vec<_>>()
        .join(", ")
}

/// Compares the sweeps a finished run made with the stages its kind declares.
fn stage_mismatch(ctx: &StudyContext, declared: Result<Vec<Stage>>) -> Option<String> {
    let reached = ctx.reached.lock().unwrap_or_else(|e| e.into_inner());
    let declared = match declared {
        Ok(d) => d,
        Err(e) => {
            return Some(format!(
                "{}: its stages cannot be listed: {e:#}",
                ctx.name()
            ));
        }
    };
    let same = declared.len() == reached.len()
        && declared
            .iter()
            .zip(reached.iter())
            .all(|(d, (l, o))| d.label == *l && d.occurrence == *o);
    (!same).then(|| {
        let made: Vec<String> = reached.iter().map(|(l, o)| format!("{l}#{o}")).collect();
        let listed: Vec<String> = declared
            .iter()
            .map(|d| format!("{}#{}", d.label, d.occurrence))
            .collect();
        format!(
            "{}: the study made the sweeps [{}] but kind `{}` declares the stages [{}]; a staged \
             (--stage, stance slurm) run of it would fail",
            ctx.name(),
            made.join(", "),
            ctx.kind(),
            listed.join(", ")
        )
    })
}

/// A study file and the stages it runs in, in order (`stance study --list-stages`).
pub fn list_stages(path: &Path, quick: bool) -> Result<(Source, Vec<Stage>)> {
    let src = load(path)?;
    let (_, _, stager) = dispatch(&src.header.kind).expect("checked by load");
    let stages =
        stager(&src, quick).with_context(|| format!("{}: listing its stages", path.display()))?;
    Ok((src, stages))
}

/// What [`run_stage`] did.
#[derive(Debug)]
pub struct StageOutcome {
    pub study: String,
    /// `None` for a study without sweeps: nothing to shard, the report run computes it.
    pub stage: Option<String>,
    pub shard: Shard,
    pub seconds: f64,
}

/// Runs shard `shard` of one stage of a study: every earlier stage is read from the cache
/// under `opts.out` (a missing point is an error naming its stage, never computed here), this
/// stage's share of points is computed and cached, and nothing else is written. `stage` may be
/// left out for a study with one stage.
pub fn run_stage(
    path: &Path,
    opts: &RunOptions,
    stage: Option<&str>,
    shard: Shard,
) -> Result<StageOutcome> {
    if opts.fresh {
        bail!(
            "--fresh cannot be combined with --stage or --shard: a stage reads the earlier \
             stages from the cache that --fresh ignores"
        );
    }
    let (src, stages) = list_stages(path, opts.quick)?;
    let index = match stage {
        Some(s) => stages.iter().position(|x| x.name == s).ok_or_else(|| {
            anyhow!(
                "{}: no stage `{s}`; its stages are: {} (`stance study {} --list-stages`)",
                path.display(),
                stage_names(&stages),
                path.display()
            )
        })?,
        None if stages.len() == 1 => 0,
        None if stages.is_empty() => {
            eprintln!(
                "{}: no sweeps, so nothing to shard; the report run computes it",
                src.name
            );
            return Ok(StageOutcome {
                study: src.name,
                stage: None,
                shard,
                seconds: 0.0,
            });
        }
        None => bail!(
            "{} runs in {} stages ({}); name one with --stage",
            path.display(),
            stages.len(),
            stage_names(&stages)
        ),
    };
    let name = stages[index].name.clone();
    let (_, run, _) = dispatch(&src.header.kind).expect("checked by load");
    let pool = worker_pool(opts)?;
    let start = Instant::now();
    let mut ctx = StudyContext::new(src.clone(), opts);
    ctx.mode = Mode::Stage {
        stages,
        index,
        shard,
    };
    // No `cache::remove_orphans` here: the other shards' temporary files are in flight.
    let result = pool.install(|| run(&mut ctx, &src, opts.quick));
    let done = ctx.stage_done.load(std::sync::atomic::Ordering::Relaxed);
    match result {
        // The stage's share is computed: whatever the study did after (it stops at once) does
        // not matter.
        _ if done => {}
        Err(e) => return Err(e.context(format!("{}: stage `{name}` shard {shard}", src.name))),
        Ok(()) => bail!(
            "{}: the study finished without reaching stage `{name}`; the stage list in \
             src/study/{}.rs is out of date",
            src.name,
            src.header.kind
        ),
    }
    Ok(StageOutcome {
        study: src.name,
        stage: Some(name),
        shard,
        seconds: start.elapsed().as_secs_f64(),
    })
}

#[cfg(test)]
mod tests {
    #[test]
    fn sizes_read_in_the_unit_that_fits() {
        assert_eq!(super::size_text(24), "0.0 kB");
        assert_eq!(super::size_text(40_960), "41.0 kB");
        assert_eq!(super::size_text(999_999), "1000.0 kB");
        assert_eq!(super::size_text(49_000_000), "49.0 MB");
        assert_eq!(super::size_text(1_900_000_000), "1.90 GB");
    }
}
