//! `agrivln prompts import`: the reference implementation's prompt texts, read from the
//! user's own checkout of MDE-AgriVLN by running its functions (`get_system_prompt`,
//! `get_user_prompt`, and `STL`, whose request is recorded instead of sent), and written as a
//! `--prompts` folder of literal templates (crates/agent/src/prompt_literal.rs). agrivln ships
//! none of those texts; each is checked by rendering an example both ways before it is kept.

use std::io::Read;
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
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

/// How long the reference's code may take to build its strings.
const TIME_LIMIT: Duration = Duration::from_secs(60);
/// The most the script may print (the prompts are a few kB each).
const OUTPUT_LIMIT: u64 = 16 << 20;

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

/// Runs the script with `python` and returns what it printed.
fn run_script(python: &Path, parent: &Path) -> anyhow::Result<Extracted> {
    let work = tempfile::tempdir().context("cannot create a temporary folder")?;
    let script = work.path().join("agrivln_extract.py");
    std::fs::write(&script, SCRIPT).context("cannot write the extraction script")?;
    let mut child = Command::new(python)
        .arg(&script)
        .arg(parent)
        .arg(work.path())
        .env("PYTHONDONTWRITEBYTECODE", "1")
        .stdin(Stdio::null())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .map_err(|e| match e.kind() {
            std::io::ErrorKind::NotFound => anyhow!(
                "{} not found: prompts import runs the reference's own Python code to read its prompts; install Python 3 or pass --python PATH",
                python.display()
            ),
            _ => anyhow!("cannot start {}: {e}", python.display()),
        })?;
    let mut stdout = child.stdout.take();
    let mut stderr = child.stderr.take();
    // Both streams are read to their end (a child whose pipe is left full would block, or
    // die of a broken pipe), keeping at most OUTPUT_LIMIT of each.
    let drain = |mut r: Box<dyn Read + Send>| {
        std::thread::spawn(move || {
            let mut kept = Vec::new();
            let mut overflow = false;
            let mut buf = [0u8; 64 * 1024];
            while let Ok(n) = r.read(&mut buf) {
                if n == 0 {
                    break;
                }
                if kept.len() as u64 + n as u64 <= OUTPUT_LIMIT {
                    kept.extend_from_slice(&buf[..n]);
                } else {
                    overflow = true;
                }
            }
            (kept, overflow)
        })
    };
    let reader = drain(Box::new(stdout.take().expect("piped")));
    let err_reader = drain(Box::new(stderr.take().expect("piped")));
    let start = Instant::now();
    let status = loop {
        if let Some(s) = child.try_wait()? {
            break s;
        }
        if start.elapsed() > TIME_LIMIT {
            let _ = child.kill();
            let _ = child.wait();
            bail!(
                "{}: reading the prompts took over {} s; the checkout's code may be waiting for something (a server, input)",
                parent.display(),
                TIME_LIMIT.as_secs()
            );
        }
        std::thread::sleep(Duration::from_millis(20));
    };
    let (out, out_overflow) = reader.join().unwrap_or_default();
    let (err, _) = err_reader.join().unwrap_or_default();
    if out_overflow {
        bail!(
            "{}: the checkout's code printed more than {} MiB on standard output while its prompts were read; remove the printing",
            parent.display(),
            OUTPUT_LIMIT >> 20
        );
    }
    if !status.success() {
        let tail: String = String::from_utf8_lossy(&err)
            .lines()
            .rev()
            .find(|l| !l.trim().is_empty())
            .unwrap_or("")
            .to_string();
        bail!(
            "{} failed on {} ({status}): {tail}",
            python.display(),
            parent.display()
        );
    }
    serde_json::from_slice(&out).map_err(|e| {
        anyhow!(
            "{} printed something other than the prompts ({e}); is {} an MDE-AgriVLN checkout?",
            python.display(),
            parent.display()
        )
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

/// Reads the prompts of the checkout at `reference` with `python`.
pub fn import(reference: &Path, python: &Path) -> anyhow::Result<Imported> {
    let parent = package_parent(reference)?;
    let x = run_script(python, &parent)?;
    if let Some(e) = x.error {
        bail!("{}: {e}", reference.display());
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
