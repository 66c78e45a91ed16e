//! Kinematics (placeholder).
