//! The side-by-side benchmark's plumbing, with a stand-in peer script (bare
//! `python3`, no torch): the rounds alternate the thread counts, the ratios
//! and SGEMM fractions are computed from both sides' figures, and a failing
//! or garbled peer is reported naming its command.

use safehri::predict::fmp::bench::{compare_predict, compare_train, random_predictor};
use safehri::predict::fmp::config::ModelKind;
use safehri::predict::fmp::peer::TorchPeer;
use safehri::predict::fmp::training::{Backend, TrainEngine};

/// A peer script printing fixed figures (or failing, or printing junk).
fn peer(dir: &std::path::Path, body: &str) -> TorchPeer {
    let script = dir.join("peer.py");
    std::fs::write(&script, body).unwrap();
    TorchPeer {
        python: "python3".into(),
        script,
    }
}

const FIXED: &str = r#"import json, sys
a = sys.argv[1:]
if "--sgemm" in a:
    print(json.dumps({"sgemm_gflops": 1e6}))
elif "--train" in a:
    print("training...")
    print(json.dumps({"windows_per_s": 500.0}))
else:
    assert a[a.index("--samples") + 1] == "4", a
    print(json.dumps({"median_ms": 40.0}))
"#;

#[test]
fn train_rounds_alternate_threads_and_take_ratios_of_both_sides() {
    let dir = tempfile::tempdir().unwrap();
    let p = peer(dir.path(), FIXED);
    let c = compare_train(&p, 8, 8, 1, 2, &[1, 2], Backend::Flex, TrainEngine::Auto).unwrap();
    assert_eq!(c.benchmark, "train");
    assert!(!c.lower_is_better);
    let threads: Vec<usize> = c.rounds.iter().map(|r| r.threads).collect();
    assert_eq!(threads, [1, 2, 1, 2]);
    for r in &c.rounds {
        assert_eq!(r.peer, 500.0);
        assert!(r.safehri > 0.0);
        assert!((r.ratio - r.safehri / 500.0).abs() < 1e-12);
        assert!((r.safehri_gflops - r.safehri * c.flop_per_unit / 1e9).abs() < 1e-9);
    }
    for s in &c.summary {
        assert_eq!(s.rounds, 2);
        // The peer's stand-in rate is the larger: it is the denominator.
        assert_eq!(s.sgemm_torch_gflops, 1e6);
        assert_eq!(s.sgemm_gflops, 1e6);
        assert!(s.sgemm_gemm_gflops > 0.0);
        assert!(s.ratio_range[0] <= s.ratio_range[1]);
        assert!((s.sgemm_fraction_range[1] - s.gflops_range[1] / 1e6).abs() < 1e-12);
    }
}

#[test]
fn predict_rounds_time_the_same_prediction_on_both_sides() {
    let dir = tempfile::tempdir().unwrap();
    let p = peer(dir.path(), FIXED);
    let pred = random_predictor(ModelKind::Fmp, 8, Backend::Flex).unwrap();
    let c = compare_predict(&pred, &p, None, 4, 2, 1, &[2], "random").unwrap();
    assert!(c.lower_is_better);
    assert_eq!(c.rounds.len(), 1);
    let r = &c.rounds[0];
    assert_eq!((r.threads, r.peer), (2, 40.0));
    assert!((r.ratio - r.safehri / 40.0).abs() < 1e-12);
    // 4 samples' FLOPs over the median time.
    assert!((r.safehri_gflops - c.flop_per_unit / (r.safehri / 1e3) / 1e9).abs() < 1e-9);
    let seq2seq = random_predictor(ModelKind::Seq2Seq, 8, Backend::Flex).unwrap();
    let e = compare_predict(&seq2seq, &p, None, 4, 2, 1, &[1], "random").unwrap_err();
    assert!(e.contains("seq2seq"), "{e}");
}

#[test]
fn a_failing_or_garbled_peer_is_reported_with_its_command() {
    let dir = tempfile::tempdir().unwrap();
    let p = peer(
        dir.path(),
        "import sys\nsys.stderr.write(\"ModuleNotFoundError: No module named 'torch'\\n\")\nsys.exit(1)\n",
    );
    let e = p.sgemm_gflops(64, 1).unwrap_err().to_string();
    assert!(
        e.contains("peer.py --sgemm 64") && e.contains("No module named 'torch'"),
        "{e}"
    );
    let p = peer(dir.path(), "print('hello')\n");
    let e = p.train_windows_per_s(8, 8, 1, 1).unwrap_err().to_string();
    assert!(e.contains("not JSON") && e.contains("hello"), "{e}");
    let p = peer(dir.path(), "print('{\"median_ms\": -3}')\n");
    let e = p.predict_ms(8, 4, 1, 1, None).unwrap_err().to_string();
    assert!(e.contains("median_ms"), "{e}");
    let missing = TorchPeer {
        python: dir.path().join("no-python"),
        script: dir.path().join("peer.py"),
    };
    let e = missing.sgemm_gflops(8, 1).unwrap_err().to_string();
    assert!(
        e.contains("could not start") && e.contains("no-python"),
        "{e}"
    );
}
