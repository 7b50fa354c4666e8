//! `agrinav inspect ...`: run one half of the controller on a recorded input and print JSON.

/// Arguments of `agrinav inspect`.
#[derive(clap::Args)]
pub struct InspectArgs {
    #[command(subcommand)]
    what: InspectWhat,
}

#[derive(clap::Subcommand)]
enum InspectWhat {
    /// Run the vision pipeline on a PNG or JPEG image.
    Image(super::inspect_image::ImageArgs),
}

/// Runs `agrinav inspect`.
pub fn run(a: InspectArgs) -> anyhow::Result<std::process::ExitCode> {
    match a.what {
        InspectWhat::Image(a) => super::inspect_image::run(a),
    }
}
