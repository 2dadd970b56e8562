//! Several people in one forward pass: `predict_many` gives each person the
//! prediction they get alone (the same samples, masks and σ to float
//! rounding), on the native path, burn's and an ONNX file's, and refuses a
//! batch it cannot run.

use std::path::PathBuf;

use nalgebra::Vector3;
use safehri::motion::Motion;
use safehri::predict::fmp::bench::{random_predictor, test_observation};
use safehri::predict::fmp::config::ModelKind;
use safehri::predict::fmp::training::Backend;
use safehri::predict::fmp::{Engine, LearnedPredictor};
use safehri::predict::{PredictRequest, Prediction, Predictor};

/// Three people, each the test window moved somewhere else and slowed or
/// sped up, so their predictions differ.
fn people(frames: usize) -> Vec<Motion> {
    (0..3)
        .map(|p| {
            let base = test_observation(frames);
            let j = base.joints();
            let shift = Vector3::new(0.4 * p as f64, -0.3 * p as f64, 0.0);
            Motion::new(
                j,
                base.positions()
                    .iter()
                    .enumerate()
                    .map(|(k, q)| q + shift + Vector3::new(0.002 * (p * (k / j)) as f64, 0.0, 0.0))
                    .collect(),
            )
        })
        .collect()
}

fn requests(n: usize, samples: usize) -> Vec<PredictRequest> {
    requests_of(n, samples, 30)
}

fn requests_of(n: usize, samples: usize, frames: usize) -> Vec<PredictRequest> {
    (0..n)
        .map(|i| PredictRequest {
            frames,
            samples,
            seed: 100 + 7 * i as u64,
        })
        .collect()
}

/// The largest coordinate difference between two predictions (means and σ),
/// after checking that they have the same shape.
fn max_diff(a: &Prediction, b: &Prediction) -> f64 {
    assert_eq!(a.samples.len(), b.samples.len(), "sample counts differ");
    assert_eq!(a.sigma.is_some(), b.sigma.is_some(), "one has σ, one not");
    let mut d: f64 = 0.0;
    for (x, y) in a.samples.iter().zip(&b.samples) {
        assert_eq!(x.positions().len(), y.positions().len());
        for (p, q) in x.positions().iter().zip(y.positions()) {
            d = d.max((p - q).amax());
        }
    }
    if let (Some(sa), Some(sb)) = (&a.sigma, &b.sigma) {
        for (x, y) in sa.iter().zip(sb) {
            for (p, q) in x.iter().zip(y) {
                d = d.max((p - q).amax());
            }
        }
    }
    d
}

/// Checks a predictor's batch against its one-by-one predictions, and that
/// the people's predictions differ from each other (so a batch that gave
/// everyone the first person's would fail).
fn check_batch(p: &dyn Predictor, frames: usize, samples: usize, tolerance: f64) {
    check_batch_of(p, frames, samples, 30, tolerance)
}

fn check_batch_of(
    p: &dyn Predictor,
    frames: usize,
    samples: usize,
    horizon: usize,
    tolerance: f64,
) {
    let obs = people(frames);
    let req = requests_of(obs.len(), samples, horizon);
    let batch = p.predict_many(&obs, &req).unwrap();
    assert_eq!(batch.len(), obs.len());
    for (i, (o, r)) in obs.iter().zip(&req).enumerate() {
        let alone = p.predict(o, r).unwrap();
        let d = max_diff(&batch[i], &alone);
        assert!(
            d <= tolerance,
            "{}: person {i} differs from their prediction alone by {d:e} m",
            p.name()
        );
    }
    let apart = max_diff(&batch[0], &batch[1]);
    assert!(
        apart > 0.05,
        "{}: people 0 and 1 predicted alike ({apart} m)",
        p.name()
    );
}

#[test]
fn native_fmp_batch_equals_each_person_alone() {
    let p = random_predictor(ModelKind::Fmp, 24, Backend::Flex)
        .unwrap()
        .with_engine(Engine::Native);
    check_batch(&p, 48, 6, 1e-6);
    // The samples of one person differ (MC dropout) in the batch too.
    let obs = people(48);
    let b = p.predict_many(&obs, &requests(3, 6)).unwrap();
    let s = &b[2].samples;
    let spread = (s[0].positions().last().unwrap() - s[1].positions().last().unwrap()).norm();
    assert!(spread > 1e-4, "samples 0 and 1 of person 2 alike: {spread}");
}

#[test]
fn native_seq2seq_and_burn_batches_equal_each_person_alone() {
    let s2s = random_predictor(ModelKind::Seq2Seq, 24, Backend::Flex)
        .unwrap()
        .with_engine(Engine::Native);
    check_batch(&s2s, 48, 4, 1e-6);
    let burn = random_predictor(ModelKind::Fmp, 16, Backend::Flex)
        .unwrap()
        .with_engine(Engine::Burn);
    assert_eq!(burn.engine(), Engine::Burn);
    check_batch(&burn, 48, 3, 1e-5);
}

#[test]
fn onnx_batch_equals_each_person_alone() {
    let file = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("tests/fixtures/onnx/fmp-h8.onnx");
    let p = LearnedPredictor::load(&file, Backend::Flex).unwrap();
    let net = &p.meta().net;
    check_batch_of(&p, net.observed, 4, net.predicted, 1e-6);
}

#[test]
fn a_batch_with_different_horizons_or_a_short_window_is_refused() {
    let p = random_predictor(ModelKind::Fmp, 8, Backend::Flex).unwrap();
    let obs = people(48);
    let mut req = requests(3, 2);
    req[1].frames = 20;
    let e = p.predict_many(&obs, &req).unwrap_err().to_string();
    assert!(e.contains("same number of frames"), "{e}");
    let mut short = people(48);
    short[2] = short[2].slice(10..48);
    let e = p
        .predict_many(&short, &requests(3, 2))
        .unwrap_err()
        .to_string();
    assert!(e.contains("needs 48 observed frames, got 38"), "{e}");
    let e = p
        .predict_many(&obs, &requests(2, 2))
        .unwrap_err()
        .to_string();
    assert!(e.contains("3 observations with 2 requests"), "{e}");
}

#[test]
fn the_default_batch_refuses_mismatched_lengths_too() {
    // A model-free predictor uses the trait's one-after-another default.
    let p = safehri::predict::baselines::ZeroVelocity;
    let obs = people(48);
    let e = p
        .predict_many(&obs, &requests(2, 1))
        .unwrap_err()
        .to_string();
    assert!(e.contains("3 observations with 2 requests"), "{e}");
    assert_eq!(p.predict_many(&obs, &requests(3, 1)).unwrap().len(), 3);
}
