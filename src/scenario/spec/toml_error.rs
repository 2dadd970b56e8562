//! TOML errors as scenario errors: the file, the line and column, the key
//! whose value is wrong, and for keys that were removed what to write
//! instead.

use std::path::Path;

use super::ScenarioError;

/// A scenario's TOML error with its place: `value_key` names the key of a
/// bad value (`` `physics_hz`: invalid value: integer `-1`, expected u32 ``),
/// and a removed key says what replaced it.
pub(super) fn parse_error(file: &Path, text: &str, e: &toml::de::Error) -> ScenarioError {
    let span = e.span().unwrap_or(0..0);
    let (line, column) = line_column(text, span.start);
    let message = e.message().trim();
    let at = text.get(span.clone()).unwrap_or("");
    let message = match (removed_key(at, message), value_key(text, span.start)) {
        (Some(hint), _) => hint,
        (None, Some(key)) => format!("`{key}`: {message}"),
        (None, None) => message.to_string(),
    };
    ScenarioError::Parse {
        file: file.into(),
        line,
        column,
        message,
    }
}

/// What to write instead of a key that scenario files used to have, if the
/// error is that key being unknown (`at` is the text the error points at).
fn removed_key(at: &str, message: &str) -> Option<String> {
    if !message.starts_with("unknown field") {
        return None;
    }
    match at.trim() {
        "horizon_s" => Some(format!(
            "`planner.horizon_s` is no longer a scenario key (it never set the horizon): \
             the planning horizon is `planner.waypoints` × the planner's step of {} s \
             (the default 50 waypoints are 2 s); delete the line, and set `waypoints` \
             to change the horizon",
            crate::plan::DT
        )),
        _ => None,
    }
}

/// The key whose value starts at `offset`: the last `key =` before it on
/// its line. `None` where the offset is at a key itself (an unknown key
/// names itself) or no key is on the line.
fn value_key(text: &str, offset: usize) -> Option<&str> {
    let offset = offset.min(text.len());
    if !text.is_char_boundary(offset) {
        return None;
    }
    let is_key = |c: char| c.is_ascii_alphanumeric() || c == '_' || c == '-';
    let rest = &text[offset..];
    let word = rest.find(|c: char| !is_key(c)).unwrap_or(rest.len());
    if word > 0 && rest[word..].trim_start().starts_with('=') {
        return None;
    }
    let line_start = text[..offset].rfind('\n').map_or(0, |i| i + 1);
    let before = &text[line_start..offset];
    let key = before[..before.rfind('=')?].trim_end();
    let key = &key[key.rfind(|c: char| !is_key(c)).map_or(0, |i| i + 1)..];
    (!key.is_empty()).then_some(key)
}

/// Line and column (1-based) of a byte offset.
fn line_column(text: &str, offset: usize) -> (usize, usize) {
    let before = &text[..offset.min(text.len())];
    let line = before.matches('\n').count() + 1;
    let column = before.rsplit('\n').next().map_or(0, |l| l.chars().count()) + 1;
    (line, column)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn line_and_column_of_an_offset() {
        assert_eq!(line_column("ab\ncd", 4), (2, 2));
        assert_eq!(line_column("ab", 0), (1, 1));
    }

    #[test]
    fn the_key_of_a_value() {
        let text = "[timing]\nphysics_hz = -1\nx = { a = 1, b-c = nan }\n";
        let at = |s: &str| text.find(s).unwrap();
        assert_eq!(value_key(text, at("-1")), Some("physics_hz"));
        assert_eq!(value_key(text, at("nan")), Some("b-c"));
        assert_eq!(value_key(text, at("physics_hz")), None);
        assert_eq!(value_key(text, at("b-c")), None);
        assert_eq!(value_key(text, 0), None);
    }
}
