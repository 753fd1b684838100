//! Text for XML (SVG and VTK files), one escape for attribute values and
//! element text alike.

/// `s` as XML attribute value or element text: the five markup characters
/// as entities, and control characters (which XML 1.0 forbids, and which a
/// hand-edited label may carry) as U+FFFD, so one stray byte cannot make
/// the whole file unreadable.
pub fn xml_escape(s: &str) -> String {
    let mut out = String::with_capacity(s.len());
    for c in s.chars() {
        match c {
            '&' => out.push_str("&amp;"),
            '<' => out.push_str("&lt;"),
            '>' => out.push_str("&gt;"),
            '"' => out.push_str("&quot;"),
            '\'' => out.push_str("&apos;"),
            c if c.is_control() => out.push('\u{fffd}'),
            c => out.push(c),
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn markup_and_control_characters_are_escaped() {
        assert_eq!(xml_escape("a<\"b\"&"), "a&lt;&quot;b&quot;&amp;");
        assert_eq!(xml_escape("it's > \u{1}"), "it&apos;s &gt; \u{fffd}");
        assert_eq!(xml_escape("μr 0.58, e 0.566"), "μr 0.58, e 0.566");
    }
}
