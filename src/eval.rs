//! (to be written)

/// Arguments of `met eval`.
#[derive(Debug, Clone, clap::Args)]
pub struct EvalArgs {}

/// Run `met eval`.
pub fn run(args: &EvalArgs) -> crate::Result<()> {
    let _ = args;
    Err(crate::Error::invalid("met eval is not implemented yet"))
}
