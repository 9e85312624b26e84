//! The error every command returns: bad input (exit 2) or a failed run (exit 1).

use std::fmt;

/// An error that ends the program: bad input (exit 2) or a failed run (exit 1).
#[derive(Debug)]
pub enum CliError {
    /// The user's input is wrong: arguments, files, configs.
    Input(String),
    /// The work itself failed.
    Failed(String),
}

impl CliError {
    pub fn exit_code(&self) -> u8 {
        match self {
            CliError::Input(_) => 2,
            CliError::Failed(_) => 1,
        }
    }
}

impl fmt::Display for CliError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            CliError::Input(m) | CliError::Failed(m) => f.write_str(m),
        }
    }
}
