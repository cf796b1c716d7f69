//! [`LengthUnit`], the units of marker files.

/// Length units found in marker files, with their factor to millimetres.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum LengthUnit {
    /// Millimetres (factor 1).
    Millimetre,
    /// Centimetres (factor 10).
    Centimetre,
    /// Metres (factor 1000).
    Metre,
    /// Inches (factor 25.4).
    Inch,
}

impl LengthUnit {
    /// Parses a unit label as files write it (`mm`, `cm`, `m`, `in`, case-insensitive,
    /// surrounding whitespace and NUL padding ignored). `None` for anything else.
    pub fn from_label(label: &str) -> Option<Self> {
        let l = label.trim_matches(|c: char| c.is_whitespace() || c == '\0');
        match l.to_ascii_lowercase().as_str() {
            "mm" | "millimeter" | "millimetre" | "millimeters" | "millimetres" => {
                Some(Self::Millimetre)
            }
            "cm" | "centimeter" | "centimetre" => Some(Self::Centimetre),
            "m" | "meter" | "metre" | "meters" | "metres" => Some(Self::Metre),
            "in" | "inch" | "inches" => Some(Self::Inch),
            _ => None,
        }
    }

    /// Factor that converts a length in this unit to millimetres.
    pub fn to_mm(self) -> f64 {
        match self {
            Self::Millimetre => 1.0,
            Self::Centimetre => 10.0,
            Self::Metre => 1000.0,
            Self::Inch => 25.4,
        }
    }

    /// The label files use for this unit.
    pub fn label(self) -> &'static str {
        match self {
            Self::Millimetre => "mm",
            Self::Centimetre => "cm",
            Self::Metre => "m",
            Self::Inch => "in",
        }
    }
}
