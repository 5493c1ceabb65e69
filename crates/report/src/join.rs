//! The outputs of `join`: the JSON document (components with their transforms and ATE,
//! edges with the frames they rest on and whether the ground truth confirms them, the
//! trade-off over thresholds), one TUM trajectory per component, and the trade-off as CSV.

use serde::Serialize;

use submerge_core::join::{
    EdgeKind, JoinContext, JoinedComponent, JoinedEdge, Joining, Sim3, TradeoffPoint,
};
use submerge_core::timestamp::Nanos;

/// The whole document.
#[derive(Debug, Clone, Serialize)]
pub struct JoinJson {
    /// The rule.
    pub rule: String,
    /// The threshold.
    pub threshold: f64,
    /// The report's transferred threshold it joined at, when it was (`join
    /// --threshold-from`).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub threshold_from: Option<ThresholdFromJson>,
    /// The descriptor's name (none for the time rule).
    pub descriptor: Option<String>,
    /// `same-place` or `gt`.
    pub relative_pose: &'static str,
    /// Frames joined.
    pub frames: usize,
    /// Submaps.
    pub submaps: usize,
    /// The components, the largest first; component `k` is in `joined_<k>.tum`.
    pub components: Vec<ComponentJson>,
    /// Frames of the largest component over all frames.
    pub largest_component_fraction: f64,
    /// Pooled ATE RMSE of all components, each aligned on its own (metres).
    pub joined_ate_rmse: Option<f64>,
    /// Pooled ATE RMSE of the submaps, each aligned on its own.
    pub unjoined_ate_rmse: Option<f64>,
    /// The forest's edges, most confident first.
    pub edges: Vec<EdgeJson>,
    /// The joined map summarised over thresholds.
    pub tradeoff: Vec<TradeoffPoint>,
}

/// Where a transferred threshold came from.
#[derive(Debug, Clone, Serialize)]
pub struct ThresholdFromJson {
    /// The report's `summary.json` (`null`: a summary in memory, as `demo`'s).
    pub summary: Option<String>,
    /// The dataset it was transferred to (`null`: chosen by all, for a new run).
    pub held_out: Option<String>,
    /// `tau*` (`null` for `-inf`: only the edges the rule always has).
    pub tau_star: Option<f64>,
    /// The precision it was chosen to reach.
    pub target_precision: f64,
    /// All of it in words.
    pub origin: String,
}

impl ThresholdFromJson {
    /// The document of a transferred threshold.
    pub fn of(t: &crate::transfer::TransferredThreshold) -> Self {
        ThresholdFromJson {
            summary: t.summary.as_ref().map(|p| p.display().to_string()),
            held_out: t.held_out.clone(),
            tau_star: super::json::threshold_json(t.threshold),
            target_precision: t.target_precision,
            origin: t.origin.clone(),
        }
    }
}

/// How a join meets a transferred `tau*`, in words.
fn joined_how(tau_star: f64) -> &'static str {
    match tau_star.is_finite() {
        true => "joined just above it",
        false => "joined below the run's smallest activation: only the edges the rule always has",
    }
}

/// One component.
#[derive(Debug, Clone, Serialize)]
pub struct ComponentJson {
    /// SLAM ids of its submaps; the first is the reference frame.
    pub submaps: Vec<i64>,
    /// Its frames.
    pub frames: usize,
    /// ATE RMSE after Sim(3) alignment (metres), as `evo_ape tum GT joined_<k>.tum -as`.
    pub ate_rmse: Option<f64>,
    /// The file of its joined trajectory, in the output folder.
    pub trajectory: String,
    /// Each submap's transform into the reference frame, in the order of `submaps`.
    pub transforms: Vec<TransformJson>,
}

/// A Sim(3): `x -> scale * R(rotation) x + translation`.
#[derive(Debug, Clone, Serialize)]
pub struct TransformJson {
    /// The SLAM id of the submap it maps (for component transforms).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub submap: Option<i64>,
    /// Scale.
    pub scale: f64,
    /// Rotation as a unit quaternion `[qx, qy, qz, qw]`.
    pub rotation: [f64; 4],
    /// Translation.
    pub translation: [f64; 3],
}

impl TransformJson {
    fn new(submap: Option<i64>, t: &Sim3) -> Self {
        let q = t.rotation.quaternion();
        TransformJson {
            submap,
            scale: t.scale,
            rotation: [q.i, q.j, q.k, q.w],
            translation: [t.translation.x, t.translation.y, t.translation.z],
        }
    }
}

/// One forest edge.
#[derive(Debug, Clone, Serialize)]
pub struct EdgeJson {
    /// SLAM id of one submap.
    pub a: i64,
    /// SLAM id of the other.
    pub b: i64,
    /// `vpr` or `time`.
    pub kind: &'static str,
    /// Timestamp of the frame of `a` the edge rests on.
    pub frame_a: f64,
    /// Timestamp of the frame of `b`.
    pub frame_b: f64,
    /// Whether `A_gt` has the edge.
    pub gt_adjacent: Option<bool>,
    /// The edge's activation threshold (`null` for `-inf`).
    pub activation: Option<f64>,
    /// `umeyama`, `orientation`, `best-pair` or `constant-velocity`.
    pub method: &'static str,
    /// `same-place` or `gt`.
    pub relative_pose: &'static str,
    /// Matched frame pairs used.
    pub pairs: usize,
    /// Of those, the ones the transform agrees with.
    pub inliers: usize,
    /// The transform from `b`'s frame into `a`'s.
    pub transform: TransformJson,
}

/// The file name of component `k`'s joined trajectory.
pub fn trajectory_file_name(k: usize) -> String {
    format!("joined_{k}.tum")
}

impl JoinJson {
    /// The document of a joining.
    pub fn new(
        ctx: &JoinContext,
        descriptor: Option<&str>,
        joining: &Joining,
        tradeoff: &[TradeoffPoint],
    ) -> Self {
        let ids = &ctx.submaps.ids;
        let t = &ctx.input.timestamps;
        JoinJson {
            rule: ctx.options.rule.to_string(),
            threshold: joining.threshold,
            threshold_from: None,
            descriptor: descriptor
                .filter(|_| ctx.options.rule.uses_descriptors())
                .map(str::to_string),
            relative_pose: ctx.options.relative_pose.name(),
            frames: ctx.submaps.frame_count(),
            submaps: ctx.submaps.len(),
            components: joining
                .components
                .iter()
                .enumerate()
                .map(|(k, c)| component_json(ids, k, c))
                .collect(),
            largest_component_fraction: joining.largest_component_fraction,
            joined_ate_rmse: joining.joined_ate_rmse,
            unjoined_ate_rmse: joining.unjoined_ate_rmse,
            edges: joining.edges.iter().map(|e| edge_json(ids, t, e)).collect(),
            tradeoff: tradeoff.to_vec(),
        }
    }

    /// Pretty-printed JSON with a final newline.
    pub fn to_text(&self) -> String {
        let mut s = serde_json::to_string_pretty(self).expect("plain data serialises");
        s.push('\n');
        s
    }
}

fn component_json(ids: &[i64], k: usize, c: &JoinedComponent) -> ComponentJson {
    ComponentJson {
        submaps: c.submaps.iter().map(|&j| ids[j]).collect(),
        frames: c.frames.len(),
        ate_rmse: c.ate.map(|a| a.rmse),
        trajectory: trajectory_file_name(k),
        transforms: c
            .submaps
            .iter()
            .zip(&c.transforms)
            .map(|(&j, t)| TransformJson::new(Some(ids[j]), t))
            .collect(),
    }
}

fn edge_json(ids: &[i64], times: &[Nanos], e: &JoinedEdge) -> EdgeJson {
    EdgeJson {
        a: ids[e.edge.a],
        b: ids[e.edge.b],
        kind: match e.edge.kind {
            EdgeKind::Vpr => "vpr",
            EdgeKind::Time => "time",
        },
        frame_a: times[e.frame_a].seconds(),
        frame_b: times[e.frame_b].seconds(),
        gt_adjacent: e.gt_adjacent,
        activation: Some(e.edge.activation.value()).filter(|a| a.is_finite()),
        method: e.method.name(),
        relative_pose: e.relative_pose.name(),
        pairs: e.pairs,
        inliers: e.inliers,
        transform: TransformJson::new(None, &e.transform),
    }
}

/// A component's joined trajectory as TUM text (`t x y z qx qy qz qw`, seconds), the
/// timestamps exactly as the integer nanoseconds they were read as, every other number in
/// its shortest exact form.
pub fn component_tum(ctx: &JoinContext, c: &JoinedComponent) -> String {
    let mut s = String::with_capacity(c.frames.len() * 96);
    s.push_str("# timestamp tx ty tz qx qy qz qw (joined by submaps ");
    let ids: Vec<String> = c
        .submaps
        .iter()
        .map(|&j| ctx.submaps.ids[j].to_string())
        .collect();
    s.push_str(&ids.join(" "));
    s.push_str(")\n");
    for (&f, p) in c.frames.iter().zip(&c.poses) {
        let q = p.rotation.quaternion();
        let t = p.translation;
        s.push_str(&format!(
            "{} {} {} {} {} {} {} {}\n",
            ctx.input.timestamps[f], t.x, t.y, t.z, q.i, q.j, q.k, q.w
        ));
    }
    s
}

fn opt_count(v: Option<usize>) -> String {
    v.map_or(String::new(), |x| x.to_string())
}

/// The trade-off as CSV (empty fields for missing values).
pub fn tradeoff_csv(points: &[TradeoffPoint]) -> String {
    let opt = |v: Option<f64>| v.map_or(String::new(), |x| x.to_string());
    let mut s = String::from(
        "threshold,components,largest_component_fraction,joined_ate_rmse,largest_ate_rmse,false_edges\n",
    );
    for p in points {
        s.push_str(&format!(
            "{},{},{},{},{},{}\n",
            p.threshold,
            p.components,
            p.largest_component_fraction,
            opt(p.joined_ate_rmse),
            opt(p.largest_ate_rmse),
            opt_count(p.false_edges)
        ));
    }
    s
}

/// The outputs of `join`: its document, figures, summary lines and folder.
pub trait JoinOutput {
    /// The `--json` document (`join.json`), pretty-printed with a final newline.
    fn json(&self) -> String;
    /// The figures: the joined map, and the trade-off when it was swept.
    fn figures(&self) -> submerge_core::error::Result<Vec<super::plot::Figure>>;
    /// Writes `dir`: `joined_<k>.tum` per component (removing those left by an earlier run
    /// with more), `join.json`, `tradeoff.csv` and the figures (PNGs at `dpi`), each file
    /// complete or not at all, and returns the names of the files written. Everything but
    /// the PNGs (rendered as they are written) is computed before the first file is
    /// written.
    fn write_dir(
        &self,
        dir: &std::path::Path,
        dpi: super::plot::Dpi,
    ) -> submerge_core::error::Result<Vec<std::path::PathBuf>>;
    /// [`Self::write_dir`] with the figures already drawn by [`Self::figures`].
    fn write_dir_with(
        &self,
        dir: &std::path::Path,
        dpi: super::plot::Dpi,
        figures: &[super::plot::Figure],
    ) -> submerge_core::error::Result<Vec<std::path::PathBuf>>;
    /// The lines `join` prints: where the threshold came from (when it was not given),
    /// components and edges, the largest component, ATE.
    fn summary(&self) -> String;
}

impl JoinOutput for submerge_core::join::JoinReport {
    /// The `--json` document (`join.json`), pretty-printed with a final newline.
    fn json(&self) -> String {
        let descriptor = self.descriptor.as_deref();
        let mut doc = JoinJson::new(&self.context, descriptor, &self.joining, &self.tradeoff);
        doc.threshold_from = self.transferred.as_ref().map(ThresholdFromJson::of);
        doc.to_text()
    }

    /// The figures: the joined map, and the trade-off when it was swept.
    fn figures(&self) -> submerge_core::error::Result<Vec<super::plot::Figure>> {
        use super::plot::join::{joined_map_figure, tradeoff_figure};
        let (ctx, descriptor) = (&self.context, self.descriptor.as_deref());
        let mut figures = vec![joined_map_figure(ctx, descriptor, &self.joining)?];
        if !self.tradeoff.is_empty() {
            figures.push(tradeoff_figure(
                ctx,
                descriptor,
                &self.joining,
                &self.tradeoff,
            )?);
        }
        Ok(figures)
    }

    /// Writes `dir`: `joined_<k>.tum` per component (removing those left by an earlier run
    /// with more), `join.json`, `tradeoff.csv` and the figures (PNGs at `dpi`), each file
    /// complete or not at all, and returns the names of the files written. Everything but
    /// the PNGs (rendered as they are written) is computed before the first file is
    /// written.
    fn write_dir(
        &self,
        dir: &std::path::Path,
        dpi: super::plot::Dpi,
    ) -> submerge_core::error::Result<Vec<std::path::PathBuf>> {
        self.write_dir_with(dir, dpi, &self.figures()?)
    }

    /// [`Self::write_dir`] with the figures already drawn by [`Self::figures`].
    fn write_dir_with(
        &self,
        dir: &std::path::Path,
        dpi: super::plot::Dpi,
        figures: &[super::plot::Figure],
    ) -> submerge_core::error::Result<Vec<std::path::PathBuf>> {
        use super::write_atomic;
        use submerge_core::error::Error;
        let doc = self.json();
        std::fs::create_dir_all(dir).map_err(|e| Error::io(dir, "create the folder", e))?;
        let mut files = Vec::new();
        for (k, c) in self.joining.components.iter().enumerate() {
            let tum = component_tum(&self.context, c);
            let name = trajectory_file_name(k);
            write_atomic(&dir.join(&name), tum.as_bytes())?;
            files.push(name.into());
        }
        remove_stale_trajectories(dir, self.joining.components.len())?;
        write_atomic(&dir.join("join.json"), doc.as_bytes())?;
        files.push("join.json".into());
        if !self.tradeoff.is_empty() {
            write_atomic(
                &dir.join("tradeoff.csv"),
                tradeoff_csv(&self.tradeoff).as_bytes(),
            )?;
            files.push("tradeoff.csv".into());
        }
        for f in figures {
            files.extend(f.write_into(dir, dpi)?);
        }
        Ok(files)
    }

    /// The lines `join` prints: where the threshold came from (when it was not given),
    /// components and edges, the largest component, ATE.
    fn summary(&self) -> String {
        use submerge_core::error::plural;
        let (ctx, j) = (&self.context, &self.joining);
        let ate = |v: Option<f64>| v.map_or("n/a".to_string(), |x| format!("{x:.3} m"));
        let checked = match j.false_edges() {
            Some(f) => format!(" ({f} false)"),
            None => String::new(),
        };
        let mut s = match &self.transferred {
            Some(t) => format!("tau* = {}; {}\n", t.origin, joined_how(t.threshold)),
            None => String::new(),
        };
        let rule = match &self.descriptor {
            Some(d) => format!("{} / {d}", ctx.options.rule),
            None => ctx.options.rule.to_string(),
        };
        s += &format!(
            "{rule} at threshold {}: {} joined into {} by {}{checked}\n",
            j.threshold,
            plural(ctx.submaps.len(), "submap"),
            plural(j.components.len(), "component"),
            plural(j.edges.len(), "edge"),
        );
        s.push_str(&format!(
            "largest component: {:.1} % of {}, ATE {}\n",
            100.0 * j.largest_component_fraction,
            plural(ctx.submaps.frame_count(), "frame"),
            ate(j.components.first().and_then(|c| c.ate.map(|a| a.rmse)))
        ));
        s.push_str(&format!(
            "ATE of all components {}, of the unjoined submaps {}\n",
            ate(j.joined_ate_rmse),
            ate(j.unjoined_ate_rmse)
        ));
        s
    }
}

/// Removes `joined_<k>.tum` files left by an earlier run with more components.
fn remove_stale_trajectories(
    dir: &std::path::Path,
    count: usize,
) -> submerge_core::error::Result<()> {
    for k in count.. {
        let p = dir.join(trajectory_file_name(k));
        if !p.exists() {
            break;
        }
        std::fs::remove_file(&p).map_err(|e| submerge_core::error::Error::io(&p, "remove", e))?;
    }
    Ok(())
}
