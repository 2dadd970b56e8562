//! The paper's prediction tables: which test sets and rows they have, which
//! predictors and settings each row runs, and how it is scored.
//!
//! Table 1 scores walking-only models on walking, on an unseen action of the
//! test subject (eating) and on an unseen action of the training subjects
//! (sittingdown). Table 2 scores every predictor on one subject's actions,
//! with the FMP's uncertainty (UMD rejection, OMS selection) switched on row
//! by row. Both report MPJPE on acceptance (metres) at each horizon.

use serde_json::{Map, Value, json};

use crate::motion::protocol::Protocol;
use crate::motion::{FrameConvention, JointSet, MotionSource};
use crate::predict::eval::EvalError;
use crate::predict::fmp::LearnedPredictor;
use crate::predict::input::SensorModel;
use crate::predict::uq_eval::{CollectConfig, Scored, ScoredTable, WindowRecord, collect, table};
use crate::predict::{ConstantVelocity, Predictor, ZeroVelocity};

/// Observed frames per window in the paper's tables (25 fps).
pub const OBSERVED: usize = 48;
/// Predicted frames per window in the paper's tables (25 fps).
pub const PREDICTED: usize = 50;
/// Table 1's horizons, ms.
pub const TABLE1_HORIZONS_MS: [u32; 5] = [400, 800, 1200, 1600, 2000];
/// The Human3.6M training subjects.
pub const TRAINING_SUBJECTS: [&str; 5] = ["S1", "S6", "S7", "S8", "S9"];

/// The models the tables compare.
pub struct TableModels<'a> {
    /// The FMP (walking-only for Table 1), calibrated.
    pub fmp: &'a LearnedPredictor,
    /// The FMP's calibrated UMD threshold D_thd.
    pub umd_threshold: f64,
    /// The Seq2Seq baseline, if given (its rows are left out otherwise).
    pub seq2seq: Option<&'a LearnedPredictor>,
}

/// The collection settings every table shares: 17 joints, 48 observed and
/// 50 predicted frames, seed 0, the FMP's OMS parameters.
fn paper_config(
    subjects: Vec<String>,
    actions: Vec<String>,
    protocol: Protocol,
    frame: FrameConvention,
    samples: usize,
    fmp: &LearnedPredictor,
    sensor: SensorModel,
) -> CollectConfig {
    CollectConfig {
        subjects,
        actions,
        protocol,
        frame,
        joints: JointSet::J17,
        observed: OBSERVED,
        predicted: PREDICTED,
        samples,
        seed: 0,
        oms: fmp.meta().oms,
        sensor,
        umd: fmp.meta().umd.as_ref().map(|u| u.score).unwrap_or_default(),
    }
}

/// Table 1's settings.
#[derive(Clone, Debug)]
pub struct Table1Options {
    /// The test protocol.
    pub protocol: Protocol,
    /// Samples per prediction.
    pub samples: usize,
    /// The sensor noise and filter of the observed windows.
    pub sensor: SensorModel,
}

/// One test set of Table 1: an action and the subjects it is taken from.
#[derive(Clone, Debug)]
pub struct TestSet {
    /// The action.
    pub action: &'static str,
    /// The subjects.
    pub subjects: Vec<String>,
}

/// Table 1's test sets: walking and eating of S11, sittingdown of the
/// training subjects.
pub fn table1_test_sets() -> Vec<TestSet> {
    let train_subjects: Vec<String> = TRAINING_SUBJECTS.iter().map(|s| s.to_string()).collect();
    vec![
        TestSet {
            action: "walking",
            subjects: vec!["S11".into()],
        },
        TestSet {
            action: "eating",
            subjects: vec!["S11".into()],
        },
        TestSet {
            action: "sittingdown",
            subjects: train_subjects,
        },
    ]
}

/// Table 1's figures on one test set.
#[derive(Clone, Debug)]
pub struct Table1Set {
    /// The action.
    pub action: &'static str,
    /// The subjects whose sequences were found (a subject without the file is skipped).
    pub used_subjects: Vec<String>,
    /// Windows scored.
    pub windows: usize,
    /// `subject/action` sequences missing from the data.
    pub skipped: Vec<String>,
    /// The zero-velocity row.
    pub zero_velocity: ScoredTable,
    /// The Seq2Seq row (when a Seq2Seq model was given).
    pub seq2seq: Option<ScoredTable>,
    /// The FMP row (sample mean, every window).
    pub fmp: ScoredTable,
    /// The FMP+UMD row (sample mean on accepted windows).
    pub fmp_umd: ScoredTable,
}

impl Table1Set {
    /// The share of windows the UMD rejects (the detection rate on unseen actions).
    pub fn detection_rate(&self) -> f64 {
        self.fmp_umd.rejection_rate
    }

    /// The set as JSON: `skipped`, one entry per row, `detection_rate`.
    pub fn json(&self) -> Value {
        let mut rows = Map::new();
        rows.insert("skipped".into(), json!(self.skipped));
        rows.insert("zero-velocity".into(), json!(self.zero_velocity));
        if let Some(t) = &self.seq2seq {
            rows.insert("seq2seq".into(), json!(t));
        }
        rows.insert("fmp".into(), json!(self.fmp));
        rows.insert("fmp+umd".into(), json!(self.fmp_umd));
        rows.insert("detection_rate".into(), json!(self.detection_rate()));
        Value::Object(rows)
    }
}

/// Table 1, every test set.
#[derive(Clone, Debug)]
pub struct Table1 {
    /// The test sets, in [`table1_test_sets`] order.
    pub sets: Vec<Table1Set>,
}

impl Table1 {
    /// The table as JSON: one object per action.
    pub fn json(&self) -> Value {
        let mut out = Map::new();
        for s in &self.sets {
            out.insert(s.action.into(), s.json());
        }
        Value::Object(out)
    }
}

/// Scores one test set of Table 1.
pub fn table1_set(
    source: &dyn MotionSource,
    models: &TableModels,
    set: &TestSet,
    options: &Table1Options,
) -> Result<Table1Set, EvalError> {
    let horizons = TABLE1_HORIZONS_MS;
    let cfg = paper_config(
        set.subjects.clone(),
        vec![set.action.to_string()],
        options.protocol,
        FrameConvention::Global,
        options.samples,
        models.fmp,
        options.sensor,
    );
    let (zr, skipped) = collect(source, &ZeroVelocity, &cfg)?;
    let zero_velocity = table(&zr, &horizons, Scored::Mean, None);
    let used_subjects = set
        .subjects
        .iter()
        .filter(|sub| !skipped.iter().any(|k| k.starts_with(&format!("{sub}/"))))
        .cloned()
        .collect();
    let seq2seq = match models.seq2seq {
        Some(s) => {
            let (sr, _) = collect(source, s, &cfg)?;
            Some(table(&sr, &horizons, Scored::Mean, None))
        }
        None => None,
    };
    let (fr, _) = collect(source, models.fmp, &cfg)?;
    let fmp = table(&fr, &horizons, Scored::Mean, None);
    let fmp_umd = table(&fr, &horizons, Scored::Mean, Some(models.umd_threshold));
    Ok(Table1Set {
        action: set.action,
        used_subjects,
        windows: zr.len(),
        skipped,
        zero_velocity,
        seq2seq,
        fmp,
        fmp_umd,
    })
}

/// Table 1: every test set in turn; `on_set` sees each as it is done.
pub fn table1(
    source: &dyn MotionSource,
    models: &TableModels,
    options: &Table1Options,
    mut on_set: impl FnMut(&Table1Set),
) -> Result<Table1, EvalError> {
    let mut sets = Vec::new();
    for set in table1_test_sets() {
        let s = table1_set(source, models, &set, options)?;
        on_set(&s);
        sets.push(s);
    }
    Ok(Table1 { sets })
}

/// Table 2's settings.
#[derive(Clone, Debug)]
pub struct Table2Options {
    /// The test subject.
    pub subject: String,
    /// The test protocol.
    pub protocol: Protocol,
    /// The root convention.
    pub frame: FrameConvention,
    /// Horizons, ms: positive multiples of 40 up to 2000.
    pub horizons_ms: Vec<u32>,
    /// Samples per prediction.
    pub samples: usize,
    /// The sensor noise and filter of the observed windows.
    pub sensor: SensorModel,
}

impl Table2Options {
    /// Checks that every horizon is a positive multiple of 40 ms within the
    /// 50 predicted frames.
    pub fn validate(&self) -> Result<(), EvalError> {
        for &h in &self.horizons_ms {
            if h == 0 || h % 40 != 0 || h > 2000 {
                return Err(EvalError::Config(format!(
                    "{h} ms is not a positive multiple of 40 ms up to 2000 ms"
                )));
            }
        }
        Ok(())
    }
}

/// The predictor a row of Table 2 runs.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Table2Predictor {
    /// The last observed pose held.
    ZeroVelocity,
    /// The last observed velocity continued.
    ConstantVelocity,
    /// The Seq2Seq baseline (the row is left out without a model).
    Seq2Seq,
    /// The FMP.
    Fmp,
}

/// One row of Table 2.
#[derive(Clone, Copy, Debug)]
pub struct Table2Row {
    /// The row's name (and its JSON key).
    pub name: &'static str,
    /// The predictor it runs.
    pub predictor: Table2Predictor,
    /// Which prediction of a window is scored.
    pub scored: Scored,
    /// Whether only windows the UMD accepts are scored.
    pub umd: bool,
    /// Whether the printed table notes the rejection rate beside the row.
    pub note_rejection: bool,
}

const fn row(
    name: &'static str,
    predictor: Table2Predictor,
    scored: Scored,
    umd: bool,
    note_rejection: bool,
) -> Table2Row {
    Table2Row {
        name,
        predictor,
        scored,
        umd,
        note_rejection,
    }
}

/// Table 2's rows, in order. The last is the peer of the OMS rows: a sample
/// picked without looking at σ.
pub const TABLE2_ROWS: [Table2Row; 8] = [
    row(
        "Zero-velocity",
        Table2Predictor::ZeroVelocity,
        Scored::Mean,
        false,
        false,
    ),
    row(
        "Constant-velocity",
        Table2Predictor::ConstantVelocity,
        Scored::Mean,
        false,
        false,
    ),
    row(
        "Seq2Seq",
        Table2Predictor::Seq2Seq,
        Scored::Mean,
        false,
        false,
    ),
    row("FMP", Table2Predictor::Fmp, Scored::Mean, false, false),
    row("FMP+UMD", Table2Predictor::Fmp, Scored::Mean, true, true),
    row(
        "FMP+UMD+OMS",
        Table2Predictor::Fmp,
        Scored::Oms,
        true,
        false,
    ),
    row("FMP+OMS", Table2Predictor::Fmp, Scored::Oms, false, false),
    row(
        "FMP+UMD+any sample",
        Table2Predictor::Fmp,
        Scored::AnySample,
        true,
        false,
    ),
];

/// Table 2's figures.
#[derive(Clone, Debug)]
pub struct Table2 {
    /// The rows scored (Seq2Seq's only with a model), by name.
    pub rows: Vec<(&'static str, ScoredTable)>,
    /// `subject/action` sequences missing from the data.
    pub skipped: Vec<String>,
    /// The FMP's UMD threshold.
    pub umd_threshold: f64,
}

impl Table2 {
    /// The table as JSON: one entry per row, `skipped`, `umd_threshold`.
    pub fn json(&self) -> Value {
        let mut out = Map::new();
        for (name, t) in &self.rows {
            out.insert((*name).into(), json!(t));
        }
        out.insert("skipped".into(), json!(self.skipped));
        out.insert("umd_threshold".into(), json!(self.umd_threshold));
        Value::Object(out)
    }
}

/// The records of the predictor last collected: rows that score the same
/// predictor share one collection.
struct Table2Records<'a> {
    source: &'a dyn MotionSource,
    models: &'a TableModels<'a>,
    config: CollectConfig,
    last: Option<(Table2Predictor, Vec<WindowRecord>)>,
    skipped: Vec<String>,
}

impl Table2Records<'_> {
    /// The records of `which`, or `None` for a Seq2Seq row without a model.
    fn get(&mut self, which: Table2Predictor) -> Result<Option<&[WindowRecord]>, EvalError> {
        if self.last.as_ref().is_none_or(|(p, _)| *p != which) {
            let predictor: &dyn Predictor = match which {
                Table2Predictor::ZeroVelocity => &ZeroVelocity,
                Table2Predictor::ConstantVelocity => &ConstantVelocity,
                Table2Predictor::Seq2Seq => match self.models.seq2seq {
                    Some(s) => s,
                    None => return Ok(None),
                },
                Table2Predictor::Fmp => self.models.fmp,
            };
            let (records, skipped) = collect(self.source, predictor, &self.config)?;
            if matches!(
                which,
                Table2Predictor::ZeroVelocity | Table2Predictor::ConstantVelocity
            ) {
                self.skipped = skipped;
            }
            self.last = Some((which, records));
        }
        Ok(self.last.as_ref().map(|(_, r)| r.as_slice()))
    }
}

/// Table 2: every row of [`TABLE2_ROWS`] on every action of the subject;
/// `on_row` sees each row as it is scored.
pub fn table2(
    source: &dyn MotionSource,
    models: &TableModels,
    options: &Table2Options,
    mut on_row: impl FnMut(&Table2Row, &ScoredTable),
) -> Result<Table2, EvalError> {
    options.validate()?;
    let mut records = Table2Records {
        source,
        models,
        config: paper_config(
            vec![options.subject.clone()],
            source.actions(),
            options.protocol,
            options.frame,
            options.samples,
            models.fmp,
            options.sensor,
        ),
        last: None,
        skipped: Vec::new(),
    };
    let mut rows = Vec::new();
    for r in &TABLE2_ROWS {
        let Some(recs) = records.get(r.predictor)? else {
            continue;
        };
        let threshold = r.umd.then_some(models.umd_threshold);
        let t = table(recs, &options.horizons_ms, r.scored, threshold);
        on_row(r, &t);
        rows.push((r.name, t));
    }
    Ok(Table2 {
        rows,
        skipped: records.skipped,
        umd_threshold: models.umd_threshold,
    })
}
