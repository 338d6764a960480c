//! The mission language's grammar and its typed, lossless syntax tree.
