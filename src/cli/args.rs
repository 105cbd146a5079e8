//! Arguments and helpers shared by several subcommands: the image size, the models'
//! options, loading a hardware configuration, writing JSON.

use convpipe::hw::HwConfig;
use convpipe::report::{Model, ModelOptions};
use convpipe::scene::Scene;
use convpipe::{Error, pipeline, reference};
use std::path::{Path, PathBuf};

/// `--envelope`: which envelope test the golden model runs.
#[derive(Clone, Copy, Debug, clap::ValueEnum)]
pub enum Envelope {
    /// The paper's eq. (10)–(11).
    Paper,
    /// The sign-aware test (docs/algorithm.md §3.3).
    Tight,
}

/// A `--model`-like argument: one of the models by name (the help lists them).
pub fn model_parser() -> impl clap::builder::TypedValueParser<Value = Model> {
    use clap::builder::TypedValueParser;
    clap::builder::PossibleValuesParser::new(Model::ALL.map(Model::name))
        .map(|s: String| Model::from_name(&s).expect("a possible value"))
}

/// `--cost-metric`: one of the cost map's counters by name.
pub fn cost_metric_parser()
-> impl clap::builder::TypedValueParser<Value = convpipe::frame::heat::CostMetric> {
    use clap::builder::TypedValueParser;
    use convpipe::frame::heat::CostMetric;
    clap::builder::PossibleValuesParser::new(CostMetric::ALL.map(CostMetric::name))
        .map(|s: String| CostMetric::from_name(&s).expect("a possible value"))
}

/// Options of the models, shared by `render` and `compare`.
#[derive(clap::Args, Debug)]
pub struct ModelArgs {
    /// Golden model: envelope test.
    #[arg(long, value_enum, default_value_t = Envelope::Tight)]
    pub envelope: Envelope,
    /// Golden model: binary-depth levels per pixel.
    #[arg(long, default_value_t = pipeline::Options::default().depth_levels,
          value_parser = clap::value_parser!(u32).range(1..=60))]
    pub depth_levels: u32,
    /// Golden model: sub-intervals per primitive depth interval (the paper: 2).
    #[arg(long, default_value_t = pipeline::Options::default().root.subintervals,
          value_parser = clap::value_parser!(u32).range(1..=1024))]
    pub subintervals: u32,
    /// Reference model: dense steps per feature length (see docs/rendering.md).
    #[arg(long, default_value_t = reference::Options::default().density,
          value_parser = clap::value_parser!(u32).range(1..))]
    pub ref_density: u32,
    /// Hardware model configuration (formats, algorithm parameters, timing). When a
    /// comparison involves `hw`, the golden model runs the same algorithm parameters.
    #[arg(long = "hw", default_value = "hw_model/default.toml")]
    pub hw: PathBuf,
}

impl ModelArgs {
    /// The library's options, with the hardware configuration loaded when `models` use it.
    pub fn options_for(&self, models: &[Model]) -> Result<ModelOptions, Error> {
        let mut opts = self.options();
        if models.contains(&Model::Hw) {
            let loaded = load_config(&self.hw)?;
            opts.hw = loaded.config;
            opts.hw_source = loaded.source;
            opts.golden = opts.hw.options();
        }
        Ok(opts)
    }

    /// The library's options.
    pub fn options(&self) -> ModelOptions {
        // Start from the defaults so that options added to a model keep their defaults.
        let mut opts = ModelOptions::default();
        opts.golden.envelope = match self.envelope {
            Envelope::Paper => pipeline::EnvelopeTest::Paper,
            Envelope::Tight => pipeline::EnvelopeTest::Tight,
        };
        opts.golden.depth_levels = self.depth_levels;
        opts.golden.root.subintervals = self.subintervals;
        opts.reference.density = self.ref_density;
        opts
    }
}

/// `--width` / `--height`: override the scene's `[image]` size.
#[derive(clap::Args, Debug)]
pub struct SizeArgs {
    /// Image width in pixels (default: the scene's).
    #[arg(long, value_parser = clap::value_parser!(u32).range(1..=65536))]
    pub width: Option<u32>,
    /// Image height in pixels (default: the scene's).
    #[arg(long, value_parser = clap::value_parser!(u32).range(1..=65536))]
    pub height: Option<u32>,
}

/// Frames a command holds at once (two models compared, or a frame and its encoded copy).
const FRAMES_HELD: u64 = 2;

impl SizeArgs {
    /// Load `path` and apply the size overrides.
    pub fn load(&self, path: &Path) -> Result<Scene, Error> {
        let scene = Scene::load(path)?;
        let (w, h) = (scene.image.width, scene.image.height);
        let (w, h) = (self.width.unwrap_or(w), self.height.unwrap_or(h));
        let cl = Path::new("<command line>");
        if self.width.is_some() || self.height.is_some() {
            // The same limit as the scene file's `[image]`.
            convpipe::scene::check_image_size(w, h)
                .map_err(|m| Error::input(cl, "image (--width, --height)", m))?;
        }
        // Fail cleanly now rather than abort on the frame allocation later.
        convpipe::frame::preflight(w, h, FRAMES_HELD).map_err(|m| Error::input(cl, "image", m))?;
        Ok(scene.with_size(w, h))
    }
}

/// The `--hw` every command defaults to.
pub const DEFAULT_CONFIG: &str = "hw_model/default.toml";

/// How messages and reports name the compiled-in copy of the default configuration,
/// read when [`DEFAULT_CONFIG`] is absent (a command run outside the repository).
pub const BUILT_IN_CONFIG: &str = "<built-in hw_model/default.toml>";

/// A hardware configuration as loaded.
pub struct LoadedConfig {
    /// The configuration.
    pub config: HwConfig,
    /// The file it was read from, as messages and reports name it ([`BUILT_IN_CONFIG`]
    /// for the compiled-in copy).
    pub source: PathBuf,
    /// Its text (what its SHA-256 in a report is of).
    pub text: String,
}

/// Load a configuration; the compiled-in default when the default path is absent (so
/// the command works from any directory), named [`BUILT_IN_CONFIG`] in every message.
pub fn load_config(path: &Path) -> Result<LoadedConfig, convpipe::Error> {
    if !path.exists() && path == Path::new(DEFAULT_CONFIG) {
        let source = PathBuf::from(BUILT_IN_CONFIG);
        let text = convpipe::hw::config::DEFAULT_TOML.to_string();
        let config = HwConfig::parse(&text, &source)?;
        return Ok(LoadedConfig {
            config,
            source,
            text,
        });
    }
    let text = std::fs::read_to_string(path).map_err(|e| Error::io(path, e))?;
    let config = HwConfig::parse(&text, path)?;
    Ok(LoadedConfig {
        config,
        source: path.to_path_buf(),
        text,
    })
}

/// Write a value as pretty JSON, atomically.
pub fn write_json(path: &Path, value: &impl serde::Serialize) -> Result<(), Error> {
    let text = serde_json::to_string_pretty(value).map_err(|e| Error::io(path, e.into()))?;
    convpipe::io::write_bytes(path, format!("{text}\n").as_bytes())
}
