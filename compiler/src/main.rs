//! The `amc` command-line tool.

fn main() {}
