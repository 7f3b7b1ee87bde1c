//! Input mapping: a pure function from a terminal event, the mode, the last frame's
//! geometry and the key map to the [`Action`] it asks for. Keys go through the key map
//! (text while typing); clicks are hit-tested against the rectangles the frame was drawn
//! with (`tui::layout::Geometry`), never recomputed here.

use ratatui::crossterm::event::{
    Event, KeyCode, KeyEvent, KeyEventKind, KeyModifiers, MouseButton, MouseEvent, MouseEventKind,
};

use super::action::{Action, Command};
use super::keymap::{Key, KeyMap};
use super::layout::{Geometry, Panel};
use super::mode::{Mode, Screen};

/// The action an event asks for, if any.
pub fn map(ev: &Event, mode: &Mode, geometry: &Geometry, keys: &KeyMap) -> Option<Action> {
    match ev {
        Event::Resize(w, h) => Some(Action::Resize(*w, *h)),
        Event::Key(k) if k.kind != KeyEventKind::Release => key(k, mode, keys),
        Event::Mouse(m) => mouse(m, mode, geometry),
        _ => None,
    }
}

fn key(k: &KeyEvent, mode: &Mode, keys: &KeyMap) -> Option<Action> {
    // Ctrl-C quits from anywhere, before the key map: no key map can leave the viewer with
    // no way out. What was typed is not kept; a pending STOP is not entered.
    if k.modifiers.contains(KeyModifiers::CONTROL) && k.code == KeyCode::Char('c') {
        return Some(Action::Command(Command::Quit));
    }
    if mode.typing() {
        return match k.code {
            KeyCode::Char(c) => Some(Action::Type(c)),
            KeyCode::Backspace => Some(Action::Erase),
            KeyCode::Enter => Some(Action::Submit),
            KeyCode::Esc => Some(Action::Cancel),
            _ => None,
        };
    }
    let pressed = Key::from_event(k);
    // The help scrolls with the keys that move through a list (the browser's), whatever
    // the screen under it binds them to.
    if mode.overlay() == Some(crate::mode::Overlay::Help)
        && let Some(c) =
            pressed.and_then(|key| keys.lookup(&[crate::keymap::Context::Browser], key))
        && matches!(
            c,
            Command::Up
                | Command::Down
                | Command::PageUp
                | Command::PageDown
                | Command::First
                | Command::Last
        )
    {
        return Some(Action::Command(c));
    }
    let command = pressed.and_then(|key| keys.lookup(&mode.contexts(), key));
    // A STOP ends the episode, so it must never happen by a slip: any key but the
    // confirmation takes it back, bound or not.
    if mode
        .annotation()
        .is_some_and(|a| a.session.confirming_stop())
        && command != Some(Command::Confirm)
    {
        return Some(Action::CancelStop);
    }
    match (command, pressed) {
        (Some(c), _) => Some(Action::Command(c)),
        (None, Some(key)) if mode.overlay().is_none() && mode.annotation().is_none() => {
            // Only places this viewer can reach: annotating is its own command.
            crate::keymap::Context::ALL
                .into_iter()
                .filter(|c| *c != crate::keymap::Context::Annotate)
                .find_map(|ctx| keys.lookup(&[ctx], key).map(|c| Action::Elsewhere(c, ctx)))
        }
        _ => None,
    }
}

fn mouse(m: &MouseEvent, mode: &Mode, g: &Geometry) -> Option<Action> {
    if mode.overlay() == Some(crate::mode::Overlay::Dashboard) {
        return match m.kind {
            MouseEventKind::Down(MouseButton::Left) => {
                Some(Action::ClickDashboard(m.column, m.row))
            }
            MouseEventKind::ScrollDown => Some(Action::Command(Command::StepForward)),
            MouseEventKind::ScrollUp => Some(Action::Command(Command::StepBack)),
            _ => None,
        };
    }
    if mode.overlay() == Some(crate::mode::Overlay::Help) {
        return match m.kind {
            MouseEventKind::ScrollDown => Some(Action::Command(Command::Down)),
            MouseEventKind::ScrollUp => Some(Action::Command(Command::Up)),
            _ => None,
        };
    }
    if mode.overlay().is_some() {
        return None;
    }
    let (x, y) = (m.column, m.row);
    match mode.screen() {
        // Annotators use the keys; a stray click must not change anything.
        Screen::Annotate => None,
        Screen::Browser => match m.kind {
            MouseEventKind::ScrollDown => Some(Action::Command(Command::Down)),
            MouseEventKind::ScrollUp => Some(Action::Command(Command::Up)),
            MouseEventKind::Down(MouseButton::Left) => {
                g.browser?.row_at(x, y).map(Action::ClickRow)
            }
            _ => None,
        },
        Screen::Episode => {
            let e = g.episode.as_ref()?;
            let hit = e.layout.hit(x, y).map(|(p, _)| p);
            match (m.kind, hit) {
                (MouseEventKind::ScrollDown, Some(Panel::Thought)) => {
                    Some(Action::Command(Command::PageDown))
                }
                (MouseEventKind::ScrollUp, Some(Panel::Thought)) => {
                    Some(Action::Command(Command::PageUp))
                }
                (MouseEventKind::ScrollDown, Some(Panel::Matrix))
                    if e.matrix.is_some_and(|m| m.clipped()) =>
                {
                    Some(Action::ScrollMatrix(1))
                }
                (MouseEventKind::ScrollUp, Some(Panel::Matrix))
                    if e.matrix.is_some_and(|m| m.clipped()) =>
                {
                    Some(Action::ScrollMatrix(-1))
                }
                (MouseEventKind::ScrollDown, _) => Some(Action::Command(Command::StepForward)),
                (MouseEventKind::ScrollUp, _) => Some(Action::Command(Command::StepBack)),
                (MouseEventKind::Down(MouseButton::Left), Some(Panel::Matrix)) => e
                    .matrix?
                    .cell_at(x, y)
                    .map(|(c, r)| Action::PlaceCursor(c, r)),
                (
                    MouseEventKind::Down(MouseButton::Left),
                    Some(p @ (Panel::Frame | Panel::DepthMap)),
                ) => {
                    let img = e.image(p)?;
                    if img.width == 0
                        || x < img.x
                        || y < img.y
                        || x >= img.right()
                        || y >= img.bottom()
                    {
                        return None;
                    }
                    // The centre of the clicked cell, as a fraction of the picture.
                    Some(Action::PickPoint(
                        ((x - img.x) as f64 + 0.5) / img.width as f64,
                        ((y - img.y) as f64 + 0.5) / img.height as f64,
                    ))
                }
                (MouseEventKind::Down(MouseButton::Left), Some(Panel::Timeline)) => {
                    e.timeline?.time_at(x, y).map(Action::Seek)
                }
                _ => None,
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::layout::{BrowserGeometry, LayoutInput, LayoutScreen, compute};
    use ratatui::layout::Rect;
    use ratatui_image::FontSize;

    fn press(c: char) -> Event {
        Event::Key(KeyEvent::new(KeyCode::Char(c), KeyModifiers::NONE))
    }

    fn click(x: u16, y: u16) -> Event {
        Event::Mouse(MouseEvent {
            kind: MouseEventKind::Down(MouseButton::Left),
            column: x,
            row: y,
            modifiers: KeyModifiers::NONE,
        })
    }

    #[test]
    fn keys_are_commands_or_text_by_mode() {
        let keys = KeyMap::defaults();
        let g = Geometry::default();
        let browse = Mode::Browser { typing: false };
        assert_eq!(
            map(&press('/'), &browse, &g, &keys),
            Some(Action::Command(Command::Search))
        );
        let typing = Mode::Browser { typing: true };
        assert_eq!(
            map(&press('q'), &typing, &g, &keys),
            Some(Action::Type('q'))
        );
        let ep = Mode::Episode {
            cursor: None,
            mark: None,
        };
        assert_eq!(
            map(&press('l'), &ep, &g, &keys),
            Some(Action::Command(Command::StepForward))
        );
        let cur = Mode::Episode {
            cursor: Some((1, 1)),
            mark: None,
        };
        assert_eq!(
            map(&press('l'), &cur, &g, &keys),
            Some(Action::Command(Command::CursorRight))
        );
    }

    #[test]
    fn ctrl_c_quits_whatever_the_key_map_binds_it_to() {
        let keys = KeyMap::with_overrides(
            "[global]\nquit = [\"q\"]\n[episode]\nzoom = [\"ctrl+c\"]\n[browser]\nsearch = [\"ctrl+c\"]\n",
        )
        .unwrap();
        let g = Geometry::default();
        let ctrl_c = Event::Key(KeyEvent::new(KeyCode::Char('c'), KeyModifiers::CONTROL));
        for mode in [
            Mode::Episode {
                cursor: None,
                mark: None,
            },
            Mode::Browser { typing: false },
            Mode::Browser { typing: true },
        ] {
            assert_eq!(
                map(&ctrl_c, &mode, &g, &keys),
                Some(Action::Command(Command::Quit)),
                "{mode:?}"
            );
        }
    }

    #[test]
    fn clicks_hit_what_the_geometry_drew() {
        let keys = KeyMap::defaults();
        let g = Geometry {
            browser: Some(BrowserGeometry {
                table: Rect::new(0, 1, 80, 20),
                rows: Rect::new(1, 3, 78, 17),
                top: 4,
                shown: 17,
            }),
            ..Default::default()
        };
        let b = Mode::Browser { typing: false };
        assert_eq!(map(&click(5, 3), &b, &g, &keys), Some(Action::ClickRow(4)));
        assert_eq!(map(&click(5, 2), &b, &g, &keys), None, "the column header");
        let input = LayoutInput {
            area: Rect::new(0, 0, 160, 48),
            screen: LayoutScreen::Episode { zoom: None },
            font: FontSize::new(10, 20),
            frame_px: (1280, 720),
            depth_px: (640, 360),
            matrix: (16, 9),
            matrix_scroll: (0, 0),
            cursor: None,
            span_seconds: 10.0,
            runs: 2,
        };
        let g = compute(&input);
        let e = g.episode.as_ref().unwrap();
        let m = e.matrix.unwrap();
        let ep = Mode::Episode {
            cursor: None,
            mark: None,
        };
        assert_eq!(
            map(
                &click(m.body.x + m.cell_w * 3 + 1, m.body.y + 2),
                &ep,
                &g,
                &keys
            ),
            Some(Action::PlaceCursor(3, 2))
        );
        let t = e.timeline.unwrap();
        let Some(Action::Seek(s)) = map(&click(t.body.x + t.name_w, t.body.y), &ep, &g, &keys)
        else {
            panic!("a click on the axis seeks")
        };
        assert_eq!(s, 0.0);
        let img = e.frame_img.unwrap();
        let Some(Action::PickPoint(fx, fy)) = map(&click(img.x, img.y), &ep, &g, &keys) else {
            panic!("a click on the frame picks a point")
        };
        assert!(fx < 0.1 && fy < 0.1, "{fx} {fy}");
        let ann = Mode::Overlay(
            crate::mode::Overlay::Help,
            Box::new(Mode::Episode {
                cursor: None,
                mark: None,
            }),
        );
        assert_eq!(
            map(&click(img.x, img.y), &ann, &g, &keys),
            None,
            "help is on top"
        );
    }
}
