//! ftc
