//! (to be written)

/// Arguments of `met predict`.
#[derive(Debug, Clone, clap::Args)]
pub struct PredictArgs {}

/// Run `met predict`.
pub fn run(args: &PredictArgs) -> crate::Result<()> {
    let _ = args;
    Err(crate::Error::invalid("met predict is not implemented yet"))
}
