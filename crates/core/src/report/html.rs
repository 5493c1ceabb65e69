//! `report.html`: one self-contained page (inline SVG, no external requests) with the
//! tables, the figures and the parameters used.

use std::fmt::Write as _;

use super::plot::Figure;
use super::summary::Summary;
use crate::evaluate::EvaluateOptions;

/// Escapes text for HTML.
pub fn escape(s: &str) -> String {
    s.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
        .replace('"', "&quot;")
}

/// The figure's SVG without its XML declaration, for inlining.
fn inline_svg(svg: &str) -> &str {
    match svg.find("<svg") {
        Some(k) => &svg[k..],
        None => svg,
    }
}

/// The whole page. `note` is shown in a box at the top (e.g. that the data are simulated).
pub fn page(
    title: &str,
    note: Option<&str>,
    summary: &Summary,
    figures: &[Figure],
    options: &EvaluateOptions,
    warnings: &[String],
) -> String {
    let mut h = String::new();
    let _ = write!(
        h,
        "<!DOCTYPE html>\n<html lang=\"en\"><head><meta charset=\"utf-8\">\
         <title>{t}</title><style>\
         body{{font-family:'DejaVu Sans',Helvetica,Arial,sans-serif;max-width:1400px;margin:2em auto;padding:0 1em;color:#222}}\
         table{{border-collapse:collapse;margin:1em 0}}td,th{{border:1px solid #bbb;padding:4px 10px;text-align:right}}\
         th{{background:#eee}}td.l,th.l{{text-align:left}}.r1{{font-weight:bold;background:#d9f0d3}}\
         .r2{{background:#e8f5e4}}.r3{{background:#f3faf1}}.note{{border:2px solid #e6a700;background:#fff6d9;padding:.8em 1em}}\
         figure{{margin:1.5em 0}}figcaption{{color:#555;font-size:.9em}}svg{{max-width:100%;height:auto}}\
         code{{background:#f3f3f3;padding:0 3px}}</style></head><body>\n<h1>{t}</h1>\n",
        t = escape(title)
    );
    if let Some(n) = note {
        let _ = writeln!(h, "<p class=\"note\">{}</p>", escape(n));
    }
    h.push_str(
        "<h2>AUC of precision over coverage</h2>\n<p>Rows: joining rule and descriptor; \
         columns: datasets, their mean and the worst case. The best three of each column are \
         shaded (best in bold).</p>\n<table>\n<tr>",
    );
    let (header, rows) = summary.cells();
    for (k, col) in header.iter().enumerate() {
        let _ = write!(
            h,
            "<th{}>{}</th>",
            if k < 2 { " class=\"l\"" } else { "" },
            escape(col)
        );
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
    h.push_str("</table>\n<h2>Runs</h2>\n<table>\n<tr>");
    let (header, rows) = summary.run_cells();
    for (k, col) in header.iter().enumerate() {
        let class = if k == 0 { " class=\"l\"" } else { "" };
        let _ = write!(h, "<th{class}>{}</th>", escape(col));
    }
    h.push_str("</tr>\n");
    for row in rows {
        h.push_str("<tr>");
        for (k, cell) in row.iter().enumerate() {
            let class = if k == 0 { " class=\"l\"" } else { "" };
            let _ = write!(h, "<td{class}>{}</td>", escape(cell));
        }
        h.push_str("</tr>\n");
    }
    h.push_str("</table>\n<h2>Figures</h2>\n");
    for f in figures {
        let _ = writeln!(
            h,
            "<figure id=\"{}\">{}<figcaption>{} (<code>figures/{}.svg</code>, <code>.png</code>)</figcaption></figure>",
            escape(&f.name),
            inline_svg(&f.svg),
            escape(&f.caption),
            escape(&f.name)
        );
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
