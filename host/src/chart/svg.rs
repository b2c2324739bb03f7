//! Writing SVG text: escaping, the font every chart names, and the
//! standalone document around a chart.
//!
//! The charts write their elements with `write!` and literal markup: the
//! markup is short, a reader sees the element as it lands in the file, and
//! the report's tests read those elements back by class and attribute.

/// The font family every chart asks for: text is drawn by whatever shows
/// the SVG, so no font is needed where it is written.
pub const FONT: &str = "Helvetica, Arial, sans-serif";

/// Escape text for XML and HTML.
pub fn esc(s: &str) -> String {
    let mut o = String::with_capacity(s.len());
    for c in s.chars() {
        match c {
            '&' => o.push_str("&amp;"),
            '<' => o.push_str("&lt;"),
            '>' => o.push_str("&gt;"),
            '"' => o.push_str("&quot;"),
            '\'' => o.push_str("&#39;"),
            c => o.push(c),
        }
    }
    o
}

/// A standalone SVG document of `w x h` pixels on a white background
/// around `body`, ending in a newline.
pub fn document(w: f64, h: f64, body: &str) -> String {
    format!(
        r##"<svg xmlns="http://www.w3.org/2000/svg" width="{w}" height="{h}" viewBox="0 0 {w} {h}" font-family="{FONT}"><rect width="{w}" height="{h}" fill="#ffffff"/>{body}</svg>
"##
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn escapes_markup() {
        assert_eq!(esc("a<b>&\"c'"), "a&lt;b&gt;&amp;&quot;c&#39;");
    }

    #[test]
    fn documents_are_whole_and_white() {
        let d = document(960.0, 30.5, "<g/>");
        assert!(
            d.starts_with(r#"<svg xmlns="http://www.w3.org/2000/svg" width="960" height="30.5""#)
        );
        assert!(d.contains(r##"<rect width="960" height="30.5" fill="#ffffff"/><g/>"##));
        assert!(d.ends_with("</svg>\n"));
    }
}
