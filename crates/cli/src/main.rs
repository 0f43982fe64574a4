//! `strandhead`: the command-line front end. A thin layer: each subcommand parses its
//! arguments, calls the library crates, and reports errors in words a user can act on.
//! No geometry, parsing or rendering logic lives here.

mod cmd;
mod progress;

use clap::{Parser, Subcommand};

#[derive(Parser)]
#[command(name = "strandhead", version, about = "Text prompt → 3D head avatar with strand hair (StrandHead)")]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

// Each subcommand lives in `cmd/<name>.rs` with an `Args` struct and `run(args)`.
#[derive(Subcommand)]
enum Command {
    /// Prompt → head avatar with strand hair: the full pipeline, one output folder (see docs/GENERATE.md).
    Generate(cmd::generate::Args),
    /// Recompute a generate folder's metrics from its files and compare with report.json.
    Eval(cmd::eval::Args),
    /// Run `generate` for every prompt of a file (one folder each), optionally one shard I/N.
    Batch(cmd::batch::Args),
    /// Differentiable prismatization of a strand file into a triangle mesh (OBJ or PLY).
    Prism(cmd::prism::Args),
    /// Convert hair between .data, .ply, .obj and .usda (chosen by extension).
    Convert(cmd::convert::Args),
    /// Prompt → head + procedural strand hair (guides, dense, USD, metrics, preview) in one folder.
    Hair(cmd::hair::Args),
    /// List the hairstyle library with each generator's parameters.
    Styles(cmd::styles::Args),
    /// Render previews (PNG, grid of views, or turntable GIF) of an output folder.
    Render(cmd::render::Args),
    /// Train the strand codec (synthetic corpus + USC-HairSalon .data folders) → safetensors + report.
    TrainCodec(cmd::train_codec::Args),
    /// Fit a neural scalp texture to a groom on a head folder → nst.safetensors, hair_guides.data, fit_error.json.
    Fit(cmd::fit::Args),
    /// Edit a generated folder's hair: cut, curl, recolor, thin, densify, comb, by region (see docs/EDIT.md).
    #[command(after_help = cmd::edit::OPS_HELP)]
    Edit(cmd::edit::Args),
    /// Move a folder's hair onto another head (a head folder or a prompt) (see docs/EDIT.md).
    Transfer(cmd::transfer::Args),
    /// Simulate the guide strands on a moving head → hair_anim.usda, frames/*.data, motion.gif.
    Simulate(cmd::simulate::Args),
    /// Micro-benchmarks; each prints one JSON line.
    #[command(subcommand)]
    Bench(cmd::bench::BenchCommand),
    /// Prompt (or --spec JSON) → bald head: head.obj, scalp.obj, head.json.
    Head(cmd::head::Args),
    /// Fetch the MakeHuman head assets into the cache, or print where they are.
    #[command(subcommand)]
    Assets(cmd::assets::AssetsCommand),
    /// Developer tools (`dev tiny-weights DIR`: random stand-in diffusion models).
    Dev(cmd::dev::Args),
}

fn main() {
    let cli = Cli::parse();
    let result = match cli.command {
        Command::Generate(a) => cmd::generate::run(a),
        Command::Eval(a) => cmd::eval::run(a),
        Command::Batch(a) => cmd::batch::run(a),
        Command::Prism(a) => cmd::prism::run(a),
        Command::Convert(a) => cmd::convert::run(a),
        Command::Hair(a) => cmd::hair::run(a),
        Command::Styles(a) => cmd::styles::run(a),
        Command::Render(a) => cmd::render::run(a),
        Command::TrainCodec(a) => cmd::train_codec::run(a),
        Command::Fit(a) => cmd::fit::run(a),
        Command::Edit(a) => cmd::edit::run(a),
        Command::Transfer(a) => cmd::transfer::run(a),
        Command::Simulate(a) => cmd::simulate::run(a),
        Command::Bench(a) => cmd::bench::run(a),
        Command::Head(a) => cmd::head::run(a),
        Command::Assets(a) => cmd::assets::run(a),
        Command::Dev(a) => cmd::dev::run(a),
    };
    if let Err(e) = result {
        eprintln!("error: {e:#}");
        std::process::exit(1);
    }
}
