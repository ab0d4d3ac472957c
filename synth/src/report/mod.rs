//! The margin analysis report of a gain table (`synth report`): one
//! self-contained HTML file and its Markdown twin.
//!
//! The command gathers the results into a [`data::ReportData`] (computing is
//! its business); [`data::ReportData::document`] arranges them into a
//! layout-neutral [`document::Document`]; [`html`] and [`markdown`] only render
//! that document.

pub mod data;
pub mod document;
pub mod html;
pub mod inputs;
pub mod markdown;
