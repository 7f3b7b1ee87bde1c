//! The largest sixel image the terminal will show. xterm drops a sixel larger than its
//! `maxGraphicSize` without a word (a blank panel); XTSMGRAPHICS (`CSI ? 2 ; 1 ; 0 S`) asks
//! for that size. The query is followed by a primary device attributes request, which every
//! terminal answers, so a terminal that ignores XTSMGRAPHICS costs one round trip, not a
//! timeout. Without an answer the cap stays at xterm's default, 1000×1000.

use std::sync::atomic::{AtomicU64, Ordering};
use std::time::Duration;

/// xterm's default `maxGraphicSize`.
pub(crate) const DEFAULT_LIMIT: (u32, u32) = (1000, 1000);

/// Sides beyond this are treated as "no practical limit" (some terminals answer with huge
/// values); the cap then is the panel itself.
const LARGEST_BELIEVED: u32 = 16_384;

static LIMIT: AtomicU64 = AtomicU64::new(pack(DEFAULT_LIMIT));

const fn pack((w, h): (u32, u32)) -> u64 {
    ((w as u64) << 32) | h as u64
}

/// The sixel size limit in force (width, height) in pixels.
pub fn limit() -> (u32, u32) {
    let v = LIMIT.load(Ordering::Relaxed);
    ((v >> 32) as u32, v as u32)
}

/// Sets the limit (from the terminal's answer).
pub fn set_limit(l: (u32, u32)) {
    LIMIT.store(pack(l), Ordering::Relaxed);
}

/// What the terminal's reply bytes say so far.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct Reply {
    /// The size XTSMGRAPHICS reported, when it succeeded.
    pub max: Option<(u32, u32)>,
    /// The device attributes answer arrived: nothing more is coming.
    pub done: bool,
    /// The device attributes list 4, sixel graphics (xterm -ti vt340 says so even when it
    /// answers no font-size query).
    pub sixel: bool,
}

/// Reads XTSMGRAPHICS (`ESC [ ? 2 ; 0 ; W ; H S`) and DA1 (`ESC [ ? … c`) answers out of
/// whatever the terminal sent; anything else (key presses typed meanwhile, other replies)
/// is skipped. A status other than 0 (error, unsupported) reports no size.
pub fn parse(bytes: &[u8]) -> Reply {
    let mut out = Reply::default();
    let mut i = 0;
    while i + 2 < bytes.len() {
        if !(bytes[i] == 0x1b && bytes[i + 1] == b'[' && bytes[i + 2] == b'?') {
            i += 1;
            continue;
        }
        let body_start = i + 3;
        let Some(len) = bytes[body_start..]
            .iter()
            .position(|b| !(b.is_ascii_digit() || *b == b';'))
        else {
            break; // the reply is not complete yet
        };
        let end = body_start + len;
        let body = &bytes[body_start..end];
        match bytes[end] {
            b'S' => {
                let f: Vec<&[u8]> = body.split(|b| *b == b';').collect();
                if let [b"2", b"0", w, h] = f.as_slice() {
                    if let (Some(w), Some(h)) = (number(w), number(h)) {
                        if w > 0 && h > 0 {
                            out.max = Some((w.min(LARGEST_BELIEVED), h.min(LARGEST_BELIEVED)));
                        }
                    }
                }
            }
            b'c' => {
                out.done = true;
                out.sixel |= body.split(|b| *b == b';').any(|a| a == b"4");
            }
            _ => {}
        }
        i = end + 1;
    }
    out
}

fn number(b: &[u8]) -> Option<u32> {
    if b.is_empty() || b.len() > 9 {
        return None;
    }
    std::str::from_utf8(b).ok()?.parse().ok()
}

/// Asks the terminal on stdin/stdout (in raw mode, which the caller has not yet left) for
/// its sixel limit and its device attributes, waiting at most `timeout`.
#[cfg(unix)]
pub fn query(timeout: Duration) -> Reply {
    use std::io::Write;
    use std::time::Instant;

    use rustix::event::{PollFd, PollFlags, poll};

    let mut out = std::io::stdout();
    if out.write_all(b"\x1b[?2;1;0S\x1b[c").is_err() || out.flush().is_err() {
        return Reply::default();
    }
    let stdin = std::io::stdin();
    let deadline = Instant::now() + timeout;
    let mut got: Vec<u8> = Vec::new();
    let mut buf = [0u8; 256];
    // Bounded: a terminal (or a user typing) cannot make this read forever or grow it
    // without limit.
    while got.len() < 4096 {
        let left = deadline.saturating_duration_since(Instant::now());
        if left.is_zero() {
            break;
        }
        let mut fds = [PollFd::new(&stdin, PollFlags::IN)];
        match poll(&mut fds, left.as_millis().min(i32::MAX as u128) as i32) {
            Ok(n) if n > 0 => {}
            _ => break,
        }
        let n = match rustix::io::read(&stdin, &mut buf) {
            Ok(n) if n > 0 => n,
            _ => break,
        };
        got.extend_from_slice(&buf[..n]);
        let r = parse(&got);
        if r.done {
            return r;
        }
    }
    parse(&got)
}

/// Not asked off Unix: the default cap holds.
#[cfg(not(unix))]
pub fn query(_timeout: Duration) -> Reply {
    Reply::default()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn reads_the_size_and_the_end() {
        let r = parse(b"\x1b[?2;0;2048;1536S\x1b[?63;1;4c");
        assert_eq!(
            r,
            Reply {
                max: Some((2048, 1536)),
                done: true,
                sixel: true,
            }
        );
        // xterm -ti vt340's attributes list sixel (4); 14 or 42 are not 4.
        assert!(parse(b"\x1b[?63;1;2;4;6;9;15;22c").sixel);
        assert!(!parse(b"\x1b[?62;14;42c").sixel);
    }

    #[test]
    fn an_error_status_or_no_answer_gives_no_size() {
        // Status 3: the terminal refuses the request; then DA1.
        assert_eq!(parse(b"\x1b[?2;3;0S\x1b[?62c").max, None);
        assert!(parse(b"\x1b[?2;3;0S\x1b[?62c").done);
        // Only DA1: a terminal without XTSMGRAPHICS.
        assert_eq!(
            parse(b"\x1b[?1;2c"),
            Reply {
                max: None,
                done: true,
                sixel: false,
            }
        );
    }

    #[test]
    fn partial_replies_and_typed_keys_are_waited_for_or_skipped() {
        assert_eq!(parse(b"\x1b[?2;0;10"), Reply::default());
        let r = parse(b"jj\x1b[A\x1b[?2;0;800;600Sq\x1b[?6");
        assert_eq!(r.max, Some((800, 600)));
        assert!(!r.done);
    }

    #[test]
    fn absurd_sizes_are_bounded_and_zero_is_refused() {
        assert_eq!(
            parse(b"\x1b[?2;0;99999999;5S").max,
            Some((LARGEST_BELIEVED, 5))
        );
        assert_eq!(parse(b"\x1b[?2;0;0;600S").max, None);
        assert_eq!(parse(b"\x1b[?2;0;1234567890123;6S").max, None);
    }
}
