//! The amc compiler: checks `.mission` files and lowers them for the runtime.
//!
//! The library is pure: it never touches the file system or the network. The CLI (`main.rs` and
//! [`cli`]) reads files, hands their text to the library, and writes what it returns; [`ros2`], the
//! CLI side's ROS 2 publisher, is the one module that talks to the network.

pub mod cli;
pub mod codes;
pub mod diagnostics;
pub mod ros2;
