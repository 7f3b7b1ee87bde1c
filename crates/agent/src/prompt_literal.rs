//! Literal prompt templates: the exact text a model receives, with only `{subtask_list}`,
//! `{matrix}` and `{instruction}` filled in and every other character, whitespace included,
//! left as it is. `agrivln prompts import` writes them from the reference's own functions, so
//! a run with them sends the reference's prompts byte for byte.

use serde_json::Value;

/// The subtask list as the reference prints it: `json.dumps(list, indent=3,
/// ensure_ascii=False)` (no trailing newline).
pub(crate) fn subtask_list_text(list: &[Value]) -> String {
    let bytes = agrivln_core::fsio::to_json_bytes(list, 3);
    let mut s = String::from_utf8(bytes).unwrap_or_default();
    s.truncate(s.trim_end().len());
    s
}

/// Fills `{name}` placeholders from `vars` in one pass, so a value that itself contains a
/// placeholder's spelling is never filled again; unknown braces (JSON examples) stay.
pub fn fill(template: &str, vars: &[(&str, &str)]) -> String {
    let mut out =
        String::with_capacity(template.len() + vars.iter().map(|v| v.1.len()).sum::<usize>());
    let mut rest = template;
    'scan: while let Some(open) = rest.find('{') {
        out.push_str(&rest[..open]);
        let after = &rest[open + 1..];
        for (name, value) in vars {
            if let Some(tail) = after.strip_prefix(name).and_then(|t| t.strip_prefix('}')) {
                out.push_str(value);
                rest = tail;
                continue 'scan;
            }
        }
        out.push('{');
        rest = after;
    }
    out.push_str(rest);
    out
}

/// The user prompt from a literal template.
pub fn user(template: &str, list: &[Value], matrix: Option<&str>) -> String {
    let list = subtask_list_text(list);
    fill(
        template,
        &[("subtask_list", &list), ("matrix", matrix.unwrap_or(""))],
    )
}

#[cfg(test)]
mod tests {
    use super::*;
    use serde_json::json;

    #[test]
    fn fills_once_and_keeps_everything_else() {
        assert_eq!(
            fill("\n<a>\n{x}\n</a>\n      ", &[("x", "1")]),
            "\n<a>\n1\n</a>\n      "
        );
        assert_eq!(fill("{x}{y}", &[("x", "{y}"), ("y", "2")]), "{y}2");
        assert_eq!(fill("{\"step\": {n}}", &[("n", "3")]), "{\"step\": 3}");
        assert_eq!(fill("{unknown} {", &[("x", "1")]), "{unknown} {");
    }

    #[test]
    fn the_list_is_printed_as_python_json_with_three_spaces() {
        let l = [json!({"step": 1, "state": "doing ✓"})];
        assert_eq!(
            subtask_list_text(&l),
            "[\n   {\n      \"step\": 1,\n      \"state\": \"doing ✓\"\n   }\n]"
        );
    }
}
