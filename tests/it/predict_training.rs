//! Training: the loss falls, runs are deterministic under a seed, resume
//! continues exactly, and the trained folder loads as a predictor.

use burn::prelude::*;
use safehri::motion::MotionSource;
use safehri::motion::synth::SyntheticSet;
use safehri::predict::fmp::Net;
use safehri::predict::fmp::config::{ModelKind, NetConfig};
use safehri::predict::fmp::data::{batch, load_sequences, norm_stats, windows};
use safehri::predict::fmp::masks::McMasks;
use safehri::predict::fmp::training::{TrainConfig, TrainEngine, optimizer, train, train_step};
use safehri::predict::model_file;

/// A tiny training run on the synthetic set (a few steps of 8 windows).
pub fn tiny(kind: ModelKind, out: std::path::PathBuf) -> TrainConfig {
    let mut net = NetConfig::new(kind, 16);
    net.observed = 12;
    net.predicted = 6;
    let mut c = TrainConfig::new(net, out);
    c.subjects = vec!["S1".into()];
    c.actions = vec!["synth-walking".into()];
    c.batch = 8;
    c.steps = 4;
    c.stride = 25;
    c.val_every = 2;
    c.val_windows = 8;
    c.val_samples = 2;
    c.checkpoint_every = 2;
    c.progress = false;
    c
}

/// The synthetic sequences of a [`tiny`] run, in its frame and joint set.
fn tiny_sequences(c: &TrainConfig) -> Vec<safehri::predict::fmp::data::Sequence> {
    load_sequences(
        &SyntheticSet,
        &c.subjects,
        &c.actions,
        c.net.frame,
        c.net.joints,
    )
    .unwrap()
    .0
}

#[test]
fn loss_falls_over_a_few_steps_on_a_tiny_synthetic_set() {
    for (kind, engine) in [
        (ModelKind::Fmp, TrainEngine::Native),
        (ModelKind::Fmp, TrainEngine::Burn),
        (ModelKind::Seq2Seq, TrainEngine::Burn),
    ] {
        let mut c = tiny(kind, std::env::temp_dir());
        c.net.p_input = 0.0;
        c.net.p_hidden = 0.0;
        let seqs = tiny_sequences(&c);
        let refs: Vec<_> = windows(&seqs, 18, 40).into_iter().take(8).collect();
        let norm = norm_stats(&seqs, &refs, &c.net);
        let b = batch(&seqs, &refs, &c.net);
        let device = Device::flex().autodiff();
        let mut net = Net::new(&c.net, 0, &device);
        let mut optim = optimizer(&c);
        let masks = McMasks::for_prediction(&c.net, 0, b.size);
        let mut losses = Vec::new();
        for _ in 0..25 {
            let (n, l) = train_step(
                net, &mut optim, &b, &masks, &norm, &c.net, 5e-3, 0.0, &device, engine,
            );
            net = n;
            losses.push(l);
        }
        let (first, last) = (losses[0], *losses.last().unwrap());
        assert!(
            last < first - 0.1 * first.abs().max(1e-3),
            "{kind} ({engine}): loss {first} → {last}: {losses:?}"
        );
    }
}

/// The checkpoint's weight values as bits (the burnpack bytes also hold
/// per-run parameter ids, so the values are compared, not the files).
fn weights(dir: &std::path::Path) -> Vec<u32> {
    let c = tiny(ModelKind::Fmp, dir.into());
    let net = Net::new(&c.net, 99, &Device::flex())
        .try_load_file(&dir.join("checkpoint").join("model.bpk"))
        .unwrap();
    net.export()
        .into_iter()
        .flat_map(|(_, _, v)| v.into_iter().map(f32::to_bits))
        .collect()
}

#[test]
fn training_is_deterministic_under_a_seed_and_resumes_exactly() {
    let a = tempfile::tempdir().unwrap();
    let b = tempfile::tempdir().unwrap();
    let c = tempfile::tempdir().unwrap();
    let d = tempfile::tempdir().unwrap();
    let src: &dyn MotionSource = &SyntheticSet;
    let ra = train(src, &tiny(ModelKind::Fmp, a.path().into())).unwrap();
    train(src, &tiny(ModelKind::Fmp, b.path().into())).unwrap();
    assert_eq!(
        weights(a.path()),
        weights(b.path()),
        "same seed, same weights"
    );
    let mut other = tiny(ModelKind::Fmp, c.path().into());
    other.seed = 1;
    train(src, &other).unwrap();
    assert_ne!(
        weights(a.path()),
        weights(c.path()),
        "another seed, other weights"
    );
    // Two steps, then resume to four: the same as four in one go.
    let mut half = tiny(ModelKind::Fmp, d.path().into());
    half.steps = 2;
    train(src, &half).unwrap();
    let mut rest = tiny(ModelKind::Fmp, d.path().into());
    rest.resume = true;
    let rd = train(src, &rest).unwrap();
    assert_eq!(rd.steps, 4);
    assert_eq!(
        weights(a.path()),
        weights(d.path()),
        "resume continues exactly"
    );
    assert_eq!(ra.steps, 4);
    // The output folder is a loadable model with validation figures.
    let meta = model_file::read_meta(a.path()).unwrap();
    assert_eq!(meta.training.seed, 0);
    assert!(
        meta.validation
            .as_ref()
            .is_some_and(|v| v.mpjpe.is_finite() && v.windows > 0)
    );
    let p = safehri::predict::registry::load_learned(a.path()).unwrap();
    assert_eq!(p.meta().net.hidden, 16);
}

#[test]
fn resume_without_a_checkpoint_names_the_file() {
    let dir = tempfile::tempdir().unwrap();
    let mut c = tiny(ModelKind::Fmp, dir.path().into());
    c.resume = true;
    let err = train(&SyntheticSet, &c).unwrap_err().to_string();
    assert!(err.contains("state.json"), "{err}");
}

#[test]
fn beta_nll_weights_each_term_by_sigma_without_changing_eq_3_at_beta_0() {
    use safehri::predict::fmp::heteroscedastic_loss;
    let device = Device::flex().autodiff();
    let t = |v: Vec<f32>| Tensor::<3>::from_data(TensorData::new(v, [1, 1, 2]), &device);
    let (x, sigma) = ([0.3f32, -0.2], [0.1f32, 0.4]);
    let nll: Vec<f64> = (0..2)
        .map(|k| {
            let (d, s) = (x[k] as f64, sigma[k] as f64);
            d * d / (2.0 * s * s) + s.ln()
        })
        .collect();
    for (beta, want) in [
        (0.0, (nll[0] + nll[1]) / 2.0),
        (0.5, (nll[0] * 0.1 + nll[1] * 0.4) / 2.0),
    ] {
        let mean = t(vec![0.0, 0.0]).require_grad();
        let l = heteroscedastic_loss(mean.clone(), t(sigma.to_vec()), t(x.to_vec()), beta);
        let got = l.clone().into_scalar::<f32>() as f64;
        assert!((got - want).abs() < 1e-5, "β {beta}: {got} vs {want}");
        // The mean's gradient: −(x − x̂)/σ² · w / 2 with w = σ^{2β}.
        let grads = l.backward();
        let g = mean
            .grad(&grads)
            .unwrap()
            .into_data()
            .try_to_vec::<f32>()
            .unwrap();
        for k in 0..2 {
            let s = sigma[k] as f64;
            let w = s.powf(2.0 * beta);
            let want_g = -(x[k] as f64) / (s * s) * w / 2.0;
            assert!(
                (g[k] as f64 - want_g).abs() < 1e-4 * want_g.abs().max(1.0),
                "β {beta}, k {k}: {} vs {want_g}",
                g[k]
            );
        }
    }
}

fn augmentation() -> safehri::predict::fmp::training::NoiseAugmentation {
    safehri::predict::fmp::training::NoiseAugmentation {
        max_noise_m: 0.02,
        clean_share: 0.0,
        validation_noise_m: 0.01,
        filter: safehri::predict::input::ObservationFilter::KalmanCa,
    }
}

#[test]
fn augmented_training_sees_noisy_filtered_observations_and_clean_futures() {
    let c = tiny(ModelKind::Fmp, std::env::temp_dir());
    let seqs = tiny_sequences(&c);
    let refs: Vec<_> = windows(&seqs, 18, 40).into_iter().take(8).collect();
    let clean = batch(&seqs, &refs, &c.net);
    let a = augmentation();
    let noisy = a.training_batch(&seqs, &refs, &c.net, 0, 3);
    assert_eq!(
        noisy,
        a.training_batch(&seqs, &refs, &c.net, 0, 3),
        "a function of (seed, step)"
    );
    assert_ne!(
        noisy,
        a.training_batch(&seqs, &refs, &c.net, 0, 4),
        "each step draws anew"
    );
    let rms = |x: &[f32], y: &[f32]| {
        (x.iter()
            .zip(y)
            .map(|(a, b)| ((a - b) as f64).powi(2))
            .sum::<f64>()
            / x.len() as f64)
            .sqrt()
    };
    let d_obs = rms(&noisy.observed, &clean.observed);
    assert!(
        d_obs > 1e-4 && d_obs < 0.02,
        "observations moved by the filtered noise: rms {d_obs}"
    );
    // The future is the clean one in the frame of the sensed last frame: a
    // rigid move of the clean batch's future, so distances between any two
    // future points are unchanged.
    let p = c.net.predicted;
    let point = |f: &[f32], w: usize, t: usize, j: usize| {
        let k = (w * p + t) * 51 + 3 * j;
        nalgebra::Vector3::new(f[k] as f64, f[k + 1] as f64, f[k + 2] as f64)
    };
    let mut moved = 0.0f64;
    for w in 0..refs.len() {
        for (t0, j0, t1, j1) in [(0, 0, p - 1, 16), (0, 3, 2, 10), (1, 7, p - 1, 0)] {
            let dn = (point(&noisy.future, w, t0, j0) - point(&noisy.future, w, t1, j1)).norm();
            let dc = (point(&clean.future, w, t0, j0) - point(&clean.future, w, t1, j1)).norm();
            assert!((dn - dc).abs() < 1e-5, "window {w}: {dn} vs {dc}");
        }
        moved = moved.max((point(&noisy.future, w, 0, 0) - point(&clean.future, w, 0, 0)).norm());
    }
    assert!(
        moved > 1e-4,
        "the anchor is the sensed one, not the clean one"
    );
    let v = a.validation_batch(&seqs, &refs, &c.net, 0);
    assert_eq!(
        v,
        a.validation_batch(&seqs, &refs, &c.net, 0),
        "validation is fixed"
    );
    // A clean share: that share of windows is the clean batch's, the others
    // noisy; all clean is the clean batch.
    let window = (c.net.observed * 51, p * 51);
    let all_clean = safehri::predict::fmp::training::NoiseAugmentation {
        clean_share: 1.0,
        ..a
    };
    assert_eq!(all_clean.training_batch(&seqs, &refs, &c.net, 0, 3), clean);
    let half = safehri::predict::fmp::training::NoiseAugmentation {
        clean_share: 0.5,
        ..a
    };
    let mixed = half.training_batch(&seqs, &refs, &c.net, 0, 3);
    let is_clean = |w: usize| {
        mixed.observed[w * window.0..(w + 1) * window.0]
            == clean.observed[w * window.0..(w + 1) * window.0]
            && mixed.future[w * window.1..(w + 1) * window.1]
                == clean.future[w * window.1..(w + 1) * window.1]
    };
    let clean_windows = (0..refs.len()).filter(|&w| is_clean(w)).count();
    assert!(
        clean_windows > 0 && clean_windows < refs.len(),
        "{clean_windows} of {} windows clean",
        refs.len()
    );
    let bad = safehri::predict::fmp::training::NoiseAugmentation {
        clean_share: 1.5,
        ..a
    };
    assert!(bad.validate().unwrap_err().contains("clean_share"));
}

#[test]
fn init_starts_from_a_model_and_augmentation_is_recorded() {
    let base = tempfile::tempdir().unwrap();
    let tuned = tempfile::tempdir().unwrap();
    let src: &dyn MotionSource = &SyntheticSet;
    train(src, &tiny(ModelKind::Fmp, base.path().into())).unwrap();
    let base_meta = model_file::read_meta(base.path()).unwrap();
    let mut c = tiny(ModelKind::Fmp, tuned.path().into());
    c.init = Some(base.path().into());
    c.augmentation = Some(augmentation());
    c.steps = 2;
    train(src, &c).unwrap();
    let meta = model_file::read_meta(tuned.path()).unwrap();
    assert_eq!(meta.training.augmentation, Some(augmentation()));
    let from = meta
        .training
        .initialised_from
        .expect("the starting model is named");
    assert_eq!(from.weights_fnv1a64, base_meta.weights_fnv1a64);
    assert_eq!(from.steps, 4);
    assert_eq!(
        meta.norm, base_meta.norm,
        "the starting model's normalisation is kept"
    );
    // A different architecture, and init with resume, are refused.
    let mut wide = tiny(ModelKind::Fmp, tempfile::tempdir().unwrap().path().into());
    wide.net.hidden = 8;
    wide.init = Some(base.path().into());
    let err = train(src, &wide).unwrap_err().to_string();
    assert!(err.contains("different architecture"), "{err}");
    let mut both = tiny(ModelKind::Fmp, tuned.path().into());
    both.init = Some(base.path().into());
    both.resume = true;
    let err = train(src, &both).unwrap_err().to_string();
    assert!(err.contains("init and resume"), "{err}");
    let mut bad = tiny(ModelKind::Fmp, tuned.path().into());
    bad.augmentation = Some(safehri::predict::fmp::training::NoiseAugmentation {
        max_noise_m: f64::NAN,
        ..augmentation()
    });
    let err = train(src, &bad).unwrap_err().to_string();
    assert!(err.contains("max_noise_m"), "{err}");
}

#[test]
fn the_sigma_factor_scales_every_samples_sigma_and_nothing_else() {
    use safehri::predict::{PredictRequest, Predictor};
    let dir = tempfile::tempdir().unwrap();
    train(&SyntheticSet, &tiny(ModelKind::Fmp, dir.path().into())).unwrap();
    let (seqs, _) = load_sequences(
        &SyntheticSet,
        &["S1".to_string()],
        &["synth-walking".to_string()],
        safehri::motion::FrameConvention::Global,
        safehri::motion::JointSet::J17,
    )
    .unwrap();
    let m = safehri::motion::Motion::new(
        17,
        seqs[0].data[..12 * 51]
            .chunks(3)
            .map(|v| nalgebra::Vector3::new(v[0] as f64, v[1] as f64, v[2] as f64))
            .collect(),
    );
    let req = PredictRequest {
        frames: 6,
        samples: 3,
        seed: 5,
    };
    let plain = safehri::predict::registry::load_learned(dir.path())
        .unwrap()
        .predict(&m, &req)
        .unwrap();
    let mut meta = model_file::read_meta(dir.path()).unwrap();
    meta.sigma_calibration = Some(safehri::predict::sigma_cal::SigmaCalibration {
        scale: 0.5,
        lambda: 1.28,
        target: 0.7995,
        coverage_unscaled: 0.9,
        coverage_scaled: 0.8,
        windows: 1,
        sensor: Default::default(),
    });
    model_file::write_meta(dir.path(), &meta).unwrap();
    let loaded = safehri::predict::registry::load_learned(dir.path()).unwrap();
    let scaled = loaded.predict(&m, &req).unwrap();
    assert_eq!(plain.samples, scaled.samples, "the means do not move");
    let (a, b) = (plain.sigma.unwrap(), scaled.sigma.unwrap());
    for (sa, sb) in a.iter().zip(&b) {
        for (x, y) in sa.iter().zip(sb) {
            assert!((x * 0.5 - y).norm() < 1e-12);
        }
    }
    let raw = loaded
        .without_sigma_calibration()
        .predict(&m, &req)
        .unwrap();
    assert_eq!(
        raw.sigma.unwrap(),
        a,
        "calibrate fits on the network's own σ"
    );
}
