//! Scenario and suite commands: `run`, `demo`, `suite`, `merge`, `report`
//! and `check`.

use std::path::{Path, PathBuf};

use anyhow::{Context, Result, bail};
use clap::Args;

use safehri::experiment::check::{Baseline, Tolerances, junit_xml};
use safehri::experiment::report::Report;
use safehri::experiment::suite::{Shard, SuiteSpec, collect_episodes, run_episodes, shard};
use safehri::io::{write_atomic, write_json};
use safehri::scenario::runner::{RunContext, ScenarioRunner};

use super::save_json;

/// The scenario `demo` runs.
const DEMO_SCENARIO: &str = "scenarios/demo.toml";

/// `safehri run`.
#[derive(Args)]
pub struct RunArgs {
    /// Scenario file.
    scenario: PathBuf,
    /// Comma-separated conditions (default: the scenario's).
    #[arg(long, value_delimiter = ',')]
    conditions: Option<Vec<String>>,
    /// Record the first seed of each condition (OUT.rrd, or OUT-<condition>.rrd for several).
    #[arg(long)]
    record: Option<PathBuf>,
    /// Write the report as JSON here.
    #[arg(long)]
    json: Option<PathBuf>,
    /// Human3.6M folder for h36m people (default: $SAFEHRI_DATA, else ../shared/data/h36m).
    #[arg(long)]
    data: Option<PathBuf>,
}

/// `safehri demo`.
#[derive(Args)]
pub struct DemoArgs {
    /// Write the report as JSON here.
    #[arg(long)]
    json: Option<PathBuf>,
    /// Where the recording goes (one file per condition beside it).
    #[arg(long, default_value = "out/demo.rrd")]
    record: PathBuf,
}

/// `safehri suite`.
#[derive(Args)]
pub struct SuiteArgs {
    /// Suite file.
    suite: PathBuf,
    /// Episodes run at once.
    #[arg(long, default_value_t = 2)]
    jobs: usize,
    /// Run only shard i of n (i/n, 0-based).
    #[arg(long)]
    shard: Option<Shard>,
    /// Output folder (resumable: finished episodes are kept and skipped).
    #[arg(long)]
    out: PathBuf,
    /// Human3.6M folder for h36m people.
    #[arg(long)]
    data: Option<PathBuf>,
}

/// `safehri merge`.
#[derive(Args)]
pub struct MergeArgs {
    /// Output folder.
    #[arg(long)]
    out: PathBuf,
    /// Suite output folders to merge.
    #[arg(required = true)]
    inputs: Vec<PathBuf>,
}

/// `safehri report`.
#[derive(Args)]
pub struct ReportArgs {
    /// Suite output folder.
    dir: PathBuf,
    /// Where the report goes (default: DIR/report).
    #[arg(long)]
    out: Option<PathBuf>,
}

/// `safehri check`.
#[derive(Args)]
pub struct CheckArgs {
    /// Suite output folder, or a report JSON (from run, demo or report).
    dir: PathBuf,
    /// Baseline JSON.
    #[arg(long)]
    baseline: PathBuf,
    /// Also write JUnit XML here.
    #[arg(long)]
    junit: Option<PathBuf>,
    /// Write the baseline from this run instead of checking (default tolerances).
    #[arg(long)]
    update: bool,
}

/// `safehri run`.
pub fn run(a: RunArgs) -> Result<()> {
    run_scenario(
        &a.scenario,
        a.conditions.as_deref(),
        a.record.as_deref(),
        a.json.as_deref(),
        a.data,
    )
}

/// `safehri demo`.
pub fn demo(a: DemoArgs) -> Result<()> {
    run_scenario(
        Path::new(DEMO_SCENARIO),
        None,
        Some(&a.record),
        a.json.as_deref(),
        None,
    )
}

/// Runs every condition and seed of a scenario and prints the comparison.
fn run_scenario(
    scenario: &Path,
    conditions: Option<&[String]>,
    record: Option<&Path>,
    json: Option<&Path>,
    data: Option<PathBuf>,
) -> Result<()> {
    let spec = safehri::scenario::ScenarioSpec::load(scenario)?;
    let ctx = RunContext::new(data);
    let start = std::time::Instant::now();
    let (episodes, report) =
        safehri::experiment::batch::run_scenario(&spec, conditions, &ctx, record)
            .map_err(anyhow::Error::msg)?;
    println!(
        "{}: {} episodes in {:.1} s\n",
        spec.name,
        episodes.len(),
        start.elapsed().as_secs_f64()
    );
    print!("{}", safehri::experiment::report::table(&report.conditions));
    if let Some(r) = record {
        println!("\nrecording(s) beside {}", r.display());
    }
    save_json(json, &report)
}

/// `safehri suite`.
pub fn suite(a: SuiteArgs) -> Result<()> {
    let (spec, scenarios) = SuiteSpec::load(&a.suite)?;
    let mut episodes = spec.episodes(&scenarios);
    if let Some(s) = a.shard {
        episodes = shard(episodes, s);
    }
    let runner = ScenarioRunner {
        context: RunContext::new(a.data),
    };
    let summary = run_episodes(&episodes, &runner, &a.out, a.jobs, true)?;
    println!(
        "suite {}: {} episodes run, {} already done, results in {}",
        spec.name,
        summary.ran,
        summary.already_done,
        a.out.display()
    );
    Ok(())
}

/// `safehri merge`.
pub fn merge(a: MergeArgs) -> Result<()> {
    let n = safehri::experiment::suite::merge(&a.inputs, &a.out)?;
    println!(
        "merged {} folders into {}: {n} new episode files",
        a.inputs.len(),
        a.out.display()
    );
    Ok(())
}

/// A report from a suite output folder (an empty folder is an error), or
/// from the JSON file that `run`, `demo` and `report` write.
fn load_report(dir: &Path) -> Result<Report> {
    if dir.is_file() {
        let text =
            std::fs::read_to_string(dir).with_context(|| format!("reading {}", dir.display()))?;
        return serde_json::from_str(&text).with_context(|| {
            format!(
                "{}: not a safehri report (the JSON of run, demo or report)",
                dir.display()
            )
        });
    }
    let episodes = collect_episodes(dir)?;
    if episodes.is_empty() {
        bail!("{}: no episode results under episodes/", dir.display());
    }
    Ok(Report::from_episodes(&episodes))
}

/// `safehri report`.
pub fn report(a: ReportArgs) -> Result<()> {
    let report = load_report(&a.dir)?;
    let out = a.out.unwrap_or_else(|| a.dir.join("report"));
    let write = |name: &str, text: &str| {
        let p = out.join(name);
        write_atomic(&p, text.as_bytes()).with_context(|| format!("writing {}", p.display()))
    };
    let markdown = report.markdown();
    write("report.md", &markdown)?;
    write("report.csv", &report.csv())?;
    write_json(&out.join("report.json"), &report)
        .with_context(|| format!("writing {}", out.display()))?;
    print!("{markdown}");
    match safehri::experiment::plots::write_plots(&report, &out) {
        Ok(files) => println!("\nwrote {} and {} plot files", out.display(), files.len()),
        Err(e) => eprintln!("warning: plots not written: {e}"),
    }
    Ok(())
}

/// `safehri check`.
pub fn check(a: CheckArgs) -> Result<()> {
    let report = load_report(&a.dir)?;
    if a.update {
        return update_baseline(&report, &a.baseline);
    }
    let text = std::fs::read_to_string(&a.baseline)
        .with_context(|| format!("reading {}", a.baseline.display()))?;
    let b: Baseline = serde_json::from_str(&text)
        .with_context(|| format!("{}: not a baseline file", a.baseline.display()))?;
    let items = b.check(&report);
    for i in &items {
        println!("{} {}", if i.passed { "ok  " } else { "FAIL" }, i.message);
    }
    if let Some(path) = &a.junit {
        let name = a
            .dir
            .file_name()
            .and_then(|n| n.to_str())
            .unwrap_or("suite");
        let xml = junit_xml(name, &items).map_err(anyhow::Error::msg)?;
        write_atomic(path, xml.as_bytes())
            .with_context(|| format!("writing {}", path.display()))?;
    }
    let failed = items.iter().filter(|i| !i.passed).count();
    if failed > 0 {
        bail!(
            "{failed} of {} checks regressed against {}",
            items.len(),
            a.baseline.display()
        );
    }
    println!(
        "{} checks passed against {}",
        items.len(),
        a.baseline.display()
    );
    Ok(())
}

/// `safehri check --update`: writes the baseline of `report` with default tolerances.
fn update_baseline(report: &Report, baseline: &Path) -> Result<()> {
    let b = Baseline::from_report(report, Tolerances::default());
    write_json(baseline, &b).with_context(|| format!("writing {}", baseline.display()))?;
    println!(
        "wrote baseline {} ({} conditions)",
        baseline.display(),
        b.conditions.len()
    );
    Ok(())
}
