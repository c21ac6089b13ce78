//! `svocast generate`: procedural models written as OBJ files.

use super::args::parse_positive;
use anyhow::{Context, Result};
use std::path::PathBuf;
use svocast::generate::{hairball, write_obj, HairballOptions};

#[derive(clap::Args, Debug)]
pub(crate) struct GenerateArgs {
    #[command(subcommand)]
    model: Model,
}

#[derive(clap::Subcommand, Debug)]
enum Model {
    /// Thin coloured tubes tangled through a ball (the thesis's HAIRBALL benchmark model).
    Hairball(HairballArgs),
}

#[derive(clap::Args, Debug)]
struct HairballArgs {
    /// Output OBJ with vertex colours (written to a temporary name, then renamed).
    #[arg(short, long)]
    output: PathBuf,
    /// Tubes in the ball.
    #[arg(long, value_name = "N", default_value_t = HairballOptions::default().strands, value_parser = parse_positive, allow_negative_numbers = true)]
    strands: usize,
    /// Seed of the random strands: the same seed gives the same file.
    #[arg(long, value_name = "N", default_value_t = HairballOptions::default().seed)]
    seed: u64,
}

pub(crate) fn run(a: GenerateArgs) -> Result<()> {
    match a.model {
        Model::Hairball(h) => {
            let mesh = hairball(&HairballOptions { strands: h.strands, seed: h.seed, ..Default::default() });
            write_obj(&mesh, &h.output).with_context(|| format!("{}", h.output.display()))?;
            eprintln!(
                "wrote {}: {} strands, {} vertices, {} triangles",
                h.output.display(),
                h.strands,
                mesh.positions.len(),
                mesh.triangles.len()
            );
            Ok(())
        }
    }
}
