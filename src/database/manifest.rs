//! The database's manifest: what a database file says about its vectors besides the vectors
//! themselves, so that it is used as it was built.
//!
//! - **pipeline**: how frames became vectors ([`PipelineSpec`]: preprocessor, extractor,
//!   feature count, keypoint selection), so that queries are described the same way;
//! - **labels**: a text per entry, e.g. the image file an entry was made from.
//!
//! It lives inside the database file (format version 3, after the entries; layout in
//! [`io`](super::io)), so it is written in the same atomic write as the vectors and covered by
//! the same checksum: a database and its labels cannot be torn apart or mismatched. It is
//! stored as UTF-8 JSON:
//!
//! ```json
//! {"version": 1,
//!  "pipeline": {"preprocess": "minmax", "extractor": "native", "features": 1000, "selection": "orbslam"},
//!  "labels": [[0, "frames/000001.png"], [1, "frames/000002.png"]]}
//! ```
//!
//! `version` is the manifest schema's version ([`MANIFEST_VERSION`]); `pipeline` may be
//! `null`; `labels` lists (entry id, label) in strictly increasing id, each id a live entry of
//! the database. Unknown fields are refused. Removing an entry drops its label.

use std::collections::BTreeMap;

use super::EntryId;
use crate::pipeline::PipelineSpec;

/// The manifest schema version this build writes and reads.
pub const MANIFEST_VERSION: u32 = 1;

/// A database's pipeline spec and entry labels; see the [module docs](self).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Manifest {
    pub(super) pipeline: Option<PipelineSpec>,
    pub(super) labels: BTreeMap<EntryId, String>,
}

impl Manifest {
    /// How the database's frames became vectors, if recorded.
    pub fn pipeline(&self) -> Option<&PipelineSpec> {
        self.pipeline.as_ref()
    }

    /// The label of entry `id`, if it has one.
    pub fn label(&self, id: EntryId) -> Option<&str> {
        self.labels.get(&id).map(String::as_str)
    }

    /// Every (entry id, label), in increasing id.
    pub fn labels(&self) -> impl Iterator<Item = (EntryId, &str)> + '_ {
        self.labels.iter().map(|(&id, l)| (id, l.as_str()))
    }

    /// True when there is neither pipeline nor label.
    pub fn is_empty(&self) -> bool {
        self.pipeline.is_none() && self.labels.is_empty()
    }
}

/// The JSON form (see the module docs).
#[derive(serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct ManifestJson {
    pub version: u32,
    pub pipeline: Option<PipelineSpec>,
    pub labels: Vec<(EntryId, String)>,
}

impl From<&Manifest> for ManifestJson {
    fn from(m: &Manifest) -> Self {
        Self {
            version: MANIFEST_VERSION,
            pipeline: m.pipeline.clone(),
            labels: m.labels.iter().map(|(&id, l)| (id, l.clone())).collect(),
        }
    }
}
