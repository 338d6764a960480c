//! Path planning (placeholder while building).
