//! The brute-force reference renderer (placeholder).
