//! What the app state changes by: an [`Action`], made from input by `tui::input::map` (keys
//! through the key map become [`Command`]s, whose names are the ones key map files use;
//! clicks become the positions they hit) and applied by `App::update`, the only place state
//! changes in answer to the user.

macro_rules! actions {
    ($( $(#[$m:meta])* $variant:ident = $name:literal, $help:literal; )*) => {
        /// Something a key asks for (bindable in key map files).
        #[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
        pub enum Command {
            $( $(#[$m])* $variant, )*
        }

        impl Command {
            /// Every action, in help order.
            pub const ALL: &[Command] = &[$(Command::$variant),*];

            /// The name used in key map files.
            pub fn name(self) -> &'static str {
                match self { $(Command::$variant => $name,)* }
            }

            /// One line for the help overlay.
            pub fn help(self) -> &'static str {
                match self { $(Command::$variant => $help,)* }
            }

            /// The command a key map name stands for.
            pub(crate) fn from_name(s: &str) -> Option<Command> {
                match s { $($name => Some(Command::$variant),)* _ => None }
            }
        }
    };
}

actions! {
    /// Leave the viewer.
    Quit = "quit", "quit";
    /// Show or hide the key help.
    Help = "help", "show / hide this help";
    /// Go back: close help, leave search or cursor mode, return to the browser.
    Back = "back", "back: close help, cursor, zoom, then to the browser";
    /// Browser: move the selection up.
    Up = "up", "selection up / cursor up";
    /// Browser: move the selection down.
    Down = "down", "selection down / cursor down";
    /// Browser: a page up.
    PageUp = "page_up", "page up / scroll the thought up";
    /// Browser: a page down.
    PageDown = "page_down", "page down / scroll the thought down";
    /// Open the selected episode.
    Open = "open", "open the selected episode";
    /// Browser: show only episodes some run failed.
    FilterFailed = "filter_failed", "filter: failed episodes only";
    /// Browser: show only episodes some run ended by deviation.
    FilterDeviation = "filter_deviation", "filter: deviation episodes only";
    /// Browser: show only episodes whose thoughts (focused run) hold a claim mismatch.
    FilterMismatch = "filter_mismatch", "filter: episodes with claim mismatches only";
    /// Browser: cycle the scene filter.
    FilterScene = "filter_scene", "filter: cycle scene";
    /// Browser: open (or close) the dashboard of the loaded runs.
    Dashboard = "dashboard", "dashboard: per-scene SR / NE, NE histogram, outcomes";
    /// Browser: cycle the sort order.
    Sort = "sort", "cycle sort order";
    /// Browser: type a search in instructions.
    Search = "search", "search instructions";
    /// Episode: one frame back.
    StepBack = "step_back", "previous frame";
    /// Episode: one frame forward.
    StepForward = "step_forward", "next frame";
    /// Episode: first frame.
    First = "first", "first frame";
    /// Episode: last frame.
    Last = "last", "last frame";
    /// Episode: play or pause.
    PlayPause = "play_pause", "play / pause";
    /// Episode: play slower.
    Slower = "slower", "play slower";
    /// Episode: play faster.
    Faster = "faster", "play faster";
    /// Episode: next prediction that disagrees with the ground truth.
    NextDisagreement = "next_disagreement", "next disagreement with the ground truth";
    /// Episode: previous disagreement.
    PrevDisagreement = "prev_disagreement", "previous disagreement";
    /// Episode: next step whose thought holds a claim mismatch (focused run).
    NextMismatch = "next_mismatch", "next step with a claim mismatch";
    /// Episode: previous step with a claim mismatch.
    PrevMismatch = "prev_mismatch", "previous step with a claim mismatch";
    /// Episode: write the step figure (`agrivln figure`) of the current step.
    ExportFigure = "export_figure", "write this step's figure as PNG (path in status line)";
    /// Episode: next marker (label stop, predicted stop, deviation window, [STOP]).
    NextMarker = "next_marker", "next STOP / deviation / label stop";
    /// Episode: previous marker.
    PrevMarker = "prev_marker", "previous STOP / deviation / label stop";
    /// Next run: the one the thought panel, the jumps and the browser's filters and sort
    /// follow.
    NextRun = "next_run", "focus the next run (thought, jumps, filters, sort)";
    /// Show the whole instruction (panels and the browser cut it to their width).
    Instruction = "instruction", "show the full instruction";
    /// Episode: show the raw reply instead of the thought.
    ToggleRaw = "toggle_raw", "thought / raw reply";
    /// Episode: zoom the next panel (cycles, then back to all panels).
    Zoom = "zoom", "zoom a panel (cycles)";
    /// Episode: toggle the misalignment cursor on the depth matrix.
    Cursor = "cursor", "misalignment cursor on / off";
    /// Cursor: add the cursor's cell to the object mark being made, or take it out.
    MarkCell = "mark_cell", "add / remove the cell from the object mark";
    /// Cursor: name the object on the marked cells (the cursor's cell when none is) and
    /// save the mark for `agrivln misalign` (`agrivln marks`).
    MarkObject = "mark_object", "name the object on the marked cells and save";
    /// Cursor: take back the saved marks on the cursor's cell at this frame.
    Unmark = "unmark", "remove the saved marks on the cursor's cell";
    /// Cursor one matrix cell left.
    CursorLeft = "cursor_left", "cursor left";
    /// Cursor one matrix cell right.
    CursorRight = "cursor_right", "cursor right";
    /// Cursor one matrix cell up.
    CursorUp = "cursor_up", "cursor up";
    /// Cursor one matrix cell down.
    CursorDown = "cursor_down", "cursor down";
    /// Live: run the method on the open (or selected) episode.
    RunLive = "run_live", "live: run the method on this episode";
    /// Live: pause or resume the run between steps.
    PauseLive = "pause_live", "live: pause / resume";
    /// Live: stop the run (the step in flight is dropped, nothing half-written).
    StopLive = "stop_live", "live: stop";
    /// Annotation: FORWARD for the frame on screen.
    Forward = "forward", "annotate FORWARD (0.2 s)";
    /// Annotation: LEFT ROTATE.
    LeftRotate = "left_rotate", "annotate LEFT ROTATE";
    /// Annotation: RIGHT ROTATE.
    RightRotate = "right_rotate", "annotate RIGHT ROTATE";
    /// Annotation: STOP (asks for confirmation).
    Stop = "stop", "annotate STOP (then confirm)";
    /// Annotation: confirm a STOP, ending the episode.
    Confirm = "confirm", "confirm STOP";
    /// Annotation: take back the last step.
    Undo = "undo", "undo the last step";
    /// Annotation: write a note (thought) for the next action.
    Thought = "thought", "write a note for this step";
}

/// One change the user asked for, with what it needs to know of the screen already
/// resolved (a click is a row, a cell or a time, never a terminal position).
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Action {
    /// A bound key's command.
    Command(Command),
    /// A character typed into the search line or a note.
    Type(char),
    /// Backspace while typing.
    Erase,
    /// Enter while typing: keep the text.
    Submit,
    /// Esc while typing: drop the text.
    Cancel,
    /// Annotation: any key but the confirmation while a STOP waits for it.
    CancelStop,
    /// Browser: a click on a row (index into the filtered rows); a click on the selected
    /// row opens it.
    ClickRow(usize),
    /// Dashboard: a click at terminal cell `(x, y)`; on a bar it selects it, on the
    /// selected bar it filters the browser as enter does.
    ClickDashboard(u16, u16),
    /// Episode: put the cursor on matrix cell `(col, row)`.
    PlaceCursor(usize, usize),
    /// Episode: a click on an image at `(x, y)`, fractions of its width and height: the
    /// cursor goes to the nearest matrix cell.
    PickPoint(f64, f64),
    /// Episode: a click on the timeline at this time (seconds).
    Seek(f64),
    /// Episode: the mouse wheel over the matrix, rows down (negative: up).
    ScrollMatrix(i32),
    /// The terminal's new size.
    Resize(u16, u16),
    /// A key bound to nothing here but to `Command` in another context: the status line
    /// says where it works, rather than nothing happening.
    Elsewhere(Command, crate::context::Context),
}

impl From<Command> for Action {
    fn from(c: Command) -> Action {
        Action::Command(c)
    }
}
