//! The depth cache under hostile conditions: links in it and a cache root pointed at a
//! project's folder (only the cache's own files may ever go), `cache clear` and `cache trim`
//! racing readers, a full disk, and folders or links where cache entries go.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};
use std::sync::atomic::{AtomicBool, Ordering};

use agrivln_core::episode::{Place, TimeKey};
use agrivln_synth::cache_tag::{MARKER, marker_text};
use agrivln_synth::writer::{WriteOptions, write_episode};
use agrivln_synth::{GroundTruth, SynthEpisode, SynthSpec};

use crate::common::{self, files};

/// The binary with its cache at `cache` and everything else in `home`.
fn agrivln(home: &Path, cache: &Path, args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_agrivln"))
        .args(args)
        .env("AGRIVLN_CACHE", cache)
        .env("HOME", home)
        .env("XDG_CONFIG_HOME", home.join("config"))
        .env("XDG_CACHE_HOME", home.join("xdg-cache"))
        .env_remove("AGRIVLN_CACHE_MAX")
        .output()
        .expect("run agrivln")
}

fn s(p: &Path) -> &str {
    p.to_str().unwrap()
}

fn err(o: &Output) -> String {
    common::stderr(o)
}

fn out(o: &Output) -> String {
    common::stdout(o)
}

fn assert_ok(o: &Output) {
    assert!(o.status.success(), "{:?}: {}{}", o.status, out(o), err(o));
    assert!(!err(o).contains("panicked"), "{}", err(o));
}

/// A non-zero exit that is no panic, with one line on stderr containing every `want`.
fn assert_refused(o: &Output, want: &[&str]) {
    let e = err(o);
    let code = o.status.code();
    assert!(
        code.is_some() && code != Some(0) && code != Some(101),
        "{code:?}: {e}"
    );
    assert_eq!(e.trim_end().lines().count(), 1, "one sentence: {e}");
    for w in want {
        assert!(e.contains(w), "missing {w:?} in: {e}");
    }
}

/// Marks `root` as agrivln's cache, as the cache does when it makes its root.
fn marked(root: &Path) -> PathBuf {
    std::fs::create_dir_all(root).unwrap();
    std::fs::write(root.join(MARKER), marker_text()).unwrap();
    root.to_path_buf()
}

/// A user's folder of pictures and depth: what no cache operation may remove.
fn precious(dir: &Path) -> Vec<(String, Vec<u8>)> {
    std::fs::create_dir_all(dir.join("output/farm_1")).unwrap();
    std::fs::write(dir.join("holiday.png"), b"a picture").unwrap();
    std::fs::write(dir.join("output/farm_1/frame_0'0.npz"), b"depth").unwrap();
    std::fs::write(dir.join("output/farm_1/frame_0'0.png"), b"map").unwrap();
    std::fs::write(dir.join("meta.json"), br#"{"units": "metres"}"#).unwrap();
    files(dir)
}

/// One small synthetic episode (320×180 frames) in `data`.
fn synthetic(data: &Path) -> PathBuf {
    let ep = SynthEpisode::generate(SynthSpec::derive(3, Place::Garden, 1)).unwrap();
    let dir = data.join("garden_1");
    let opts = WriteOptions {
        frame_size: (320, 180),
        ..WriteOptions::default()
    };
    write_episode(&dir, &ep, &opts, &|| {}).unwrap();
    dir
}

fn depth_run(home: &Path, cache: &Path, data: &Path, out_dir: &Path) -> Output {
    agrivln(
        home,
        cache,
        &[
            "depth",
            "run",
            s(data),
            "--estimator",
            "ground-truth",
            "--out",
            s(out_dir),
        ],
    )
}

#[test]
fn links_in_the_cache_are_never_followed() {
    let home = tempfile::tempdir().unwrap();
    let pictures = home.path().join("pictures");
    let mine = precious(&pictures);
    let project_depth = home.path().join("project-depth");
    let theirs = precious(&project_depth);
    let cache = marked(&home.path().join("cache"));
    std::os::unix::fs::symlink(&pictures, cache.join("ground-truth")).unwrap();
    std::os::unix::fs::symlink(&project_depth, cache.join("depth")).unwrap();

    let o = agrivln(home.path(), &cache, &["cache", "info"]);
    assert_ok(&o);
    assert!(
        out(&o).contains("ground-truth/: 0 B in 0 files"),
        "{}",
        out(&o)
    );
    assert!(
        out(&o).contains("ground-truth/ is a link to"),
        "{}",
        out(&o)
    );
    assert!(
        out(&o).contains("depth/: 0 B of ONNX estimates in 0 folders"),
        "{}",
        out(&o)
    );
    assert_ok(&agrivln(
        home.path(),
        &cache,
        &["cache", "trim", "--max", "0"],
    ));
    assert!(
        files(&pictures) == mine,
        "trim removed what a link points to"
    );

    let o = agrivln(home.path(), &cache, &["cache", "clear", "--all"]);
    assert_ok(&o);
    assert!(
        files(&pictures) == mine,
        "clear removed what a link points to"
    );
    assert!(files(&project_depth) == theirs);
    assert!(
        out(&o).contains("2 links (the links themselves"),
        "{}",
        out(&o)
    );
    assert!(std::fs::symlink_metadata(cache.join("ground-truth")).is_err());

    // Links further down: to a file and to a folder.
    let entry = cache.join("ground-truth/garden-low-s3-v1/garden_1");
    std::fs::create_dir_all(&entry).unwrap();
    std::os::unix::fs::symlink(
        pictures.join("output/farm_1/frame_0'0.npz"),
        entry.join("frame_0'0.npz"),
    )
    .unwrap();
    std::os::unix::fs::symlink(&pictures, entry.join("frame_0'2.npz")).unwrap();
    std::os::unix::fs::symlink(&pictures, entry.join("more")).unwrap();
    assert_ok(&agrivln(
        home.path(),
        &cache,
        &["cache", "trim", "--max", "0"],
    ));
    assert!(files(&pictures) == mine);
    let o = agrivln(home.path(), &cache, &["cache", "clear"]);
    assert_ok(&o);
    assert!(
        files(&pictures) == mine,
        "clear removed what a link points to"
    );
    assert!(!cache.join("ground-truth").exists(), "{}", out(&o));
}

#[test]
fn a_root_that_is_not_the_cache_is_refused_whole() {
    let home = tempfile::tempdir().unwrap();
    // AGRIVLN_CACHE set to a project by mistake: its own depth folder and ground truth.
    let project = home.path().join("project");
    std::fs::create_dir_all(project.join("dataset/farm_1")).unwrap();
    std::fs::write(project.join("dataset/farm_1/info.json"), b"{}").unwrap();
    precious(&project.join("depth"));
    precious(&project.join("ground-truth"));
    let before = files(&project);
    for args in [
        &["cache", "clear", "--all"][..],
        &["cache", "clear"],
        &["cache", "trim", "--max", "0"],
    ] {
        let o = agrivln(home.path(), &project, args);
        assert_refused(
            &o,
            &[
                s(&project),
                "not known to be agrivln's cache",
                MARKER,
                "--adopt",
            ],
        );
        assert!(
            files(&project) == before,
            "{args:?} removed a project's files"
        );
    }
    // Only a depth folder, but not the cache's (no model-and-hash folders in it).
    let only_depth = home.path().join("only-depth");
    precious(&only_depth.join("depth/depth_pro"));
    let before_depth = files(&only_depth);
    let o = agrivln(home.path(), &only_depth, &["cache", "clear", "--all"]);
    assert_refused(&o, &["depth_pro"]);
    assert!(files(&only_depth) == before_depth);
    let o = agrivln(home.path(), &project, &["cache", "info"]);
    assert_ok(&o);
    assert!(
        out(&o).contains("not marked as agrivln's cache"),
        "{}",
        out(&o)
    );
    assert!(!project.join(MARKER).exists(), "info marks nothing");
    // Asked for explicitly: marked, and still only the cache's own kinds of file go.
    std::fs::write(project.join("depth/notes.txt"), b"mine").unwrap();
    let o = agrivln(
        home.path(),
        &project,
        &["cache", "clear", "--all", "--adopt"],
    );
    assert_ok(&o);
    assert!(project.join(MARKER).is_file());
    assert!(project.join("dataset/farm_1/info.json").is_file());
    assert!(!project.join("depth/holiday.png").exists());
    assert_eq!(
        std::fs::read(project.join("depth/notes.txt")).unwrap(),
        b"mine"
    );
    assert!(
        out(&o).contains("left 1 file that agrivln did not write"),
        "{}",
        out(&o)
    );
}

#[test]
fn an_earlier_versions_cache_is_adopted() {
    let home = tempfile::tempdir().unwrap();
    let cache = home.path().join("cache");
    let gt = cache.join("ground-truth/garden-low-s1-v3/garden_1/frame_0'0.npz");
    let est = cache.join("depth/depth-pro-model-0123456789abcdef/garden_1/frame_0'0.npz");
    for p in [&gt, &est] {
        std::fs::create_dir_all(p.parent().unwrap()).unwrap();
        std::fs::write(p, vec![0u8; 1000]).unwrap();
    }
    let o = agrivln(home.path(), &cache, &["cache", "info"]);
    assert!(
        out(&o).contains("an earlier version's cache"),
        "{}",
        out(&o)
    );
    let o = agrivln(home.path(), &cache, &["cache", "clear", "--all"]);
    assert_ok(&o);
    assert!(err(&o).contains("marked as agrivln's cache"), "{}", err(&o));
    assert!(!gt.exists() && !est.exists());
    let tag = std::fs::read_to_string(cache.join(MARKER)).unwrap();
    assert!(
        tag.starts_with("Signature: 8a477f597d28d172789f06886806bc55"),
        "{tag}"
    );
    // A cache the command line makes is marked from the start.
    let data = home.path().join("data");
    synthetic(&data);
    let fresh = home.path().join("fresh");
    assert_ok(&depth_run(
        home.path(),
        &fresh,
        &data,
        &home.path().join("gt"),
    ));
    assert!(
        std::fs::read_to_string(fresh.join(MARKER))
            .unwrap()
            .contains("agrivln")
    );
}

#[test]
fn clear_leaves_the_files_of_writers_still_running() {
    let home = tempfile::tempdir().unwrap();
    let cache = marked(&home.path().join("cache"));
    let dir = cache.join("ground-truth/garden-low-s1-v3/garden_1");
    std::fs::create_dir_all(&dir).unwrap();
    // This test's own process is alive: its temporary file is being written.
    let tag = &agrivln_core::process::me().tag;
    let live =
        agrivln_core::fsio::temp_name_of(&dir.join("frame_0'0.npz"), std::process::id(), tag);
    let dead = agrivln_core::fsio::temp_name_of(&dir.join("frame_0'2.npz"), 4194305, tag);
    std::fs::write(&live, b"half").unwrap();
    std::fs::write(&dead, b"left").unwrap();
    std::fs::write(dir.join("frame_0'4.npz"), b"done").unwrap();
    let o = agrivln(home.path(), &cache, &["cache", "clear"]);
    assert_ok(&o);
    assert!(
        live.exists(),
        "a running writer's file was removed: {}",
        out(&o)
    );
    assert!(!dead.exists() && !dir.join("frame_0'4.npz").exists());
}

#[test]
fn clearing_and_trimming_while_depth_is_read_fail_nothing() {
    let home = tempfile::tempdir().unwrap();
    let data = home.path().join("data");
    synthetic(&data);
    let cache = home.path().join("cache");
    let reference = home.path().join("reference");
    assert_ok(&depth_run(home.path(), &cache, &data, &reference));
    let stop = AtomicBool::new(false);
    let (prunes, runs) = std::thread::scope(|sc| {
        let pruner = sc.spawn(|| {
            let mut n = 0;
            while !stop.load(Ordering::Relaxed) {
                let args: &[&str] = if n % 2 == 0 {
                    &["cache", "clear"]
                } else {
                    &["cache", "trim", "--max", "0"]
                };
                assert_ok(&agrivln(home.path(), &cache, args));
                n += 1;
            }
            n
        });
        let start = std::time::Instant::now();
        let mut runs = 0;
        let mut failed = None;
        while failed.is_none() && (runs < 3 || (start.elapsed().as_secs() < 4 && runs < 12)) {
            let o = home.path().join(format!("gt-{runs}"));
            let r = depth_run(home.path(), &cache, &data, &o);
            runs += 1;
            if !r.status.success() || err(&r).contains("warning") {
                failed = Some(format!("run {runs}: {:?}: {}", r.status, err(&r)));
            } else if files(&o.join("garden_1")) != files(&reference.join("garden_1")) {
                failed = Some(format!("run {runs} differs"));
            }
        }
        // The pruner stops before anything is asserted: the scope waits for it.
        stop.store(true, Ordering::Relaxed);
        let prunes = pruner.join().unwrap();
        assert!(failed.is_none(), "{}", failed.unwrap_or_default());
        (prunes, runs)
    });
    assert!(
        prunes >= 10,
        "only {prunes} clears and trims raced {runs} runs"
    );
}

/// Runs `depth run` with the cache on a full tmpfs (in a mount namespace of its own), or
/// `None` where mounting is not allowed.
fn depth_run_on_full_disk(home: &Path, data: &Path, out_dir: &Path) -> Option<Output> {
    let cache = home.join("full");
    std::fs::create_dir_all(&cache).unwrap();
    // One page: the marker takes it, and nothing else fits.
    let script = r#"mount -t tmpfs -o size=4k tmpfs "$CACHE" || exit 77
printf '%s' "$MARK" > "$CACHE/CACHEDIR.TAG" || exit 77
exec "$BIN" depth run "$DATA" --estimator ground-truth --out "$OUT""#;
    let o = Command::new("unshare")
        .args(["-m", "sh", "-c", script])
        .env("CACHE", &cache)
        .env("MARK", marker_text())
        .env("BIN", env!("CARGO_BIN_EXE_agrivln"))
        .env("DATA", data)
        .env("OUT", out_dir)
        .env("AGRIVLN_CACHE", &cache)
        .env("HOME", home)
        .output()
        .ok()?;
    if o.status.code() == Some(77) || (!o.status.success() && err(&o).contains("unshare")) {
        crate::common::skipped(
            "mount",
            &format!(
                "the cache's tmpfs case did not run: cannot mount here ({})",
                err(&o).trim()
            ),
        );
        return None;
    }
    Some(o)
}

fn assert_one_warning(o: &Output, names: &[&str]) {
    let e = err(o);
    let warnings: Vec<&str> = e.lines().filter(|l| l.contains("warning")).collect();
    assert_eq!(warnings.len(), 1, "one warning per process: {e}");
    for n in names {
        assert!(warnings[0].contains(n), "missing {n:?} in: {e}");
    }
}

#[test]
fn a_cache_that_cannot_be_written_costs_a_warning_not_the_result() {
    let home = tempfile::tempdir().unwrap();
    let data = home.path().join("data");
    synthetic(&data);
    let reference = home.path().join("reference");
    assert_ok(&depth_run(
        home.path(),
        &home.path().join("cache"),
        &data,
        &reference,
    ));
    let want = files(&reference.join("garden_1"));

    // A file where the cache's folder should be: every write fails, for root too.
    let blocked = home.path().join("blocked");
    std::fs::write(&blocked, b"mine").unwrap();
    let o_dir = home.path().join("gt-blocked");
    let o = depth_run(home.path(), &blocked, &data, &o_dir);
    assert_ok(&o);
    assert_one_warning(
        &o,
        &["the depth cache", s(&blocked), "going on without caching"],
    );
    assert!(files(&o_dir.join("garden_1")) == want, "the result differs");
    assert_eq!(std::fs::read(&blocked).unwrap(), b"mine");

    // A full disk.
    let o_dir = home.path().join("gt-full");
    if let Some(o) = depth_run_on_full_disk(home.path(), &data, &o_dir) {
        assert_ok(&o);
        assert_one_warning(&o, &["the depth cache", "No space left on device"]);
        assert!(files(&o_dir.join("garden_1")) == want, "the result differs");
    }
}

#[test]
fn a_folder_or_link_where_a_cache_entry_goes_is_named_for_what_it_is() {
    let home = tempfile::tempdir().unwrap();
    let data = home.path().join("data");
    let ep = synthetic(&data);
    let cache = marked(&home.path().join("cache"));
    let gt = GroundTruth::open_with_cache(&ep, &cache).unwrap();
    let key = TimeKey::ZERO;
    let entry = gt.cache_dir().join(format!("frame_{key}.npz"));
    std::fs::create_dir_all(&entry).unwrap();
    let reference = home.path().join("reference");
    assert_ok(&depth_run(
        home.path(),
        &home.path().join("other"),
        &data,
        &reference,
    ));

    let o_dir = home.path().join("gt");
    let o = depth_run(home.path(), &cache, &data, &o_dir);
    assert_ok(&o);
    assert_one_warning(
        &o,
        &[
            s(&entry),
            "is a folder",
            "cache entry",
            "agrivln cache clear",
        ],
    );
    assert!(!err(&o).contains("output path"), "{}", err(&o));
    assert!(files(&o_dir.join("garden_1")) == files(&reference.join("garden_1")));
    // What the warning says fixes it.
    assert_ok(&agrivln(home.path(), &cache, &["cache", "clear"]));
    assert!(std::fs::symlink_metadata(&entry).is_err());

    // A link to a user's file: read through, never replaced, and cleared as a link.
    let theirs = home.path().join("theirs.npz");
    std::fs::write(&theirs, b"not depth").unwrap();
    std::fs::create_dir_all(entry.parent().unwrap()).unwrap();
    std::os::unix::fs::symlink(&theirs, &entry).unwrap();
    let o = depth_run(home.path(), &cache, &data, &home.path().join("gt-link"));
    assert_ok(&o);
    assert_one_warning(
        &o,
        &[s(&entry), "is a symbolic link", "agrivln cache clear"],
    );
    assert_ok(&agrivln(home.path(), &cache, &["cache", "clear"]));
    assert_eq!(std::fs::read(&theirs).unwrap(), b"not depth");
    assert!(std::fs::symlink_metadata(&entry).is_err());
}
