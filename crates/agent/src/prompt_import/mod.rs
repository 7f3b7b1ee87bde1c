//! `agrivln prompts import`: the reference implementation's prompt texts, read from the
//! user's own checkout of MDE-AgriVLN by running its functions (`get_system_prompt`,
//! `get_user_prompt`, and `STL`, whose request is recorded instead of sent), and written as a
//! `--prompts` folder of literal templates (crates/agent/src/prompt_literal.rs). agrivln ships
//! none of those texts; each is checked by rendering an example both ways before it is kept.

use std::io::Read;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

use anyhow::{Context, anyhow, bail};
use serde::Deserialize;
use serde_json::Value;

use super::prompt_literal;
use agrivln_depth::matrix::DepthMatrix;

/// The extraction script, run by the user's Python.
const SCRIPT: &str = include_str!("extract.py");

/// The reference's sizes and representations that have prompts of their own.
pub(crate) const SYSTEM_KEYS: [&str; 5] = [
    "matrix_16x9",
    "matrix_32x18",
    "matrix_64x36",
    "map",
    "hybrid",
];
const USER_KEYS: [&str; 3] = ["matrix", "map", "hybrid"];

/// The most the script may print (the prompts are a few kB each): reading stops there.
const OUTPUT_LIMIT: u64 = 16 << 20;
/// How much of the end of the checkout's standard error is kept, for its last line.
const STDERR_TAIL: usize = 64 << 10;

const LIST_MARK: &str = "\"@@AGRIVLN_SUBTASK_LIST@@\"";
const MATRIX_MARK: &str = "[\n  [\"@@AGRIVLN_MATRIX_ROW@@\"],\n]";
const INSTRUCTION_MARK: &str = "@@AGRIVLN_INSTRUCTION@@";

#[derive(Debug, Deserialize)]
struct Message {
    role: String,
    content: String,
}

#[derive(Debug, Deserialize)]
struct Stl {
    messages: Vec<Message>,
    options: serde_json::Map<String, Value>,
    example_messages: Vec<Message>,
    example_instruction: String,
}

#[derive(Debug, Deserialize)]
struct Extracted {
    #[serde(default)]
    error: Option<String>,
    #[serde(default)]
    system: std::collections::BTreeMap<String, String>,
    #[serde(default)]
    user: std::collections::BTreeMap<String, String>,
    #[serde(default)]
    user_example: std::collections::BTreeMap<String, String>,
    #[serde(default)]
    stl: Option<Stl>,
    #[serde(default)]
    example_list: Vec<Value>,
    #[serde(default)]
    example_matrix: Vec<Vec<f64>>,
    #[serde(default)]
    stubbed: Vec<String>,
}

/// A template folder made from a reference checkout.
#[derive(Debug, Clone, PartialEq)]
pub struct Imported {
    /// File name → content, in the order they are written.
    pub files: Vec<(String, String)>,
    /// Modules the reference imports that were stood in for while reading its texts.
    pub stubbed: Vec<String>,
}

/// Where the `mde_agrivln` package is: `REF/mde_agrivln/` (a checkout) or `REF` itself.
fn package_parent(reference: &Path) -> anyhow::Result<PathBuf> {
    if reference.join("mde_agrivln").join("decide.py").is_file() {
        return Ok(reference.to_path_buf());
    }
    if reference.join("decide.py").is_file()
        && reference.file_name().is_some_and(|n| n == "mde_agrivln")
    {
        return Ok(reference.parent().unwrap_or(Path::new(".")).to_path_buf());
    }
    bail!(
        "{}: no mde_agrivln/decide.py here; pass the folder of your MDE-AgriVLN checkout (the one holding mde_agrivln/)",
        reference.display()
    )
}

/// The checkout's Python, started as the leader of a process group of its own so that
/// whatever it starts (a server, a helper that inherits its output) is ended with it: on
/// every return from [`run_script`], early or not, the whole group is killed.
struct Group {
    child: Child,
    pgid: rustix::process::Pid,
}

impl Group {
    fn kill(&mut self) {
        let _ = rustix::process::kill_process_group(self.pgid, rustix::process::Signal::Kill);
        let _ = self.child.kill();
    }
}

impl Drop for Group {
    fn drop(&mut self) {
        self.kill();
        let _ = self.child.wait();
    }
}

/// What one of the child's streams gave.
enum Stream {
    /// Standard output, whole, or `None` when it passed [`OUTPUT_LIMIT`].
    Out(Option<Vec<u8>>),
    /// The last [`STDERR_TAIL`] bytes of standard error.
    Err(Vec<u8>),
}

/// Reads standard output up to [`OUTPUT_LIMIT`] and no further: past it the child is killed
/// rather than drained, so neither memory nor time is spent on output that is refused anyway.
fn read_out(r: impl Read) -> Stream {
    let mut kept = Vec::new();
    match r.take(OUTPUT_LIMIT + 1).read_to_end(&mut kept) {
        Ok(_) if kept.len() as u64 > OUTPUT_LIMIT => Stream::Out(None),
        _ => Stream::Out(Some(kept)),
    }
}

/// Reads standard error to its end (a child whose pipe is left full would block), keeping
/// only its tail.
fn read_err(mut r: impl Read) -> Stream {
    let mut tail = Vec::new();
    let mut buf = [0u8; 16 << 10];
    while let Ok(n) = r.read(&mut buf) {
        if n == 0 {
            break;
        }
        tail.extend_from_slice(&buf[..n]);
        if tail.len() > 2 * STDERR_TAIL {
            tail.drain(..tail.len() - STDERR_TAIL);
        }
    }
    Stream::Err(tail)
}

/// The last non-blank line of the checkout's standard error, its control characters made
/// visible (it is the checkout's text, shown on the user's terminal).
fn last_line(err: &[u8]) -> Option<String> {
    String::from_utf8_lossy(err)
        .lines()
        .rev()
        .map(str::trim)
        .find(|l| !l.is_empty())
        .map(|l| agrivln_core::text::visible(l).into_owned())
}

/// Runs the script with `python` and returns what it printed.
fn run_script(python: &Path, parent: &Path, limit: Duration) -> anyhow::Result<Extracted> {
    use std::os::unix::process::CommandExt;
    let work = tempfile::tempdir().context("cannot create a temporary folder")?;
    let script = work.path().join("agrivln_extract.py");
    std::fs::write(&script, SCRIPT).context("cannot write the extraction script")?;
    let child = Command::new(python)
        .arg(&script)
        .arg(parent)
        .arg(work.path())
        .env("PYTHONDONTWRITEBYTECODE", "1")
        // A checkout that asks for input gets end-of-file at once instead of waiting for a
        // terminal it would share with agrivln.
        .stdin(Stdio::null())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .process_group(0)
        .spawn()
        .map_err(|e| match e.kind() {
            std::io::ErrorKind::NotFound => anyhow!(
                "{} not found: prompts import runs the reference's own Python code to read its prompts; install Python 3 or pass --python PATH",
                python.display()
            ),
            _ => anyhow!("cannot start {}: {e}", python.display()),
        })?;
    let pgid = rustix::process::Pid::from_child(&child);
    let mut group = Group { child, pgid };
    let (tx, rx) = std::sync::mpsc::channel();
    if let Some(out) = group.child.stdout.take() {
        let tx = tx.clone();
        std::thread::spawn(move || tx.send(read_out(out)));
    }
    if let Some(err) = group.child.stderr.take() {
        std::thread::spawn(move || tx.send(read_err(err)));
    }
    let deadline = Instant::now() + limit;
    let (mut out, mut err, mut status) = (None, None, None);
    let (status, out, err) = loop {
        while let Ok(s) = rx.try_recv() {
            match s {
                Stream::Out(None) => bail!(
                    "{}: the checkout's code printed more than {} MiB on standard output while its prompts were read, so it was stopped; remove the printing",
                    parent.display(),
                    OUTPUT_LIMIT >> 20
                ),
                Stream::Out(Some(o)) => out = Some(o),
                Stream::Err(e) => err = Some(e),
            }
        }
        if status.is_none()
            && let Some(s) = group.child.try_wait()?
        {
            status = Some(s);
            // Its helpers, if any, would hold the pipes open and keep the reads waiting.
            group.kill();
        }
        if let (Some(s), Some(_), Some(_)) = (status, &out, &err) {
            break (
                s,
                out.take().unwrap_or_default(),
                err.take().unwrap_or_default(),
            );
        }
        if Instant::now() >= deadline {
            bail!(
                "{}: the checkout's code was still running after {} s, so it and every process it started were stopped; it may be waiting for something (a server, a lock, a download): fix that, or pass a larger --time-limit if it is only slow",
                parent.display(),
                limit.as_secs_f64()
            );
        }
        std::thread::sleep(Duration::from_millis(20));
    };
    let failed = |why: &str| match last_line(&err) {
        Some(line) => anyhow!(
            "{} failed on {} ({why}): {line}",
            python.display(),
            parent.display()
        ),
        None => anyhow!(
            "{} failed on {} ({why}) and printed nothing on standard error",
            python.display(),
            parent.display()
        ),
    };
    if !status.success() {
        return Err(failed(&status.to_string()));
    }
    serde_json::from_slice(&out).map_err(|e| {
        // A traceback says more than "not the prompts": the checkout's code broke.
        if String::from_utf8_lossy(&err).contains("Traceback (most recent call last)") {
            failed("a Python traceback")
        } else {
            anyhow!(
                "{} printed something other than the prompts ({e}); is {} an MDE-AgriVLN checkout?",
                python.display(),
                parent.display()
            )
        }
    })
}

/// Replaces the one occurrence of `mark` in `text` by `placeholder`.
fn replace_once(text: &str, mark: &str, placeholder: &str, what: &str) -> anyhow::Result<String> {
    match text.matches(mark).count() {
        1 => Ok(text.replacen(mark, placeholder, 1)),
        0 => bail!("{what} does not print it the way agrivln can fill in (expected {mark:?})"),
        n => bail!("{what} prints it {n} times; agrivln fills one place"),
    }
}

/// How the checkout's code is run.
#[derive(Debug, Clone)]
pub struct Runner<'a> {
    /// The Python that runs it.
    pub python: &'a Path,
    /// How long it may take, every process it starts included.
    pub time_limit: Duration,
}

/// Reads the prompts of the checkout at `reference`. `announce` is given the sentence that
/// tells the user whose code is about to run, once the folder is known to be a checkout.
pub fn import(
    reference: &Path,
    runner: &Runner,
    announce: impl FnOnce(&str),
) -> anyhow::Result<Imported> {
    let parent = package_parent(reference)?;
    announce(&format!(
        "agrivln: running {}'s own Python code ({}, importing mde_agrivln.decide and mde_agrivln.STL and calling their functions) to read its prompts; it runs with your permissions, for at most {} s",
        reference.display(),
        runner.python.display(),
        runner.time_limit.as_secs_f64()
    ));
    let x = run_script(runner.python, &parent, runner.time_limit)?;
    if let Some(e) = x.error {
        bail!(
            "{}: {}",
            reference.display(),
            agrivln_core::text::visible(&e)
        );
    }
    let mut files = Vec::new();
    for key in SYSTEM_KEYS {
        let text = x
            .system
            .get(key)
            .ok_or_else(|| anyhow!("{}: no system prompt for {key}", reference.display()))?;
        files.push((format!("system_{key}.txt"), text.clone()));
    }
    let example_matrix = DepthMatrix {
        values: x.example_matrix.clone(),
    }
    .to_prompt_text();
    for rep in USER_KEYS {
        let what = format!("{}: get_user_prompt(…, \"{rep}\")", reference.display());
        let marked = x.user.get(rep).ok_or_else(|| anyhow!("{what}: missing"))?;
        let mut t = replace_once(
            marked,
            LIST_MARK,
            "{subtask_list}",
            &format!("{what}: the subtask list"),
        )?;
        if rep != "map" {
            t = replace_once(
                &t,
                MATRIX_MARK,
                "{matrix}",
                &format!("{what}: the depth matrix"),
            )?;
        }
        let ours = prompt_literal::user(
            &t,
            &x.example_list,
            (rep != "map").then_some(example_matrix.as_str()),
        );
        if x.user_example.get(rep) != Some(&ours) {
            bail!(
                "{what}: a template cannot reproduce its text exactly (the list or the matrix is printed in another way)"
            );
        }
        files.push((format!("user_{rep}.txt"), t));
    }
    let stl = x
        .stl
        .ok_or_else(|| anyhow!("{}: STL() sent no request", reference.display()))?;
    let (system, user) = match stl.messages.as_slice() {
        [s, u] if s.role == "system" && u.role == "user" => (s, u),
        _ => bail!(
            "{}: STL() does not send one system and one user message; agrivln cannot reproduce its request",
            reference.display()
        ),
    };
    let user_t = replace_once(
        &user.content,
        INSTRUCTION_MARK,
        "{instruction}",
        &format!(
            "{}: STL()'s user message, the instruction",
            reference.display()
        ),
    )?;
    let example = prompt_literal::fill(&user_t, &[("instruction", &stl.example_instruction)]);
    if stl.example_messages.get(1).map(|m| &m.content) != Some(&example)
        || stl.example_messages.first().map(|m| &m.content) != Some(&system.content)
    {
        bail!(
            "{}: STL()'s prompts change with the instruction in a way a template cannot reproduce",
            reference.display()
        );
    }
    if !stl.options.is_empty() {
        bail!(
            "{}: STL() passes options to ollama.chat ({}); agrivln imports only requests that send none",
            reference.display(),
            stl.options.keys().cloned().collect::<Vec<_>>().join(", ")
        );
    }
    files.push(("stl_system.txt".into(), system.content.clone()));
    files.push(("stl_user.txt".into(), user_t));
    Ok(Imported {
        files,
        stubbed: x.stubbed,
    })
}

/// Writes the folder (each file atomically), refusing to overwrite other files without
/// `force`.
pub fn write(imported: &Imported, out: &Path, force: bool) -> anyhow::Result<()> {
    if !force {
        let clash: Vec<&str> = imported
            .files
            .iter()
            .map(|(n, _)| n.as_str())
            .filter(|n| out.join(n).exists())
            .collect();
        if !clash.is_empty() {
            bail!(
                "{}: already holds {}; pass --force to replace them",
                out.display(),
                clash.join(", ")
            );
        }
    }
    // All or nothing: a half-written set would make a later run mix the reference's prompts
    // with built-in ones (a missing template falls back to its built-in text).
    let mut staged = Vec::with_capacity(imported.files.len());
    for (name, text) in &imported.files {
        match agrivln_core::fsio::stage(&out.join(name), text.as_bytes()) {
            Ok(s) => staged.push(s),
            Err(e) => bail!("{e}; nothing was written to {}", out.display()),
        }
    }
    for (i, s) in staged.into_iter().enumerate() {
        s.commit().map_err(|e| {
            anyhow!(
                "{e}; {i} of {} templates were written before it: import again",
                imported.files.len()
            )
        })?;
    }
    Ok(())
}
