//! Byte-level number formats of the three C3D processor types, and
//! bounds-checked reads in them.

use super::{C3dError, C3dErrorKind, err};

/// The processor type of a C3D file: how its integers and floats are stored.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Processor {
    /// Intel (code 84): little-endian integers, IEEE floats.
    Intel,
    /// DEC (code 85): little-endian integers, VAX F floats.
    Dec,
    /// MIPS / SGI (code 86): big-endian integers and IEEE floats.
    Mips,
}

impl Processor {
    /// The byte stored in the parameter section header (84, 85, 86).
    pub fn code(self) -> u8 {
        match self {
            Self::Intel => 84,
            Self::Dec => 85,
            Self::Mips => 86,
        }
    }

    /// The processor for a parameter-section code, `None` if unknown.
    pub fn from_code(code: u8) -> Option<Self> {
        match code {
            84 => Some(Self::Intel),
            85 => Some(Self::Dec),
            86 => Some(Self::Mips),
            _ => None,
        }
    }

    /// All three, for tests and loops.
    pub const ALL: [Processor; 3] = [Self::Intel, Self::Dec, Self::Mips];

    pub(crate) fn i16_from(self, b: [u8; 2]) -> i16 {
        match self {
            Self::Mips => i16::from_be_bytes(b),
            _ => i16::from_le_bytes(b),
        }
    }

    pub(crate) fn i16_to(self, v: i16) -> [u8; 2] {
        match self {
            Self::Mips => v.to_be_bytes(),
            _ => v.to_le_bytes(),
        }
    }

    pub(crate) fn f32_from(self, b: [u8; 4]) -> f32 {
        match self {
            Self::Intel => f32::from_le_bytes(b),
            Self::Mips => f32::from_be_bytes(b),
            Self::Dec => dec_to_f32(b),
        }
    }

    /// Encodes a float; `None` when it cannot be represented (non-finite, or
    /// beyond the VAX F range for DEC).
    pub(crate) fn f32_to(self, v: f32) -> Option<[u8; 4]> {
        if !v.is_finite() {
            return None;
        }
        match self {
            Self::Intel => Some(v.to_le_bytes()),
            Self::Mips => Some(v.to_be_bytes()),
            Self::Dec => f32_to_dec(v),
        }
    }
}

/// VAX F float (as stored by DEC C3D files) to IEEE.
///
/// VAX F has the same field layout as IEEE single, but its exponent bias is
/// 129 instead of 127 (so the same bits are worth a quarter) and its 16-bit
/// halves are stored high half first. Exponent 0 is zero (sign 0) or a
/// reserved operand (sign 1), read as NaN.
pub(crate) fn dec_to_f32(b: [u8; 4]) -> f32 {
    let bits = u32::from_le_bytes([b[2], b[3], b[0], b[1]]);
    let exp = (bits >> 23) & 0xff;
    if exp == 0 {
        return if bits >> 31 == 0 { 0.0 } else { f32::NAN };
    }
    f32::from_bits(bits) / 4.0
}

/// IEEE to VAX F; values too small for VAX become 0, too large give `None`.
pub(crate) fn f32_to_dec(v: f32) -> Option<[u8; 4]> {
    if v == 0.0 || v.is_subnormal() {
        return Some([0; 4]);
    }
    let exp = (v.to_bits() >> 23) & 0xff;
    if exp >= 253 {
        return None;
    }
    let m = v * 4.0;
    let c = m.to_bits().to_le_bytes();
    Some([c[2], c[3], c[0], c[1]])
}

/// Bounds-checked reads in the file's processor format.
pub(super) struct Bytes<'a> {
    pub(super) b: &'a [u8],
    pub(super) p: Processor,
}

impl Bytes<'_> {
    pub(super) fn slice(&self, off: usize, n: usize, what: &str) -> Result<&[u8], C3dError> {
        let end = off.checked_add(n);
        match end {
            Some(e) if e <= self.b.len() => Ok(&self.b[off..e]),
            _ => Err(err(
                off,
                C3dErrorKind::Truncated {
                    what: what.to_string(),
                    needed: n as u64,
                    available: self.b.len().saturating_sub(off) as u64,
                },
            )),
        }
    }
    pub(super) fn u8(&self, off: usize, what: &str) -> Result<u8, C3dError> {
        Ok(self.slice(off, 1, what)?[0])
    }
    pub(super) fn i8(&self, off: usize, what: &str) -> Result<i8, C3dError> {
        Ok(self.u8(off, what)? as i8)
    }
    pub(super) fn i16(&self, off: usize, what: &str) -> Result<i16, C3dError> {
        let s = self.slice(off, 2, what)?;
        Ok(self.p.i16_from([s[0], s[1]]))
    }
    pub(super) fn u16(&self, off: usize, what: &str) -> Result<u16, C3dError> {
        Ok(self.i16(off, what)? as u16)
    }
    pub(super) fn f32(&self, off: usize, what: &str) -> Result<f32, C3dError> {
        let s = self.slice(off, 4, what)?;
        Ok(self.p.f32_from([s[0], s[1], s[2], s[3]]))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    #[test]
    fn dec_known_values() {
        // 1.0 in VAX F is 0x4080_0000 stored as words [0x4080, 0x0000].
        assert_eq!(dec_to_f32([0x80, 0x40, 0, 0]), 1.0);
        assert_eq!(f32_to_dec(1.0), Some([0x80, 0x40, 0, 0]));
        assert_eq!(dec_to_f32([0, 0, 0, 0]), 0.0);
        assert!(dec_to_f32([0, 0x80, 0, 0]).is_nan());
        assert_eq!(f32_to_dec(-2.5).map(dec_to_f32), Some(-2.5));
        assert_eq!(f32_to_dec(f32::MAX), None);
    }

    proptest! {
        #[test]
        fn dec_round_trips_normal_floats(v in proptest::num::f32::NORMAL) {
            if let Some(b) = f32_to_dec(v) {
                prop_assert_eq!(dec_to_f32(b), v);
            } else {
                // VAX F tops out at 2^127 (IEEE exponents 253 and 254 have no VAX F equivalent).
                prop_assert!(v.abs() >= 2f32.powi(126));
            }
        }
    }
}
