//! The FMP's hand-written training gradients: equal to burn's autodiff on the
//! same weights, batch and masks; independent of the thread count; and the
//! engine choice refuses what it cannot serve.

use burn::prelude::*;
use safehri::motion::synth::SyntheticSet;
use safehri::motion::{FrameConvention, JointSet};
use safehri::predict::fmp::Net;
use safehri::predict::fmp::config::{ModelKind, NetConfig, VelocityHead};
use safehri::predict::fmp::data::{Batch, batch, load_sequences, norm_stats, windows};
use safehri::predict::fmp::masks::McMasks;
use safehri::predict::fmp::model::NormStats;
use safehri::predict::fmp::native::NativeNet;
use safehri::predict::fmp::native::train::{FmpGradients, TrainBatch};
use safehri::predict::fmp::training::{Backend, TrainEngine, batch_tensors};

/// A small FMP config, a batch of `rows` synthetic windows (more than one
/// chunk of the native pass) and its normalisation.
fn setup(rows: usize) -> (NetConfig, Batch, NormStats) {
    setup_joints(rows, JointSet::J17)
}

/// [`setup`] for a joint set (the 22-joint set root-relative, as it must be).
fn setup_joints(rows: usize, joints: JointSet) -> (NetConfig, Batch, NormStats) {
    let mut net = NetConfig::new(ModelKind::Fmp, 16);
    net.observed = 12;
    net.predicted = 7;
    net.joints = joints;
    if joints == JointSet::J22 {
        net.frame = FrameConvention::Local;
    }
    net.validate().unwrap();
    let subjects = vec!["S1".to_string()];
    let actions = vec!["synth-walking".to_string(), "synth-turning".to_string()];
    let (seqs, _) =
        load_sequences(&SyntheticSet, &subjects, &actions, net.frame, net.joints).unwrap();
    let refs: Vec<_> = windows(&seqs, net.observed + net.predicted, 5)
        .into_iter()
        .take(rows)
        .collect();
    assert_eq!(refs.len(), rows, "enough synthetic windows");
    let norm = norm_stats(&seqs, &refs, &net);
    let b = batch(&seqs, &refs, &net);
    (net, b, norm)
}

fn native_gradients(
    net: &Net,
    cfg: &NetConfig,
    b: &Batch,
    masks: &McMasks,
    norm: &NormStats,
    beta: f64,
) -> FmpGradients {
    NativeNet::from_net(net, norm, cfg).fmp_gradients(
        TrainBatch {
            rows: b.size,
            observed: &b.observed,
            future: &b.future,
            masks,
        },
        beta,
    )
}

#[test]
fn native_gradients_equal_burns_autodiff() {
    for (joints, velocity) in [
        (JointSet::J17, VelocityHead::Absolute),
        (JointSet::J22, VelocityHead::Absolute),
        (JointSet::J17, VelocityHead::Residual),
    ] {
        gradients_equal_burns(joints, velocity);
    }
}

fn gradients_equal_burns(joints: JointSet, velocity: VelocityHead) {
    let (mut cfg, b, norm) = setup_joints(40, joints);
    cfg.velocity = velocity;
    assert_eq!(b.observed.len(), 40 * 12 * 3 * joints.len());
    let device = Device::flex().autodiff();
    let net = Net::new(&cfg, 3, &device);
    let masks = McMasks::for_prediction(&cfg, 11, b.size);
    for beta in [0.0, 0.5] {
        let (obs, fut) = batch_tensors(&b, &cfg, &device);
        let out = net.forward(
            obs,
            &masks.to_tensors(&cfg, &device),
            &norm.to_tensors(cfg.input_features(), &device),
            cfg.predicted,
        );
        let l = safehri::predict::fmp::loss(out, fut, beta);
        let burn_loss = l.clone().into_scalar::<f32>() as f64;
        let grads = l.backward();
        let Net::Fmp(n) = &net else { unreachable!() };
        let native = native_gradients(&net, &cfg, &b, &masks, &norm, beta);
        assert!(
            (native.loss - burn_loss).abs() < 1e-4 * burn_loss.abs().max(1.0),
            "{joints} joints, {velocity} head, β {beta}: loss {} against burn's {burn_loss}",
            native.loss
        );
        let layers = [
            &n.encoder.ih,
            &n.encoder.hh,
            &n.decoder.ih,
            &n.decoder.hh,
            &n.head,
        ];
        let names = [
            "encoder.ih",
            "encoder.hh",
            "decoder.ih",
            "decoder.hh",
            "head",
        ];
        for ((layer, got), name) in layers.iter().zip(&native.layers).zip(names) {
            let want_w = layer
                .weight
                .val()
                .grad(&grads)
                .unwrap()
                .into_data()
                .try_to_vec::<f32>()
                .unwrap();
            let want_b = layer
                .bias
                .as_ref()
                .unwrap()
                .val()
                .grad(&grads)
                .unwrap()
                .into_data()
                .try_to_vec::<f32>()
                .unwrap();
            for (what, got, want) in [("weight", &got.w, &want_w), ("bias", &got.b, &want_b)] {
                super::common::assert_gradient_close(
                    &format!("{joints} joints, {velocity} head, β {beta}: {name}.{what}"),
                    got,
                    want,
                );
            }
        }
    }
}

#[test]
fn native_gradients_do_not_depend_on_the_thread_count() {
    let (cfg, b, norm) = setup(70);
    let net = Net::new(&cfg, 5, &Device::flex());
    let masks = McMasks::for_prediction(&cfg, 2, b.size);
    let run = |threads: usize| {
        rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap()
            .install(|| native_gradients(&net, &cfg, &b, &masks, &norm, 0.0))
    };
    let (one, two) = (run(1), run(2));
    assert_eq!(one.loss.to_bits(), two.loss.to_bits());
    assert_eq!(one.layers, two.layers);
}

#[test]
fn the_engine_choice_refuses_what_it_cannot_serve() {
    assert_eq!(
        TrainEngine::Auto.resolve(ModelKind::Fmp, Backend::Flex),
        Ok(TrainEngine::Native)
    );
    assert_eq!(
        TrainEngine::Auto.resolve(ModelKind::Seq2Seq, Backend::Flex),
        Ok(TrainEngine::Burn)
    );
    assert_eq!(
        TrainEngine::Auto.resolve(ModelKind::Fmp, Backend::Wgpu),
        Ok(TrainEngine::Burn)
    );
    let e = TrainEngine::Native
        .resolve(ModelKind::Seq2Seq, Backend::Flex)
        .unwrap_err();
    assert!(e.contains("seq2seq") && e.contains("--engine burn"), "{e}");
    let e = TrainEngine::Native
        .resolve(ModelKind::Fmp, Backend::Cuda)
        .unwrap_err();
    assert!(e.contains("cuda") && e.contains("--engine burn"), "{e}");
    assert!(
        "fast"
            .parse::<TrainEngine>()
            .unwrap_err()
            .contains("auto, native or burn")
    );
}
