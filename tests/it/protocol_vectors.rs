//! MT19937, numpy's legacy randint and the srnn8 / mao256 windows against
//! vectors generated with numpy (tools/reference/h36m_reference.py).

use safehri::motion::mt19937::LegacyRandomState;
use safehri::motion::protocol::{DEFAULT_OBSERVED, DEFAULT_PREDICTED, Protocol};
use safehri::motion::{FrameConvention, MotionSource};

use crate::common::{h36m, test_data};

#[test]
fn mt19937_matches_numpy() {
    let v = test_data("protocol_vectors.json");
    let seed = v["mt19937_seed"].as_u64().unwrap() as u32;
    let mut rng = LegacyRandomState::new(seed);
    let expected: Vec<u64> = v["mt19937_first"]
        .as_array()
        .unwrap()
        .iter()
        .map(|x| x.as_u64().unwrap())
        .collect();
    assert_eq!(expected.len(), 20);
    let got: Vec<u64> = (0..expected.len()).map(|_| rng.next_u32() as u64).collect();
    assert_eq!(got, expected);
}

#[test]
fn randint_matches_numpy_legacy() {
    let v = test_data("protocol_vectors.json");
    let cases = v["randint_cases"].as_array().unwrap();
    assert!(cases.len() >= 6);
    for c in cases {
        let (seed, lo, hi) = (
            c["seed"].as_u64().unwrap() as u32,
            c["lo"].as_i64().unwrap(),
            c["hi"].as_i64().unwrap(),
        );
        let mut rng = LegacyRandomState::new(seed);
        let got: Vec<i64> = c["values"]
            .as_array()
            .unwrap()
            .iter()
            .map(|_| rng.randint(lo, hi).unwrap())
            .collect();
        let expected: Vec<i64> = c["values"]
            .as_array()
            .unwrap()
            .iter()
            .map(|x| x.as_i64().unwrap())
            .collect();
        assert_eq!(got, expected, "seed {seed} randint({lo}, {hi})");
    }
}

fn check_protocol(name: &str, protocol: Protocol, expected_count: usize) {
    let v = test_data("protocol_vectors.json");
    let actions = v[name]["actions"].as_object().unwrap();
    assert!(
        actions.len() >= 10,
        "{name}: too few actions in the vectors"
    );
    for (action, a) in actions {
        let (t1, t2) = (
            a["T1"].as_u64().unwrap() as usize,
            a["T2"].as_u64().unwrap() as usize,
        );
        let windows = protocol
            .windows([Some(t1), Some(t2)], DEFAULT_OBSERVED, DEFAULT_PREDICTED)
            .unwrap();
        let expected = a["windows"].as_array().unwrap();
        assert_eq!(windows.len(), expected_count, "{name} {action}");
        assert_eq!(expected.len(), expected_count, "{name} {action}");
        for (w, e) in windows.iter().zip(expected) {
            assert_eq!(
                w.subaction as u64,
                e["subaction"].as_u64().unwrap(),
                "{name} {action}"
            );
            assert_eq!(
                w.first_predicted as u64,
                e["first_predicted"].as_u64().unwrap(),
                "{name} {action}"
            );
        }
    }
}

#[test]
fn srnn8_windows_match_numpy() {
    check_protocol("srnn8", Protocol::Srnn8, 8);
}

#[test]
fn mao256_windows_match_numpy() {
    check_protocol("mao256", Protocol::Mao256, 256);
}

#[test]
#[cfg_attr(
    not(h36m),
    ignore = "needs Human3.6M (SAFEHRI_DATA or ../shared/data/h36m)"
)]
fn s11_lengths_match_the_vectors() {
    let data = h36m();
    let v = test_data("protocol_vectors.json");
    for (action, a) in v["srnn8"]["actions"].as_object().unwrap() {
        for (sub, key) in [(1, "T1"), (2, "T2")] {
            let m = data
                .load("S11", action, sub, FrameConvention::Local)
                .unwrap();
            assert_eq!(
                m.frames() as u64,
                a[key].as_u64().unwrap(),
                "S11 {action}_{sub}"
            );
        }
    }
}
