//! `agrivln run` promises made in docs/run.md, through the binary against the scripted server
//! of tests/suite/support (real HTTP on 127.0.0.1): a key rejected mid-batch stops the batch;
//! `--timeout-connect`; a server that sends its headers and then stalls (vLLM loading a
//! model) against `--timeout-first-token` and `--timeout-reply`; several `--vlm` servers with
//! `--shard`; a replay run; `mde-map` and `mde-matrix` end to end with the depth they send
//! checked against `agrivln depth render` / `depth matrix`; `--early-exit` and its report.

use crate::common;
use crate::support;

use std::io::{Read, Write};
use std::net::{TcpListener, TcpStream};
use std::path::Path;
use std::process::Output;
use std::sync::Arc;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::time::{Duration, Instant};

use base64::Engine;
use serde_json::Value;
use support::vlm_server::{Answer, Fault, Server, default_answer};

fn agrivln(args: &[&str]) -> Output {
    let mut c = std::process::Command::new(env!("CARGO_BIN_EXE_agrivln"));
    common::isolate(&mut c);
    c.args(args)
        .env_remove("AGRIVLN_API_KEY")
        .env_remove("OPENAI_API_KEY")
        .output()
        .expect("run agrivln")
}

fn text(b: &[u8]) -> String {
    String::from_utf8_lossy(b).into_owned()
}

fn s(p: &Path) -> &str {
    p.to_str().unwrap()
}

fn read(p: &Path) -> Value {
    serde_json::from_slice(&std::fs::read(p).unwrap()).unwrap()
}

fn steps(p: &Path) -> usize {
    read(p).as_array().map_or(0, Vec::len)
}

#[test]
fn a_key_rejected_mid_batch_stops_the_batch() {
    for (code, body) in [
        (401, r#"{"error":{"message":"invalid api key"}}"#),
        (403, r#"{"detail":"forbidden"}"#),
    ] {
        let d = tempfile::tempdir().unwrap();
        let ds = d.path().join("ds");
        support::dataset::tiny(&ds);
        let srv = Server::start();
        // The check before the first episode passes; the key is revoked after four chats.
        let seen = Arc::new(AtomicUsize::new(0));
        let n = seen.clone();
        srv.set_default(move |r| {
            if n.fetch_add(1, Ordering::SeqCst) < 4 {
                default_answer(r)
            } else {
                Answer::fault(Fault::Status(code, body.into()))
            }
        });
        let out = d.path().join("run");
        let o = agrivln(&[
            "run",
            s(&ds),
            "--method",
            "agrivln",
            "--vlm",
            &srv.ollama("m"),
            "--out",
            s(&out),
            "--headless",
            "--retries",
            "2",
        ]);
        let err = text(&o.stderr);
        assert!(!o.status.success(), "{code}: {err}");
        assert!(
            err.contains(&format!("HTTP {code}")) && err.contains("stopped"),
            "{code}: {err}"
        );
        // Not retried (a key does not become valid), and no other episode was started.
        assert_eq!(srv.count(), 5, "{code}: {err}");
        let started = ["farm_1", "farm_2", "garden_1"]
            .iter()
            .filter(|e| out.join(e).join("predict.json").exists())
            .count();
        assert_eq!(started, 1, "{code}: {err}");
    }
}

/// A listener whose accept queue is full: the kernel drops further SYNs, so a connect
/// hangs until the client gives up.
fn black_hole() -> (
    tokio::runtime::Runtime,
    tokio::net::TcpListener,
    Vec<TcpStream>,
) {
    let rt = tokio::runtime::Builder::new_current_thread()
        .enable_all()
        .build()
        .unwrap();
    let l = rt.block_on(async {
        let s = tokio::net::TcpSocket::new_v4().unwrap();
        s.bind("127.0.0.1:0".parse().unwrap()).unwrap();
        s.listen(1).unwrap()
    });
    let addr = l.local_addr().unwrap();
    let mut held = Vec::new();
    for _ in 0..16 {
        match TcpStream::connect_timeout(&addr, Duration::from_millis(300)) {
            Ok(c) => held.push(c),
            Err(_) => return (rt, l, held),
        }
    }
    panic!("the accept queue never filled");
}

#[test]
fn timeout_connect_bounds_a_connect_that_gets_no_answer() {
    let d = tempfile::tempdir().unwrap();
    let ds = d.path().join("ds");
    support::dataset::tiny(&ds);
    let (_rt, l, _held) = black_hole();
    let url = format!("ollama://{}/m", l.local_addr().unwrap());
    for secs in [1u64, 3] {
        let t = Instant::now();
        let o = agrivln(&[
            "run",
            s(&ds),
            "--method",
            "agrivln",
            "--vlm",
            &url,
            "--out",
            s(&d.path().join(format!("run{secs}"))),
            "--headless",
            "-q",
            "--retries",
            "0",
            "--timeout-connect",
            &secs.to_string(),
        ]);
        let took = t.elapsed();
        let err = text(&o.stderr);
        assert!(!o.status.success(), "{err}");
        assert!(
            err.contains("stopped: cannot reach") && err.contains("/api/show"),
            "{err}"
        );
        assert!(
            took >= Duration::from_secs(secs) && took < Duration::from_secs(secs + 5),
            "--timeout-connect {secs}: {took:?}: {err}"
        );
    }
}

/// A server that answers the model check, then for a chat sends the status line and
/// headers of a stream and nothing more (a server still loading its model).
fn stalling_server() -> String {
    let l = TcpListener::bind("127.0.0.1:0").unwrap();
    let addr = l.local_addr().unwrap();
    std::thread::spawn(move || {
        for conn in l.incoming() {
            let Ok(mut c) = conn else { continue };
            std::thread::spawn(move || {
                let mut buf = Vec::new();
                let mut tmp = [0u8; 65536];
                loop {
                    let Some(end) = buf.windows(4).position(|w| w == b"\r\n\r\n") else {
                        match c.read(&mut tmp) {
                            Ok(0) | Err(_) => return,
                            Ok(n) => buf.extend_from_slice(&tmp[..n]),
                        }
                        continue;
                    };
                    let head = String::from_utf8_lossy(&buf[..end]).to_ascii_lowercase();
                    let len: usize = head
                        .lines()
                        .find_map(|l| l.strip_prefix("content-length:"))
                        .and_then(|v| v.trim().parse().ok())
                        .unwrap_or(0);
                    while buf.len() < end + 4 + len {
                        match c.read(&mut tmp) {
                            Ok(0) | Err(_) => return,
                            Ok(n) => buf.extend_from_slice(&tmp[..n]),
                        }
                    }
                    buf.drain(..end + 4 + len);
                    if head.starts_with("post /api/show") {
                        let body = r#"{"modelfile":"","details":{}}"#;
                        let _ = write!(
                            c,
                            "HTTP/1.1 200 OK\r\nContent-Type: application/json\r\nContent-Length: {}\r\n\r\n{body}",
                            body.len()
                        );
                        continue;
                    }
                    let _ = c.write_all(b"HTTP/1.1 200 OK\r\nContent-Type: application/x-ndjson\r\nTransfer-Encoding: chunked\r\n\r\n");
                    let _ = c.flush();
                    std::thread::sleep(Duration::from_secs(120));
                    return;
                }
            });
        }
    });
    format!("ollama://{addr}/m")
}

#[test]
fn headers_then_silence_meets_the_first_token_and_reply_timeouts() {
    let d = tempfile::tempdir().unwrap();
    let ds = d.path().join("ds");
    support::dataset::tiny(&ds);
    let url = stalling_server();
    // Subtask lists from a finished run, so the first request is a step.
    let stl = d.path().join("stl");
    std::fs::create_dir_all(stl.join("farm_1")).unwrap();
    std::fs::write(
        stl.join("farm_1/STL.json"),
        r#"[{"step": 1, "subtask": "Walk to the gate", "start_condition": "always", "end_condition": "at the gate"}]"#,
    )
    .unwrap();
    let run = |flags: &[&str], out: &str| {
        let mut a = vec![
            "run",
            s(&ds),
            "--method",
            "agrivln",
            "--vlm",
            &url,
            "--stl-from",
            s(&stl),
            "--episodes",
            "farm_1",
            "--headless",
            "-q",
            "--retries",
            "0",
        ];
        let out = d.path().join(out);
        a.extend_from_slice(&["--out", s(&out)]);
        a.extend_from_slice(flags);
        let t = Instant::now();
        let o = agrivln(&a);
        (t.elapsed(), o, out)
    };
    let (took, o, out) = run(
        &["--timeout-first-token", "1", "--timeout-reply", "60"],
        "a",
    );
    let err = text(&o.stderr);
    assert!(!o.status.success(), "{err}");
    assert!(
        took >= Duration::from_secs(1) && took < Duration::from_secs(30),
        "{took:?}: {err}"
    );
    let status = std::fs::read_to_string(out.join("farm_1/run_status.json")).unwrap_or_default();
    let said = format!("{err}{status}");
    assert!(
        said.contains("gave no first token within 1 s; raise --timeout-first-token"),
        "{said}"
    );

    let (took, o, out) = run(
        &["--timeout-first-token", "60", "--timeout-reply", "2"],
        "b",
    );
    let err = text(&o.stderr);
    assert!(!o.status.success(), "{err}");
    assert!(
        took >= Duration::from_secs(2) && took < Duration::from_secs(40),
        "{took:?}: {err}"
    );
    let status = std::fs::read_to_string(out.join("farm_1/run_status.json")).unwrap_or_default();
    let said = format!("{err}{status}");
    assert!(
        said.contains("gave no complete reply within 2 s; raise --timeout-reply"),
        "{said}"
    );
}

#[test]
fn several_servers_and_shards_share_one_run() {
    let d = tempfile::tempdir().unwrap();
    let ds = d.path().join("ds");
    support::dataset::tiny(&ds);
    let a = Server::start();
    let b = Server::start();
    let out = d.path().join("run");
    let shard = |k: &str| {
        agrivln(&[
            "run",
            s(&ds),
            "--method",
            "agrivln",
            "--vlm",
            &a.ollama("m"),
            "--vlm",
            &b.ollama("m"),
            "--shard",
            k,
            "--out",
            s(&out),
            "--headless",
            "-q",
        ])
    };
    let o = shard("1/2");
    assert!(o.status.success(), "{}", text(&o.stderr));
    let all = ["farm_1", "farm_2", "garden_1"];
    let done = |e: &&str| out.join(e).join("run_status.json").exists();
    let first: Vec<&str> = all.iter().copied().filter(done).collect();
    // Episode i of the sorted dataset belongs to shard i mod N + 1 (docs/run.md).
    assert_eq!(first, ["farm_1", "garden_1"], "shard 1/2 ran {first:?}");
    let before: Vec<Vec<u8>> = first
        .iter()
        .map(|e| std::fs::read(out.join(e).join("predict.json")).unwrap())
        .collect();
    let o = shard("2/2");
    assert!(o.status.success(), "{}", text(&o.stderr));
    for e in all {
        assert_eq!(
            read(&out.join(e).join("run_status.json"))["status"],
            "finished",
            "{e}"
        );
    }
    // Shard 2 left shard 1's episodes alone.
    for (e, bytes) in first.iter().zip(before) {
        assert_eq!(
            std::fs::read(out.join(e).join("predict.json")).unwrap(),
            bytes,
            "{e}"
        );
    }
    assert!(
        a.count() > 0 && b.count() > 0,
        "both servers served: {} and {}",
        a.count(),
        b.count()
    );
    // The merged folder evaluates as one run.
    let o = agrivln(&[
        "eval",
        "-d",
        s(&ds),
        "-r",
        s(&out),
        "-f",
        "json",
        "--ci",
        "none",
    ]);
    assert!(o.status.success(), "{}", text(&o.stderr));
    let v: Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(v["runs"][0]["aggregates"]["all"]["episodes"], 3);
    assert_eq!(v["runs"][0]["aggregates"]["all"]["missing"], 0);
}

#[test]
fn a_replay_run_repeats_the_predictions_and_scores_the_same() {
    let d = tempfile::tempdir().unwrap();
    let ds = d.path().join("ds");
    support::dataset::tiny(&ds);
    let first = d.path().join("random");
    let o = agrivln(&[
        "run",
        s(&ds),
        "--method",
        "random",
        "--seed",
        "3",
        "--out",
        s(&first),
        "--headless",
        "-q",
    ]);
    assert!(o.status.success(), "{}", text(&o.stderr));
    let again = d.path().join("replay");
    let o = agrivln(&[
        "run",
        s(&ds),
        "--method",
        "replay",
        "--replay",
        s(&first),
        "--out",
        s(&again),
        "--headless",
        "-q",
    ]);
    assert!(o.status.success(), "{}", text(&o.stderr));
    let acts = |run: &Path, e: &str| -> Vec<(Value, Value)> {
        read(&run.join(e).join("predict.json"))
            .as_array()
            .unwrap()
            .iter()
            .map(|p| (p["time"].clone(), p["action"].clone()))
            .collect()
    };
    for e in ["farm_1", "farm_2", "garden_1"] {
        assert_eq!(acts(&first, e), acts(&again, e), "{e}");
        assert_eq!(
            read(&again.join(e).join("run_status.json"))["status"],
            "finished"
        );
    }
    let score = |run: &Path| -> Value {
        let o = agrivln(&[
            "eval",
            "-d",
            s(&ds),
            "-r",
            s(run),
            "-f",
            "json",
            "--ci",
            "none",
        ]);
        assert!(o.status.success(), "{}", text(&o.stderr));
        let v: Value = serde_json::from_slice(&o.stdout).unwrap();
        v["runs"][0]["aggregates"]["all"].clone()
    };
    assert_eq!(score(&first), score(&again));
}

/// 360×640 depth for every frame of `ds` in the flat layout, distinct values per pixel.
fn write_depth(ds: &Path, dir: &Path) {
    let (set, _) = agrivln_core::episode::Dataset::discover(ds).unwrap();
    for r in set.load_all() {
        let (ep, _) = r.unwrap();
        for (i, k) in ep.step_keys().into_iter().enumerate() {
            let d = ndarray::Array2::from_shape_fn((360, 640), |(y, x)| {
                // The slope across changes from frame to frame, so that each frame's map
                // (normalised to its own range) differs too, not only its values.
                1.0 + (y as f32) * 0.05 + (x as f32) * 0.01 * (1.0 + i as f32 * 0.5)
            });
            let p = dir.join(ep.id.to_string()).join(format!("frame_{k}.npz"));
            std::fs::create_dir_all(p.parent().unwrap()).unwrap();
            agrivln_depth::npz::write_depth(&p, &d).unwrap();
        }
    }
}

/// The images of a chat request (Ollama's `images` lists), decoded.
fn images(body: &Value) -> Vec<Vec<u8>> {
    body["messages"]
        .as_array()
        .unwrap()
        .iter()
        .flat_map(|m| m["images"].as_array().cloned().unwrap_or_default())
        .map(|i| {
            base64::engine::general_purpose::STANDARD
                .decode(i.as_str().unwrap())
                .unwrap()
        })
        .collect()
}

fn content(body: &Value) -> String {
    body["messages"]
        .as_array()
        .unwrap()
        .iter()
        .filter_map(|m| m["content"].as_str())
        .collect::<Vec<_>>()
        .join("\n")
}

#[test]
fn mde_map_and_mde_matrix_send_the_depth_of_each_frame() {
    let d = tempfile::tempdir().unwrap();
    let ds = d.path().join("ds");
    support::dataset::tiny(&ds);
    let depth = d.path().join("depth");
    write_depth(&ds, &depth);
    for method in ["mde-map", "mde-matrix"] {
        let srv = Server::start();
        let out = d.path().join(method);
        let o = run_garden_1(&ds, &depth, method, &srv.ollama("m"), &out, &[]);
        assert!(o.status.success(), "{method}: {}", text(&o.stderr));
        let manifest = read(&out.join("run.json"));
        assert_eq!(manifest["method"], method, "{manifest}");
        assert_eq!(
            read(&out.join("garden_1/run_status.json"))["status"],
            "finished"
        );
        let step_bodies = step_bodies(&srv);
        let step_reqs: Vec<&Value> = step_bodies.iter().collect();
        let n = steps(&out.join("garden_1/predict.json"));
        assert_eq!(step_reqs.len(), n, "{method}: one request per step");
        // Every step's frame and depth, as the depth commands give them (each frame's depth
        // differs, so a step sent another step's depth shows).
        let keys: Vec<String> = read(&out.join("garden_1/predict.json"))
            .as_array()
            .unwrap()
            .iter()
            .map(|p| p["time"].as_str().unwrap().to_string())
            .collect();
        for (body, k) in step_reqs.iter().zip(&keys) {
            let npz = depth.join(format!("garden_1/frame_{k}.npz"));
            let frame = std::fs::read(ds.join(format!("garden_1/frames/frame_{k}.jpg"))).unwrap();
            let imgs = images(body);
            assert_eq!(
                imgs[0], frame,
                "{method} {k}: the frame goes first, as it is"
            );
            if method == "mde-map" {
                let png = d.path().join("map.png");
                let r = agrivln(&["depth", "render", s(&npz), s(&png)]);
                assert!(r.status.success(), "{}", text(&r.stderr));
                assert_eq!(imgs.len(), 2, "frame and map");
                assert_eq!(
                    imgs[1],
                    std::fs::read(&png).unwrap(),
                    "the map of frame {k}"
                );
            } else {
                let r = agrivln(&["depth", "matrix", s(&npz)]);
                assert!(r.status.success(), "{}", text(&r.stderr));
                let matrix = text(&r.stdout);
                assert_eq!(imgs.len(), 1, "the frame only");
                assert!(
                    content(body).contains(matrix.trim_end()),
                    "the 16x9 matrix of frame {k}:\n{matrix}\nnot in\n{}",
                    content(body)
                );
            }
        }
        let o = agrivln(&["eval", "-d", s(&ds), "-r", s(&out), "--ci", "none"]);
        assert!(o.status.success(), "{}", text(&o.stderr));
    }
}

/// `run DS --method METHOD` of garden_1 on the npz depth in `depth` (metres) against the
/// model at `url`, into `out`, headless and quiet, with `extra` arguments.
fn run_garden_1(
    ds: &Path,
    depth: &Path,
    method: &str,
    url: &str,
    out: &Path,
    extra: &[&str],
) -> Output {
    let mut args = vec![
        "run",
        s(ds),
        "--method",
        method,
        "--estimator",
        "cache",
        "--depth-dir",
        s(depth),
        "--units",
        "metres",
        "--vlm",
        url,
        "--episodes",
        "garden_1",
        "--out",
        s(out),
        "--headless",
        "-q",
    ];
    args.extend_from_slice(extra);
    agrivln(&args)
}

/// The bodies of the step requests a server received, in order (the subtask-list request
/// left out).
fn step_bodies(srv: &Server) -> Vec<Value> {
    srv.requests
        .lock()
        .unwrap()
        .iter()
        .map(|r| r.body.clone())
        .filter(|b| !b.to_string().contains("<instruction>"))
        .collect()
}

/// The rows of the depth matrix in a prompt: lines that are a bracketed list of numbers.
fn prompt_matrix(content: &str) -> Vec<Vec<f64>> {
    content
        .lines()
        .map(|l| l.trim().trim_end_matches(','))
        .filter(|l| l.starts_with('[') && l.ends_with(']') && l.len() > 2)
        .filter_map(|l| {
            l[1..l.len() - 1]
                .split(',')
                .map(|v| v.trim().parse::<f64>().ok())
                .collect::<Option<Vec<f64>>>()
        })
        .collect()
}

/// Depth written at another size than 360×640 (720×1280 as Depth Pro writes at the frames'
/// size, 518×924 as a ViT at patch 14 does) reaches every step's prompt as the reference
/// reads it: the matrix sampled from the file itself (its grid: `interval = W / 16`,
/// positions `range(int(interval / 2), size, int(interval))`, values Python's `round(v, 2)`)
/// and the map drawn at the file's size, pixel for pixel what `agrivln depth render` draws.
#[test]
fn depth_at_its_own_size_reaches_every_prompt_as_the_reference_reads_it() {
    for (h, w) in [(720usize, 1280usize), (518, 924)] {
        let d = tempfile::tempdir().unwrap();
        let ds = d.path().join("ds");
        support::dataset::tiny(&ds);
        let depth = d.path().join("depth");
        // Fine detail, so that resizing first would give other values at the sampled pixels.
        let frame = |i: usize| {
            ndarray::Array2::from_shape_fn((h, w), |(y, x)| {
                2.0 + ((x * 7 + y * 13 + i * 3) % 17) as f32 * 0.37 + (y as f32) * 0.003
            })
        };
        let (set, _) = agrivln_core::episode::Dataset::discover(&ds).unwrap();
        let ep = set
            .load_all()
            .into_iter()
            .map(|r| r.unwrap().0)
            .find(|e| e.id.to_string() == "garden_1")
            .unwrap();
        let keys = ep.step_keys();
        for (i, k) in keys.iter().enumerate() {
            let p = depth.join(format!("garden_1/frame_{k}.npz"));
            std::fs::create_dir_all(p.parent().unwrap()).unwrap();
            agrivln_depth::npz::write_depth(&p, &frame(i)).unwrap();
        }
        let srv = Server::start();
        let out = d.path().join("run");
        let o = run_garden_1(&ds, &depth, "mde-hybrid", &srv.ollama("m"), &out, &[]);
        assert!(o.status.success(), "{h}×{w}: {}", text(&o.stderr));
        let step_bodies = step_bodies(&srv);
        let step_reqs: Vec<&Value> = step_bodies.iter().collect();
        assert_eq!(step_reqs.len(), steps(&out.join("garden_1/predict.json")));
        let interval = w as f64 / 16.0;
        let (first, step) = ((interval / 2.0) as usize, interval as usize);
        for (i, body) in step_reqs.iter().enumerate() {
            let f = frame(i);
            let want: Vec<Vec<f64>> = (first..h)
                .step_by(step)
                .map(|y| {
                    (first..w)
                        .step_by(step)
                        .map(|x| agrivln_core::pyfloat::round(f[(y, x)] as f64, 2))
                        .collect()
                })
                .collect();
            assert_eq!((want.len(), want[0].len()), (9, 16), "{h}×{w}");
            let got = prompt_matrix(&content(body));
            assert_eq!(got.len(), 9, "{h}×{w} step {i}: {}", content(body));
            for (r, (g, e)) in got.iter().zip(&want).enumerate() {
                assert_eq!(g.len(), 16);
                for (c, (a, b)) in g.iter().zip(e).enumerate() {
                    assert!(
                        (a - b).abs() < 1e-9,
                        "{h}×{w} step {i} ({r},{c}): sent {a}, the file gives {b}"
                    );
                }
            }
            let imgs = images(body);
            assert_eq!(imgs.len(), 2, "frame and map");
            let map = image::load_from_memory(&imgs[1]).unwrap();
            assert_eq!(
                (map.height() as usize, map.width() as usize),
                (h, w),
                "the map at the file's size"
            );
            if i == 0 || i + 1 == step_reqs.len() {
                let png = d.path().join("map.png");
                let npz = depth.join(format!("garden_1/frame_{}.npz", keys[i]));
                let r = agrivln(&["depth", "render", s(&npz), s(&png)]);
                assert!(r.status.success(), "{}", text(&r.stderr));
                let drawn = image::open(&png).unwrap().to_rgb8();
                assert!(
                    map.to_rgb8() == drawn,
                    "{h}×{w} step {i}: the map differs from `depth render`"
                );
            }
        }
    }
}

/// `--vlm-temperature none` sends the VLM no sampling options, as the reference code does,
/// over both protocols; run.json records null and eval's manifest line says whose sampling
/// it was. The default stays the paper's 1e-4.
#[test]
fn vlm_temperature_none_sends_no_sampling_options() {
    let d = tempfile::tempdir().unwrap();
    let ds = d.path().join("ds");
    support::dataset::tiny(&ds);
    let depth = d.path().join("depth");
    write_depth(&ds, &depth);
    for (api, flag) in [
        ("ollama", Some("none")),
        ("openai", Some("none")),
        ("ollama", None),
        ("openai", Some("0.3")),
    ] {
        let srv = Server::start();
        let url = if api == "ollama" {
            srv.ollama("m")
        } else {
            srv.openai("m")
        };
        let out = d
            .path()
            .join(format!("{api}-{}", flag.unwrap_or("default")));
        let extra: Vec<&str> = flag.map_or(Vec::new(), |f| vec!["--vlm-temperature", f]);
        let o = run_garden_1(&ds, &depth, "mde-matrix", &url, &out, &extra);
        assert!(o.status.success(), "{api} {flag:?}: {}", text(&o.stderr));
        let steps = step_bodies(&srv);
        assert!(!steps.is_empty());
        let want = match flag {
            Some("none") => None,
            Some(t) => Some(t.parse::<f64>().unwrap()),
            None => Some(1e-4),
        };
        for b in &steps {
            let sent = if api == "ollama" {
                b.get("options").map(|o| o["temperature"].as_f64())
            } else {
                Some(b.get("temperature").and_then(Value::as_f64))
            };
            match want {
                None => assert!(
                    b.get("options").is_none() && b.get("temperature").is_none(),
                    "{api}: {b}"
                ),
                Some(t) => assert_eq!(sent, Some(Some(t)), "{api}: {b}"),
            }
        }
        let manifest = read(&out.join("run.json"));
        assert_eq!(manifest["temperature"].as_f64(), want, "{manifest}");
        let e = agrivln(&["eval", "-d", s(&ds), "-r", s(&out), "--ci", "none"]);
        let said = text(&e.stdout) + &text(&e.stderr);
        if want.is_none() {
            assert!(said.contains("the VLM server's own sampling"), "{said}");
        }
    }
}

/// The LLM's subtask list is kept as written (key order, a missing key, a step written
/// `"1"`): STL.json and the prompt's list carry it unchanged, and, as in the reference, whose
/// state update compares steps with numbers, the string step never changes state although
/// the model says it does; the run warns why.
#[test]
fn the_subtask_list_is_kept_as_the_llm_wrote_it() {
    let d = tempfile::tempdir().unwrap();
    let ds = d.path().join("ds");
    support::dataset::tiny(&ds);
    let depth = d.path().join("depth");
    write_depth(&ds, &depth);
    let srv = Server::start();
    let list = r#"[{"subtask": "Walk to the gate", "step": "1", "end_condition": "at the gate"}, {"step": 2, "subtask": "Stop", "start_condition": "at the gate", "end_condition": "stopped"}]"#;
    let reply = format!("<subtask_list>\n{list}\n</subtask_list>");
    srv.set_default(move |r| {
        if r.text().contains("<instruction>") {
            Answer::ok(&reply)
        } else {
            Answer::ok(support::vlm_server::FORWARD)
        }
    });
    let out = d.path().join("run");
    let o = run_garden_1(&ds, &depth, "mde-matrix", &srv.ollama("m"), &out, &[]);
    assert!(o.status.success(), "{}", text(&o.stderr));
    let stderr = text(&o.stderr);
    assert!(
        stderr.contains("garden_1: the subtask list's steps \"1\" are not numbers"),
        "{stderr}"
    );
    let stl: Value = read(&out.join("garden_1/STL.json"));
    let want: Value = serde_json::from_str(list).unwrap();
    assert_eq!(stl, want);
    let keys: Vec<&String> = stl[0].as_object().unwrap().keys().collect();
    assert_eq!(
        keys,
        ["subtask", "step", "end_condition"],
        "the LLM's order, nothing added"
    );
    // The prompt shows the same object, with its state last.
    let reqs = srv.requests.lock().unwrap().clone();
    let first = reqs
        .iter()
        .map(|r| content(&r.body))
        .find(|c| !c.contains("<instruction>"))
        .unwrap();
    let at = first.find("\"subtask\": \"Walk to the gate\"").unwrap();
    let obj = &first[at..first[at..].find('}').unwrap() + at];
    assert!(
        obj.contains("\"step\": \"1\"") && !obj.contains("start_condition"),
        "{obj}"
    );
    // Every state sentence says NO.1 changes from pending to doing; none applies.
    let log = read(&out.join("garden_1/log.json"));
    for entry in log.as_array().unwrap() {
        assert_eq!(entry["subtask_list"][0]["state"], "pending", "{log}");
        assert_eq!(entry["subtask_list"][0]["step"], "1", "{log}");
    }
}

#[test]
fn early_exit_from_the_cli_stops_at_the_verdict_and_reports_the_calls_saved() {
    let d = tempfile::tempdir().unwrap();
    let ds = d.path().join("ds");
    support::dataset::tiny(&ds);
    // One episode at a time (the default concurrency): the model says STOP at its
    // eleventh step (2.0 s, where the reference's scan starts) and FORWARD otherwise, so the
    // verdict (valid_stop at 2.0 s) is known after 11 of each episode's steps.
    let srv = Server::start();
    let step = Arc::new(AtomicUsize::new(0));
    let at = step.clone();
    srv.set_default(move |r| {
        let mut a = default_answer(r);
        if r.text().contains("<instruction>") {
            at.store(0, Ordering::SeqCst);
        } else if at.fetch_add(1, Ordering::SeqCst) == 10 {
            a.reply = "<thought> Here. </thought>\n<action> [STOP] </action>\n<state> Subtask NO.1 keeps state of doing. </state>".into();
        }
        a
    });
    let url = srv.ollama("m");
    let run = |out: &Path, early: bool| {
        let mut a = vec![
            "run",
            s(&ds),
            "--method",
            "agrivln",
            "--vlm",
            &url,
            "--out",
            s(out),
            "--headless",
        ];
        if early {
            a.push("--early-exit");
        }
        agrivln(&a)
    };
    let full = d.path().join("full");
    let o = run(&full, false);
    assert!(o.status.success(), "{}", text(&o.stderr));
    let served_full = srv.count();
    let early = d.path().join("early");
    let o = run(&early, true);
    assert!(o.status.success(), "{}", text(&o.stderr));
    let served_early = srv.count() - served_full;
    let mut saved = 0;
    for e in ["farm_1", "farm_2", "garden_1"] {
        let st = read(&early.join(e).join("run_status.json"));
        assert_eq!(st["status"], "early_exit", "{e}: {st}");
        let (n_full, n_early) = (
            steps(&full.join(e).join("predict.json")),
            steps(&early.join(e).join("predict.json")),
        );
        // Up to and including the 2.0 s step (11 steps), nothing after.
        assert_eq!(n_early, 11, "{e}");
        assert!(n_full > n_early, "{e}");
        saved += n_full - n_early;
    }
    assert_eq!(served_full - served_early, saved, "calls not made");
    let said = format!("{}{}", text(&o.stdout), text(&o.stderr));
    assert!(
        said.contains(&format!("early exit saved up to {saved} model calls")),
        "{saved}: {said}"
    );
    // The same verdicts as the full run.
    let score = |run: &Path| -> Value {
        let o = agrivln(&[
            "eval",
            "-d",
            s(&ds),
            "-r",
            s(run),
            "-f",
            "json",
            "--ci",
            "none",
        ]);
        let v: Value = serde_json::from_slice(&o.stdout).unwrap();
        v["runs"][0]["episodes"]
            .as_array()
            .unwrap()
            .iter()
            .map(|e| {
                (
                    e["episode_id"].clone(),
                    e["type"].clone(),
                    e["SR"].clone(),
                    e["NE"].clone(),
                    e["stop_t"].clone(),
                )
            })
            .map(|t| serde_json::json!([t.0, t.1, t.2, t.3, t.4]))
            .collect()
    };
    assert_eq!(score(&full), score(&early));
}

/// Each episode's closing line gives that episode's tokens, then the run's so far: the two
/// differ from the second episode on, and the episodes' own counts add up to the run's.
#[test]
fn progress_lines_give_each_episodes_own_tokens() {
    let d = tempfile::tempdir().unwrap();
    let ds = d.path().join("ds");
    support::dataset::tiny(&ds);
    let srv = Server::start();
    let out = d.path().join("run");
    let o = agrivln(&[
        "run",
        s(&ds),
        "--method",
        "agrivln",
        "--vlm",
        &srv.ollama("m"),
        "--out",
        s(&out),
        "--headless",
    ]);
    assert!(o.status.success(), "{}", text(&o.stderr));
    let err = text(&o.stderr);
    let pair = |s: &str| -> (u64, u64) {
        let (p, c) = s.split_once('/').unwrap();
        (
            p.parse().unwrap(),
            c.trim_end_matches(|ch: char| !ch.is_ascii_digit())
                .parse()
                .unwrap(),
        )
    };
    let lines: Vec<((u64, u64), (u64, u64))> = err
        .lines()
        .filter(|l| l.starts_with('['))
        .map(|l| {
            let (mine, run) = l
                .split_once(" · run so far: ")
                .unwrap_or_else(|| panic!("{l}"));
            let mine = pair(mine.rsplit_once("tokens ").unwrap().1);
            let run = pair(
                run.split_once("tokens ")
                    .unwrap()
                    .1
                    .split(' ')
                    .next()
                    .unwrap(),
            );
            (mine, run)
        })
        .collect();
    assert_eq!(lines.len(), 3, "{err}");
    let (mut p, mut c) = (0, 0);
    for (mine, run) in &lines {
        p += mine.0;
        c += mine.1;
        assert!(mine.0 > 0, "{err}");
        assert_eq!(*run, (p, c), "{err}");
    }
    assert!(lines[1].0 != lines[1].1, "{err}");
}
