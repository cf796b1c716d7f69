//! Total least squares.
