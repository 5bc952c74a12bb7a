//! The sweep's CSV fields: split a line into fields ([`fields`]: a field may be quoted with
//! `"`, a quote inside written `""`) and write one ([`field`]: quoted when it holds a comma, a
//! quote or a line break, which is written as a space). No equations.

/// The fields of one CSV line.
pub fn fields(line: &str) -> Vec<String> {
    quoted_fields(line).into_iter().map(|(f, _)| f).collect()
}

/// The fields of one CSV line, each with whether it was quoted (in part or whole).
pub fn quoted_fields(line: &str) -> Vec<(String, bool)> {
    let mut out = Vec::new();
    let mut cur = String::new();
    let mut was_quoted = false;
    let mut quoted = false;
    let mut chars = line.chars().peekable();
    while let Some(c) = chars.next() {
        if quoted {
            if c == '"' {
                if chars.peek() == Some(&'"') {
                    cur.push('"');
                    chars.next();
                } else {
                    quoted = false;
                }
            } else {
                cur.push(c);
            }
        } else if c == '"' {
            quoted = true;
            was_quoted = true;
        } else if c == ',' {
            out.push((std::mem::take(&mut cur), was_quoted));
            was_quoted = false;
        } else {
            cur.push(c);
        }
    }
    out.push((cur, was_quoted));
    out
}

/// `text` as one CSV field.
pub fn field(text: &str) -> String {
    let one_line = text.replace(['\n', '\r'], " ");
    if one_line.contains([',', '"']) {
        format!("\"{}\"", one_line.replace('"', "\"\""))
    } else {
        one_line
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn fields_round_trip() {
        for f in ["plain", "a,b", "say \"x\"", "", "[1.0, 2.0]"] {
            let line = format!("{},{}", field(f), field("z"));
            assert_eq!(fields(&line), [f, "z"], "{line}");
        }
        assert_eq!(field("two\nlines"), "two lines");
    }
}
