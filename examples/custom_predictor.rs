//! Plugging a predictor of your own into safehri through the `Predictor`
//! trait, and scoring it against zero-velocity with the literature's MPJPE
//! protocol on the built-in synthetic people (no data needed).
//!
//!     cargo run --release --example custom_predictor
//!
//! The predictor here is "damped velocity": the last observed velocity,
//! decaying by half every 0.4 s, which a walking person roughly follows.

use safehri::motion::protocol::Protocol;
use safehri::motion::synth::SyntheticSet;
use safehri::motion::{FPS, FrameConvention, JointSet, Motion, MotionSource};
use safehri::predict::eval::{EvalConfig, evaluate, format_table};
use safehri::predict::{PredictError, PredictRequest, Prediction, Predictor, ZeroVelocity};

/// The last observed velocity, halving every `half_life_s`.
struct DampedVelocity {
    half_life_s: f64,
}

impl Predictor for DampedVelocity {
    fn name(&self) -> String {
        "damped-velocity".into()
    }

    fn predict(
        &self,
        observed: &Motion,
        request: &PredictRequest,
    ) -> Result<Prediction, PredictError> {
        let t = observed.frames();
        if t < 2 {
            return Err(PredictError::BadInput {
                predictor: self.name(),
                problem: "needs at least 2 observed frames".into(),
            });
        }
        let (last, before) = (observed.frame(t - 1), observed.frame(t - 2));
        let decay = 0.5f64.powf(1.0 / (self.half_life_s * FPS));
        let mut pose = last.to_vec();
        let mut velocity: Vec<_> = last.iter().zip(before).map(|(a, b)| a - b).collect();
        let mut positions = Vec::with_capacity(request.frames * pose.len());
        for _ in 0..request.frames {
            for (p, v) in pose.iter_mut().zip(velocity.iter_mut()) {
                *v *= decay;
                *p += *v;
            }
            positions.extend_from_slice(&pose);
        }
        Ok(Prediction::deterministic(Motion::new(
            observed.joints(),
            positions,
        )))
    }
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let source = SyntheticSet;
    let config = EvalConfig {
        subject: "synthetic".into(),
        actions: source.actions(),
        protocol: Protocol::Stride(25),
        joints: JointSet::J17,
        frame: FrameConvention::Global,
        horizons_ms: vec![400, 1000, 2000],
        observed: 48,
        predicted: 50,
        samples: 1,
        seed: 0,
        sensor: Default::default(),
    };
    let mine = DampedVelocity { half_life_s: 0.4 };
    for predictor in [&mine as &dyn Predictor, &ZeroVelocity] {
        let report = evaluate(&source, predictor, &config)?;
        println!("{}", predictor.name());
        print!("{}", format_table(&report));
        println!();
    }
    Ok(())
}
