//! Warnings found while work is under way (a frame whose depth holds invalid values, …):
//! printed on stderr, or, while the terminal viewer owns the screen, handed to it, since a
//! line written over the viewer's screen would garble it.

use std::sync::Mutex;

type Sink = Box<dyn Fn(String) + Send + Sync>;

static SINK: Mutex<Option<Sink>> = Mutex::new(None);

/// Reports one warning (`warning: …`).
pub fn warn(message: String) {
    let sink = SINK.lock().unwrap_or_else(|p| p.into_inner());
    match sink.as_ref() {
        Some(f) => f(message),
        None => crate::say!("{message}"),
    }
}

/// Sends warnings to `f` instead of stderr until the guard is dropped.
#[must_use = "warnings go back to stderr when the guard is dropped"]
pub fn capture(f: impl Fn(String) + Send + Sync + 'static) -> Capture {
    *SINK.lock().unwrap_or_else(|p| p.into_inner()) = Some(Box::new(f));
    Capture(())
}

/// Restores stderr as the place warnings go.
pub struct Capture(());

impl Drop for Capture {
    fn drop(&mut self) {
        *SINK.lock().unwrap_or_else(|p| p.into_inner()) = None;
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::sync::Arc;

    #[test]
    fn captured_warnings_reach_the_sink_until_the_guard_goes() {
        let got = Arc::new(Mutex::new(Vec::new()));
        {
            let g = got.clone();
            let _c = capture(move |m| g.lock().unwrap().push(m));
            warn("warning: one".into());
        }
        warn("warning: to stderr".into());
        assert_eq!(*got.lock().unwrap(), ["warning: one"]);
    }
}
