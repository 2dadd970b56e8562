//! Rerun recordings, read back with the official Python SDK (`rerun-sdk`,
//! see .ci/requirements.txt).

use std::path::PathBuf;
use std::process::Command;

use safehri::scenario::replay::{ReplayHuman, ReplaySpec, run};
use safehri::sim::{ArmMode, JointPath, Placement, SsmParams, WorldConfig};

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

/// Prints, per entity of an .rrd file, its rows, whether it is static, its
/// timelines and its ticks, as JSON.
pub const CHECK: &str = r#"
import json, sys
from rerun.experimental import RrdReader
store = RrdReader(sys.argv[1]).store()
out = {}
for chunk in store.stream().to_chunks():
    path = str(chunk.entity_path)
    e = out.setdefault(path, {"rows": 0, "static": False, "timelines": [], "ticks": []})
    e["rows"] += chunk.num_rows
    e["static"] = e["static"] or chunk.is_static
    for t in chunk.timeline_names:
        if t not in e["timelines"]:
            e["timelines"].append(t)
    if "tick" in chunk.timeline_names:
        batch = chunk.to_record_batch()
        e["ticks"] += [int(v) for v in batch.column(batch.schema.get_field_index("tick")).to_pylist()]
print(json.dumps(out))
"#;

/// Reads `file` back with the Rerun SDK into the summary of [`CHECK`].
pub fn read_back(file: &std::path::Path) -> serde_json::Value {
    let out = Command::new("python3")
        .arg("-c")
        .arg(CHECK)
        .arg(file)
        .output()
        .expect("python3 must be installed with rerun-sdk (pip install -r .ci/requirements.txt)");
    assert!(
        out.status.success(),
        "reading the recording with rerun-sdk failed (pip install -r .ci/requirements.txt): {}",
        String::from_utf8_lossy(&out.stderr)
    );
    serde_json::from_slice(&out.stdout).unwrap()
}

#[test]
fn a_recording_reads_back_with_the_python_sdk() {
    let dir = tempfile::tempdir().unwrap();
    let file = dir.path().join("swing.rrd");
    let start = -std::f64::consts::FRAC_PI_2;
    let spec = ReplaySpec {
        robot: root().join("tests/fixtures/urdf/swing_arm.urdf"),
        package_paths: vec![],
        human: ReplayHuman::Stand,
        data: None,
        placement: Placement {
            x: 0.6,
            y: 0.0,
            yaw: std::f64::consts::PI,
            ..Default::default()
        },
        table: Some((root().join("robots/table.urdf"), [-1.0, 0.0, 0.0])),
        path: Some(JointPath::new(vec![0.0, 1.0], vec![vec![start], vec![1.2]], 1).unwrap()),
        duration: 1.0,
        world: WorldConfig {
            mode: ArmMode::Kinematic,
            ..Default::default()
        },
        ssm: SsmParams::default(),
        record: Some((file.clone(), 5)),
    };
    let report = run(&spec).unwrap();
    let recorded = report.recorded_ticks.unwrap();
    // Every 5th of 500 ticks, plus the first and the ticks where contacts start or end.
    assert!((100..120).contains(&recorded), "{recorded}");
    assert!(report.summary.robot_human_contacts > 0);
    let v = read_back(&file);
    let entity = |p: &str| v.get(p).unwrap_or_else(|| panic!("no entity {p} in {}", v));
    for link in ["base", "arm"] {
        let e = entity(&format!("/world/robot/{link}"));
        assert_eq!(e["rows"].as_u64().unwrap(), recorded, "{link}");
    }
    entity("/world/robot/arm/geometry/0");
    let human = entity("/world/human0");
    assert_eq!(human["rows"].as_u64().unwrap(), recorded);
    let ticks: Vec<u64> = human["ticks"]
        .as_array()
        .unwrap()
        .iter()
        .map(|t| t.as_u64().unwrap())
        .collect();
    assert_eq!(ticks.len() as u64, recorded);
    assert_eq!(*ticks.iter().max().unwrap(), 500);
    for t in ["tick", "sim_time"] {
        assert!(
            human["timelines"]
                .as_array()
                .unwrap()
                .iter()
                .any(|x| x == t),
            "timeline {t}"
        );
    }
    assert_eq!(
        entity("/metrics/clearance")["rows"].as_u64().unwrap(),
        recorded
    );
    entity("/metrics/ssm_margin");
    let events = entity("/events")["rows"].as_u64().unwrap();
    assert_eq!(
        events as usize,
        report.summary.events.len() * 2,
        "a start and an end per event"
    );
    let table = entity("/world/env/table/table");
    assert!(table["static"].as_bool().unwrap());
}
