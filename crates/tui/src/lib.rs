//! `agrivln view`: the episode inspector, in layers (docs/inspector.md): a terminal event
//! becomes an [`action::Action`] in [`input`] (a pure function of the event, the [`mode`],
//! the last frame's [`layout::Geometry`] and the [`keymap`]); [`app`]'s `update` applies
//! it to the state; before each frame the app computes the [`layout`] once; [`draw`] and
//! [`panels`] draw from the state and that layout alone. Image work runs on [`images`]'
//! worker threads and live runs on [`live`]'s runtime, both answering through [`event`].

pub mod action;
pub mod annotation;
pub mod app;
pub mod claims_view;
pub mod context;
pub mod dashboard;
pub(crate) mod dashboard_layout;
pub mod data;
pub mod depth_adapter;
pub mod domain;
pub mod draw;
pub mod event;
pub(crate) mod help_text;
pub mod images;
pub mod input;
pub mod keymap;
pub mod layout;
pub mod live;
pub mod marking;
pub mod mode;
pub mod panels;
pub(crate) mod shown;
pub mod terminal;
pub mod theme;

use std::sync::mpsc::{Receiver, RecvTimeoutError};
use std::time::Instant;

use ratatui::Terminal;
use ratatui::backend::Backend;
use ratatui::layout::Rect;

pub use app::App;
pub use event::AppEvent;

/// Runs the viewer on `terminal` until the user quits or the channel closes. `sync` wraps
/// each draw in the real terminal's synchronized update. Draws only when something changed
/// and waits without a timer unless playing, so an idle viewer costs no CPU.
pub fn run_loop<B: Backend>(
    terminal: &mut Terminal<B>,
    app: &mut App,
    rx: &Receiver<AppEvent>,
    sync: bool,
) -> anyhow::Result<()>
where
    B::Error: Send + Sync + 'static,
{
    let mut last: Option<Rect> = None;
    let mut deadline: Option<Instant> = None;
    loop {
        if app.dirty {
            let size = terminal.size()?;
            let area = Rect::new(0, 0, size.width, size.height);
            if last.is_some_and(|l| l != area) {
                // A resize: resizing the viewport clears the whole screen, so no stale
                // graphics remain. (`Terminal::clear` would ask the terminal for the cursor
                // position, which the input thread would swallow.)
                terminal.autoresize()?;
            }
            app.prepare(area);
            if sync {
                terminal::begin_sync();
            }
            // Drawing reads the state and the geometry `prepare` just computed.
            terminal.draw(|f| draw::draw(f, app))?;
            if sync {
                terminal::end_sync();
            }
            app.dirty = false;
            last = Some(area);
        }
        let ev = match app.tick_timeout() {
            // A deadline, not a timeout: images arriving must not delay the next frame.
            Some(d) => {
                let due = *deadline.get_or_insert_with(|| Instant::now() + d);
                match rx.recv_timeout(due.saturating_duration_since(Instant::now())) {
                    Ok(ev) => ev,
                    Err(RecvTimeoutError::Timeout) => {
                        deadline = None;
                        AppEvent::Tick
                    }
                    Err(RecvTimeoutError::Disconnected) => return Ok(()),
                }
            }
            None => {
                deadline = None;
                match rx.recv() {
                    Ok(ev) => ev,
                    Err(_) => return Ok(()),
                }
            }
        };
        app.handle_event(ev);
        // Take whatever else is already waiting (key repeat, a burst of images) before
        // drawing once.
        while let Ok(ev) = rx.try_recv() {
            app.handle_event(ev);
            if app.quit {
                break;
            }
        }
        if app.quit {
            return Ok(());
        }
    }
}
