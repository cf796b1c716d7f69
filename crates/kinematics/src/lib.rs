//! kinematics.
