//! The real terminal: raw mode, alternate screen and mouse on entry; everything undone on
//! exit, on error and on panic; draws wrapped in synchronized updates against flicker.

use std::io::{self, Stdout, Write};

use ratatui::Terminal;
use ratatui::backend::CrosstermBackend;
use ratatui::crossterm::event::{DisableMouseCapture, EnableMouseCapture};
use ratatui::crossterm::terminal::{
    BeginSynchronizedUpdate, EndSynchronizedUpdate, EnterAlternateScreen, LeaveAlternateScreen,
    disable_raw_mode, enable_raw_mode,
};
use ratatui::crossterm::{cursor, execute};

/// The terminal type the viewer draws on.
pub(crate) type Tui = Terminal<CrosstermBackend<Stdout>>;

/// Restores the terminal when dropped, so every exit path (errors included) cleans up.
pub struct Guard;

impl Drop for Guard {
    fn drop(&mut self) {
        restore();
    }
}

/// Enters the viewer's terminal mode and installs a panic hook that leaves it first.
pub fn enter() -> io::Result<(Tui, Guard)> {
    let previous = std::panic::take_hook();
    std::panic::set_hook(Box::new(move |info| {
        restore();
        previous(info);
    }));
    enable_raw_mode()?;
    let guard = Guard;
    execute!(
        io::stdout(),
        EnterAlternateScreen,
        EnableMouseCapture,
        cursor::Hide
    )?;
    let terminal = Terminal::new(CrosstermBackend::new(io::stdout()))?;
    Ok((terminal, guard))
}

/// Leaves raw mode, the alternate screen and mouse capture (safe to call twice).
pub fn restore() {
    let _ = execute!(
        io::stdout(),
        EndSynchronizedUpdate,
        DisableMouseCapture,
        LeaveAlternateScreen,
        cursor::Show
    );
    let _ = disable_raw_mode();
    let _ = io::stdout().flush();
}

/// Starts a synchronized update: the terminal shows nothing of the frame until [`end_sync`].
pub(crate) fn begin_sync() {
    let _ = execute!(io::stdout(), BeginSynchronizedUpdate);
}

/// Ends a synchronized update.
pub(crate) fn end_sync() {
    let _ = execute!(io::stdout(), EndSynchronizedUpdate);
}
