//! `caudal identify` (being written).

use anyhow::Result;

/// Options of `caudal identify`.
#[derive(clap::Args)]
pub struct Args {}

/// Run the command.
pub fn run(_a: Args) -> Result<()> {
    Err(crate::UserError("caudal identify is not available yet".into()).into())
}
