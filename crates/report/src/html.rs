//! `report.html`: one self-contained page (inline SVG, no external requests) with the
//! tables, every figure (each linked to its SVG, PNG and PDF), the join when there is one,
//! and the parameters used.

use crate::prelude::*;
use std::fmt::Write as _;

use super::plot::{FORMATS, Figure};
use super::summary::{Cell, Summary};
use submerge_core::evaluate::EvaluateOptions;
use submerge_core::join::JoinReport;

/// A join shown on the page, with its figures.
#[derive(Debug, Clone, Copy)]
pub struct JoinSection<'a> {
    /// The join.
    pub report: &'a JoinReport,
    /// Its figures, as written into `join/`.
    pub figures: &'a [Figure],
}

/// What the page shows.
#[derive(Debug, Clone, Copy)]
pub struct Page<'a> {
    /// The page's title.
    pub title: &'a str,
    /// A note in a box at the top (e.g. that the data are simulated).
    pub note: Option<&'a str>,
    /// The tables.
    pub summary: &'a Summary,
    /// The figures of `figures/`.
    pub figures: &'a [Figure],
    /// The join of `join/`, when there is one.
    pub join: Option<JoinSection<'a>>,
    /// The parameters of the evaluation.
    pub options: &'a EvaluateOptions,
    /// The evaluations' warnings.
    pub warnings: &'a [String],
}

/// Escapes text for HTML.
pub fn escape(s: &str) -> String {
    s.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
        .replace('"', "&quot;")
}

/// The figure's SVG without its XML declaration, for inlining, drawn at 1.6 times its
/// size in print (a 3.5 in figure 538 px wide) and never wider than the page.
fn inline_svg(svg: &str) -> String {
    let svg = match svg.find("<svg") {
        Some(k) => &svg[k..],
        None => svg,
    };
    let width = svg
        .split_once("width=\"")
        .and_then(|(_, rest)| rest.split_once("in\""))
        .and_then(|(w, _)| w.parse::<f64>().ok());
    match width {
        Some(w) => svg.replacen(
            "<svg ",
            &format!("<svg style=\"width:{:.0}px\" ", w * 96.0 * 1.6),
            1,
        ),
        None => svg.to_string(),
    }
}

/// `name` as a path segment of a link: bytes other than letters, digits and `-_.~`
/// percent-encoded (a `#` or a space in a dataset's name would break the link).
fn url_segment(name: &str) -> String {
    name.bytes()
        .map(|b| match b {
            b'A'..=b'Z' | b'a'..=b'z' | b'0'..=b'9' | b'-' | b'_' | b'.' | b'~' => {
                (b as char).to_string()
            }
            _ => format!("%{b:02X}"),
        })
        .collect()
}

/// A figure with its caption and links to its files in `folder`.
fn figure_html(h: &mut String, f: &Figure, folder: &str) {
    let links: Vec<String> = FORMATS
        .iter()
        .map(|x| {
            format!(
                "<a href=\"{folder}/{n}.{x}\">{x}</a>",
                n = url_segment(&f.name)
            )
        })
        .collect();
    let _ = writeln!(
        h,
        "<figure id=\"{}\">{}<figcaption>{} ({})</figcaption></figure>",
        escape(&f.name),
        inline_svg(&f.svg),
        escape(&f.caption),
        links.join(", ")
    );
}

/// The join's section: what it joined, and its figures.
fn join_html(h: &mut String, join: &JoinSection<'_>) {
    h.push_str("<h2>Join</h2>\n");
    let csv = if join.report.tradeoff.is_empty() {
        ""
    } else {
        ", <code>tradeoff.csv</code>"
    };
    let _ = writeln!(
        h,
        "<p>The submaps joined into one map (files in <code>join/</code>: \
         <code>join.json</code>, <code>joined_&lt;k&gt;.tum</code>{csv}).</p>\n<pre>{}</pre>",
        escape(join.report.summary().trim_end())
    );
    for f in join.figures {
        figure_html(h, f, "join");
    }
}

/// A table whose first two columns (rule, descriptor) are left-aligned and whose cells
/// among the best three of their column are shaded.
fn ranked_table(h: &mut String, (header, rows): (Vec<String>, Vec<Vec<Cell>>)) {
    h.push_str("<table>\n<tr>");
    for (k, col) in header.iter().enumerate() {
        let class = if k < 2 { " class=\"l\"" } else { "" };
        let _ = write!(h, "<th{class}>{}</th>", escape(col));
    }
    h.push_str("</tr>\n");
    for row in rows {
        h.push_str("<tr>");
        for (k, (text, rank)) in row.iter().enumerate() {
            let class = match (k < 2, rank) {
                (true, _) => " class=\"l\"".to_string(),
                (false, Some(r)) => format!(" class=\"r{r}\""),
                _ => String::new(),
            };
            let _ = write!(h, "<td{class}>{}</td>", escape(text));
        }
        h.push_str("</tr>\n");
    }
    h.push_str("</table>\n");
}

/// A table whose first `left` columns are left-aligned.
fn plain_table(h: &mut String, (header, rows): (Vec<String>, Vec<Vec<String>>), left: usize) {
    let class = |k: usize| if k < left { " class=\"l\"" } else { "" };
    h.push_str("<table>\n<tr>");
    for (k, col) in header.iter().enumerate() {
        let _ = write!(h, "<th{}>{}</th>", class(k), escape(col));
    }
    h.push_str("</tr>\n");
    for row in rows {
        h.push_str("<tr>");
        for (k, cell) in row.iter().enumerate() {
            let _ = write!(h, "<td{}>{}</td>", class(k), escape(cell));
        }
        h.push_str("</tr>\n");
    }
    h.push_str("</table>\n");
}

/// The whole page.
pub fn page(p: &Page<'_>) -> String {
    let (title, note, summary, options, warnings) =
        (p.title, p.note, p.summary, p.options, p.warnings);
    let mut h = String::new();
    let _ = write!(
        h,
        "<!DOCTYPE html>\n<html lang=\"en\"><head><meta charset=\"utf-8\">\
         <title>{t}</title><style>\
         body{{font-family:'DejaVu Sans',Helvetica,Arial,sans-serif;max-width:1400px;margin:2em auto;padding:0 1em;color:#222}}\
         table{{border-collapse:collapse;margin:1em 0}}td,th{{border:1px solid #bbb;padding:4px 10px;text-align:right}}\
         th{{background:#eee}}td.l,th.l{{text-align:left}}.r1{{font-weight:bold;background:#d9f0d3}}\
         .r2{{background:#e8f5e4}}.r3{{background:#f3faf1}}.note{{border:2px solid #e6a700;background:#fff6d9;padding:.8em 1em}}\
         figure{{margin:1.5em 0}}figcaption{{color:#555;font-size:.9em}}svg{{max-width:100%;height:auto;display:block}}pre{{background:#f6f6f6;padding:.6em}}\
         code{{background:#f3f3f3;padding:0 3px}}</style></head><body>\n<h1>{t}</h1>\n",
        t = escape(title)
    );
    if let Some(n) = note {
        let _ = writeln!(h, "<p class=\"note\">{}</p>", escape(n));
    }
    h.push_str(
        "<h2>AUC of precision over coverage</h2>\n<p>Rows: joining rule and descriptor; \
         columns: datasets, their mean and the worst case. The best three of each column are \
         shaded (best in bold).</p>\n",
    );
    ranked_table(&mut h, summary.cells());
    h.push_str(
        "<h2>Coverage at precision 1 (C@100P)</h2>\n<p>The largest coverage among the \
         points of precision 1: how much a rule joins without a single wrong join, at the \
         best threshold of each dataset.</p>\n",
    );
    ranked_table(&mut h, summary.coverage_cells());
    let _ = writeln!(
        h,
        "<h2>Threshold transfer</h2>\n<p>{}</p>",
        escape(&summary.transfer_caption())
    );
    if !summary.transfer.is_empty() {
        plain_table(&mut h, summary.transfer_cells(), 2);
    }
    h.push_str("<h2>Runs</h2>\n");
    plain_table(&mut h, summary.run_cells(), 1);
    h.push_str("<h2>Figures</h2>\n");
    for f in p.figures {
        figure_html(&mut h, f, "figures");
    }
    if let Some(join) = &p.join {
        join_html(&mut h, join);
    }
    let rules: Vec<String> = options.rules.iter().map(|r| r.to_string()).collect();
    let _ = write!(
        h,
        "<h2>Parameters</h2>\n<table>\
         <tr><td class=\"l\">rules</td><td class=\"l\">{}</td></tr>\
         <tr><td class=\"l\">descriptor metric</td><td class=\"l\">{}</td></tr>\
         <tr><td class=\"l\">eps_dist (same place, strict &lt;)</td><td class=\"l\">{} m</td></tr>\
         <tr><td class=\"l\">eps_rot (same view, strict &lt;)</td><td class=\"l\">{} deg</td></tr>\
         <tr><td class=\"l\">ground truth: nearest sample within</td><td class=\"l\">{} s</td></tr>\
         <tr><td class=\"l\">ground truth: interpolate when both samples within</td><td class=\"l\">{} s</td></tr>\
         </table>\n",
        escape(&rules.join(", ")),
        options.metric,
        options.adjacency.eps_dist,
        options.adjacency.eps_rot_deg,
        options.association.max_diff,
        options.association.max_gap
    );
    if !warnings.is_empty() {
        h.push_str("<h2>Warnings</h2>\n<ul>\n");
        for w in warnings {
            let _ = writeln!(h, "<li>{}</li>", escape(w));
        }
        h.push_str("</ul>\n");
    }
    h.push_str(
        "<p>Made by <code>submerge</code>: the evaluation of Weißflog et al., \"Towards Revisiting \
         Visual Place Recognition for Joining Submaps in Multimap SLAM\" (TAROS 2024).</p>\n</body></html>\n",
    );
    h
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn links_encode_what_would_break_them() {
        assert_eq!(url_segment("curves_run #1"), "curves_run%20%231");
        assert_eq!(url_segment("curves_s-1.x~_"), "curves_s-1.x~_");
        assert_eq!(url_segment("ü"), "%C3%BC");
    }
}
