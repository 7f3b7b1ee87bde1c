//! `claim-corpus rank` refuses what it cannot use before it draws anything: one sentence
//! naming the argument and what to give instead, and a non-zero exit.

use std::process::Command;

fn rank(args: &[&str]) -> (bool, String) {
    let o = Command::new(env!("CARGO_BIN_EXE_claim-corpus"))
        .arg("rank")
        .args(args)
        .env(
            "AGRIVLN_CACHE",
            std::env::temp_dir().join("claim-corpus-cli-cache"),
        )
        .output()
        .unwrap();
    (
        o.status.success(),
        String::from_utf8_lossy(&o.stderr).into_owned(),
    )
}

#[test]
fn bad_arguments_get_one_sentence_and_fail() {
    let d = tempfile::tempdir().unwrap();
    let file = d.path().join("a-file");
    std::fs::write(&file, "x").unwrap();
    let full = d.path().join("full");
    std::fs::create_dir(&full).unwrap();
    std::fs::write(full.join("kept.txt"), "x").unwrap();
    let cases: [(&[&str], &str); 4] = [
        (&["--episodes", "0"], "is not in 1..=600"),
        (&["--episodes", "1000000000000"], "is not in 1..=600"),
        (
            &["--keep", file.to_str().unwrap()],
            "is not a folder; name a new or empty folder",
        ),
        (
            &["--keep", full.to_str().unwrap()],
            "is not empty; name a new or empty folder",
        ),
    ];
    for (args, says) in cases {
        let (ok, err) = rank(args);
        assert!(!ok, "{args:?} succeeded");
        assert!(err.contains(says), "{args:?}: {err}");
        assert!(!err.contains("panicked"), "{args:?}: {err}");
    }
    // Nothing was written into the folders it refused.
    assert_eq!(std::fs::read_dir(&full).unwrap().count(), 1);
    assert_eq!(std::fs::read(&file).unwrap(), b"x");
}
