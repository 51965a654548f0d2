//! A tiny document model rendered twice: as Markdown (figures linked) and as
//! one self-contained HTML file (SVG figures inlined), so report.md and
//! report.html always say the same thing.

use std::fmt::Write as _;
use std::path::PathBuf;

/// A block of the report.
#[derive(Clone, Debug)]
pub enum Block {
    Heading(u8, String),
    Paragraph(String),
    /// Pre-formatted text (commands).
    Code(String),
    Bullets(Vec<String>),
    Table {
        header: Vec<String>,
        rows: Vec<Vec<String>>,
    },
    /// A figure: the SVG (inlined in HTML), its PNG twin, both relative to the
    /// report's folder, and a caption.
    Figure {
        svg: PathBuf,
        png: Option<PathBuf>,
        caption: String,
    },
}

/// Markdown; figures are links relative to the report's folder.
pub fn to_markdown(blocks: &[Block]) -> String {
    let mut out = String::new();
    for block in blocks {
        match block {
            Block::Heading(level, text) => {
                let _ = writeln!(out, "{} {text}\n", "#".repeat(usize::from(*level)));
            }
            Block::Paragraph(text) => {
                let _ = writeln!(out, "{text}\n");
            }
            Block::Code(text) => {
                let _ = writeln!(out, "```\n{text}\n```\n");
            }
            Block::Bullets(items) => {
                for item in items {
                    let _ = writeln!(out, "- {item}");
                }
                out.push('\n');
            }
            Block::Table { header, rows } => {
                let cell = |s: &String| s.replace('|', "\\|");
                let _ = writeln!(
                    out,
                    "| {} |",
                    header.iter().map(cell).collect::<Vec<_>>().join(" | ")
                );
                let _ = writeln!(out, "|{}", "---|".repeat(header.len()));
                for row in rows {
                    let _ = writeln!(
                        out,
                        "| {} |",
                        row.iter().map(cell).collect::<Vec<_>>().join(" | ")
                    );
                }
                out.push('\n');
            }
            Block::Figure { svg, png, caption } => {
                let _ = write!(out, "![{caption}]({})", link(svg));
                if let Some(png) = png {
                    let _ = write!(out, " ([PNG]({}))", link(png));
                }
                let _ = writeln!(out, "\n\n*{caption}*\n");
            }
        }
    }
    out
}

fn link(path: &std::path::Path) -> String {
    path.to_string_lossy()
        .replace('\\', "/")
        .replace(' ', "%20")
}

/// Escapes text for HTML element content and attribute values.
pub fn escape_html(s: &str) -> String {
    let mut out = String::with_capacity(s.len());
    for c in s.chars() {
        match c {
            '&' => out.push_str("&amp;"),
            '<' => out.push_str("&lt;"),
            '>' => out.push_str("&gt;"),
            '"' => out.push_str("&quot;"),
            '\'' => out.push_str("&#39;"),
            _ => out.push(c),
        }
    }
    out
}

/// An SVG file's markup ready to inline: without an XML declaration or doctype.
pub fn inline_svg(svg_text: &str) -> &str {
    match svg_text.find("<svg") {
        Some(start) => &svg_text[start..],
        None => svg_text,
    }
}

/// One self-contained HTML page. `read_svg` returns a figure's SVG markup
/// (or `None` if it is missing, in which case the caption says so).
pub fn to_html(
    title: &str,
    blocks: &[Block],
    read_svg: &dyn Fn(&std::path::Path) -> Option<String>,
) -> String {
    let mut out = String::new();
    let _ = write!(
        out,
        "<!DOCTYPE html>\n<html lang=\"en\">\n<head>\n<meta charset=\"utf-8\">\n<title>{}</title>\n<style>\n{}\n</style>\n</head>\n<body>\n",
        escape_html(title),
        STYLE
    );
    for block in blocks {
        match block {
            Block::Heading(level, text) => {
                let l = (*level).clamp(1, 6);
                let _ = writeln!(out, "<h{l}>{}</h{l}>", escape_html(text));
            }
            Block::Paragraph(text) => {
                let _ = writeln!(out, "<p>{}</p>", escape_html(text));
            }
            Block::Code(text) => {
                let _ = writeln!(out, "<pre><code>{}</code></pre>", escape_html(text));
            }
            Block::Bullets(items) => {
                out.push_str("<ul>\n");
                for item in items {
                    let _ = writeln!(out, "<li>{}</li>", escape_html(item));
                }
                out.push_str("</ul>\n");
            }
            Block::Table { header, rows } => {
                out.push_str("<table>\n<thead><tr>");
                for h in header {
                    let _ = write!(out, "<th>{}</th>", escape_html(h));
                }
                out.push_str("</tr></thead>\n<tbody>\n");
                for row in rows {
                    out.push_str("<tr>");
                    for c in row {
                        let _ = write!(out, "<td>{}</td>", escape_html(c));
                    }
                    out.push_str("</tr>\n");
                }
                out.push_str("</tbody>\n</table>\n");
            }
            Block::Figure { svg, caption, .. } => {
                out.push_str("<figure>\n");
                match read_svg(svg) {
                    Some(markup) => out.push_str(inline_svg(&markup)),
                    None => {
                        let _ = write!(
                            out,
                            "<p>(figure {} is missing)</p>",
                            escape_html(&svg.to_string_lossy())
                        );
                    }
                }
                let _ = writeln!(
                    out,
                    "\n<figcaption>{}</figcaption>\n</figure>",
                    escape_html(caption)
                );
            }
        }
    }
    out.push_str("</body>\n</html>\n");
    out
}

const STYLE: &str = "body { font-family: sans-serif; max-width: 1400px; margin: 2em auto; padding: 0 1em; color: #222; }
table { border-collapse: collapse; margin: 0.5em 0 1.5em; font-size: 0.9em; }
th, td { border: 1px solid #bbb; padding: 0.25em 0.6em; text-align: left; }
th { background: #eee; }
pre { background: #f4f4f4; padding: 0.6em; overflow-x: auto; white-space: pre-wrap; word-break: break-all; }
figure { margin: 1em 0; }
figure svg { max-width: 100%; height: auto; }
figcaption { font-size: 0.9em; color: #555; }";

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn html_escapes_and_inlines() {
        let blocks = vec![
            Block::Paragraph("a < b & c".into()),
            Block::Figure {
                svg: "x.svg".into(),
                png: None,
                caption: "cap".into(),
            },
        ];
        let html = to_html("t", &blocks, &|_| {
            Some("<?xml version=\"1.0\"?>\n<svg id=\"q\"></svg>".into())
        });
        assert!(html.contains("<p>a &lt; b &amp; c</p>"));
        assert!(html.contains("<svg id=\"q\"></svg>"));
        assert!(!html.contains("<?xml"));
    }

    #[test]
    fn markdown_tables_escape_pipes() {
        let md = to_markdown(&[Block::Table {
            header: vec!["a".into()],
            rows: vec![vec!["x|y".into()]],
        }]);
        assert_eq!(md, "| a |\n|---|\n| x\\|y |\n\n");
    }
}
