//! Evaluation: recall@N, precision–recall over top-1 scores, APCE with a MATLAB-compatible
//! Canny, and the Table 1 study that runs them over a dataset for several preprocessors
//! ([`Study`]), with its report files ([`write_outputs`]).

pub mod apce;
pub mod canny;
pub mod condition_grid;
pub mod demo;
#[cfg(feature = "plot")]
pub mod heat_map;
pub mod output;
pub mod paper;
pub mod pictures;
#[cfg(feature = "plot")]
pub mod plot;
pub mod pr;
pub mod recall;
pub mod report;
pub mod result;
pub mod retrievals;
pub mod row;
#[cfg(feature = "plot")]
pub mod sheets;
pub mod study;
#[cfg(feature = "onnx")]
pub mod style_selection;
mod vocab_cache;

pub use apce::{apce, Apce};
pub use demo::{Demo, DemoConfig, DemoOutcome, DemoTimings};
pub use output::{write_outputs, OutputFiles};
pub use paper::{is_sthereo_valley_split, PaperFigures, PAPER_FIGURES};
pub use pr::{pr_curve, PrCurve, PrPoint};

pub use recall::{recall_at_n, RecallAtN};
pub use report::{render_report, render_table};
pub use result::{
    FeatureCounts, FrameInfo, RadiusResult, Retrieval, RowResult, RowTimings, StudyCounts,
    StudyResult, StudySettings, StudyTimings, TrainingSummary, VocabularyInfo, VocabularyOrigin,
};
pub use row::{split_row_list, StudyRow};
pub use study::{
    describe_orb, ExtractorChoice, Study, StudyBuilder, TrainingSet, VocabularySource,
    DEFAULT_SAMPLE_M, DEFAULT_TOP_N,
};
#[cfg(feature = "onnx")]
pub use style_selection::{
    select_style, StyleCandidate, StyleCriterion, StyleSearch, StyleSelection, SELECTED_STYLE,
};
