//! The siMLPe-style Bayesian MLP: untrained it is zero velocity, its native
//! forward pass equals burn's, its masks are the FMP's, a few training
//! steps lower its loss, and its model folders (and the older ones) load.

use burn::prelude::*;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use safehri::motion::synth::SyntheticSet;
use safehri::predict::fmp::bench::{random_predictor, test_observation};
use safehri::predict::fmp::config::{ModelKind, NetConfig};
use safehri::predict::fmp::data::{
    batch, load_sequences, norm_stats, observation_to_local, windows,
};
use safehri::predict::fmp::masks::{McMasks, sample_seed};
use safehri::predict::fmp::training::{Backend, TrainEngine, optimizer, train, train_step};
use safehri::predict::fmp::{Engine, LearnedPredictor, Net};
use safehri::predict::model_file;
use safehri::predict::{PredictRequest, Predictor, ZeroVelocity};

/// The MLP's configuration at the shipped window (48 observed, 50
/// predicted: the window is padded by two frames), with few blocks.
fn mlp_config(blocks: usize) -> NetConfig {
    let mut c = NetConfig::new(ModelKind::Mlp, 51);
    c.mlp.as_mut().unwrap().blocks = blocks;
    c
}

/// [`mlp_config`] with the linear skip.
fn mlp_config_with_skip(blocks: usize) -> NetConfig {
    let mut c = mlp_config(blocks);
    c.mlp.as_mut().unwrap().linear_skip = true;
    c
}

/// An MLP trained `steps` steps on synthetic windows at a high rate, so
/// that every layer (the zero-initialised heads too) holds non-zero
/// weights; with its normalisation.
fn trained_mlp(config: &NetConfig, steps: usize) -> (Net, safehri::predict::fmp::model::NormStats) {
    let (net, norm, _) = trained_mlp_with_batch(config, steps);
    (net.valid(), norm)
}

/// [`trained_mlp`] on the autodiff device, with the batch it trained on.
fn trained_mlp_with_batch(
    config: &NetConfig,
    steps: usize,
) -> (
    Net,
    safehri::predict::fmp::model::NormStats,
    safehri::predict::fmp::data::Batch,
) {
    let mut tc =
        safehri::predict::fmp::training::TrainConfig::new(config.clone(), std::env::temp_dir());
    tc.batch = 8;
    let seqs = load_sequences(
        &SyntheticSet,
        &["S1".to_string()],
        &["synth-walking".to_string()],
        config.frame,
        config.joints,
    )
    .unwrap()
    .0;
    let refs: Vec<_> = windows(&seqs, config.observed + config.predicted, 30)
        .into_iter()
        .take(8)
        .collect();
    assert_eq!(refs.len(), 8, "the synthetic set has 8 windows");
    let norm = norm_stats(&seqs, &refs, config);
    let b = batch(&seqs, &refs, config);
    let device = Device::flex().autodiff();
    let mut net = Net::new(config, 3, &device);
    let mut optim = optimizer(&tc);
    for step in 0..steps {
        let masks = McMasks::for_prediction(config, step as u64, b.size);
        let (n, _) = train_step(
            net,
            &mut optim,
            &b,
            &masks,
            &norm,
            config,
            1e-2,
            0.5,
            &device,
            TrainEngine::Burn,
        );
        net = n;
    }
    (net, norm, b)
}

fn meta_of(
    config: &NetConfig,
    norm: safehri::predict::fmp::model::NormStats,
) -> model_file::ModelMeta {
    let mut meta = random_predictor(ModelKind::Mlp, config.hidden, Backend::Flex)
        .unwrap()
        .meta()
        .clone();
    meta.net = config.clone();
    meta.norm = norm;
    meta
}

#[test]
fn the_untrained_mlp_is_zero_velocity_exactly() {
    let base = random_predictor(ModelKind::Mlp, 51, Backend::Flex).unwrap();
    let obs = test_observation(48);
    for (engine, skip) in [
        (Engine::Native, false),
        (Engine::Burn, false),
        (Engine::Native, true),
        (Engine::Burn, true),
    ] {
        let cfg = if skip {
            mlp_config_with_skip(16)
        } else {
            base.meta().net.clone()
        };
        let (local, _) = observation_to_local(&obs, &cfg);
        let c = cfg.coords();
        let last = &local[47 * c..48 * c];
        let mut meta = base.meta().clone();
        meta.net = cfg.clone();
        let net = Net::new(&cfg, 1, &Device::flex());
        let p = LearnedPredictor::from_parts("z".into(), net, meta, Device::flex(), Backend::Flex)
            .with_engine(engine);
        assert_eq!(p.engine(), engine);
        let (mean, sigma) = p.forward_local(&local, 50, 4, 7).unwrap();
        assert_eq!(mean.len(), 4 * 50 * c);
        for (i, row) in mean.chunks(c).enumerate() {
            assert_eq!(
                row, last,
                "{engine:?}: frame {i} moved off the last observed frame"
            );
        }
        // σ starts at sigma_min + sigma_scale · ln 2 everywhere.
        let s0 = (cfg.sigma_min + cfg.sigma_scale * 2f64.ln()) as f32;
        assert!(
            sigma.iter().all(|s| (s - s0).abs() < 1e-6),
            "{engine:?}: σ {:?}",
            &sigma[..3]
        );
        // And as a predictor, in the world frame, it is zero velocity (to
        // the f32 working frame's rounding).
        let req = PredictRequest {
            frames: 50,
            samples: 3,
            seed: 1,
        };
        let got = p.predict(&obs, &req).unwrap();
        let zero = ZeroVelocity.predict(&obs, &req).unwrap();
        assert_eq!(got.len(), 3, "MC samples");
        for s in &got.samples {
            for (a, b) in s.positions().iter().zip(zero.samples[0].positions()) {
                assert!((a - b).norm() < 1e-6, "{engine:?}: {a:?} vs {b:?}");
            }
        }
    }
}

#[test]
fn an_mlp_whose_skip_starts_at_damped_cv_is_that_extrapolation_untrained() {
    let base = random_predictor(ModelKind::Mlp, 51, Backend::Flex).unwrap();
    let obs = test_observation(48);
    let tau = 10.0;
    let mut cfg = mlp_config_with_skip(4);
    cfg.mlp.as_mut().unwrap().skip_cv_tau_frames = Some(tau);
    // No masks, so that every joint follows the extrapolation.
    cfg.p_input = 0.0;
    cfg.p_hidden = 0.0;
    cfg.validate().unwrap();
    let (local, _) = observation_to_local(&obs, &cfg);
    let c = cfg.coords();
    let (prev, last) = (&local[46 * c..47 * c], &local[47 * c..48 * c]);
    let gains = safehri::predict::mlp::damped_cv_gains(50, tau);
    assert!((gains[0] - tau * (1.0 - (-0.1f64).exp())).abs() < 1e-12);
    for engine in [Engine::Native, Engine::Burn] {
        let mut meta = base.meta().clone();
        meta.net = cfg.clone();
        let net = Net::new(&cfg, 1, &Device::flex());
        let p = LearnedPredictor::from_parts("cv".into(), net, meta, Device::flex(), Backend::Flex)
            .with_engine(engine);
        let (mean, _) = p.forward_local(&local, 50, 2, 7).unwrap();
        let mut moved = 0.0f64;
        for (i, row) in mean.chunks(c).take(50).enumerate() {
            for q in 0..c {
                let want = last[q] as f64 + gains[i] * (last[q] - prev[q]) as f64;
                assert!(
                    (row[q] as f64 - want).abs() < 1e-4,
                    "{engine:?}: frame {i} coordinate {q}: {} against {want}",
                    row[q]
                );
                moved = moved.max((row[q] - last[q]).abs() as f64);
            }
        }
        assert!(moved > 1e-3, "{engine:?}: the test window must move");
    }
    // Without the skip the key is refused, by name.
    let mut bad = mlp_config(4);
    bad.mlp.as_mut().unwrap().skip_cv_tau_frames = Some(tau);
    let err = bad.validate().unwrap_err();
    assert!(err.contains("skip_cv_tau_frames"), "{err}");
}

#[test]
fn native_inference_equals_burns_forward() {
    for config in [mlp_config(3), mlp_config_with_skip(2)] {
        native_equals_burn(config);
    }
}

fn native_equals_burn(config: NetConfig) {
    let (net, norm) = trained_mlp(&config, 6);
    // Every layer has moved off its initialisation.
    for (name, _, values) in net.export() {
        assert!(
            values.iter().any(|v| *v != 0.0 && *v != 1.0),
            "{name} untrained"
        );
    }
    let meta = meta_of(&config, norm);
    let p = LearnedPredictor::from_parts("t".into(), net, meta, Device::flex(), Backend::Flex);
    let native = p.with_engine(Engine::Native);
    assert_eq!(native.engine(), Engine::Native);
    let obs = test_observation(48);
    let (local, _) = observation_to_local(&obs, &config);
    for frames in [50, 13] {
        let masks = McMasks::for_prediction(&config, 11, 9);
        let (bm, bs) = native.forward_burn(&local, frames, &masks);
        let (nm, ns) = native.forward_local(&local, frames, 9, 11).unwrap();
        assert_eq!((bm.len(), bs.len()), (nm.len(), ns.len()));
        let worst = |a: &[f32], b: &[f32]| {
            a.iter()
                .zip(b)
                .map(|(x, y)| (x - y).abs())
                .fold(0.0f32, f32::max)
        };
        let (dm, ds) = (worst(&bm, &nm), worst(&bs, &ns));
        assert!(dm < 1e-5 && ds < 1e-5, "{frames} frames: mean {dm}, σ {ds}");
        // The samples differ (the masks act), so the comparison is not of
        // identical rows.
        let f = frames * config.coords();
        assert!(
            worst(&nm[..f], &nm[f..2 * f]) > 1e-5,
            "masked samples differ"
        );
    }
    // More frames than the model predicts is an error, not a panic.
    let req = PredictRequest {
        frames: 51,
        samples: 2,
        seed: 0,
    };
    assert!(native.predict(&obs, &req).is_err());
}

#[test]
fn the_mlps_masks_are_drawn_by_the_fmps_rules() {
    let config = mlp_config(4);
    let (n, seed) = (6, 42);
    let m = McMasks::for_prediction(&config, seed, n);
    let (c, h, blocks) = (config.coords(), config.hidden, 4);
    assert_eq!(m.enc_in.len(), n * c);
    assert_eq!(m.blocks.len(), n * blocks * h);
    // The input mask is the FMP's whole-joint mask: the FMP of the same
    // dropout draws the same joints first from the same per-sample stream.
    let mut fmp = NetConfig::new(ModelKind::Fmp, h);
    fmp.p_input = config.p_input;
    let f = McMasks::for_prediction(&fmp, seed, n);
    for r in 0..n {
        assert_eq!(
            &m.enc_in[r * c..(r + 1) * c],
            &f.enc_in[r * 3 * c..r * 3 * c + c],
            "sample {r}'s joint mask"
        );
    }
    // The block masks continue the stream with the FMP's inverted-dropout
    // draw (one uniform per value).
    let keep = (1.0 / (1.0 - config.p_hidden)) as f32;
    for r in 0..n {
        let mut rng = ChaCha8Rng::seed_from_u64(sample_seed(seed, r as u64));
        for _ in 0..17 {
            let _: f64 = rng.random();
        }
        for (k, v) in m.blocks[r * blocks * h..(r + 1) * blocks * h]
            .iter()
            .enumerate()
        {
            let u: f64 = rng.random();
            let want = if u < config.p_hidden { 0.0 } else { keep };
            assert_eq!(*v, want, "sample {r}, value {k}");
        }
    }
    // Sample i's masks do not depend on how many are drawn.
    let m2 = McMasks::for_prediction(&config, seed, 2);
    assert_eq!(&m.blocks[..2 * blocks * h], &m2.blocks[..]);
    assert_eq!(
        m.rows(1..3),
        McMasks::for_prediction(&config, seed, 3).rows(1..3)
    );
    let dropped = m.blocks.iter().filter(|v| **v == 0.0).count() as f64 / m.blocks.len() as f64;
    assert!(
        (dropped - config.p_hidden).abs() < 0.05,
        "dropped {dropped}"
    );
}

#[test]
fn a_few_training_steps_lower_the_mlps_loss() {
    let mut c = super::predict_training::tiny(ModelKind::Mlp, std::env::temp_dir());
    c.net.hidden = c.net.coords();
    let seqs = load_sequences(
        &SyntheticSet,
        &c.subjects,
        &c.actions,
        c.net.frame,
        c.net.joints,
    )
    .unwrap()
    .0;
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
            net,
            &mut optim,
            &b,
            &masks,
            &norm,
            &c.net,
            5e-3,
            0.5,
            &device,
            TrainEngine::Burn,
        );
        net = n;
        losses.push(l);
    }
    let (first, last) = (losses[0], *losses.last().unwrap());
    assert!(
        last < first - 0.1 * first.abs().max(1e-3),
        "mlp: loss {first} → {last}: {losses:?}"
    );
    // The native engine trains the MLP too, on a CPU backend.
    assert_eq!(
        TrainEngine::Native.resolve(ModelKind::Mlp, Backend::Flex),
        Ok(TrainEngine::Native)
    );
}

#[test]
fn a_trained_mlp_folder_loads_and_round_trips() {
    let dir = tempfile::tempdir().unwrap();
    let mut c = super::predict_training::tiny(ModelKind::Mlp, dir.path().join("m"));
    c.net.hidden = c.net.coords();
    c.net.mlp.as_mut().unwrap().blocks = 2;
    let report = train(&SyntheticSet, &c).unwrap();
    assert_eq!(report.steps, 4);
    let p = LearnedPredictor::load(&c.out, Backend::Flex).unwrap();
    assert_eq!(p.meta().net, c.net);
    assert!(p.is_stochastic());
    let obs = test_observation(12);
    let req = PredictRequest {
        frames: 6,
        samples: 4,
        seed: 2,
    };
    let a = p.predict(&obs, &req).unwrap();
    assert_eq!(a.len(), 4);
    assert!(a.sigma.is_some());
    assert_eq!(
        a,
        p.predict(&obs, &req).unwrap(),
        "deterministic under a seed"
    );
    let text = std::fs::read_to_string(c.out.join("model.json")).unwrap();
    let json: serde_json::Value = serde_json::from_str(&text).unwrap();
    assert_eq!(json["net"]["kind"], "mlp");
    assert_eq!(json["net"]["mlp"]["blocks"], 2);
}

#[test]
fn older_model_files_read_as_before_and_a_bad_mlp_entry_is_named() {
    let shipped = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("models/fmp-default");
    let meta = model_file::read_meta(&shipped).unwrap();
    assert_eq!(meta.net.kind, ModelKind::Fmp);
    assert_eq!(meta.net.mlp, None);
    // Written back, it gains no `mlp` entry.
    let json = serde_json::to_value(&meta).unwrap();
    assert!(json["net"].get("mlp").is_none());
    // An MLP without its settings, or an FMP with them, is refused, naming
    // the file.
    let dir = tempfile::tempdir().unwrap();
    for (kind, mlp, expect) in [
        ("mlp", None, "needs its"),
        (
            "fmp",
            Some(serde_json::json!({"blocks": 4})),
            "given for kind = fmp",
        ),
    ] {
        let mut v = serde_json::to_value(&meta).unwrap();
        v["net"]["kind"] = kind.into();
        if let Some(m) = mlp {
            v["net"]["mlp"] = m;
        }
        std::fs::write(dir.path().join("model.json"), v.to_string()).unwrap();
        let e = model_file::read_meta(dir.path()).unwrap_err().to_string();
        assert!(e.contains("model.json") && e.contains(expect), "{e}");
    }
}

/// The Python interpreter with torch for the twin check (`SAFEHRI_PYTHON`,
/// else `python3`).
fn torch_python() -> String {
    std::env::var("SAFEHRI_PYTHON").unwrap_or_else(|_| "python3".into())
}

/// Runs `benches/mlp_torch.py --weights WEIGHTS MODE PATH`, asserting it
/// succeeds.
fn mlp_twin(weights: &std::path::Path, mode: &str, path: &std::path::Path) -> std::process::Output {
    let script = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("benches/mlp_torch.py");
    let out = std::process::Command::new(torch_python())
        .arg(script)
        .arg("--weights")
        .arg(weights)
        .arg(mode)
        .arg(path)
        .output()
        .expect("python runs");
    assert!(
        out.status.success(),
        "mlp_torch.py {mode} failed: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    out
}

#[test]
#[ignore = "needs torch (pip install -r .ci/requirements-torch.txt); run: cargo test --release -- --ignored torch_twin"]
fn torch_twin_of_the_shipped_mlp_computes_what_the_native_pass_computes() {
    let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR"));
    let dir = tempfile::tempdir().unwrap();
    let weights = dir.path().join("w.json");
    super::common::succeed(
        std::process::Command::new(env!("CARGO_BIN_EXE_safehri"))
            .arg("export-weights")
            .arg(root.join("models/mlp-default"))
            .arg("--json")
            .arg(&weights),
    );
    let p = LearnedPredictor::load(&root.join("models/mlp-default"), Backend::Flex).unwrap();
    let cfg = p.meta().net.clone();
    let native = safehri::predict::mlp::NativeMlp::from_export(
        &p.net().unwrap().export(),
        &p.meta().norm,
        &cfg,
    );
    let (local, _) = observation_to_local(&test_observation(48), &cfg);
    let frames = cfg.predicted;
    // One row under drawn masks (some joints and features dropped), one
    // without any.
    let masks = McMasks::for_prediction(&cfg, 5, 1);
    assert!(masks.enc_in.contains(&0.0) && masks.blocks.contains(&0.0));
    for masked in [true, false] {
        let (in_mask, block_masks) = if masked {
            (
                serde_json::json!(masks.enc_in),
                serde_json::json!(masks.blocks),
            )
        } else {
            (serde_json::Value::Null, serde_json::Value::Null)
        };
        let ones = McMasks {
            enc_in: vec![1.0; masks.enc_in.len()],
            blocks: vec![1.0; masks.blocks.len()],
            ..masks.clone()
        };
        let (mean, sigma) =
            native.forward(&[(&local, 1)], if masked { &masks } else { &ones }, frames);
        let input = dir.path().join("in.json");
        let body = serde_json::json!({
            "observed": local, "frames": frames,
            "in_mask": in_mask, "block_masks": block_masks,
        });
        std::fs::write(&input, body.to_string()).unwrap();
        let out = mlp_twin(&weights, "--forward", &input);
        let line = String::from_utf8_lossy(&out.stdout);
        let twin: serde_json::Value =
            serde_json::from_str(line.lines().last().unwrap_or("")).unwrap();
        for (name, ours) in [("mean", &mean), ("sigma", &sigma)] {
            let theirs = twin[name].as_array().unwrap();
            assert_eq!(theirs.len(), ours.len(), "{name}");
            let worst = ours
                .iter()
                .zip(theirs)
                .map(|(a, b)| (*a as f64 - b.as_f64().unwrap()).abs())
                .fold(0.0, f64::max);
            assert!(worst < 1e-4, "masked {masked}: {name} differs by {worst} m");
        }
    }
    // Its ONNX export in the predictor contract, run by tract, computes the
    // same under the same masks (the contract's masks: one per joint, and
    // the blocks' features).
    let onnx = dir.path().join("mlp.onnx");
    mlp_twin(&weights, "--export-onnx", &onnx);
    let (net, _, _) = safehri::predict::onnx::OnnxNet::load(&onnx).unwrap();
    let names: Vec<&str> = net
        .contract()
        .masks
        .iter()
        .map(|m| m.name.as_str())
        .collect();
    assert_eq!(names, ["mask_joints", "mask_blocks"]);
    let joints: Vec<f32> = masks.enc_in.iter().step_by(3).copied().collect();
    let (mean, sigma) = net
        .forward(&local, &[joints, masks.blocks.clone()], 1, frames)
        .unwrap();
    let (want_mean, want_sigma) = native.forward(&[(&local, 1)], &masks, frames);
    for (name, a, b) in [("mean", &mean, &want_mean), ("sigma", &sigma, &want_sigma)] {
        let worst = a
            .iter()
            .zip(b)
            .map(|(x, y)| (x - y).abs())
            .fold(0.0f32, f32::max);
        assert!(worst < 1e-4, "ONNX {name} differs by {worst} m");
    }
}

/// Native gradients of `net` (trained weights) on `b` under `masks`.
fn native_mlp_gradients(
    net: &Net,
    config: &NetConfig,
    norm: &safehri::predict::fmp::model::NormStats,
    b: &safehri::predict::fmp::data::Batch,
    masks: &McMasks,
    beta: f64,
) -> safehri::predict::mlp::gradients::MlpGradients {
    safehri::predict::mlp::NativeMlp::from_export(&net.export(), norm, config).gradients(
        safehri::predict::fmp::native::train::TrainBatch {
            rows: b.size,
            observed: &b.observed,
            future: &b.future,
            masks,
        },
        beta,
    )
}

#[test]
fn the_mlps_native_gradients_equal_burns_autodiff() {
    use safehri::predict::fmp::training::batch_tensors;
    // The shipped window (padded by two frames) with masks, and a short
    // one (no padding) with the linear skip and no dropout.
    let mut short = mlp_config_with_skip(2);
    short.observed = 12;
    short.predicted = 7;
    short.p_input = 0.0;
    short.p_hidden = 0.0;
    for config in [mlp_config(3), short] {
        let (net, norm, b) = trained_mlp_with_batch(&config, 6);
        let device = Device::flex().autodiff();
        let masks = McMasks::for_prediction(&config, 5, b.size);
        for beta in [0.0, 0.5] {
            let (obs, fut) = batch_tensors(&b, &config, &device);
            let out = net.forward(
                obs,
                &masks.to_tensors(&config, &device),
                &norm.to_tensors(config.input_features(), &device),
                config.predicted,
            );
            let l = safehri::predict::mlp::training_loss(out, fut, beta);
            let burn_loss = l.clone().into_scalar::<f32>() as f64;
            let grads = l.backward();
            let native = native_mlp_gradients(&net, &config, &norm, &b, &masks, beta);
            let what = format!("{} observed, β {beta}", config.observed);
            assert!(
                (native.loss - burn_loss).abs() < 1e-4 * burn_loss.abs().max(1.0),
                "{what}: loss {} against burn's {burn_loss}",
                native.loss
            );
            let Net::Mlp(n) = &net else { unreachable!() };
            let want = |t: Tensor<1>| t.into_data().try_to_vec::<f32>().unwrap();
            let mut pairs = Vec::new();
            type Pairs = Vec<(String, Vec<f32>, Vec<f32>)>;
            let linear =
                |pairs: &mut Pairs,
                 name: &str,
                 l: &burn::nn::Linear,
                 g: &safehri::predict::fmp::native::train::LayerGrad| {
                    let w = l
                        .weight
                        .val()
                        .grad(&grads)
                        .unwrap()
                        .into_data()
                        .try_to_vec::<f32>()
                        .unwrap();
                    let bias = l.bias.as_ref().unwrap().val().grad(&grads).unwrap();
                    pairs.push((format!("{name}.weight"), g.w.clone(), w));
                    pairs.push((format!("{name}.bias"), g.b.clone(), want(bias)));
                };
            linear(&mut pairs, "fc_in", &n.fc_in, &native.fc_in);
            linear(&mut pairs, "fc_out", &n.fc_out, &native.fc_out);
            linear(&mut pairs, "fc_sigma", &n.fc_sigma, &native.fc_sigma);
            if let (Some(s), Some(g)) = (&n.skip, &native.skip) {
                linear(&mut pairs, "skip", s, g);
            }
            for (k, (block, g)) in n.blocks.iter().zip(&native.blocks).enumerate() {
                linear(
                    &mut pairs,
                    &format!("blocks.{k}.temporal"),
                    &block.temporal,
                    &g.temporal,
                );
                pairs.push((
                    format!("blocks.{k}.gamma"),
                    g.gamma.clone(),
                    want(block.gamma.val().grad(&grads).unwrap()),
                ));
                pairs.push((
                    format!("blocks.{k}.beta"),
                    g.beta.clone(),
                    want(block.beta.val().grad(&grads).unwrap()),
                ));
            }
            assert_eq!(
                pairs.len(),
                6 + 4 * n.blocks.len() + 2 * usize::from(n.skip.is_some())
            );
            let largest = |v: &[f32]| v.iter().fold(0.0f32, |a, x| a.max(x.abs()));
            let weight_scale: std::collections::HashMap<String, f32> = pairs
                .iter()
                .filter(|(name, _, _)| name.ends_with("temporal.weight"))
                .map(|(name, _, want)| (name.replace(".weight", ""), largest(want)))
                .collect();
            for (name, got, want) in pairs {
                assert_eq!(got.len(), want.len(), "{what}: {name}");
                if let Some(w) = name
                    .strip_suffix(".bias")
                    .and_then(|layer| weight_scale.get(layer))
                {
                    // A temporal map's bias adds the same to every feature,
                    // which the LayerNorm after it removes: its gradient is
                    // zero but for rounding, in both passes.
                    assert!(
                        largest(&got).max(largest(&want)) <= 1e-3 * w,
                        "{what}: {name}: {} and burn's {} against the weights' {w}",
                        largest(&got),
                        largest(&want)
                    );
                    continue;
                }
                super::common::assert_gradient_close(&format!("{what}: {name}"), &got, &want);
            }
        }
    }
}

#[test]
fn the_mlps_native_gradients_do_not_depend_on_the_thread_count() {
    let config = mlp_config(2);
    let (net, norm, b) = trained_mlp_with_batch(&config, 2);
    let net = net.valid();
    // More rows than one chunk of the native pass.
    let rows = 70;
    let pick = |v: &[f32], per: usize| -> Vec<f32> {
        (0..rows)
            .flat_map(|r| v[(r % b.size) * per..(r % b.size + 1) * per].to_vec())
            .collect()
    };
    let c = config.coords();
    let big = safehri::predict::fmp::data::Batch {
        size: rows,
        observed: pick(&b.observed, config.observed * c),
        future: pick(&b.future, config.predicted * c),
    };
    let masks = McMasks::for_prediction(&config, 9, rows);
    let run = |threads: usize| {
        rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap()
            .install(|| native_mlp_gradients(&net, &config, &norm, &big, &masks, 0.5))
    };
    let (one, two) = (run(1), run(2));
    assert_eq!(one.loss.to_bits(), two.loss.to_bits());
    assert_eq!(one, two);
}
