//! Qualisys QTM TSV export (3-D marker data).
//!
//! The dialect of QTM's "TSV export" of labelled trajectories:
//!
//! ```text
//! NO_OF_FRAMES<TAB>6000
//! NO_OF_CAMERAS<TAB>7
//! NO_OF_MARKERS<TAB>21
//! FREQUENCY<TAB>100
//! NO_OF_ANALOG<TAB>0
//! ANALOG_FREQUENCY<TAB>0
//! DESCRIPTION<TAB>--
//! TIME_STAMP<TAB>2021-08-26, 15:19:24.317<TAB>1483034.68525310
//! DATA_INCLUDED<TAB>3D
//! MARKER_NAMES<TAB>hand_top<TAB>hand_left ...
//! TRAJECTORY_TYPES<TAB>Measured<TAB>Mixed ...
//! Frame<TAB>Time<TAB>hand_top X<TAB>hand_top Y<TAB>hand_top Z ...<TAB>
//! 1<TAB>0.00000<TAB>110.406<TAB>135.075<TAB>460.584 ...
//! ```
//!
//! Reading: header lines are `KEY<TAB>value...` with an upper-case key, in any
//! order and number; `MARKER_NAMES` and `FREQUENCY` are required,
//! `NO_OF_MARKERS` and `NO_OF_FRAMES` are checked when present. The column
//! header line is optional (without it, rows of `3 n` fields are coordinates
//! only and rows of `3 n + 2` fields start with frame and time). Trailing
//! tabs and CRLF line ends are accepted everywhere. A missing sample is `nan`
//! for x, y and z together. Older QTM exports wrote a gap as `0 0 0`: a file
//! whose data rows hold no `nan` at all is read that way (an exact `0 0 0`
//! triple is missing, and [`TsvFile::zero_gaps`] counts them so that the caller
//! can say so); in a file that writes its gaps as `nan`, `0 0 0` is a sample
//! at the origin. Coordinates are millimetres unless an override says otherwise.
//! The `Frame` column of the first row becomes the sequence's
//! `first_frame_in_file` (1 when the rows have no `Frame` column: QTM numbers a
//! take's frames from 1; 0 for a file without rows); later frame numbers must follow it one by one, and
//! the `Time` column must advance by one frame period per row (to within
//! half a period): a skipped frame is an error, not a shorter take.
//! `FREQUENCY` must be from 0.01 Hz to 1 MHz. Data rows of more than 1 MiB are read in
//! parallel chunks (two per available thread), each from the state the serial reading
//! would have at its first line: the same sequence, or the same first error with the same
//! line number. [`parse_file`] keeps every
//! header entry ([`TsvHeader`]) so that [`write_with_header`] writes them
//! back.
//!
//! Writing produces the same 11 header lines (`TRAJECTORY_TYPES` `Mixed` for a
//! marker with any computed sample, `Measured` otherwise), the column header
//! and CRLF line ends; coordinates are written in Rust's shortest round-trip form (lossless),
//! missing samples as `nan nan nan`, frames numbered from the sequence's first
//! frame (at least 1, as QTM counts).

use handpose_markers::MarkerSequence;

use crate::error::ParseError;
use crate::text;

mod read;
mod stream;
#[cfg(test)]
mod tests;
mod write;

pub use read::parse_file;
pub use stream::{TsvRows, begin};
pub(crate) use write::check_tab_name;
pub use write::{head, push_rows, write, write_with_header};

/// The header of a TSV file: every `KEY<TAB>values...` entry in file order
/// (trailing empty fields dropped; a key such as `EVENT` may repeat).
pub type TsvHeader = Vec<(String, Vec<String>)>;

/// The header keys the writer derives from the sequence itself.
const DERIVED_KEYS: [&str; 5] = [
    "NO_OF_FRAMES",
    "NO_OF_MARKERS",
    "FREQUENCY",
    "MARKER_NAMES",
    "TRAJECTORY_TYPES",
];

/// The entries of a header that another format cannot hold, one line
/// (`TSV header fields not written: TIME_STAMP, NO_OF_CAMERAS, ...`), or
/// nothing when all are derived from the data.
pub fn header_dropped(header: &[(String, Vec<String>)]) -> Option<String> {
    let mut keys: Vec<&str> = Vec::new();
    for (k, _) in header {
        if !DERIVED_KEYS.contains(&k.as_str()) && !keys.contains(&k.as_str()) {
            keys.push(k);
        }
    }
    let mixed = header
        .iter()
        .any(|(k, v)| k == "TRAJECTORY_TYPES" && v.iter().any(|t| t != "Measured"));
    if mixed {
        keys.push("TRAJECTORY_TYPES (gap-filled markers)");
    }
    (!keys.is_empty()).then(|| format!("TSV header fields not written: {}", keys.join(", ")))
}

/// A parsed TSV file: its header entries and its marker data.
#[derive(Debug, Clone, PartialEq)]
pub struct TsvFile {
    /// Header entries in file order: key and its values (trailing empty fields dropped).
    pub header: TsvHeader,
    /// The marker data in mm.
    pub sequence: MarkerSequence,
    /// Samples read as gaps because they were exactly `0 0 0` in a file that writes no
    /// gap as `nan` (older QTM exports' gap code).
    pub zero_gaps: usize,
}

impl TsvFile {
    /// The values of a header key, if present.
    pub fn header_values(&self, key: &str) -> Option<&[String]> {
        self.header
            .iter()
            .find(|(k, _)| k == key)
            .map(|(_, v)| v.as_slice())
    }
}

/// Parses TSV text into a marker sequence (mm).
pub fn parse(text: &str) -> Result<MarkerSequence, ParseError> {
    parse_file(text, None).map(|f| f.sequence)
}

/// Parses TSV bytes (UTF-8, optional BOM) into a marker sequence (mm).
pub fn from_bytes(bytes: &[u8]) -> Result<MarkerSequence, ParseError> {
    parse(text::utf8(bytes)?)
}
