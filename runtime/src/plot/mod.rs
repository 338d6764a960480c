//! Plots (SVG).
