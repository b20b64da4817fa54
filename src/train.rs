//! (to be written)

/// Arguments of `met train`.
#[derive(Debug, Clone, clap::Args)]
pub struct TrainArgs {}

/// Run `met train`.
pub fn run(args: &TrainArgs) -> crate::Result<()> {
    let _ = args;
    Err(crate::Error::invalid("met train is not implemented yet"))
}
