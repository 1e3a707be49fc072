//! `caudal plot` (being written).

use anyhow::Result;

/// Options of `caudal plot`.
#[derive(clap::Args)]
pub struct Args {}

/// Run the command.
pub fn run(_a: Args) -> Result<()> {
    Err(crate::UserError("caudal plot is not available yet".into()).into())
}
