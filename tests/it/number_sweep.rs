//! Hostile numbers: every number of `scenarios/demo.toml` replaced in turn
//! by nan, inf, -inf, 1e308, -1e308, 0, -1, 1e20, 1e-300 and 4294967297.
//! Each case must be a clean run or a clear error naming the key; never a
//! panic, a hang or a process killed for memory.
//!
//! The in-process sweep loads every case as a scenario and generates its
//! synthetic people; the binary sweep runs `safehri run` on every case (one
//! seed, one condition, a 2 s episode; about 45 s on 2 idle cores, at the
//! lowest CPU priority) under a 4 GiB address-space cap and a wall-clock
//! limit. Both run by default; alone:
//!
//! ```text
//! cargo test --release --test it number_sweep -- --nocapture
//! ```

use std::path::{Path, PathBuf};

use safehri::scenario::ScenarioSpec;

/// The values each number is replaced by.
const VALUES: [&str; 10] = [
    "nan",
    "inf",
    "-inf",
    "1e308",
    "-1e308",
    "0",
    "-1",
    "1e20",
    "1e-300",
    "4294967297",
];

/// The one condition each case runs (it uses the predictor's, the UMD's
/// and the planner's numbers).
const CONDITION: &str = "bnn-oms";

/// Episode length of a case, seconds, unless the episode length itself is
/// the swept number.
const SHORT_DURATION: &str = "2.0";

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

/// One number of the scenario text: its line, its byte range in the line
/// and the key it is the value of (or in the value of).
#[derive(Clone, Debug)]
struct Site {
    line: usize,
    start: usize,
    end: usize,
    key: String,
}

fn is_key_char(c: char) -> bool {
    c.is_ascii_alphanumeric() || c == '_' || c == '-'
}

/// The key of the value at `start` of `line`: the last `key =` before it.
fn key_before(line: &str, start: usize) -> String {
    let before = &line[..start];
    let key = before[..before.rfind('=').expect("a number is a value")].trim_end();
    key[key.rfind(|c| !is_key_char(c)).map_or(0, |i| i + 1)..].to_string()
}

/// The numbers of a TOML text outside strings and comments. Only the first
/// seed is swept: a case runs one seed, the swept value.
fn sites(text: &str) -> Vec<Site> {
    let mut out = Vec::new();
    for (n, line) in text.lines().enumerate() {
        let chars: Vec<(usize, char)> = line.char_indices().collect();
        let mut in_string = false;
        let mut k = 0;
        while k < chars.len() {
            let (i, c) = chars[k];
            let prev = if k == 0 { ' ' } else { chars[k - 1].1 };
            let next_digit = chars.get(k + 1).is_some_and(|&(_, d)| d.is_ascii_digit());
            if c == '"' {
                in_string = !in_string;
            } else if !in_string && c == '#' {
                break;
            } else if !in_string
                && !is_key_char(prev)
                && prev != '.'
                && (c.is_ascii_digit() || (c == '-' && next_digit))
            {
                let mut e = k + 1;
                while e < chars.len()
                    && matches!(chars[e].1, '0'..='9' | '.' | 'e' | 'E' | '+' | '-' | '_')
                {
                    e += 1;
                }
                let end = chars.get(e).map_or(line.len(), |&(j, _)| j);
                let key = key_before(line, i);
                if key != "seeds" || !out.iter().any(|s: &Site| s.key == "seeds") {
                    out.push(Site {
                        line: n,
                        start: i,
                        end,
                        key,
                    });
                }
                k = e;
                continue;
            }
            k += 1;
        }
    }
    out
}

/// The demo with `site` replaced by `value`, cut to one seed, one condition
/// and (unless swept) a short episode, its URDF paths made absolute.
fn case_text(text: &str, site: &Site, value: &str) -> String {
    let robots = format!("\"{}/robots/", root().display());
    let mut out = String::new();
    for (n, line) in text.lines().enumerate() {
        let line = if n == site.line && site.key == "seeds" {
            format!("seeds = [{value}]")
        } else if n == site.line {
            format!("{}{value}{}", &line[..site.start], &line[site.end..])
        } else if line.starts_with("seeds =") {
            "seeds = [1]".to_string()
        } else if line.starts_with("conditions =") {
            format!("conditions = [\"{CONDITION}\"]")
        } else if line.starts_with("duration_s =") {
            format!("duration_s = {SHORT_DURATION}")
        } else {
            line.to_string()
        };
        out.push_str(&line.replace("\"../robots/", &robots));
        out.push('\n');
    }
    out
}

/// Every case: the site, the value and the scenario text.
fn cases() -> Vec<(Site, &'static str, String)> {
    let text = std::fs::read_to_string(root().join("scenarios/demo.toml")).unwrap();
    let sites = sites(&text);
    assert!(
        sites.len() >= 45,
        "only {} numbers found in the demo",
        sites.len()
    );
    let mut out = Vec::new();
    for site in &sites {
        for value in VALUES {
            out.push((site.clone(), value, case_text(&text, site, value)));
        }
    }
    out
}

/// What a case is called in a failure message.
fn describe(site: &Site, value: &str) -> String {
    format!("line {} `{}` = {value}", site.line + 1, site.key)
}

#[test]
fn the_sweep_finds_every_number_of_the_demo() {
    let text = std::fs::read_to_string(root().join("scenarios/demo.toml")).unwrap();
    let sites = sites(&text);
    let keys: Vec<&str> = sites.iter().map(|s| s.key.as_str()).collect();
    for key in [
        "seeds",
        "base",
        "position",
        "dwell_s",
        "cycles",
        "time_jitter_s",
        "start",
        "heading_deg",
        "waypoints",
        "speed",
        "degrees",
        "target",
        "seconds",
        "sway",
        "physics_hz",
        "duration_s",
        "position_noise_m",
        "samples",
        "lambda",
        "e_max_m",
        "margin_m",
    ] {
        assert!(keys.contains(&key), "{key} not found among {keys:?}");
    }
    // The case text keeps every other number.
    let site = sites.iter().find(|s| s.key == "speed").unwrap();
    let case = case_text(&text, site, "nan");
    assert!(case.contains("speed = nan") && case.contains("speed = 1.1"));
    assert!(case.contains("seeds = [1]\n") && case.contains("duration_s = 2.0\n"));
}

/// In process: every case loads as a scenario whose synthetic people
/// generate, or is refused with a message naming its key.
#[test]
fn every_demo_number_is_in_range_or_refused_by_key() {
    let file = Path::new("demo.toml");
    let (mut valid, mut refused) = (0, 0);
    let mut failures = Vec::new();
    for (site, value, text) in cases() {
        match ScenarioSpec::parse(file, &text) {
            Ok(spec) => {
                valid += 1;
                for h in &spec.humans {
                    if let Some(script) = &h.script {
                        match script.generate() {
                            // At most an hour of motion at 25 fps (walks may
                            // take a few times their nominal length).
                            Ok(m) if m.frames() <= 4 * 3600 * 25 => {}
                            Ok(m) => failures.push(format!(
                                "{}: {} frames",
                                describe(&site, value),
                                m.frames()
                            )),
                            Err(e) => failures.push(format!(
                                "{}: validated but does not generate: {e}",
                                describe(&site, value)
                            )),
                        }
                    }
                }
            }
            Err(e) => {
                refused += 1;
                let message = e.to_string();
                if !message.contains(&site.key) {
                    failures.push(format!(
                        "{}: the error does not name the key: {message}",
                        describe(&site, value)
                    ));
                }
            }
        }
    }
    assert!(failures.is_empty(), "{}", failures.join("\n"));
    assert!(valid > 0 && refused > 0, "{valid} valid, {refused} refused");
}

/// The sweep through the binary (Unix: it caps the child's memory with
/// `setrlimit`).
#[cfg(unix)]
mod binary {
    use std::path::Path;
    use std::process::{Command, Stdio};
    use std::sync::Mutex;
    use std::time::{Duration, Instant};

    use super::{cases, describe, root};

    /// How one run of the binary ended.
    enum Outcome {
        /// Exit code 0.
        Ran,
        /// A clean error exit (1 or 2) and its stderr.
        Refused(String),
        /// Anything else: a panic, a signal, a timeout.
        Failed(String),
    }

    /// Whether a refusal names the swept key (a base moved out of reach of
    /// the goals is refused naming `task.goals[i]` and `robot.base`).
    fn names_key(stderr: &str, key: &str) -> bool {
        stderr.contains(key)
    }

    /// Address-space cap of a case, bytes.
    const MEMORY_CAP: libc::rlim_t = 4 << 30;
    /// Wall-clock limit of a case.
    const TIMEOUT: Duration = Duration::from_secs(120);

    /// Runs `safehri run <file>` with the memory cap and the time limit.
    fn run_case(file: &Path, dir: &Path) -> Outcome {
        use std::os::unix::process::CommandExt;
        let (out, err) = (dir.join("stdout"), dir.join("stderr"));
        let mut cmd = Command::new(env!("CARGO_BIN_EXE_safehri"));
        cmd.arg("run")
            .arg(file)
            .current_dir(root())
            // glibc reserves an arena per thread; a handful keeps the address
            // space near what is used.
            .env("MALLOC_ARENA_MAX", "2")
            .stdin(Stdio::null())
            .stdout(std::fs::File::create(&out).unwrap())
            .stderr(std::fs::File::create(&err).unwrap());
        // SAFETY: setrlimit and setpriority are async-signal-safe system
        // calls; nothing else runs between fork and exec.
        unsafe {
            cmd.pre_exec(|| {
                // The lowest priority: the other tests of the run, some of
                // them on wall-clock budgets, keep the CPU they need.
                libc::setpriority(libc::PRIO_PROCESS, 0, 19);
                let cap = libc::rlimit {
                    rlim_cur: MEMORY_CAP,
                    rlim_max: MEMORY_CAP,
                };
                if libc::setrlimit(libc::RLIMIT_AS, &cap) != 0 {
                    return Err(std::io::Error::last_os_error());
                }
                Ok(())
            });
        }
        let mut child = cmd.spawn().expect("the safehri binary starts");
        let start = Instant::now();
        let status = loop {
            if let Some(status) = child.try_wait().unwrap() {
                break status;
            }
            if start.elapsed() > TIMEOUT {
                child.kill().ok();
                child.wait().ok();
                return Outcome::Failed(format!("still running after {TIMEOUT:?}"));
            }
            std::thread::sleep(Duration::from_millis(20));
        };
        let stderr = std::fs::read_to_string(&err).unwrap_or_default();
        match status.code() {
            Some(0) => Outcome::Ran,
            Some(1 | 2) if !stderr.contains("panicked") => Outcome::Refused(stderr),
            _ => Outcome::Failed(format!("{status}: {stderr}")),
        }
    }

    /// The binary on every case, in parallel: exit 0, or exit 1 or 2 with the
    /// key in the message; no panic, no signal (the memory cap turns a runaway
    /// allocation into an abort), no timeout.
    #[test]
    fn every_demo_number_runs_cleanly_or_is_refused_by_key_in_the_binary() {
        let tmp = tempfile::tempdir().unwrap();
        let cases = cases();
        let next = Mutex::new(0usize);
        let failures = Mutex::new(Vec::new());
        let ran = Mutex::new(0usize);
        let workers = std::thread::available_parallelism().map_or(1, |n| n.get().min(2));
        std::thread::scope(|scope| {
            for _ in 0..workers {
                scope.spawn(|| {
                    loop {
                        let k = {
                            let mut next = next.lock().unwrap();
                            *next += 1;
                            *next - 1
                        };
                        let Some((site, value, text)) = cases.get(k) else {
                            break;
                        };
                        let dir = tmp.path().join(k.to_string());
                        std::fs::create_dir_all(&dir).unwrap();
                        let file = dir.join("demo.toml");
                        std::fs::write(&file, text).unwrap();
                        let problem = match run_case(&file, &dir) {
                            Outcome::Ran => {
                                *ran.lock().unwrap() += 1;
                                None
                            }
                            Outcome::Refused(stderr) if names_key(&stderr, &site.key) => None,
                            Outcome::Refused(stderr) => {
                                Some(format!("the error does not name the key: {stderr}"))
                            }
                            Outcome::Failed(why) => Some(why),
                        };
                        if let Some(p) = problem {
                            failures
                                .lock()
                                .unwrap()
                                .push(format!("{}: {p}", describe(site, value)));
                        }
                    }
                });
            }
        });
        let failures = failures.into_inner().unwrap();
        assert!(
            failures.is_empty(),
            "{} of {} cases failed:\n{}",
            failures.len(),
            cases.len(),
            failures.join("\n")
        );
        eprintln!(
            "{} cases: {} ran, the others were refused by key",
            cases.len(),
            ran.into_inner().unwrap()
        );
    }
}
