//! The page's per-frame arrays as little-endian `float32` in base64.

use base64::Engine;
use base64::engine::general_purpose::STANDARD as BASE64;

/// Little-endian `float32` values in standard base64 (`NaN` stays `NaN`).
pub fn encode_f32(values: impl IntoIterator<Item = f64>) -> String {
    let bytes: Vec<u8> = values
        .into_iter()
        .flat_map(|v| (v as f32).to_le_bytes())
        .collect();
    BASE64.encode(bytes)
}

/// The values of [`encode_f32`]; `None` when the text is not base64 of whole `float32`s.
pub fn decode_f32(text: &str) -> Option<Vec<f32>> {
    let bytes = BASE64.decode(text).ok()?;
    if bytes.len() % 4 != 0 {
        return None;
    }
    Some(
        bytes
            .chunks_exact(4)
            .map(|c| f32::from_le_bytes([c[0], c[1], c[2], c[3]]))
            .collect(),
    )
}
