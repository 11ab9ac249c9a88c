//! Experiment campaigns: a base config of one cell plus axes over any of its keys, expanded to
//! a list of points, split into shards for job arrays, and gathered into one table.
//!
//! A campaign file (TOML, docs/campaigns.md):
//!
//! ```toml
//! [campaign]
//! cell = "plane-shear"                 # the experiment every point runs
//! base_config = "../dem/table-3.2-C.toml"   # relative to the campaign file (optional)
//! combine = "cross"                     # axes crossed (every combination) or "zip"ped
//! stepped = "shear.bottom_velocity"     # optional: each point starts from the previous one
//!
//! [base]                                # keys set on top of base_config, for every point
//! shear.min_shear_time = 2.0
//!
//! [[axis]]
//! key = "control.sigma_z"
//! values = [984.0, 2000.0]
//!
//! [[axis]]
//! key = "shear.bottom_velocity"
//! range = { from = 1.0, to = 6.0, count = 4, spacing = "log" }
//! ```
//!
//! This crate does no I/O: the command-line tool reads the files, runs each [`PointSpec`] with
//! the cell's own command and hands the summaries to [`PointsTable`].

mod table;

pub use table::{PointRow, PointStatus, PointsTable};

use serde::{Deserialize, Serialize};

/// A campaign that cannot be expanded or gathered; the message names the key.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("{0}")]
pub struct CampaignError(pub String);

/// Result of this crate.
pub type Result<T> = std::result::Result<T, CampaignError>;

fn err(msg: impl Into<String>) -> CampaignError {
    CampaignError(msg.into())
}

/// The most points one campaign may expand to (a bound on memory before anything runs).
pub const MAX_POINTS: usize = 100_000;

/// The experiments a campaign can sweep.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum CellKind {
    /// The plane-shear cell (thesis Sec. 3.2), `granflow dem plane-shear`.
    PlaneShear,
    /// The inclined chute (thesis Sec. 3.4), `granflow dem chute`.
    Chute,
    /// The ring shear cell (thesis Sec. 3.3) or the cylindrical shear cell (Sec. 5.3.1),
    /// `granflow dem ring-shear`.
    RingShear,
}

impl CellKind {
    /// The name used in configs and messages.
    pub fn name(self) -> &'static str {
        match self {
            CellKind::PlaneShear => "plane-shear",
            CellKind::Chute => "chute",
            CellKind::RingShear => "ring-shear",
        }
    }
}

/// How the axes combine into points.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Combine {
    /// Every combination of the axes' values (the first axis varies slowest).
    #[default]
    Cross,
    /// The i-th point takes the i-th value of every axis (all axes of one length).
    Zip,
}

/// The `[campaign]` section.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CampaignSection {
    /// The experiment of every point.
    pub cell: CellKind,
    /// The base config file, relative to the campaign file; without it the base is `[base]`
    /// alone (every other key at the cell's defaults).
    #[serde(default)]
    pub base_config: Option<String>,
    /// How the axes combine (default `cross`).
    #[serde(default)]
    pub combine: Combine,
    /// An axis key along which each point starts from the previous point's final state (a
    /// stepped-velocity series, as a ring-shear test steps its speed). Points that differ only
    /// in this key form a chain, run in the order of the axis's values. Plane-shear only; the
    /// key must be `shear.bottom_velocity`.
    #[serde(default)]
    pub stepped: Option<String>,
}

/// How the values of a `range` axis are spaced.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Spacing {
    /// Evenly spaced values.
    #[default]
    Linear,
    /// Evenly spaced logarithms (both ends > 0).
    Log,
}

/// `range = { from, to, count, spacing }`: `count` values from `from` to `to` inclusive.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Range {
    /// First value.
    pub from: f64,
    /// Last value.
    pub to: f64,
    /// Number of values, 1 … [`MAX_POINTS`] (1 gives `from`).
    pub count: usize,
    /// Linear (default) or logarithmic.
    #[serde(default)]
    pub spacing: Spacing,
}

/// One `[[axis]]`: a dotted config key and its values (a list or a range).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Axis {
    /// The dotted key of the cell's config (`control.sigma_z`, `shear.bottom_velocity`, …).
    pub key: String,
    /// The values, any TOML values (numbers, strings, booleans, arrays).
    #[serde(default)]
    pub values: Option<Vec<toml::Value>>,
    /// Or a numeric range.
    #[serde(default)]
    pub range: Option<Range>,
}

impl Axis {
    /// The axis's values, checked (`index` is the axis's position, for messages).
    pub fn expand(&self, index: usize) -> Result<Vec<toml::Value>> {
        let name = format!("axis {} (`{}`)", index + 1, self.key);
        granflow_config::split_key(&self.key).map_err(|e| err(format!("{name}: key: {e}")))?;
        match (&self.values, &self.range) {
            (Some(_), Some(_)) => Err(err(format!("{name}: give `values` or `range`, not both"))),
            (None, None) => {
                Err(err(format!("{name}: give `values = [...]` or `range = {{ from, to, count }}`")))
            }
            (Some(v), None) => {
                if v.is_empty() || v.len() > MAX_POINTS {
                    return Err(err(format!(
                        "{name}: values has {} entries; 1 … {MAX_POINTS} are allowed",
                        v.len()
                    )));
                }
                for x in v {
                    if let toml::Value::Float(f) = x
                        && !f.is_finite()
                    {
                        return Err(err(format!("{name}: the value {f} is not finite")));
                    }
                }
                Ok(v.clone())
            }
            (None, Some(r)) => {
                if r.count == 0 || r.count > MAX_POINTS {
                    return Err(err(format!(
                        "{name}: range.count = {} is out of range 1 … {MAX_POINTS}",
                        r.count
                    )));
                }
                if !r.from.is_finite() || !r.to.is_finite() {
                    return Err(err(format!("{name}: range.from and range.to must be finite")));
                }
                if r.spacing == Spacing::Log && (r.from <= 0.0 || r.to <= 0.0) {
                    return Err(err(format!(
                        "{name}: a log range needs from > 0 and to > 0 (got {} and {})",
                        r.from, r.to
                    )));
                }
                let n = r.count;
                Ok((0..n)
                    .map(|i| {
                        // The ends are exact; the inner values interpolate (in log for `log`).
                        let t = if n == 1 { 0.0 } else { i as f64 / (n - 1) as f64 };
                        let v = if i + 1 == n && n > 1 {
                            r.to
                        } else if i == 0 {
                            r.from
                        } else {
                            match r.spacing {
                                Spacing::Linear => r.from + t * (r.to - r.from),
                                Spacing::Log => (r.from.ln() + t * (r.to.ln() - r.from.ln())).exp(),
                            }
                        };
                        toml::Value::Float(v)
                    })
                    .collect())
            }
        }
    }
}

/// One `[[series]]` of a campaign: its own base keys, axes and combination; a campaign of
/// several series runs their points one series after the other (e.g. stress-controlled
/// critical-state points and volume-controlled rate series in one data set).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Series {
    /// Its name (the table's `series` column).
    pub name: String,
    /// Keys set for its points on top of the campaign's base.
    #[serde(default)]
    pub base: toml::Table,
    /// How its axes combine (default `cross`).
    #[serde(default)]
    pub combine: Combine,
    /// As `campaign.stepped`, for this series (default: the campaign's, if this series has
    /// that axis).
    #[serde(default)]
    pub stepped: Option<String>,
    /// Its axes (at least one).
    #[serde(default, rename = "axis")]
    pub axes: Vec<Axis>,
}

/// A campaign file.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CampaignConfig {
    /// What is run and how the axes combine.
    pub campaign: CampaignSection,
    /// Keys set for every point on top of `base_config` (a partial config of the cell).
    #[serde(default)]
    pub base: toml::Table,
    /// The axes (at least one, unless the campaign is made of `[[series]]`).
    #[serde(default, rename = "axis")]
    pub axes: Vec<Axis>,
    /// Series, each with its own axes (instead of top-level axes).
    #[serde(default)]
    pub series: Vec<Series>,
}

/// One point of a campaign: its name, its position and the values of the axes.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct PointSpec {
    /// Position in the campaign, 0-based.
    pub index: usize,
    /// Folder name: `p` and the zero-padded index (`p0000`).
    pub name: String,
    /// The axis values of this point, in axis order: (dotted key, value).
    pub settings: Vec<(String, toml::Value)>,
    /// The chain it belongs to (stepped campaigns; otherwise its own index).
    pub chain: usize,
    /// The point it starts from (stepped campaigns: the previous point of its chain).
    pub starts_from: Option<usize>,
    /// The name of its `[[series]]` (campaigns of several series).
    #[serde(default)]
    pub series: Option<String>,
    /// Its series's `base` keys, set after the campaign's base and before the axis values.
    #[serde(default)]
    pub series_base: toml::Table,
}

impl PointSpec {
    /// The point's config: `base` with this point's axis values set.
    pub fn config_table(&self, base: &toml::Table) -> Result<toml::Table> {
        let mut t = base.clone();
        merge_tables(&mut t, &self.series_base);
        for (key, value) in &self.settings {
            let path = granflow_config::split_key(key).map_err(|e| err(format!("{}: {e}", self.name)))?;
            granflow_config::set_path(&mut t, &path, value.clone())
                .map_err(|e| err(format!("{}: `{key}`: {e}", self.name)))?;
        }
        Ok(t)
    }
}

/// Merges `over` into `base`, table by table (a key of `over` replaces the same key of `base`).
pub fn merge_tables(base: &mut toml::Table, over: &toml::Table) {
    for (k, v) in over {
        match (base.get_mut(k), v) {
            (Some(toml::Value::Table(b)), toml::Value::Table(o)) => merge_tables(b, o),
            _ => {
                base.insert(k.clone(), v.clone());
            }
        }
    }
}

impl CampaignConfig {
    /// Parses a campaign file's text (`source` names it in errors).
    pub fn from_toml(text: &str, source: &str) -> Result<Self> {
        let table = granflow_config::parse_toml(text, source).map_err(|e| err(e.to_string()))?;
        granflow_config::from_table(table, source).map_err(|e| err(e.to_string()))
    }

    /// Every axis key, in order of first appearance (the table's axis columns).
    pub fn axis_keys(&self) -> Vec<String> {
        let mut keys: Vec<String> = Vec::new();
        for a in self.axes.iter().chain(self.series.iter().flat_map(|s| &s.axes)) {
            if !keys.contains(&a.key) {
                keys.push(a.key.clone());
            }
        }
        keys
    }

    /// The points, in campaign order. Errors name the series, the axis and what is wrong.
    pub fn points(&self) -> Result<Vec<PointSpec>> {
        let groups: Vec<Group<'_>> = if self.series.is_empty() {
            if self.axes.is_empty() {
                return Err(err("a campaign needs at least one [[axis]] (or [[series]] with axes)"));
            }
            vec![Group {
                name: None,
                base: toml::Table::new(),
                axes: &self.axes,
                combine: self.campaign.combine,
                stepped: self.campaign.stepped.as_deref(),
            }]
        } else {
            if !self.axes.is_empty() {
                return Err(err("give the axes inside each [[series]], not at the top level as well"));
            }
            let mut names: Vec<&str> = Vec::new();
            self.series
                .iter()
                .map(|s| {
                    if s.name.is_empty() || names.contains(&s.name.as_str()) {
                        return Err(err(format!(
                            "series names must be distinct and not empty (`{}`)",
                            s.name
                        )));
                    }
                    names.push(&s.name);
                    Ok(Group {
                        name: Some(s.name.clone()),
                        base: s.base.clone(),
                        axes: &s.axes,
                        combine: s.combine,
                        // The campaign's stepped key applies to the series that sweep it.
                        stepped: s.stepped.as_deref().or(self
                            .campaign
                            .stepped
                            .as_deref()
                            .filter(|k| s.axes.iter().any(|a| a.key == *k))),
                    })
                })
                .collect::<Result<_>>()?
        };
        let mut points = Vec::new();
        for g in &groups {
            let mut p = g.expand(self.campaign.cell, points.len())?;
            if points.len() + p.len() > MAX_POINTS {
                return Err(err(format!("the campaign has more than {MAX_POINTS} points")));
            }
            points.append(&mut p);
        }
        let width = (points.len().saturating_sub(1)).to_string().len().max(4);
        for p in &mut points {
            p.name = format!("p{:0width$}", p.index);
        }
        Ok(points)
    }
}

/// The axes of the whole campaign or of one series.
struct Group<'a> {
    name: Option<String>,
    base: toml::Table,
    axes: &'a [Axis],
    combine: Combine,
    stepped: Option<&'a str>,
}

impl Group<'_> {
    /// The group's points, numbered from `offset`.
    fn expand(&self, cell: CellKind, offset: usize) -> Result<Vec<PointSpec>> {
        let within = self.name.as_ref().map_or(String::new(), |n| format!("series `{n}`: "));
        let e = |m: String| err(format!("{within}{m}"));
        if self.axes.is_empty() {
            return Err(e("needs at least one [[series.axis]]".into()));
        }
        let values: Vec<Vec<toml::Value>> = self
            .axes
            .iter()
            .enumerate()
            .map(|(i, a)| a.expand(i).map_err(|x| e(x.0)))
            .collect::<Result<_>>()?;
        for (i, a) in self.axes.iter().enumerate() {
            if let Some(j) = self.axes[..i].iter().position(|b| b.key == a.key) {
                return Err(e(format!("axes {} and {} both set `{}`", j + 1, i + 1, a.key)));
            }
        }
        // Index tuples into each axis's values.
        let tuples: Vec<Vec<usize>> = match self.combine {
            Combine::Zip => {
                let n = values[0].len();
                if let Some((i, v)) = values.iter().enumerate().find(|(_, v)| v.len() != n) {
                    return Err(e(format!(
                        "combine = \"zip\": axis {} (`{}`) has {} values, axis 1 has {n}",
                        i + 1,
                        self.axes[i].key,
                        v.len()
                    )));
                }
                (0..n).map(|k| vec![k; values.len()]).collect()
            }
            Combine::Cross => {
                let total = values
                    .iter()
                    .try_fold(1usize, |acc, v| acc.checked_mul(v.len()).filter(|&t| t <= MAX_POINTS));
                if total.is_none() {
                    return Err(e(format!(
                        "the axes cross to more than {MAX_POINTS} points ({})",
                        values.iter().map(|v| v.len().to_string()).collect::<Vec<_>>().join(" × ")
                    )));
                }
                let mut out: Vec<Vec<usize>> = vec![Vec::new()];
                for v in &values {
                    out = out
                        .into_iter()
                        .flat_map(|t| {
                            (0..v.len()).map(move |k| {
                                let mut t = t.clone();
                                t.push(k);
                                t
                            })
                        })
                        .collect();
                }
                out
            }
        };
        let mut points: Vec<PointSpec> = tuples
            .iter()
            .enumerate()
            .map(|(index, t)| PointSpec {
                index,
                name: String::new(),
                settings: t
                    .iter()
                    .zip(self.axes)
                    .zip(&values)
                    .map(|((&k, a), v)| (a.key.clone(), v[k].clone()))
                    .collect(),
                chain: index,
                starts_from: None,
                series: self.name.clone(),
                series_base: self.base.clone(),
            })
            .collect();
        if let Some(key) = self.stepped {
            let Some(axis) = self.axes.iter().position(|a| a.key == key) else {
                return Err(e(format!("campaign.stepped = `{key}` is not the key of an axis")));
            };
            if cell != CellKind::PlaneShear || key != "shear.bottom_velocity" {
                return Err(e(format!(
                    "campaign.stepped = `{key}`: only the plane-shear cell's shear.bottom_velocity can be stepped"
                )));
            }
            // A chain: the points that differ only in the stepped key (zip: all points).
            let mut chains: Vec<(Vec<usize>, usize)> = Vec::new();
            for (p, t) in tuples.iter().enumerate() {
                let mut other = t.clone();
                if self.combine == Combine::Zip {
                    other.clear();
                } else {
                    other.remove(axis);
                }
                let chain = match chains.iter().position(|(o, _)| *o == other) {
                    Some(c) => c,
                    None => {
                        chains.push((other, p));
                        chains.len() - 1
                    }
                };
                points[p].chain = chains[chain].1;
            }
            let mut last: Vec<Option<usize>> = vec![None; points.len()];
            for p in points.iter_mut() {
                p.starts_from = last[p.chain];
                last[p.chain] = Some(p.index);
            }
        }
        for p in &mut points {
            p.index += offset;
            p.chain += offset;
            p.starts_from = p.starts_from.map(|i| i + offset);
        }
        Ok(points)
    }
}

/// `--shard I/N`: the I-th (1-based) of N disjoint subsets of a campaign's chains.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct Shard {
    /// This shard, 1 … count.
    pub index: usize,
    /// Number of shards, ≥ 1.
    pub count: usize,
}

impl Shard {
    /// The whole campaign.
    pub const ALL: Shard = Shard { index: 1, count: 1 };

    /// Parses `I/N` (1 ≤ I ≤ N ≤ [`MAX_POINTS`]).
    pub fn parse(s: &str) -> Result<Self> {
        let bad = || err(format!("--shard {s}: expected I/N with 1 ≤ I ≤ N ≤ {MAX_POINTS} (e.g. 2/8)"));
        let (i, n) = s.split_once('/').ok_or_else(bad)?;
        let index: usize = i.trim().parse().map_err(|_| bad())?;
        let count: usize = n.trim().parse().map_err(|_| bad())?;
        if index == 0 || index > count || count > MAX_POINTS {
            return Err(bad());
        }
        Ok(Shard { index, count })
    }

    /// The points of this shard, in campaign order: chains are dealt round-robin in the order
    /// of their first point, so that a stepped chain never spans two shards.
    pub fn select<'a>(&self, points: &'a [PointSpec]) -> Vec<&'a PointSpec> {
        let mut heads: Vec<usize> = points.iter().map(|p| p.chain).collect();
        heads.sort_unstable();
        heads.dedup();
        points
            .iter()
            .filter(|p| heads.binary_search(&p.chain).unwrap_or(0) % self.count == self.index - 1)
            .collect()
    }
}

impl std::fmt::Display for Shard {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{}/{}", self.index, self.count)
    }
}

/// A value as a table cell: numbers in Rust's shortest round-trip form, strings as they are,
/// other values as TOML.
pub fn value_text(v: &toml::Value) -> String {
    match v {
        toml::Value::String(s) => s.clone(),
        toml::Value::Float(f) => format!("{f}"),
        toml::Value::Integer(i) => format!("{i}"),
        toml::Value::Boolean(b) => format!("{b}"),
        other => other.to_string(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn campaign(extra: &str) -> CampaignConfig {
        CampaignConfig::from_toml(
            &format!(
                "[campaign]\ncell = \"plane-shear\"\n{extra}\n[[axis]]\nkey = \"control.sigma_z\"\nvalues = [1.0, 2.0]\n[[axis]]\nkey = \"shear.bottom_velocity\"\nrange = {{ from = 1.0, to = 100.0, count = 3, spacing = \"log\" }}\n"
            ),
            "test",
        )
        .expect("parse")
    }

    #[test]
    fn cross_expands_with_the_first_axis_slowest() {
        let p = campaign("").points().expect("points");
        assert_eq!(p.len(), 6);
        assert_eq!(p[0].name, "p0000");
        let v: Vec<(f64, f64)> = p
            .iter()
            .map(|q| (q.settings[0].1.as_float().expect("f"), q.settings[1].1.as_float().expect("f")))
            .collect();
        let expect = [(1.0, 1.0), (1.0, 10.0), (1.0, 100.0), (2.0, 1.0), (2.0, 10.0), (2.0, 100.0)];
        for (got, want) in v.iter().zip(expect) {
            assert!(got.0 == want.0 && (got.1 - want.1).abs() < 1e-12 * want.1, "{got:?} vs {want:?}");
        }
        // The ends of a range are exact.
        assert_eq!(v[2].1, 100.0);
        assert!(p.iter().all(|q| q.starts_from.is_none()));
    }

    #[test]
    fn zip_needs_equal_lengths() {
        let e = campaign("combine = \"zip\"").points().expect_err("lengths");
        assert!(e.0.contains("axis 2 (`shear.bottom_velocity`) has 3 values"), "{e}");
    }

    #[test]
    fn stepped_chains_follow_the_stepped_axis() {
        let p = campaign("stepped = \"shear.bottom_velocity\"").points().expect("points");
        assert_eq!(p[0].starts_from, None);
        assert_eq!(p[1].starts_from, Some(0));
        assert_eq!(p[2].starts_from, Some(1));
        assert_eq!(p[3].starts_from, None);
        assert_eq!(p[4].chain, 3);
        // A shard holds whole chains.
        let s = Shard::parse("2/2").expect("shard");
        let mine: Vec<usize> = s.select(&p).iter().map(|q| q.index).collect();
        assert_eq!(mine, vec![3, 4, 5]);
        let e = campaign("stepped = \"control.sigma_z\"").points().expect_err("not velocity");
        assert!(e.0.contains("only the plane-shear"), "{e}");
    }

    #[test]
    fn shards_partition_the_points() {
        let p = campaign("").points().expect("points");
        let mut all: Vec<usize> = (1..=4)
            .flat_map(|i| Shard { index: i, count: 4 }.select(&p).iter().map(|q| q.index).collect::<Vec<_>>())
            .collect();
        all.sort_unstable();
        assert_eq!(all, (0..6).collect::<Vec<_>>());
        for bad in ["0/2", "3/2", "x", "1/0", "1/1000000"] {
            assert!(Shard::parse(bad).is_err(), "{bad}");
        }
    }

    #[test]
    fn bad_axes_are_named() {
        let bad = |axis: &str| {
            CampaignConfig::from_toml(&format!("[campaign]\ncell = \"plane-shear\"\n[[axis]]\n{axis}\n"), "t")
                .and_then(|c| c.points())
                .expect_err(axis)
                .0
        };
        assert!(bad("key = \"a\"\nvalues = []").contains("1 … 100000"));
        assert!(bad("key = \"a\"").contains("give `values"));
        assert!(bad("key = \"a..b\"\nvalues = [1]").contains("empty part"));
        assert!(
            bad("key = \"a\"\nrange = { from = 0.0, to = 1.0, count = 2, spacing = \"log\" }")
                .contains("from > 0")
        );
        assert!(
            bad("key = \"a\"\nrange = { from = 0.0, to = 1.0, count = 1000000 }").contains("range.count")
        );
        assert!(bad("key = \"a\"\nvalues = [1]\nvalus = 2").contains("valus"));
        let e = CampaignConfig::from_toml(
            "[campaign]\ncell = \"plane-shear\"\n[[axis]]\nkey = \"a\"\nrange = { from = 0.0, to = 1.0, count = 1000 }\n[[axis]]\nkey = \"b\"\nrange = { from = 0.0, to = 1.0, count = 1000 }\n",
            "t",
        )
        .expect("parse")
        .points()
        .expect_err("too many");
        assert!(e.0.contains("more than 100000"), "{e}");
    }

    #[test]
    fn series_run_one_after_the_other_with_their_own_base() {
        let c = CampaignConfig::from_toml(
            r#"
[campaign]
cell = "plane-shear"
stepped = "shear.bottom_velocity"
[base.control]
mode = "stress"
[[series]]
name = "csl"
base = { control = { sigma_z = 1e5 } }
[[series.axis]]
key = "shear.bottom_velocity"
values = [0.1, 0.2]
[[series]]
name = "volume"
base = { control = { mode = "volume" } }
[[series.axis]]
key = "control.void_ratio"
values = [0.7, 0.8, 0.9]
"#,
            "t",
        )
        .expect("parse");
        let p = c.points().expect("points");
        assert_eq!(p.len(), 5);
        assert_eq!(c.axis_keys(), vec!["shear.bottom_velocity".to_string(), "control.void_ratio".into()]);
        // The stepped key is an axis of the first series only: the second has chains of one.
        assert_eq!(p[1].starts_from, Some(0));
        assert!(p[2..].iter().all(|q| q.starts_from.is_none()));
        let mut base = toml::Table::new();
        merge_tables(&mut base, &c.base);
        let t = p[3].config_table(&base).expect("table");
        assert_eq!(t["control"]["mode"].as_str(), Some("volume"));
        assert_eq!(p[3].name, "p0003");
        assert_eq!(p[0].series.as_deref(), Some("csl"));
        let t = p[0].config_table(&base).expect("table");
        assert_eq!(t["control"]["sigma_z"].as_float(), Some(1e5));
        assert_eq!(t["control"]["mode"].as_str(), Some("stress"));
    }

    #[test]
    fn point_configs_set_the_axis_keys() {
        let p = campaign("").points().expect("points");
        let mut base = toml::Table::new();
        merge_tables(
            &mut base,
            &toml::from_str("[control]\nmode = \"stress\"\nsigma_z = 5.0").expect("toml"),
        );
        let t = p[4].config_table(&base).expect("table");
        assert_eq!(t["control"]["sigma_z"].as_float(), Some(2.0));
        assert_eq!(t["control"]["mode"].as_str(), Some("stress"));
        // The middle of a log range from 1 to 100 is 10 (to rounding).
        let v = t["shear"]["bottom_velocity"].as_float().expect("float");
        assert!((v - 10.0).abs() < 1e-12, "{v}");
    }
}
