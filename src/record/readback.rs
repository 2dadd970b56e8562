//! Reading a recording back with the rerun crate itself (no viewer, no
//! Python): per entity of an `.rrd` file, its rows, whether it is static,
//! its timelines, the `tick` of every row and its scalar, text and colour
//! values.
//! The tests check recordings with it; a person can use it to see what a
//! file holds (`RecordingContent` serializes to JSON).

use std::collections::{BTreeMap, BTreeSet};
use std::io::BufReader;
use std::path::{Path, PathBuf};

use rerun::external::arrow::array::{Array, ArrayRef, Float64Array, StringArray, UInt32Array};
use rerun::external::re_log_encoding::DecoderApp;
use rerun::log::{Chunk, LogMsg};
use rerun::{Component, StoreKind};

/// Why a recording could not be read back.
#[derive(Debug, thiserror::Error)]
#[error("{}: cannot read the Rerun recording: {problem}", file.display())]
pub struct ReadBackError {
    /// The .rrd file.
    pub file: PathBuf,
    /// What went wrong (as rerun or the file system said it).
    pub problem: String,
}

/// What one entity of a recording holds, over all its chunks in file order.
#[derive(Clone, Debug, Default, PartialEq, serde::Serialize)]
pub struct EntityContent {
    /// Rows logged (one per `log` call).
    pub rows: usize,
    /// Whether any of it was logged static.
    pub is_static: bool,
    /// The timelines its rows are on (`tick`, `sim_time`).
    pub timelines: BTreeSet<String>,
    /// The `tick` of every row on that timeline.
    pub ticks: Vec<i64>,
    /// Every value of its `Scalar` components (`rerun::Scalars`), row by row.
    pub scalars: Vec<f64>,
    /// Every value of its `Text` components (text log entries), row by row.
    pub texts: Vec<String>,
    /// Every value of its `Color` components as `[r, g, b, a]`, row by row.
    pub colors: Vec<[u8; 4]>,
}

/// A recording's entities, by path (`/world/robot/base`, `/plan/t_star_s`, ...).
#[derive(Clone, Debug, Default, PartialEq, serde::Serialize)]
pub struct RecordingContent {
    /// Each entity of the recording's data (blueprints are left out).
    pub entities: BTreeMap<String, EntityContent>,
}

impl RecordingContent {
    /// Decodes every chunk of `file`.
    pub fn read(file: &Path) -> Result<Self, ReadBackError> {
        let err = |problem: String| ReadBackError {
            file: file.to_path_buf(),
            problem,
        };
        let reader = std::fs::File::open(file).map_err(|e| err(e.to_string()))?;
        let messages =
            DecoderApp::decode_eager(BufReader::new(reader)).map_err(|e| err(e.to_string()))?;
        let mut content = RecordingContent::default();
        for msg in messages {
            if let LogMsg::ArrowMsg(store, arrow) = msg.map_err(|e| err(e.to_string()))?
                && store.kind() == StoreKind::Recording
            {
                let chunk = Chunk::from_arrow_msg(&arrow).map_err(|e| err(e.to_string()))?;
                content.add(&chunk);
            }
        }
        Ok(content)
    }

    /// The entity at `path` (with its leading `/`), if the recording has it.
    pub fn entity(&self, path: &str) -> Option<&EntityContent> {
        self.entities.get(path)
    }

    /// Adds one chunk's rows to its entity.
    fn add(&mut self, chunk: &Chunk) {
        let e = self
            .entities
            .entry(chunk.entity_path().to_string())
            .or_default();
        e.rows += chunk.num_rows();
        e.is_static |= chunk.is_static();
        for (name, column) in chunk.timelines() {
            e.timelines.insert(name.to_string());
            if name.as_str() == "tick" {
                e.ticks.extend_from_slice(column.times_raw());
            }
        }
        let scalar = rerun::components::Scalar::name();
        let text = rerun::components::Text::name();
        let color = rerun::components::Color::name();
        for column in chunk.components().0.values() {
            let kind = column.descriptor.component_type;
            let list = &column.list_array;
            for row in (0..list.len()).filter(|&r| list.is_valid(r)) {
                let values: ArrayRef = list.value(row);
                if kind == Some(scalar)
                    && let Some(v) = values.as_any().downcast_ref::<Float64Array>()
                {
                    e.scalars.extend(v.iter().flatten());
                } else if kind == Some(text)
                    && let Some(v) = values.as_any().downcast_ref::<StringArray>()
                {
                    e.texts.extend(v.iter().flatten().map(str::to_owned));
                } else if kind == Some(color)
                    && let Some(v) = values.as_any().downcast_ref::<UInt32Array>()
                {
                    // Rerun packs a colour as 0xRRGGBBAA.
                    e.colors.extend(v.iter().flatten().map(u32::to_be_bytes));
                }
            }
        }
    }
}
