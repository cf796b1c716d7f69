//! Per-digit scale calibration of the hand model (Lien's calibration measure, minimised by modGA).
