//! The chat clients over real HTTP against the scripted test server, one test per fault,
//! each for both protocols.

use crate::support;

use std::time::{Duration, Instant};

use agrivln_agent::vlm::{
    Api, ChatClient, ChatError, ChatOptions, Endpoint, Message, RetryPolicy, Role, Timeouts, Token,
};
use support::vlm_server::{Answer, FORWARD, Fault, Server};

const APIS: [Api; 2] = [Api::Ollama, Api::Openai];

fn url(s: &Server, api: Api) -> String {
    match api {
        Api::Ollama => s.ollama("qwen2.5vl:7b"),
        Api::Openai => s.openai("Qwen/Qwen2.5-VL-7B"),
    }
}

fn client_with(s: &Server, api: Api, key: Option<&str>, timeouts: Timeouts) -> ChatClient {
    let retry = RetryPolicy {
        max_retries: 3,
        base: Duration::from_millis(20),
        max_delay: Duration::from_secs(5),
    };
    ChatClient::new(
        Endpoint::parse(&url(s, api), None, key.map(str::to_string)).unwrap(),
        ChatOptions::default(),
        timeouts,
        retry,
    )
    .unwrap()
}

fn client(s: &Server, api: Api) -> ChatClient {
    client_with(
        s,
        api,
        None,
        Timeouts {
            connect: Duration::from_secs(2),
            first_token: Duration::from_secs(5),
            reply: Duration::from_secs(10),
        },
    )
}

fn messages() -> Vec<Message> {
    vec![
        Message {
            role: Role::System,
            text: "sys".into(),
            images: vec![],
        },
        Message {
            role: Role::User,
            text: "user".into(),
            images: vec![agrivln_agent::vlm::Image {
                mime: "image/jpeg",
                data: std::sync::Arc::new(vec![1, 2, 3]),
            }],
        },
    ]
}

#[tokio::test]
async fn streams_tokens_and_usage() {
    for api in APIS {
        let s = Server::start();
        let (tx, mut rx) = tokio::sync::mpsc::unbounded_channel();
        let r = client(&s, api).chat(&messages(), Some(&tx)).await.unwrap();
        drop(tx);
        assert_eq!(r.content, FORWARD);
        assert_eq!(
            (r.prompt_tokens, r.completion_tokens, r.retries),
            (Some(1234), Some(56), 0)
        );
        let mut streamed = String::new();
        let mut pieces = 0;
        while let Some(Token::Content(t)) = rx.recv().await {
            streamed.push_str(&t);
            pieces += 1;
        }
        assert_eq!(streamed, FORWARD);
        assert!(pieces > 3, "tokens arrive piece by piece");
        let req = &s.requests.lock().unwrap()[0];
        match api {
            Api::Ollama => {
                assert_eq!(req.path, "/api/chat");
                assert_eq!(req.body["messages"][1]["images"][0], "AQID");
                assert_eq!(req.body["options"]["temperature"], 1e-4);
                assert_eq!(req.body["stream"], true);
            }
            Api::Openai => {
                assert_eq!(req.path, "/v1/chat/completions");
                assert_eq!(
                    req.body["messages"][1]["content"][1]["image_url"]["url"],
                    "data:image/jpeg;base64,AQID"
                );
                assert_eq!(req.body["stream_options"]["include_usage"], true);
                assert_eq!(req.body["model"], "Qwen/Qwen2.5-VL-7B");
            }
        }
    }
}

#[tokio::test]
async fn retries_a_500_before_the_first_byte() {
    for api in APIS {
        let s = Server::start();
        s.script([
            Answer::fault(Fault::Status500),
            Answer::fault(Fault::Status500),
            Answer::ok(FORWARD),
        ]);
        let r = client(&s, api).chat(&messages(), None).await.unwrap();
        assert_eq!((r.retries, s.count()), (2, 3));
    }
}

#[tokio::test]
async fn gives_up_on_a_server_that_keeps_failing() {
    for api in APIS {
        let s = Server::start();
        s.set_default(|_| Answer::fault(Fault::Status500));
        let e = client(&s, api).chat(&messages(), None).await.unwrap_err();
        assert!(
            matches!(
                e,
                ChatError::Overloaded {
                    status: 500,
                    tries: 4,
                    ..
                }
            ),
            "{e}"
        );
        assert!(e.to_string().contains("the GPU fell over"), "{e}");
    }
}

#[tokio::test]
async fn honours_retry_after_on_429() {
    for api in APIS {
        let s = Server::start();
        s.script([Answer::fault(Fault::TooMany(1))]);
        let t = Instant::now();
        let r = client(&s, api).chat(&messages(), None).await.unwrap();
        assert!(
            t.elapsed() >= Duration::from_millis(950),
            "{:?}",
            t.elapsed()
        );
        assert_eq!(r.retries, 1);
    }
}

#[tokio::test]
async fn waits_for_a_slow_first_byte_within_the_limit_and_fails_past_it() {
    for api in APIS {
        let s = Server::start();
        s.script([Answer::fault(Fault::SlowFirstByte(Duration::from_millis(
            300,
        )))]);
        assert!(client(&s, api).chat(&messages(), None).await.is_ok());
        s.script([Answer::fault(Fault::SlowFirstByte(Duration::from_millis(
            800,
        )))]);
        let short = Timeouts {
            connect: Duration::from_secs(1),
            first_token: Duration::from_millis(200),
            reply: Duration::from_secs(5),
        };
        let e = client_with(&s, api, None, short)
            .chat(&messages(), None)
            .await
            .unwrap_err();
        assert!(
            matches!(
                e,
                ChatError::Timeout {
                    what: "first token",
                    ..
                }
            ),
            "{e}"
        );
        assert!(e.to_string().contains("--timeout-first-token"), "{e}");
    }
}

#[tokio::test]
async fn a_cut_stream_fails_the_step_without_resending() {
    for api in APIS {
        let s = Server::start();
        s.script([Answer::fault(Fault::Cut)]);
        let e = client(&s, api).chat(&messages(), None).await.unwrap_err();
        assert!(matches!(e, ChatError::Stream { .. }), "{e}");
        assert!(
            e.to_string().contains("broke off") && e.to_string().contains("not retried"),
            "{e}"
        );
        assert_eq!(s.count(), 1, "never resent mid-stream");
    }
}

#[tokio::test]
async fn a_mid_stream_error_fails_with_the_servers_message() {
    for api in APIS {
        let s = Server::start();
        s.script([Answer::fault(Fault::MidStreamError)]);
        let e = client(&s, api).chat(&messages(), None).await.unwrap_err();
        assert!(e.to_string().contains("model runner crashed"), "{e}");
        assert_eq!(s.count(), 1);
    }
}

#[tokio::test]
async fn a_garbage_line_fails_clearly() {
    for api in APIS {
        let s = Server::start();
        s.script([Answer::fault(Fault::GarbageLine)]);
        let e = client(&s, api).chat(&messages(), None).await.unwrap_err();
        assert!(
            e.to_string().contains("not the protocol") && e.to_string().contains("bad gateway"),
            "{e}"
        );
    }
}

#[tokio::test]
async fn a_garbage_reply_is_text_without_tags() {
    for api in APIS {
        let s = Server::start();
        s.script([Answer::ok("I cannot help with that.")]);
        let r = client(&s, api).chat(&messages(), None).await.unwrap();
        assert_eq!(agrivln_agent::reply::parse(&r.content), Default::default());
    }
}

#[tokio::test]
async fn missing_usage_gives_null_counts() {
    for api in APIS {
        let s = Server::start();
        s.script([Answer::fault(Fault::MissingUsage)]);
        let r = client(&s, api).chat(&messages(), None).await.unwrap();
        assert_eq!((r.prompt_tokens, r.completion_tokens), (None, None));
        assert_eq!(r.content, FORWARD);
    }
}

#[tokio::test]
async fn an_unknown_model_is_refused_with_a_hint() {
    for api in APIS {
        let s = Server::start();
        s.script([Answer::fault(Fault::UnknownModel)]);
        let e = client(&s, api).chat(&messages(), None).await.unwrap_err();
        assert!(e.is_fatal());
        let m = e.to_string();
        assert!(
            m.contains("404") && m.contains("not found") && m.contains("check the model name"),
            "{m}"
        );
        assert_eq!(s.count(), 1, "404 is not retried");
    }
}

#[tokio::test]
async fn an_unreachable_server_is_named_with_the_tries() {
    // A port that was just free.
    let port = std::net::TcpListener::bind("127.0.0.1:0")
        .unwrap()
        .local_addr()
        .unwrap()
        .port();
    for scheme in ["ollama", "openai"] {
        let u = if scheme == "ollama" {
            format!("ollama://127.0.0.1:{port}/m")
        } else {
            format!("openai://127.0.0.1:{port}/v1/m")
        };
        let retry = RetryPolicy {
            max_retries: 2,
            base: Duration::from_millis(10),
            max_delay: Duration::from_millis(50),
        };
        let c = ChatClient::new(
            Endpoint::parse(&u, None, None).unwrap(),
            ChatOptions::default(),
            Timeouts::default(),
            retry,
        )
        .unwrap();
        let e = c.chat(&messages(), None).await.unwrap_err();
        let m = e.to_string();
        assert!(
            m.contains(&format!("127.0.0.1:{port}")) && m.contains("after 3 tries"),
            "{m}"
        );
    }
}

#[tokio::test]
async fn the_key_goes_only_in_the_authorization_header() {
    for api in APIS {
        let s = Server::start();
        let timeouts = Timeouts {
            connect: Duration::from_secs(2),
            first_token: Duration::from_secs(5),
            reply: Duration::from_secs(10),
        };
        client_with(&s, api, Some("sk-test-SECRET"), timeouts)
            .chat(&messages(), None)
            .await
            .unwrap();
        let req = &s.requests.lock().unwrap()[0];
        assert_eq!(req.header("authorization"), Some("Bearer sk-test-SECRET"));
        assert!(!req.text().contains("SECRET"));
    }
    // Errors never carry it either.
    let s = Server::start();
    s.script([Answer::fault(Fault::UnknownModel)]);
    let timeouts = Timeouts {
        connect: Duration::from_secs(2),
        first_token: Duration::from_secs(5),
        reply: Duration::from_secs(10),
    };
    let e = client_with(&s, Api::Openai, Some("sk-test-SECRET"), timeouts)
        .chat(&messages(), None)
        .await
        .unwrap_err();
    assert!(!e.to_string().contains("SECRET") && !format!("{e:?}").contains("SECRET"));
}

#[tokio::test]
async fn subtask_lists_are_retried_until_they_parse() {
    let t = agrivln_agent::prompt::Templates::default();
    for api in APIS {
        let s = Server::start();
        s.script([
            Answer::ok("<thought>hm</thought> no list"),
            Answer::ok("<subtask_list>[{broken</subtask_list>"),
            Answer::ok(support::vlm_server::STL_REPLY),
        ]);
        let l = agrivln_agent::stl::generate(&client(&s, api), &t, "Walk to the gate.")
            .await
            .unwrap();
        assert_eq!((l.len(), s.count()), (2, 3));
        assert!(
            s.requests.lock().unwrap()[0]
                .text()
                .contains("<instruction> Walk to the gate. </instruction>")
        );
        s.script([Answer::ok("x"), Answer::ok("y"), Answer::ok("z")]);
        let e = agrivln_agent::stl::generate(&client(&s, api), &t, "Walk.")
            .await
            .unwrap_err();
        assert!(e.to_string().contains("3 tries"), "{e}");
    }
}
