//! Shared by the integration tests that check a command is refused as bad input.

use std::process::Command;

/// Runs `cmd`, asserts it exits 2 (bad input), and returns its stderr for the caller's checks.
pub fn refused(cmd: &mut Command) -> String {
    let out = cmd.output().expect("the command starts");
    let stderr = String::from_utf8_lossy(&out.stderr).into_owned();
    assert_eq!(out.status.code(), Some(2), "{stderr}");
    stderr
}
