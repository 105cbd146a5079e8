//! Argument parsing and dispatch; one file per subcommand.

#[macro_use]
mod stdout;
mod args;
mod bench_methods;
mod check;
mod compare;
mod correlate;
mod diff;
mod field;
mod merge;
mod progress;
mod propose;
mod ranges;
mod render;
mod simulate;
mod stability;
mod sweep;
mod synth;
mod vectors;

use clap::{Parser, Subcommand};

/// Simulate a convolution-surface renderer chip: golden, bit-accurate and timing models.
#[derive(Parser, Debug)]
#[command(name = "convpipe", version, about, long_about = None)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand, Debug)]
enum Command {
    /// Print the exact field and gradient of a scene at a point, as JSON.
    Field(field::Args),
    /// Validate a scene and sample every shell for conservativeness.
    Check(check::Args),
    /// Render a scene with one model to PNG (and optionally depth, stats, cost maps).
    Render(render::Args),
    /// Render a scene with two models and print how far apart they are.
    Compare(compare::Args),
    /// The main job: golden, bit-accurate and timing models, with reports (throughput,
    /// bottleneck, FIFO occupancy, error against golden).
    Simulate(simulate::Args),
    /// Two simulate reports side by side: cycles, fps, bottleneck, utilisation, FIFO
    /// maxima, area and error, with the deltas B - A (and a page with --html).
    Diff(diff::Args),
    /// Sweep configuration keys; one CSV row of error, cycles and cost per point.
    Sweep(sweep::Args),
    /// Per datapath: the range the float model needs and the given configuration's overflows.
    Ranges(ranges::Args),
    /// Propose the fewest fraction bits per datapath that meet an error target.
    Propose(propose::Args),
    /// Join sweep shards into one CSV and recompute the Pareto columns.
    Merge(merge::Args),
    /// Run the frame's work on the RTL pipeline top under Verilator and compare it with
    /// the timing model item for item: cycles, busy/stalled/starved, FIFO occupancy.
    Correlate(correlate::Args),
    /// Synthesize each unit's reference RTL with Yosys: gates, flip-flops, logic depth,
    /// achievable clock, beside the cost model; `--fit` recalibrates the model.
    Synth(synth::Args),
    /// Write golden test vectors for RTL, per unit, with a manifest.
    Vectors(vectors::Args),
    /// Run the stress suite: golden against reference and hw against golden per scene.
    Stability(stability::Args),
    /// Render one scene three ways (march, per-ray bounding shells, subdivision) and compare.
    BenchMethods(bench_methods::Args),
}

/// Run the command line; returns the process exit code.
pub fn main() -> i32 {
    // SIGINT: remove the temporaries of files being written, then exit 130 (128 + SIGINT);
    // finished outputs are complete (atomic renames), so nothing partial is left.
    let _ = ctrlc::set_handler(|| convpipe::io::remove_temporaries_and_exit(130));
    let cli = match Cli::try_parse() {
        Ok(c) => c,
        Err(e) => {
            let _ = e.print();
            return if e.use_stderr() { 2 } else { 0 };
        }
    };
    let result = match cli.command {
        Command::Field(a) => field::run(a),
        Command::Check(a) => check::run(a),
        Command::Render(a) => render::run(a),
        Command::Compare(a) => compare::run(a),
        Command::Simulate(a) => simulate::run(a),
        Command::Diff(a) => diff::run(a),
        Command::Sweep(a) => sweep::run(a),
        Command::Ranges(a) => ranges::run(a),
        Command::Propose(a) => propose::run(a),
        Command::Merge(a) => merge::run(a),
        Command::Correlate(a) => correlate::run(a),
        Command::Synth(a) => synth::run(a),
        Command::Vectors(a) => vectors::run(a),
        Command::Stability(a) => stability::run(a),
        Command::BenchMethods(a) => bench_methods::run(a),
    };
    match result {
        Ok(code) => code,
        Err(e) => {
            eprintln!("convpipe: {e}");
            e.exit_code()
        }
    }
}
