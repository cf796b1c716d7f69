//! modGA.
