//! How a long command shows its progress on stderr: on a terminal, a bar with the stage,
//! its percentage and the time left; elsewhere (a batch log, a file) one plain line per
//! stage, so a log shows where a long run is. The library reports through
//! [`convpipe::progress::Progress`]; this is the only place that draws.

use convpipe::progress::{Event, Progress, Sink};
use std::io::IsTerminal;
use std::sync::Mutex;
use std::time::{Duration, Instant};

/// `--progress`: how progress is shown.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum Mode {
    /// A bar on a terminal, one plain line per stage when stderr is not one.
    Auto,
    /// One plain line per stage, even on a terminal.
    Plain,
    /// Nothing.
    None,
}

/// The `--progress` option of the commands that show progress.
#[derive(clap::Args, Debug)]
pub struct ProgressArgs {
    /// How to show progress on stderr: `auto` (a bar with the stage, its percentage and
    /// the time left on a terminal; one line per stage otherwise), `plain`, `none`.
    #[arg(long, value_enum, default_value_t = Mode::Auto)]
    pub progress: Mode,
}

enum Draw {
    /// A bar on the terminal, made when the first stage starts.
    Bar,
    Plain,
    Off,
}

/// What the display knows of the run so far.
struct State {
    /// The job's name, shown before each stage (`simulate`, `simulate baseline`).
    job: String,
    /// Most units of the current stage reported done (reports arrive out of order from
    /// worker threads; the bar never goes back).
    done: u64,
    bar: Option<indicatif::ProgressBar>,
}

/// The terminal's bar: spinner, job and stage, the bar, percentage and time left.
fn new_bar() -> indicatif::ProgressBar {
    let b = indicatif::ProgressBar::new(1);
    let style = indicatif::ProgressStyle::with_template("{spinner} {msg} [{bar:24}] {left}")
        .map(|s| s.with_key("left", left).progress_chars("=> "))
        .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar());
    b.set_style(style);
    b
}

/// The display of one command's progress; [`Display::progress`] is the library's sink.
pub struct Display {
    draw: Draw,
    start: Instant,
    state: Mutex<State>,
}

/// The bar's ETA: empty until some of the stage is done (a stage that reports no units
/// shows only its name and elapsed time).
fn left(s: &indicatif::ProgressState, w: &mut dyn std::fmt::Write) {
    if s.pos() > 0 && s.len().is_some_and(|l| l > 0) {
        let _ = write!(w, "{:>3.0}%, {} left", 100.0 * s.fraction(), secs(s.eta()));
    }
}

/// A duration as a person reads it: `under 1 s`, `42 s`, `3 min 05 s`.
fn secs(d: Duration) -> String {
    let s = d.as_secs();
    if s == 0 {
        "under 1 s".into()
    } else if s < 60 {
        format!("{s} s")
    } else {
        format!("{} min {:02} s", s / 60, s % 60)
    }
}

impl Display {
    /// The display `args` ask for, for the job named `job`.
    pub fn new(args: &ProgressArgs, job: &str) -> Self {
        let draw = match args.progress {
            Mode::None => Draw::Off,
            Mode::Plain => Draw::Plain,
            Mode::Auto if !std::io::stderr().is_terminal() => Draw::Plain,
            Mode::Auto => Draw::Bar,
        };
        Display {
            draw,
            start: Instant::now(),
            state: Mutex::new(State {
                job: job.to_string(),
                done: 0,
                bar: None,
            }),
        }
    }

    fn state(&self) -> std::sync::MutexGuard<'_, State> {
        self.state.lock().unwrap_or_else(|p| p.into_inner())
    }
}

impl Sink for Display {
    /// Show one event of the library's.
    fn event(&self, e: Event<'_>) {
        let mut st = self.state();
        match e {
            Event::Stage { name, index, count } => {
                st.done = 0;
                let line = format!("{}: [{index}/{count}] {name}", st.job);
                match &self.draw {
                    Draw::Bar => {
                        let first = st.bar.is_none();
                        let b = st.bar.get_or_insert_with(new_bar);
                        b.set_length(1);
                        b.set_position(0);
                        b.reset_eta();
                        b.reset_elapsed();
                        b.set_message(line);
                        if first {
                            b.enable_steady_tick(Duration::from_millis(200));
                        }
                    }
                    Draw::Plain => eprintln!(
                        "{line} (started at {:.1} s)",
                        self.start.elapsed().as_secs_f64()
                    ),
                    Draw::Off => {}
                }
            }
            Event::Advance { done, total } => {
                if done > st.done {
                    st.done = done;
                    if let Some(b) = &st.bar {
                        b.set_length(total);
                        b.set_position(done);
                    }
                }
            }
        }
    }
}

impl Display {
    /// The sink to hand the library.
    pub fn progress(&self) -> Progress<'_> {
        Progress::new(self)
    }

    /// The run is over: clear the bar, or say how long the whole run took.
    pub fn finish(&self) {
        match &self.draw {
            Draw::Bar => {
                if let Some(b) = self.state().bar.take() {
                    b.finish_and_clear();
                }
            }
            Draw::Plain => eprintln!(
                "{}: done in {:.1} s",
                self.state().job,
                self.start.elapsed().as_secs_f64()
            ),
            Draw::Off => {}
        }
    }
}

impl Drop for Display {
    /// A run that ends in an error leaves no bar behind on the terminal.
    fn drop(&mut self) {
        if let Some(b) = self.state().bar.take() {
            b.finish_and_clear();
        }
    }
}
