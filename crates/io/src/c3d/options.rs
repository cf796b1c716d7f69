//! Options of the C3D writer.

use super::Processor;

/// How 3-D points are stored.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum PointFormat {
    /// 32-bit floats (`POINT:SCALE` = -1): exact for values an `f32` holds.
    Float,
    /// 16-bit integers times `scale` mm (`POINT:SCALE` = scale > 0): within
    /// half a scale step; values beyond ±32767 steps are an error.
    Integer {
        /// Millimetres per integer step.
        scale: f32,
    },
}

/// Options of the C3D writer.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct WriteOptions {
    /// Processor format of the file.
    pub processor: Processor,
    /// Float or integer points.
    pub format: PointFormat,
}

impl Default for WriteOptions {
    /// Intel, float: what current software writes and reads everywhere.
    fn default() -> Self {
        Self {
            processor: Processor::Intel,
            format: PointFormat::Float,
        }
    }
}
