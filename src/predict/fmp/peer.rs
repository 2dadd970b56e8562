//! The benchmarks' peer: the same FMP in PyTorch (`benches/fmp_torch.py`),
//! run as a child process inside safehri's own benchmark run, so that both
//! are timed on the same machine in the same minutes, round after round.

use std::path::{Path, PathBuf};
use std::process::Command;

use serde::Serialize;

/// A peer run that failed, naming the command.
#[derive(Debug, thiserror::Error)]
pub enum PeerError {
    /// The interpreter could not be started.
    #[error("could not start the peer `{command}`: {source}")]
    Spawn {
        /// The command line.
        command: String,
        /// Why.
        source: std::io::Error,
    },
    /// The peer exited with an error.
    #[error("the peer `{command}` failed ({status}): {stderr}")]
    Failed {
        /// The command line.
        command: String,
        /// Its exit status.
        status: String,
        /// The end of its standard error.
        stderr: String,
    },
    /// The peer's output is not the JSON expected.
    #[error("the peer `{command}` printed no usable result: {problem}")]
    Output {
        /// The command line.
        command: String,
        /// What is wrong.
        problem: String,
    },
}

/// The PyTorch twin of the FMP, behind a Python interpreter.
#[derive(Clone, Debug)]
pub struct TorchPeer {
    /// The interpreter (one with torch installed).
    pub python: PathBuf,
    /// `benches/fmp_torch.py`.
    pub script: PathBuf,
}

impl TorchPeer {
    /// Runs the script with `args` and reads the JSON object on the last line
    /// of its standard output.
    pub fn run(&self, args: &[String]) -> Result<serde_json::Value, PeerError> {
        let command = format!(
            "{} {} {}",
            self.python.display(),
            self.script.display(),
            args.join(" ")
        );
        let out = Command::new(&self.python)
            .arg(&self.script)
            .args(args)
            .output()
            .map_err(|source| PeerError::Spawn {
                command: command.clone(),
                source,
            })?;
        if !out.status.success() {
            let stderr = String::from_utf8_lossy(&out.stderr);
            let tail: Vec<&str> = stderr.lines().rev().take(5).collect();
            return Err(PeerError::Failed {
                command,
                status: out.status.to_string(),
                stderr: tail.into_iter().rev().collect::<Vec<_>>().join(" | "),
            });
        }
        let stdout = String::from_utf8_lossy(&out.stdout);
        let last = stdout.lines().rev().find(|l| !l.trim().is_empty());
        let Some(last) = last else {
            return Err(PeerError::Output {
                command,
                problem: "empty output".into(),
            });
        };
        serde_json::from_str(last).map_err(|e| PeerError::Output {
            command,
            problem: format!("its last line is not JSON ({e}): {last}"),
        })
    }

    /// A number field of the peer's result.
    fn number(&self, v: &serde_json::Value, key: &str, args: &[String]) -> Result<f64, PeerError> {
        v.get(key)
            .and_then(|x| x.as_f64())
            .filter(|x| x.is_finite() && *x > 0.0)
            .ok_or_else(|| PeerError::Output {
                command: format!("{} {}", self.script.display(), args.join(" ")),
                problem: format!("no positive number '{key}' in {v}"),
            })
    }

    /// The median time of an N-sample prediction, ms, on `threads` threads;
    /// `weights` is a `safehri export-weights` file (the same network).
    pub fn predict_ms(
        &self,
        hidden: usize,
        samples: usize,
        iters: usize,
        threads: usize,
        weights: Option<&Path>,
    ) -> Result<f64, PeerError> {
        let mut args = vec![
            "--hidden".into(),
            hidden.to_string(),
            "--samples".into(),
            samples.to_string(),
            "--iters".into(),
            iters.to_string(),
            "--threads".into(),
            threads.to_string(),
        ];
        if let Some(w) = weights {
            args.extend(["--weights".into(), w.display().to_string()]);
        }
        let v = self.run(&args)?;
        self.number(&v, "median_ms", &args)
    }

    /// Training windows per second at batch `batch` over `steps` steps.
    pub fn train_windows_per_s(
        &self,
        hidden: usize,
        batch: usize,
        steps: usize,
        threads: usize,
    ) -> Result<f64, PeerError> {
        let args: Vec<String> = vec![
            "--train".into(),
            "--hidden".into(),
            hidden.to_string(),
            "--batch".into(),
            batch.to_string(),
            "--steps".into(),
            steps.to_string(),
            "--threads".into(),
            threads.to_string(),
        ];
        let v = self.run(&args)?;
        self.number(&v, "windows_per_s", &args)
    }

    /// PyTorch's single-precision matrix product rate on `n × n` matrices,
    /// GFLOP/s.
    pub fn sgemm_gflops(&self, n: usize, threads: usize) -> Result<f64, PeerError> {
        let args: Vec<String> = vec![
            "--sgemm".into(),
            n.to_string(),
            "--threads".into(),
            threads.to_string(),
        ];
        let v = self.run(&args)?;
        self.number(&v, "sgemm_gflops", &args)
    }
}

/// One round of a side-by-side benchmark.
#[derive(Clone, Debug, Serialize)]
pub struct PeerRound {
    /// Round, from 1.
    pub round: usize,
    /// Threads of both.
    pub threads: usize,
    /// safehri's figure (see [`PeerComparison::measure`]).
    pub safehri: f64,
    /// The peer's figure.
    pub peer: f64,
    /// `safehri / peer`.
    pub ratio: f64,
    /// safehri's arithmetic rate, GFLOP/s.
    pub safehri_gflops: f64,
}

/// The rounds of one thread count, summarised.
#[derive(Clone, Debug, Serialize)]
pub struct ThreadSummary {
    /// Threads.
    pub threads: usize,
    /// Rounds.
    pub rounds: usize,
    /// `[min, max]` of the ratio over the rounds.
    pub ratio_range: [f64; 2],
    /// `[min, max]` of safehri's figure.
    pub safehri_range: [f64; 2],
    /// `[min, max]` of the peer's figure.
    pub peer_range: [f64; 2],
    /// `[min, max]` of safehri's GFLOP/s.
    pub gflops_range: [f64; 2],
    /// The machine's SGEMM rate on these threads, GFLOP/s: the faster of
    /// `gemm` (safehri's kernel) and PyTorch on square matrices.
    pub sgemm_gflops: f64,
    /// `gemm`'s rate.
    pub sgemm_gemm_gflops: f64,
    /// PyTorch's rate.
    pub sgemm_torch_gflops: f64,
    /// `[min, max]` of safehri's GFLOP/s as a fraction of `sgemm_gflops`.
    pub sgemm_fraction_range: [f64; 2],
}

/// A side-by-side benchmark against the PyTorch peer.
#[derive(Clone, Debug, Serialize)]
pub struct PeerComparison {
    /// What is compared: "predict" or "train".
    pub benchmark: String,
    /// What the figures are (e.g. "median ms of an N = 64 prediction").
    pub measure: String,
    /// Whether a lower figure is better.
    pub lower_is_better: bool,
    /// Floating-point operations per unit (prediction or training window):
    /// twice the multiply-adds of the matrix products.
    pub flop_per_unit: f64,
    /// Every round, in the order run.
    pub rounds: Vec<PeerRound>,
    /// Per thread count.
    pub summary: Vec<ThreadSummary>,
    /// The peer's command.
    pub peer: String,
}

/// `[min, max]` of `v`.
pub fn range(v: impl Iterator<Item = f64>) -> [f64; 2] {
    v.fold([f64::INFINITY, f64::NEG_INFINITY], |[lo, hi], x| {
        [lo.min(x), hi.max(x)]
    })
}
