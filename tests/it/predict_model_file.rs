//! Model folders: bit-exact round trip, and clear errors for corrupted or
//! mismatched files.

use burn::prelude::*;
use safehri::predict::fmp::Net;
use safehri::predict::fmp::bench::{random_predictor, test_observation};
use safehri::predict::fmp::config::ModelKind;
use safehri::predict::fmp::training::Backend;
use safehri::predict::model_file::{self, ModelMeta};
use safehri::predict::{PredictRequest, Predictor};

fn saved(kind: ModelKind, hidden: usize) -> (tempfile::TempDir, ModelMeta, Net) {
    let dir = tempfile::tempdir().unwrap();
    let p = random_predictor(kind, hidden, Backend::Flex).unwrap();
    let mut meta = p.meta().clone();
    let net = p.net().expect("a burn model").clone();
    model_file::save(dir.path(), &net, &mut meta).unwrap();
    (dir, meta, net)
}

#[test]
fn save_load_round_trip_is_bit_exact() {
    for kind in [ModelKind::Fmp, ModelKind::Seq2Seq] {
        let (dir, meta, net) = saved(kind, 12);
        let (loaded, meta2) = model_file::load(dir.path(), &Device::flex()).unwrap();
        assert_eq!(meta, meta2);
        let (a, b) = (net.export(), loaded.export());
        assert_eq!(a.len(), b.len());
        for ((na, sa, va), (nb, sb, vb)) in a.iter().zip(&b) {
            assert_eq!((na, sa), (nb, sb));
            let bits = |v: &Vec<f32>| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
            assert_eq!(bits(va), bits(vb), "{na} differs after the round trip");
        }
        // And the loaded predictor predicts exactly what the original did.
        let p1 = safehri::predict::fmp::LearnedPredictor::from_parts(
            "a".into(),
            net,
            meta.clone(),
            Device::flex(),
            Backend::Flex,
        );
        let p2 = safehri::predict::fmp::LearnedPredictor::load(dir.path(), Backend::Flex).unwrap();
        let req = PredictRequest {
            frames: 5,
            samples: 3,
            seed: 4,
        };
        let obs = test_observation(48);
        assert_eq!(
            p1.predict(&obs, &req).unwrap(),
            p2.predict(&obs, &req).unwrap()
        );
    }
}

#[test]
fn corrupted_weights_are_reported_with_the_file() {
    let (dir, _, _) = saved(ModelKind::Fmp, 8);
    let w = dir.path().join("model.bpk");
    let mut bytes = std::fs::read(&w).unwrap();
    let k = bytes.len() / 2;
    bytes[k] ^= 0xff;
    std::fs::write(&w, &bytes).unwrap();
    let err = model_file::load(dir.path(), &Device::flex())
        .unwrap_err()
        .to_string();
    assert!(
        err.contains("model.bpk") && err.contains("corrupted"),
        "{err}"
    );
    std::fs::write(&w, &bytes[..10]).unwrap();
    let err = model_file::load(dir.path(), &Device::flex())
        .unwrap_err()
        .to_string();
    assert!(err.contains("model.bpk"), "{err}");
}

#[test]
fn bad_metadata_is_reported_with_the_file() {
    let (dir, meta, _) = saved(ModelKind::Fmp, 8);
    let j = dir.path().join("model.json");
    std::fs::write(&j, "{ not json").unwrap();
    let err = model_file::load(dir.path(), &Device::flex())
        .unwrap_err()
        .to_string();
    assert!(
        err.contains("model.json") && err.contains("not valid JSON"),
        "{err}"
    );
    std::fs::write(&j, r#"{"format": "something-else", "version": 1}"#).unwrap();
    let err = model_file::load(dir.path(), &Device::flex())
        .unwrap_err()
        .to_string();
    assert!(err.contains("not a safehri model file"), "{err}");
    let mut bad = meta.clone();
    bad.net.p_input = 1.5;
    model_file::write_meta(dir.path(), &bad).unwrap();
    let err = model_file::load(dir.path(), &Device::flex())
        .unwrap_err()
        .to_string();
    assert!(err.contains("p_input"), "{err}");
    let err = model_file::load(&dir.path().join("nope"), &Device::flex())
        .unwrap_err()
        .to_string();
    assert!(
        err.contains("nope") && err.contains("not a model folder"),
        "{err}"
    );
}

#[test]
fn weights_of_another_architecture_are_rejected() {
    let (dir, meta, _) = saved(ModelKind::Fmp, 8);
    // Metadata claims 16 hidden units; the weights (whose checksum still
    // matches) have 8.
    let mut other = meta;
    other.net.hidden = 16;
    model_file::write_meta(dir.path(), &other).unwrap();
    let err = model_file::load(dir.path(), &Device::flex())
        .unwrap_err()
        .to_string();
    assert!(
        err.contains("model.bpk") && err.contains("do not fit") && err.contains("hidden = 16"),
        "{err}"
    );
    let err = safehri::predict::predictor_from_spec(&dir.path().display().to_string())
        .err()
        .unwrap()
        .to_string();
    assert!(
        err.contains("do not fit"),
        "the registry passes the error on: {err}"
    );
}
