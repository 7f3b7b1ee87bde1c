//! A model server's address as files may hold it: run.json's models
//! (crates/core/src/run/manifest.rs) and the writers of run_status.json
//! (crates/core/src/run/writer.rs) both record it, and neither may hold a key.

/// An endpoint address fit for a file: no `user:password@`, no query or fragment.
pub fn public_endpoint(url: &str) -> String {
    let (scheme, rest) = url.split_once("://").unwrap_or(("", url));
    let rest = rest.split(['?', '#']).next().unwrap_or("");
    let (host, path) = rest.split_once('/').map_or((rest, ""), |(h, p)| (h, p));
    let host = host.rsplit_once('@').map_or(host, |(_, h)| h);
    let mut out = String::new();
    if !scheme.is_empty() {
        out.push_str(scheme);
        out.push_str("://");
    }
    out.push_str(host);
    if !path.is_empty() {
        out.push('/');
        out.push_str(path);
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn no_user_information_and_no_query() {
        assert_eq!(
            public_endpoint("https://user:secret@host:8000/v1?key=x"),
            "https://host:8000/v1"
        );
        assert_eq!(public_endpoint("http://gpu1:11434"), "http://gpu1:11434");
        assert_eq!(
            public_endpoint("http://gpu1:11434#frag"),
            "http://gpu1:11434"
        );
    }
}
