//! The figures for papers: SVG, PNG and PDF of every figure with the font embedded, sized
//! in inches at `--dpi`, distinct colours per submap, the matrices figure's descriptor, and
//! what `demo` and `report` say they wrote.

use std::collections::BTreeSet;
use std::path::Path;

use crate::util::{Cli, TestDir, run_err, run_ok, s, stderr};

/// The stems of the figures in `dir`, with the extensions each has.
fn figure_files(dir: &Path) -> Vec<(String, BTreeSet<String>)> {
    let mut out: Vec<(String, BTreeSet<String>)> = Vec::new();
    for e in std::fs::read_dir(dir).unwrap().flatten() {
        let p = e.path();
        let (Some(stem), Some(ext)) = (p.file_stem(), p.extension()) else {
            continue;
        };
        let (stem, ext) = (stem.to_string_lossy(), ext.to_string_lossy().to_string());
        if !["svg", "png", "pdf"].contains(&ext.as_str()) {
            continue;
        }
        match out.iter_mut().find(|(s, _)| *s == stem) {
            Some((_, exts)) => {
                exts.insert(ext);
            }
            None => out.push((stem.to_string(), BTreeSet::from([ext]))),
        }
    }
    out.sort();
    out
}

/// The width and height of a PNG, from its header.
fn png_size(p: &Path) -> (u32, u32) {
    let b = std::fs::read(p).unwrap();
    assert_eq!(&b[1..4], b"PNG", "{}", p.display());
    let be = |k: usize| u32::from_be_bytes([b[k], b[k + 1], b[k + 2], b[k + 3]]);
    (be(16), be(20))
}

/// The files under `dir`, through its subfolders.
fn count_files(dir: &Path) -> usize {
    std::fs::read_dir(dir)
        .unwrap()
        .flatten()
        .map(|e| {
            if e.file_type().unwrap().is_dir() {
                count_files(&e.path())
            } else {
                1
            }
        })
        .sum()
}

/// The distinct stroke colours of the SVG's polylines `width` units wide.
fn stroke_colours(svg: &str, width: &str) -> BTreeSet<String> {
    svg.split("<polyline")
        .skip(1)
        .filter(|p| p.contains(&format!("stroke-width=\"{width}\"")))
        .filter_map(|p| p.split("stroke=\"").nth(1)?.split('"').next())
        .map(str::to_string)
        .collect()
}

#[test]
fn demo_writes_every_figure_as_svg_png_and_pdf_with_the_font_embedded() {
    let dir = TestDir::new();
    let out = dir.path().join("demo");
    let stdout = run_ok(&["demo", "--sessions", "3", "--out", s(&out), "--quiet"]);
    // what demo says it wrote is what is there, the data and the join included
    let total = count_files(&out);
    let data = count_files(&out.join("data"));
    assert!(
        stdout.contains(&format!("wrote {total} files into"))
            && stdout.contains(&format!("({data} of them the simulated data")),
        "{stdout}"
    );
    for folder in ["figures", "join"] {
        let figures = figure_files(&out.join(folder));
        assert!(figures.len() >= 2, "{folder}: {figures:?}");
        for (stem, exts) in &figures {
            assert_eq!(exts.len(), 3, "{folder}/{stem}: {exts:?}");
            let pdf = std::fs::read(out.join(folder).join(format!("{stem}.pdf"))).unwrap();
            assert!(pdf.starts_with(b"%PDF"), "{stem}");
            // the subset of DejaVu Sans is embedded, not named for the viewer to find
            let text = String::from_utf8_lossy(&pdf);
            assert!(
                text.contains("/FontFile2") && text.contains("+DejaVuSans"),
                "{folder}/{stem}.pdf has no embedded font"
            );
            let svg =
                std::fs::read_to_string(out.join(folder).join(format!("{stem}.svg"))).unwrap();
            assert!(svg.contains("font-family=\"DejaVu Sans\""), "{stem}");
            assert!(!svg.contains("font-family=\"sans-serif\""), "{stem}");
            // sized in inches; the PNG at 300 dpi has the same size
            let width: f64 = svg
                .split("width=\"")
                .nth(1)
                .and_then(|w| w.split("in\"").next())
                .and_then(|w| w.parse().ok())
                .unwrap_or_else(|| panic!("{stem}: no width in inches"));
            assert!(width == 3.5 || width == 7.0, "{stem}: {width} in");
            let (w, _) = png_size(&out.join(folder).join(format!("{stem}.png")));
            assert_eq!(w as f64, width * 300.0, "{stem}");
        }
    }
    // session 3 has 23 submaps: 23 colours for them, none the ground truth's grey
    let svg = std::fs::read_to_string(out.join("figures/trajectory_session-3.svg")).unwrap();
    assert!(svg.contains("session-3: 23 submaps"));
    let colours = stroke_colours(&svg, "3");
    assert_eq!(colours.len(), 23, "{colours:?}");
    // none of them a colour that means something: white, black, the ground truth's grey,
    // the red of false edges and wrong joins, the green of right joins
    for reserved in ["#FFFFFF", "#000000", "#C8C8C8", "#D62728", "#2CA02C"] {
        assert!(!colours.contains(reserved), "{reserved} used for a submap");
    }
    assert!(
        stroke_colours(&svg, "2").contains("#C8C8C8"),
        "the ground truth is grey"
    );
    // every curves figure of the same legend has the same size (the first one drawn in a
    // process too)
    let height = |k: usize| {
        let svg =
            std::fs::read_to_string(out.join(format!("figures/curves_session-{k}.svg"))).unwrap();
        svg.split("height=\"")
            .nth(1)
            .unwrap()
            .split('"')
            .next()
            .unwrap()
            .to_string()
    };
    assert_eq!(height(1), height(2));
    assert_eq!(height(1), height(3));
    // the page shows every figure, the join's too, each linked to its three files
    let html = std::fs::read_to_string(out.join("report.html")).unwrap();
    for id in [
        "curves_session-1",
        "matrices_session-3",
        "runs",
        "joined_map",
        "tradeoff",
    ] {
        assert!(html.contains(&format!("id=\"{id}\"")), "{id}");
    }
    assert!(html.contains("<h2>Join</h2>") && html.contains("href=\"join/tradeoff.pdf\""));
    assert!(html.contains("href=\"figures/runs.pdf\""));
    // the join of session 1 is at the threshold the other sessions transfer to it
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap();
    let row = summary["transfer"]
        .as_array()
        .unwrap()
        .iter()
        .find(|r| r["rule"] == "comb1" && r["descriptor"] == "sim-strong")
        .unwrap();
    let tau = row["datasets"]["session-1"]["threshold"].as_f64();
    let join: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("join/join.json")).unwrap())
            .unwrap();
    assert_eq!(join["threshold_from"]["tau_star"].as_f64(), tau);
    if let Some(tau) = tau {
        assert_eq!(join["threshold"].as_f64().unwrap(), tau.next_up());
    }
    let html = std::fs::read_to_string(out.join("report.html")).unwrap();
    assert!(html.contains("<h2>Threshold transfer</h2>") && html.contains("C@100P"));
    // the table's rows in the order of experiments.toml: sim-strong, sim-medium, sim-weak
    let md = std::fs::read_to_string(out.join("summary.md")).unwrap();
    let at = |d: &str| md.find(&format!("| vpr | {d} |")).unwrap();
    assert!(at("sim-strong") < at("sim-medium") && at("sim-medium") < at("sim-weak"));
    // the matrices figure shows the best mean AUC of vpr, and says so
    let m = std::fs::read_to_string(out.join("figures/matrices_session-1.svg")).unwrap();
    assert!(m.contains("vpr / sim-strong") && m.contains("best mean AUC of vpr"));
    assert!(
        m.contains("cosine distance"),
        "the colour bar's description"
    );
}

#[test]
fn report_takes_the_matrices_descriptor_and_the_dpi() {
    let dir = TestDir::new();
    let demo = dir.path().join("demo");
    run_ok(&["demo", "--sessions", "1", "--out", s(&demo), "--quiet"]);
    let config = demo.join("data/experiments.toml");
    let text = std::fs::read_to_string(&config).unwrap();
    let weak = demo.join("data/weak.toml");
    std::fs::write(&weak, format!("matrices = \"sim-weak\"\n{text}")).unwrap();
    let out = dir.path().join("r");
    run_ok(&[
        "report",
        "--config",
        s(&weak),
        "--out",
        s(&out),
        "--dpi",
        "100",
    ]);
    let m = std::fs::read_to_string(out.join("figures/matrices_session-1.svg")).unwrap();
    assert!(m.contains("vpr / sim-weak") && m.contains("as `matrices` in experiments.toml says"));
    assert_eq!(png_size(&out.join("figures/curves_session-1.png")).0, 350);
    assert_eq!(png_size(&out.join("figures/runs.png")).0, 700);
    // a descriptor no dataset has, and a resolution out of range: one line each
    let bad = demo.join("data/bad.toml");
    std::fs::write(&bad, format!("matrices = \"netvlad\"\n{text}")).unwrap();
    let e = stderr(&run_err(&["report", "--config", s(&bad), "--out", s(&out)]));
    assert!(
        e.contains("bad.toml") && e.contains("\"netvlad\" is not a descriptor"),
        "{e}"
    );
    assert_eq!(e.trim_end().lines().count(), 1, "{e}");
    let e = stderr(&run_err(&[
        "report",
        "--config",
        s(&config),
        "--out",
        s(&out),
        "--dpi",
        "20",
    ]));
    assert!(e.contains("50 to 1200"), "{e}");
}

#[test]
fn the_time_rule_alone_has_an_auc_column() {
    let dir = TestDir::new();
    let demo = dir.path().join("demo");
    run_ok(&["demo", "--sessions", "1", "--out", s(&demo), "--quiet"]);
    let session = demo.join("data/session-1");
    let stdout = Cli::session("evaluate", &session)
        .flag("--rules", "time")
        .ok();
    let header = stdout
        .lines()
        .find(|l| l.starts_with("rule"))
        .unwrap_or_else(|| panic!("{stdout}"));
    assert_eq!(
        header.split_whitespace().collect::<Vec<_>>(),
        ["rule", "AUC"]
    );
}

#[test]
fn vpr_eval_draws_a_pdf() {
    let dir = TestDir::new();
    let sim = crate::util::write_npy_f64(
        dir.path(),
        "s.npy",
        &[
            vec![0.9, 0.1, 0.2],
            vec![0.3, 0.8, 0.1],
            vec![0.2, 0.4, 0.7],
        ],
    );
    let gt = crate::util::write(
        dir.path(),
        "gt.csv",
        "query,matching_references\n0,0\n1,1\n2,2\n",
    );
    let similarity = format!("m={}", s(&sim));
    let plot = |path: &Path| {
        let args = [
            "vpr-eval",
            "--similarity",
            &similarity,
            "--gt",
            s(&gt),
            "--plot",
            s(path),
        ];
        args.map(String::from)
    };
    let pdf = dir.path().join("pr.pdf");
    run_ok(&plot(&pdf).each_ref().map(String::as_str));
    let bytes = std::fs::read(&pdf).unwrap();
    assert!(bytes.starts_with(b"%PDF") && String::from_utf8_lossy(&bytes).contains("/FontFile2"));
    let gif = dir.path().join("pr.gif");
    let e = stderr(&run_err(&plot(&gif).each_ref().map(String::as_str)));
    assert!(e.contains(".png, .svg or .pdf"), "{e}");
}
