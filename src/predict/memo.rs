//! A memo of a predictor's answers, for episodes that ask it the same
//! question.
//!
//! The conditions of one encounter (the same scenario and seed) observe the
//! same person through the same sensor stream at the same replanning ticks,
//! and draw the same MC-dropout seeds: `bnn-mean`, `bnn-oms`, its λ sweep
//! and their shielded runs ask the learned model identical questions. A
//! prediction is a deterministic function of the model, the observations
//! and the requests, so the memo answers a repeated question with the
//! prediction computed the first time, bit for bit, and with the time that
//! computation took, so that latency figures still measure the model.

use std::hash::{Hash, Hasher};
use std::sync::Arc;
use std::time::Instant;

use super::{PredictError, PredictRequest, Prediction, Predictor};
use crate::memo::ExactMemo;
use crate::motion::Motion;

/// What the memo keeps by default: about 6 encounters' worth of 32-sample
/// forecasts over 60 replans (a forecast of 32 samples × 30 frames is about
/// 0.8 MB with its σ).
pub const DEFAULT_CAPACITY_BYTES: usize = 512 << 20;

/// Predictions already computed, keyed by the exact question.
#[derive(Debug)]
pub struct PredictionMemo {
    answers: ExactMemo<Question, (Arc<Vec<Prediction>>, f64)>,
}

/// A question put to a model: the model, the observations and the requests.
struct Question {
    model: Arc<dyn Predictor>,
    observed: Vec<Motion>,
    requests: Vec<PredictRequest>,
}

/// Whether `q` is this question: the same model, bit-identical
/// observations and equal requests.
fn asks(
    q: &Question,
    model: &Arc<dyn Predictor>,
    observed: &[Motion],
    requests: &[PredictRequest],
) -> bool {
    Arc::ptr_eq(&q.model, model)
        && q.requests == requests
        && q.observed.len() == observed.len()
        && q.observed
            .iter()
            .zip(observed)
            .all(|(a, b)| same_bits(a, b))
}

impl PartialEq for Question {
    fn eq(&self, other: &Question) -> bool {
        asks(self, &other.model, &other.observed, &other.requests)
    }
}

impl Default for PredictionMemo {
    fn default() -> Self {
        PredictionMemo::new(DEFAULT_CAPACITY_BYTES)
    }
}

impl PredictionMemo {
    /// An empty memo keeping at most about `capacity_bytes` of predictions
    /// (past it, new answers are computed and returned but not kept).
    pub fn new(capacity_bytes: usize) -> Self {
        PredictionMemo {
            answers: ExactMemo::new(capacity_bytes),
        }
    }

    /// `model.predict_many(observed, requests)`, from the memo when the same
    /// model was asked the same (bit-identical observations, equal
    /// requests), and the milliseconds the model took to compute it.
    /// Errors are not kept: asking again asks the model again.
    pub fn predict_many(
        &self,
        model: &Arc<dyn Predictor>,
        observed: &[Motion],
        requests: &[PredictRequest],
    ) -> Result<(Arc<Vec<Prediction>>, f64), PredictError> {
        let key = key_hash(model, observed, requests);
        let is_it = |q: &Question| asks(q, model, observed, requests);
        if let Some(found) = self.answers.lookup(key, is_it) {
            return Ok(found);
        }
        let start = Instant::now();
        let predictions = Arc::new(model.predict_many(observed, requests)?);
        let compute_ms = start.elapsed().as_secs_f64() * 1e3;
        let bytes =
            size_of_predictions(&predictions) + observed.iter().map(motion_bytes).sum::<usize>();
        let question = Question {
            model: model.clone(),
            observed: observed.to_vec(),
            requests: requests.to_vec(),
        };
        self.answers
            .keep(key, question, (predictions.clone(), compute_ms), bytes);
        Ok((predictions, compute_ms))
    }

    /// `(hits, misses)` so far.
    pub fn counts(&self) -> (u64, u64) {
        self.answers.counts()
    }
}

/// Whether two motions hold the same joints and bit-identical positions.
fn same_bits(a: &Motion, b: &Motion) -> bool {
    a.joints() == b.joints()
        && a.positions().len() == b.positions().len()
        && a.positions().iter().zip(b.positions()).all(|(p, q)| {
            p.x.to_bits() == q.x.to_bits()
                && p.y.to_bits() == q.y.to_bits()
                && p.z.to_bits() == q.z.to_bits()
        })
}

fn key_hash(model: &Arc<dyn Predictor>, observed: &[Motion], requests: &[PredictRequest]) -> u64 {
    let mut h = std::collections::hash_map::DefaultHasher::new();
    (Arc::as_ptr(model) as *const () as usize).hash(&mut h);
    for r in requests {
        (r.frames, r.samples, r.seed).hash(&mut h);
    }
    for m in observed {
        m.joints().hash(&mut h);
        for p in m.positions() {
            (p.x.to_bits(), p.y.to_bits(), p.z.to_bits()).hash(&mut h);
        }
    }
    h.finish()
}

fn motion_bytes(m: &Motion) -> usize {
    std::mem::size_of_val(m.positions())
}

fn size_of_predictions(predictions: &[Prediction]) -> usize {
    predictions
        .iter()
        .map(|p| {
            p.samples.iter().map(motion_bytes).sum::<usize>()
                + p.sigma.as_ref().map_or(0, |s| {
                    s.iter().map(|v| std::mem::size_of_val(v.as_slice())).sum()
                })
        })
        .sum()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::predict::ConstantVelocity;
    use nalgebra::Vector3;
    use std::sync::atomic::{AtomicUsize, Ordering};

    /// Constant velocity that counts the questions it is asked.
    struct Counting(AtomicUsize);

    impl Predictor for Counting {
        fn name(&self) -> String {
            "counting".into()
        }
        fn predict(
            &self,
            observed: &Motion,
            request: &PredictRequest,
        ) -> Result<Prediction, PredictError> {
            self.0.fetch_add(1, Ordering::SeqCst);
            ConstantVelocity.predict(observed, request)
        }
    }

    fn walk(offset: f64) -> Motion {
        let positions = (0..4)
            .flat_map(|k| {
                (0..17).map(move |j| Vector3::new(k as f64 * 0.04 + offset, j as f64 * 0.1, 1.0))
            })
            .collect();
        Motion::new(17, positions)
    }

    fn request(seed: u64) -> PredictRequest {
        PredictRequest {
            frames: 5,
            samples: 1,
            seed,
        }
    }

    #[test]
    fn a_repeated_question_is_answered_from_the_memo_with_the_same_prediction() {
        let counting = Arc::new(Counting(AtomicUsize::new(0)));
        let model: Arc<dyn Predictor> = counting.clone();
        let memo = PredictionMemo::default();
        let (first, _) = memo
            .predict_many(&model, &[walk(0.0)], &[request(7)])
            .unwrap();
        let (again, _) = memo
            .predict_many(&model, &[walk(0.0)], &[request(7)])
            .unwrap();
        assert_eq!(first, again);
        assert_eq!(counting.0.load(Ordering::SeqCst), 1);
        assert_eq!(memo.counts(), (1, 1));
        assert_eq!(
            *first,
            model.predict_many(&[walk(0.0)], &[request(7)]).unwrap()
        );
    }

    #[test]
    fn another_observation_seed_or_model_is_another_question() {
        let counting = Arc::new(Counting(AtomicUsize::new(0)));
        let model: Arc<dyn Predictor> = counting.clone();
        let other: Arc<dyn Predictor> = Arc::new(Counting(AtomicUsize::new(0)));
        let memo = PredictionMemo::default();
        memo.predict_many(&model, &[walk(0.0)], &[request(7)])
            .unwrap();
        // One ulp off in one coordinate.
        let mut nudged = walk(0.0).positions().to_vec();
        nudged[3].x = f64::from_bits(nudged[3].x.to_bits() + 1);
        memo.predict_many(&model, &[Motion::new(17, nudged)], &[request(7)])
            .unwrap();
        memo.predict_many(&model, &[walk(0.0)], &[request(8)])
            .unwrap();
        memo.predict_many(&other, &[walk(0.0)], &[request(7)])
            .unwrap();
        assert_eq!(counting.0.load(Ordering::SeqCst), 3);
        assert_eq!(memo.counts(), (0, 4));
    }

    #[test]
    fn a_full_memo_still_answers_but_keeps_nothing_more() {
        let counting = Arc::new(Counting(AtomicUsize::new(0)));
        let model: Arc<dyn Predictor> = counting.clone();
        let memo = PredictionMemo::new(0);
        let (a, _) = memo
            .predict_many(&model, &[walk(0.0)], &[request(1)])
            .unwrap();
        let (b, _) = memo
            .predict_many(&model, &[walk(0.0)], &[request(1)])
            .unwrap();
        assert_eq!(a, b);
        assert_eq!(counting.0.load(Ordering::SeqCst), 2);
    }
}
