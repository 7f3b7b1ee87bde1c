//! `agrivln view` (also plain `agrivln`): the episode inspector.

use std::io::IsTerminal;
use std::path::PathBuf;
use std::process::ExitCode;

use anyhow::{Context as _, bail};
use ratatui_image::picker::cap_parser::QueryStdioOptions;
use ratatui_image::picker::{Picker, ProtocolType};

use crate::episode::Dataset;
use crate::tui::app::{App, AppConfig};
use crate::tui::data::{DepthSource, Episodes, RunData};
use crate::tui::images::ImageClient;
use crate::tui::keymap::KeyMap;
use crate::tui::theme::Theme;
use crate::tui::{AppEvent, event, run_loop, terminal};
use std::sync::mpsc::Sender;

/// How images reach the terminal.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum ProtocolArg {
    /// Ask the terminal (short timeout); halfblocks when it does not answer.
    Auto,
    /// DEC sixel graphics (xterm -ti vt340, foot, WezTerm, mlterm, tmux with sixel).
    Sixel,
    /// The kitty graphics protocol (kitty, Ghostty, Konsole).
    Kitty,
    /// iTerm2 inline images (iTerm2, WezTerm).
    Iterm2,
    /// Unicode half blocks: works everywhere, including tmux and plain SSH.
    Halfblocks,
}

/// The depth the viewer shows (shared by the commands that open it).
#[derive(Debug, Clone, Default, clap::Args)]
pub struct DepthSourceArgs {
    /// Depth arrays: DIR/{place}_{id}/frame_{a}'{b}.npz, or the reference cache layout
    /// DIR/{estimator}/output/{place}_{id}/… with --estimator. Without it, synthetic
    /// episodes show their exact (ground-truth) depth.
    #[arg(long = "depth", value_name = "DIR")]
    pub dir: Option<PathBuf>,
    /// The estimator whose cache under --depth to show.
    #[arg(long, value_name = "NAME")]
    pub estimator: Option<String>,
}

impl DepthSourceArgs {
    /// The depth source these arguments name (its layout found now).
    pub fn open(&self) -> anyhow::Result<DepthSource> {
        DepthSource::open(self.dir.as_deref(), self.estimator.as_deref())
    }
}

/// The terminal UI's image protocol, theme and key map (shared by every command that opens
/// the viewer).
#[derive(Debug, Clone, clap::Args)]
pub struct DisplayArgs {
    /// Image protocol.
    #[arg(long, value_enum, default_value_t = ProtocolArg::Auto)]
    pub protocol: ProtocolArg,
    /// Theme: dark, light, high-contrast, or a TOML file.
    #[arg(long, value_name = "NAME|PATH", default_value = "dark")]
    pub theme: String,
    /// Key map file (default: ~/.config/agrivln/keys.toml when present).
    #[arg(long, value_name = "PATH")]
    pub keys: Option<PathBuf>,
}

impl Default for DisplayArgs {
    fn default() -> Self {
        DisplayArgs {
            protocol: ProtocolArg::Auto,
            theme: "dark".into(),
            keys: None,
        }
    }
}

/// Arguments of `agrivln view`.
#[derive(Debug, Clone, clap::Args)]
#[command(after_help = "\
Keys: ←/→ or h/l step, space play, g/G first/last, [/] speed, n/N next/previous disagreement,
m/M next/previous STOP / deviation / label stop, c cursor, z zoom, tab next run, r raw reply,
? help, q quit. Remap them in ~/.config/agrivln/keys.toml or with --keys PATH.")]
pub struct ViewArgs {
    /// The A2A dataset (a folder of {place}_{id} episodes, or one episode folder).
    #[arg(value_name = "DATASET", default_value = "episodes")]
    pub dataset: PathBuf,
    /// A run folder to show against the labels; repeat for several.
    #[arg(long = "run", short, value_name = "RUN")]
    pub runs: Vec<PathBuf>,
    /// Where depth comes from.
    #[command(flatten)]
    pub depth: DepthSourceArgs,
    /// How the terminal UI looks and reacts.
    #[command(flatten)]
    pub display: DisplayArgs,
    /// Depth matrix columns × rows (A2A: 16x9, 32x18, 64x36; at most 640x360).
    #[arg(long, value_name = "COLSxROWS", default_value = "16x9", value_parser = parse_matrix)]
    pub matrix: (usize, usize),
    /// Open this episode instead of the browser.
    #[arg(long, value_name = "ID")]
    pub episode: Option<String>,
}

impl Default for ViewArgs {
    fn default() -> Self {
        <ViewArgs as clap::FromArgMatches>::from_arg_matches(
            &<ViewArgs as clap::Args>::augment_args(clap::Command::new("view"))
                .get_matches_from(["view"]),
        )
        .expect("defaults parse")
    }
}

fn parse_matrix(s: &str) -> Result<(usize, usize), String> {
    // A2A depth is 640×360: no more samples than pixels across or down.
    let bad = || {
        format!(
            "{s:?} is not a matrix shape: expected COLSxROWS like 16x9, columns 1 to 640 and rows 1 to 360"
        )
    };
    let (c, r) = s.split_once(['x', '×']).ok_or_else(bad)?;
    let (c, r): (usize, usize) = (
        c.trim().parse().map_err(|_| bad())?,
        r.trim().parse().map_err(|_| bad())?,
    );
    if !(1..=640).contains(&c) || !(1..=360).contains(&r) {
        return Err(bad());
    }
    Ok((c, r))
}

/// The checks that need no terminal, so that mistakes are reported before it is taken over.
pub fn check_args(a: &ViewArgs) -> anyhow::Result<()> {
    Dataset::discover(&a.dataset)?;
    a.depth.open()?;
    for r in &a.runs {
        crate::run::RunDir::open(r)?;
    }
    Theme::load(&a.display.theme)?;
    KeyMap::load(a.display.keys.as_deref())?;
    Ok(())
}

/// Loads everything and builds the app (without a terminal; tests use this too).
pub fn build(
    a: &ViewArgs,
    protocol: ProtocolType,
    images: impl FnOnce(&Theme) -> (ImageClient, ratatui_image::FontSize),
) -> anyhow::Result<App> {
    let (dataset, _) = Dataset::discover(&a.dataset)?;
    let episodes = Episodes::load(&dataset);
    if episodes.loaded.is_empty() {
        bail!(
            "no episode of {} can be opened ({} unusable); run `agrivln check {}` to see why",
            a.dataset.display(),
            episodes.broken.len(),
            a.dataset.display()
        );
    }
    let mut runs = Vec::new();
    for r in &a.runs {
        runs.push(RunData::load(r, &episodes.loaded)?);
    }
    let depth = a.depth.open()?;
    let theme = Theme::load(&a.display.theme)?;
    let keys = KeyMap::load(a.display.keys.as_deref())?;
    let (client, font) = images(&theme);
    let open = match &a.episode {
        Some(id) => Some(
            episodes
                .loaded
                .iter()
                .position(|e| e.id.to_string() == *id)
                .with_context(|| format!("episode {id} is not in {}", a.dataset.display()))?,
        ),
        None => None,
    };
    let mut app = App::new(
        AppConfig {
            root: a.dataset.clone(),
            episodes,
            runs,
            depth,
            matrix: a.matrix,
            theme,
            keys,
            protocol,
            font,
        },
        client,
    );
    if let Some(i) = open {
        app.open(i);
    }
    Ok(app)
}

/// The picker for `--protocol`: asked of the terminal for `auto` (300 ms at most, then
/// halfblocks), forced otherwise (with the font size the terminal reports, if any).
fn picker(p: ProtocolArg) -> Picker {
    if p == ProtocolArg::Halfblocks {
        return Picker::halfblocks();
    }
    let options = QueryStdioOptions {
        timeout_ms: 300,
        ..Default::default()
    };
    let mut picker =
        Picker::from_query_stdio_with_options(options).unwrap_or_else(|_| Picker::halfblocks());
    match p {
        ProtocolArg::Sixel => picker.set_protocol_type(ProtocolType::Sixel),
        ProtocolArg::Kitty => picker.set_protocol_type(ProtocolType::Kitty),
        ProtocolArg::Iterm2 => picker.set_protocol_type(ProtocolType::Iterm2),
        ProtocolArg::Auto | ProtocolArg::Halfblocks => {}
    }
    picker
}

/// Makes the image client for a theme (the worker threads draw the cursor in its colour).
pub type ImagesFor = Box<dyn FnOnce(&Theme) -> (ImageClient, ratatui_image::FontSize)>;

/// Runs the command.
pub fn run(a: ViewArgs) -> anyhow::Result<ExitCode> {
    check_args(&a)?;
    interactive("agrivln view", a.display.protocol, |protocol, images, _| {
        build(&a, protocol, images)
    })
}

/// Takes over the terminal for an app made by `make` (given the detected protocol, the
/// image client maker and the app's event channel) and runs it until the user quits; the
/// terminal is restored on every exit, panic included. A live run still going is then
/// stopped, and its writes in flight finish.
pub fn interactive(
    what: &str,
    protocol: ProtocolArg,
    make: impl FnOnce(ProtocolType, ImagesFor, Sender<AppEvent>) -> anyhow::Result<App>,
) -> anyhow::Result<ExitCode> {
    if !std::io::stdout().is_terminal() || !std::io::stdin().is_terminal() {
        bail!(
            "{what} needs an interactive terminal (stdin and stdout must be a tty); use `agrivln check` or `agrivln eval` in scripts"
        );
    }
    // The terminal must be asked before anything reads input.
    let picker = picker(protocol);
    let protocol = picker.protocol_type();
    let (tx, rx) = event::channel_pair();
    let worker_tx = tx.clone();
    let mut app = make(
        protocol,
        Box::new(move |theme: &Theme| {
            let outline = theme.cursor_rgb();
            let font = picker.font_size();
            (ImageClient::spawn(picker, outline, worker_tx), font)
        }),
        tx.clone(),
    )?;
    let (mut term, guard) = terminal::enter()?;
    event::spawn_input(tx);
    let r = run_loop(&mut term, &mut app, &rx, true);
    drop(term);
    drop(guard);
    if let Some(runner) = app.runner.take() {
        if runner.state() != crate::tui::live::LiveState::Idle {
            crate::say!("stopping the live run: letting the writes in flight finish");
        }
        runner.shutdown();
    }
    r?;
    Ok(ExitCode::SUCCESS)
}
