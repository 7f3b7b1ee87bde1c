//! `agrivln view` (also plain `agrivln`): the episode inspector.

use std::io::IsTerminal;
use std::path::PathBuf;
use std::process::ExitCode;

use anyhow::{Context as _, bail};
use ratatui_image::picker::cap_parser::QueryStdioOptions;
use ratatui_image::picker::{Capability, Picker, ProtocolType};

use agrivln_core::episode::Dataset;
use agrivln_depth::MatrixSize;
use agrivln_tui::app::{App, AppConfig};
use agrivln_tui::data::{DepthSource, Episodes, RunData};
use agrivln_tui::images::{ImageClient, graphics_limit};
use agrivln_tui::keymap::KeyMap;
use agrivln_tui::theme::Theme;
use agrivln_tui::{AppEvent, event, run_loop, terminal};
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
    #[arg(long = "depth-dir", visible_alias = "depth", value_name = "DIR")]
    pub dir: Option<PathBuf>,
    /// The estimator whose cache under --depth-dir to show.
    #[arg(long, value_name = "NAME")]
    pub estimator: Option<String>,
    /// Units of --depth-dir values when its folder has no meta.json (as `agrivln run --units`):
    /// metres or relative.
    #[arg(long, value_name = "UNITS", value_parser = crate::cli::depth::parse_units)]
    pub units: Option<agrivln_depth::Units>,
}

impl DepthSourceArgs {
    /// The depth source these arguments name (its layout and units found now).
    pub fn open(&self) -> anyhow::Result<DepthSource> {
        DepthSource::open(self.dir.as_deref(), self.estimator.as_deref(), self.units)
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
    /// Where `e` writes the step's figure (default: the key map's [export] folder, else
    /// figures/ in the working folder).
    #[arg(long, value_name = "DIR")]
    pub figures: Option<PathBuf>,
}

impl Default for DisplayArgs {
    fn default() -> Self {
        DisplayArgs {
            protocol: ProtocolArg::Auto,
            theme: "dark".into(),
            keys: None,
            figures: None,
        }
    }
}

/// Arguments of `agrivln view`.
#[derive(Debug, Clone, clap::Args)]
#[command(after_help = "\
Keys: ←/→, h/l or ,/. step, space play, g/G first/last, [/] speed, n/N next/previous
disagreement, m/M next/previous STOP / deviation / label stop, tab next run (the thought,
jumps, browser filters and NE sort follow it), r raw reply, J/K scroll the thought, i the whole
instruction, c cursor (arrows or hjkl move it), z zoom, a/A next/previous step with a claim
mismatch, e write this step's figure (PNG under figures/), ? help, esc back, q quit. Browser:
f failed in the focused run, d deviation, a claim mismatches, s scene, o sort, / search, D
dashboard, enter open. Dashboard: ←/→ bar, ↑/↓ chart, enter filters the browser to the bar's
episodes, tab next run, esc or D back. Remap them in ~/.config/agrivln/keys.toml or with
--keys PATH.

Misalignment: each run's depth claims (as `agrivln misalign` finds them) are marked in the
thought and their cells on the matrix and images, coloured by verdict (consistent green,
region mismatch red, object mismatch bright red, ambiguous yellow, unresolved dim); on
synthetic episodes the cursor names the object under it. A run without run.json is read
against --depth-dir DIR.

Images: --protocol auto asks the terminal and says in the status line which protocol it chose
and why. Stock xterm gets halfblocks; for sixel start it as
  xterm -ti vt340 -xrm 'XTerm*allowWindowOps: true'
(vt340 turns sixel on, allowWindowOps lets the viewer read the cell size; without it the
device attributes still say sixel, and the cell size is taken from the window's pixel size
the pty reports, else 10×20). Sixel images are
sized to the largest graphic the terminal reports (XTSMGRAPHICS), else kept within xterm's
default maxGraphicSize of 1000×1000 pixels.")]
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
    /// Depth matrix columns × rows (A2A: 16x9, 32x18, 64x36; at most 640x360). Default: the
    /// size the first run's prompts printed (its run.json `matrix`), else 16x9.
    #[arg(long, value_name = "COLSxROWS", value_parser = parse_matrix)]
    pub matrix: Option<MatrixSize>,
    /// Open this episode instead of the browser.
    #[arg(long, value_name = "ID")]
    pub episode: Option<String>,
}

/// The sample run shipped with the repository (a depth-rule baseline over `episodes/`),
/// opened by plain `agrivln` so the first screen has predictions and thoughts.
pub const SAMPLE_RUN: &str = "sample-runs/depth-rule";

/// The matrix size the first run's prompts printed, from its run.json (`None` without one,
/// or for a run that recorded none), so the viewer shows the grid the model was sent.
fn run_matrix(runs: &[PathBuf]) -> anyhow::Result<Option<MatrixSize>> {
    let Some(first) = runs.first() else {
        return Ok(None);
    };
    let manifest = agrivln_core::run::RunManifest::load(first)?;
    agrivln_claims::source::recorded_matrix(first, manifest.as_ref())
}

impl ViewArgs {
    /// What plain `agrivln` opens: `episodes` with the sample run, on the first episode,
    /// when both are in the current folder; else `episodes` in the browser.
    pub fn first_look(display: DisplayArgs) -> ViewArgs {
        ViewArgs {
            display,
            ..ViewArgs::default()
        }
        .with_first_look()
    }

    /// `view` with nothing chosen (the default dataset, no run, no episode) starts as plain
    /// `agrivln` does: with the sample run, on the first episode. Anything chosen is kept.
    pub fn with_first_look(mut self) -> ViewArgs {
        let run = PathBuf::from(SAMPLE_RUN);
        let nothing_chosen = self.runs.is_empty()
            && self.episode.is_none()
            && self.dataset == ViewArgs::default().dataset;
        if nothing_chosen && self.dataset.is_dir() && run.is_dir() {
            self.runs.push(run);
            self.episode = Dataset::discover(&self.dataset)
                .ok()
                .and_then(|(d, _)| d.episodes.first().map(|e| e.id.to_string()));
        }
        self
    }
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

/// `--matrix` of `view` and `annotate`: any `COLSxROWS` the 640×360 depth can be sampled
/// at (the depth module's own parser, then the bound).
pub fn parse_matrix(s: &str) -> Result<MatrixSize, String> {
    // A2A depth is 640×360: no more samples than pixels across or down.
    let bad = || {
        format!(
            "{s:?} is not a matrix shape: expected COLSxROWS like 16x9, columns 1 to 640 and rows 1 to 360"
        )
    };
    let m: MatrixSize = s.parse().map_err(|_| bad())?;
    if m.cols > 640 || m.rows > 360 {
        return Err(bad());
    }
    Ok(m)
}

/// `--matrix` of `run`: one of the sizes the reference's grid gives on 640×360 depth.
pub fn parse_run_matrix(s: &str) -> Result<MatrixSize, String> {
    let m: MatrixSize = s.parse()?;
    if ![(16, 9), (32, 18), (64, 36)].contains(&(m.cols, m.rows)) {
        return Err(format!(
            "{s:?}: the runner sends 16x9, 32x18 or 64x36 (the sizes the reference's grid gives on 640×360 depth)"
        ));
    }
    Ok(m)
}

/// Everything the viewer is built from, resolved once from the command line (`view`,
/// `annotate` and `run`'s live viewer all make one): every file named is found and read
/// here, so a mistake is one sentence before the terminal is taken over.
pub struct ViewConfig {
    /// The dataset folder.
    pub dataset: PathBuf,
    /// Run folders, checked.
    pub runs: Vec<PathBuf>,
    /// Depth, its layout and units found.
    pub depth: DepthSource,
    pub theme: Theme,
    pub keys: KeyMap,
    /// `--protocol`.
    pub protocol: ProtocolArg,
    /// The matrix shape shown.
    pub matrix: MatrixSize,
    /// Open this episode instead of the browser.
    pub episode: Option<String>,
    /// `--figures`: where `e` writes.
    pub figures: Option<PathBuf>,
}

impl ViewConfig {
    /// Resolves the viewer's arguments.
    pub fn resolve(
        dataset: &std::path::Path,
        runs: &[PathBuf],
        depth: &DepthSourceArgs,
        display: &DisplayArgs,
        matrix: Option<MatrixSize>,
        episode: Option<String>,
    ) -> anyhow::Result<ViewConfig> {
        Dataset::discover(dataset)?;
        let depth = depth.open()?;
        for r in runs {
            agrivln_core::run::RunDir::open(r)?;
        }
        let matrix = match matrix {
            Some(m) => m,
            None => run_matrix(runs)?.unwrap_or(MatrixSize::DEFAULT),
        };
        Ok(ViewConfig {
            dataset: dataset.to_path_buf(),
            runs: runs.to_vec(),
            depth,
            theme: Theme::load(&display.theme)?,
            keys: KeyMap::load(display.keys.as_deref())?,
            protocol: display.protocol,
            matrix,
            episode,
            figures: display.figures.clone(),
        })
    }
}

impl ViewArgs {
    /// The configuration these arguments name.
    pub fn resolve(&self) -> anyhow::Result<ViewConfig> {
        ViewConfig::resolve(
            &self.dataset,
            &self.runs,
            &self.depth,
            &self.display,
            self.matrix,
            self.episode.clone(),
        )
    }
}

/// Loads everything and builds the app (without a terminal; tests use this too).
pub fn build(
    c: &ViewConfig,
    protocol: ProtocolType,
    images: impl FnOnce(&Theme) -> (ImageClient, ratatui_image::FontSize),
) -> anyhow::Result<App> {
    build_with_status(c, protocol, None, images)
}

/// [`build`], with a line for the status bar at start; with `scores`, the runs' verdicts
/// are made on a background thread and sent there (the browser is up at once), else now.
pub fn build_with_status(
    c: &ViewConfig,
    protocol: ProtocolType,
    status: Option<String>,
    images: impl FnOnce(&Theme) -> (ImageClient, ratatui_image::FontSize),
) -> anyhow::Result<App> {
    build_app(c, protocol, status, None, images)
}

/// Builds the app; with `scores` the runs are scored on a background thread that sends its
/// verdicts there, else before returning.
pub fn build_app(
    c: &ViewConfig,
    protocol: ProtocolType,
    status: Option<String>,
    scores: Option<Sender<AppEvent>>,
    images: impl FnOnce(&Theme) -> (ImageClient, ratatui_image::FontSize),
) -> anyhow::Result<App> {
    let (dataset, _) = Dataset::discover(&c.dataset)?;
    let episodes = Episodes::load(&dataset);
    if episodes.loaded.is_empty() {
        bail!(
            "no episode of {} can be opened ({} unusable); run `agrivln check {}` to see why",
            c.dataset.display(),
            episodes.broken.len(),
            c.dataset.display()
        );
    }
    let mut runs = Vec::new();
    for r in &c.runs {
        runs.push(match scores {
            Some(_) => RunData::open(r, &episodes.loaded)?,
            None => RunData::load(r, &episodes.loaded)?,
        });
    }
    if let Some(tx) = scores {
        let jobs = runs
            .iter()
            .enumerate()
            .map(|(i, r)| (i, r.root.clone(), r.episodes.keys().copied().collect()))
            .collect();
        let tx = std::sync::Mutex::new(tx);
        agrivln_tui::data::spawn_scorer(jobs, episodes.loaded.clone(), move |s| {
            tx.lock()
                .map(|t| t.send(AppEvent::Scored(s)).is_ok())
                .unwrap_or(false)
        });
    }
    let (client, font) = images(&c.theme);
    let open = match &c.episode {
        Some(id) => Some(
            episodes
                .loaded
                .iter()
                .position(|e| e.id.to_string() == *id)
                .with_context(|| format!("episode {id} is not in {}", c.dataset.display()))?,
        ),
        None => None,
    };
    let mut app = App::new(
        AppConfig {
            root: c.dataset.clone(),
            episodes,
            runs,
            depth: c.depth.clone(),
            matrix: (c.matrix.cols, c.matrix.rows),
            theme: c.theme.clone(),
            keys: c.keys.clone(),
            protocol,
            font,
            status,
        },
        client,
    );
    if let Some(i) = open {
        app.open(i);
    }
    // `--figures`, else the key map's `[export] folder`, else figures/ here.
    if let Some(dir) = c.figures.as_deref().or(c.keys.figures()) {
        app.write_figures_to(dir.to_path_buf());
    }
    Ok(app)
}

/// The picker for `--protocol`: asked of the terminal for `auto` (300 ms at most, then
/// halfblocks), forced otherwise (with the font size the terminal reports, if any); and,
/// for `auto`, one line saying what was chosen and why.
fn picker(p: ProtocolArg) -> (Picker, Option<String>) {
    if p == ProtocolArg::Halfblocks {
        return (Picker::halfblocks(), None);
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
    let mut note = (p == ProtocolArg::Auto)
        .then(|| protocol_note(picker.protocol_type(), picker.capabilities()));
    // The picker gives up on a terminal that answers no font-size query (xterm without
    // allowWindowOps), though its device attributes say sixel: those decide then.
    let mut asked = None;
    if p == ProtocolArg::Auto && picker.protocol_type() == ProtocolType::Halfblocks {
        let reply = ask_terminal();
        if reply.sixel {
            let (font, how) = font_from_window();
            // The one constructor that takes a font size: the query that would find it is
            // the one this terminal does not answer.
            #[allow(deprecated)]
            {
                picker = Picker::from_fontsize(font);
            }
            picker.set_protocol_type(ProtocolType::Sixel);
            note = Some(format!(
                "images: sixel: the terminal's device attributes say so; cells {}×{} px {how}",
                font.width, font.height
            ));
        }
        asked = Some(reply);
    }
    if picker.protocol_type() == ProtocolType::Sixel {
        let limit = asked.unwrap_or_else(ask_terminal).max;
        if let Some(l) = limit {
            graphics_limit::set_limit(l);
        }
        let (w, h) = graphics_limit::limit();
        let said = match limit {
            Some(_) => {
                format!("sixel images up to {w}×{h} px (the terminal's XTSMGRAPHICS answer)")
            }
            None => format!(
                "sixel images capped at {w}×{h} px (the terminal did not answer XTSMGRAPHICS; xterm's default maxGraphicSize)"
            ),
        };
        note = Some(match note {
            Some(n) => format!("{n}; {said}"),
            None => format!("images: sixel; {said}"),
        });
    }
    (picker, note)
}

/// Asks the terminal for its largest sixel and its device attributes (raw mode for the
/// moment of the question, as the picker's own query does).
fn ask_terminal() -> graphics_limit::Reply {
    if ratatui::crossterm::terminal::enable_raw_mode().is_err() {
        return graphics_limit::Reply::default();
    }
    let got = graphics_limit::query(std::time::Duration::from_millis(300));
    let _ = ratatui::crossterm::terminal::disable_raw_mode();
    got
}

/// The cell size from the terminal's pixel size as the pty reports it (xterm fills it in),
/// else xterm's usual 10×20, and how it was found.
fn font_from_window() -> (ratatui_image::FontSize, &'static str) {
    font_from(
        ratatui::crossterm::terminal::window_size()
            .ok()
            .map(|w| (w.columns, w.rows, w.width, w.height)),
    )
}

/// [`font_from_window`] from `(columns, rows, width px, height px)`.
fn font_from(size: Option<(u16, u16, u16, u16)>) -> (ratatui_image::FontSize, &'static str) {
    match size {
        Some((c, r, w, h)) if c > 0 && r > 0 && w >= c && h >= r => (
            ratatui_image::FontSize::new(w / c, h / r),
            "(from the window's pixel size)",
        ),
        _ => (
            ratatui_image::FontSize::new(10, 20),
            "(assumed: the terminal reports no pixel size)",
        ),
    }
}

/// Why `--protocol auto` chose what it chose, from the terminal's answers.
pub fn protocol_note(chosen: ProtocolType, caps: &[Capability]) -> String {
    let has = |c: &Capability| caps.contains(c);
    let cell = caps
        .iter()
        .any(|c| matches!(c, Capability::CellSize(Some(_))));
    let name = match chosen {
        ProtocolType::Halfblocks => "halfblocks",
        ProtocolType::Sixel => "sixel",
        ProtocolType::Kitty => "kitty",
        ProtocolType::Iterm2 => "iterm2",
    };
    let why = match chosen {
        ProtocolType::Halfblocks if caps.is_empty() => {
            "no graphics reported: tmux, SSH, a console?".into()
        }
        ProtocolType::Halfblocks if has(&Capability::Sixel) && !cell => {
            "sixel, but no cell size: xterm allowWindowOps".to_string()
        }
        ProtocolType::Halfblocks => "no sixel or kitty reported: xterm -ti vt340".to_string(),
        _ => "the terminal reported it".to_string(),
    };
    // One status line on an 80-column terminal.
    format!("images: {name} ({why}; --protocol)")
}

/// Makes the image client for a theme (the worker threads draw the cursor in its colour).
pub type ImagesFor = Box<dyn FnOnce(&Theme) -> (ImageClient, ratatui_image::FontSize)>;

/// Runs the command.
pub fn run(a: ViewArgs) -> anyhow::Result<ExitCode> {
    let c = a.with_first_look().resolve()?;
    interactive(
        "agrivln view",
        c.protocol,
        &crate::cli::signals::Watch::start()?,
        |protocol, status, images, events| {
            let mut app = build_app(&c, protocol, status, Some(events.clone()), images)?;
            app.start_claims(events);
            Ok(app)
        },
    )
}

/// Takes over the terminal for an app made by `make` (given the detected protocol, the
/// image client maker and the app's event channel) and runs it until the user quits; the
/// terminal is restored on every exit, panic included. A live run still going is then
/// stopped, and its writes in flight finish. SIGTERM and SIGHUP (through `watch`) close it
/// as `q` does, and the command exits with 143 or 129.
pub fn interactive(
    what: &str,
    protocol: ProtocolArg,
    watch: &crate::cli::signals::Watch,
    make: impl FnOnce(ProtocolType, Option<String>, ImagesFor, Sender<AppEvent>) -> anyhow::Result<App>,
) -> anyhow::Result<ExitCode> {
    if !std::io::stdout().is_terminal() || !std::io::stdin().is_terminal() {
        bail!(
            "{what} needs an interactive terminal (stdin and stdout must be a tty); use `agrivln check` or `agrivln eval` in scripts"
        );
    }
    // The terminal must be asked before anything reads input.
    let (picker, note) = picker(protocol);
    let protocol = picker.protocol_type();
    let (tx, rx) = event::channel_pair();
    let worker_tx = tx.clone();
    let mut app = make(
        protocol,
        note,
        Box::new(move |theme: &Theme| {
            let outline = theme.cursor_rgb();
            let font = picker.font_size();
            (
                ImageClient::spawn(picker, outline, event::work_sink(worker_tx)),
                font,
            )
        }),
        tx.clone(),
    )?;
    let (mut term, guard) = terminal::enter()?;
    watch.forward_to_viewer(tx.clone());
    event::spawn_input(tx);
    let r = run_loop(&mut term, &mut app, &rx, true);
    drop(term);
    drop(guard);
    let stopped_by = app.stopped_by();
    if let Some((signal, _)) = stopped_by {
        agrivln_core::say!("{signal}: closing {what}");
    }
    if let Some(runner) = app.take_runner() {
        let running = runner.state() != agrivln_tui::live::LiveState::Idle;
        if running {
            agrivln_core::say!(
                "stopping the live run: the step in flight is abandoned, the locks are released"
            );
        }
        runner.shutdown();
        if running && stopped_by.is_some() {
            agrivln_core::say!("interrupted: run again with --resume to continue");
        }
    }
    r?;
    Ok(stopped_by.map_or(ExitCode::SUCCESS, |(_, code)| ExitCode::from(code)))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_cell_size_comes_from_the_pixel_size_the_pty_reports() {
        let (f, how) = font_from(Some((80, 24, 800, 480)));
        assert_eq!((f.width, f.height), (10, 20));
        assert!(how.contains("pixel size"));
        let (f, _) = font_from(Some((100, 30, 700, 510)));
        assert_eq!((f.width, f.height), (7, 17));
        // No pixel size (ws_xpixel 0, as most terminals over SSH report): xterm's usual.
        for none in [None, Some((80, 24, 0, 0)), Some((0, 0, 800, 480))] {
            let (f, how) = font_from(none);
            assert_eq!((f.width, f.height), (10, 20), "{none:?}");
            assert!(how.contains("assumed"), "{none:?}");
        }
    }

    #[test]
    fn the_protocol_note_fits_a_status_line() {
        for caps in [vec![], vec![Capability::Sixel]] {
            for chosen in [ProtocolType::Halfblocks, ProtocolType::Sixel] {
                let n = protocol_note(chosen, &caps);
                assert!(n.chars().count() <= 78, "{} chars: {n}", n.chars().count());
            }
        }
    }
}
