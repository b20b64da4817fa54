//! (to be written)

/// Arguments of `met inspect`.
#[derive(Debug, Clone, clap::Args)]
pub struct InspectArgs {}

/// Run `met inspect`.
pub fn run(args: &InspectArgs) -> crate::Result<()> {
    let _ = args;
    Err(crate::Error::invalid("met inspect is not implemented yet"))
}
