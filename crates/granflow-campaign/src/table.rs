//! The points table: one row a point — its name, status, axis values and every value of its
//! summary — as CSV text and as Parquet bytes (for pandas and polars).

use std::collections::BTreeSet;
use std::sync::Arc;

use arrow_array::{ArrayRef, BooleanArray, Float64Array, RecordBatch, StringArray};
use arrow_schema::{DataType, Field, Schema};
use serde::{Deserialize, Serialize};

use crate::{CampaignError, PointSpec, Result, value_text};

/// Where a point stands.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum PointStatus {
    /// Not run yet, or interrupted (a `--resume` continues it).
    Pending,
    /// Finished: its summary is final.
    Done,
    /// The cell refused or stopped the run; the error says why (a `--resume` retries it).
    Failed,
}

impl PointStatus {
    /// The name written to the table.
    pub fn name(self) -> &'static str {
        match self {
            PointStatus::Pending => "pending",
            PointStatus::Done => "done",
            PointStatus::Failed => "failed",
        }
    }
}

/// One row: the point and what its run gave.
#[derive(Clone, Debug, PartialEq)]
pub struct PointRow {
    /// The point.
    pub spec: PointSpec,
    /// Its status.
    pub status: PointStatus,
    /// The flat summary of a finished point (its `summary.json` object), otherwise empty.
    pub summary: serde_json::Map<String, serde_json::Value>,
    /// The error of a failed point.
    pub error: Option<String>,
}

/// The column type of a summary key over all rows.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord)]
enum Kind {
    Number,
    Boolean,
    Text,
}

fn kind_of(v: &serde_json::Value) -> Option<Kind> {
    match v {
        serde_json::Value::Null => None,
        serde_json::Value::Number(_) => Some(Kind::Number),
        serde_json::Value::Bool(_) => Some(Kind::Boolean),
        _ => Some(Kind::Text),
    }
}

fn json_text(v: &serde_json::Value) -> String {
    match v {
        serde_json::Value::Null => String::new(),
        serde_json::Value::Number(n) => n.as_f64().map_or_else(|| n.to_string(), |f| format!("{f}")),
        serde_json::Value::Bool(b) => format!("{b}"),
        serde_json::Value::String(s) => s.clone(),
        serde_json::Value::Array(a) => a.iter().map(json_text).collect::<Vec<_>>().join(";"),
        other => other.to_string(),
    }
}

/// The table of a campaign (or of the shards merged): rows in campaign order.
#[derive(Clone, Debug, PartialEq)]
pub struct PointsTable {
    axis_keys: Vec<String>,
    rows: Vec<PointRow>,
}

impl PointsTable {
    /// A table of `rows` (sorted into campaign order) whose axis columns are `axis_keys`.
    /// Two rows of the same point are refused (shards that overlap).
    pub fn new(axis_keys: Vec<String>, mut rows: Vec<PointRow>) -> Result<Self> {
        rows.sort_by_key(|r| r.spec.index);
        if let Some(w) = rows.windows(2).find(|w| w[0].spec.index == w[1].spec.index) {
            return Err(CampaignError(format!("point {} appears twice", w[0].spec.name)));
        }
        Ok(Self { axis_keys, rows })
    }

    /// The rows.
    pub fn rows(&self) -> &[PointRow] {
        &self.rows
    }

    /// The summary keys of every finished point (sorted) and each one's column type.
    fn summary_columns(&self) -> Vec<(String, Kind)> {
        let keys: BTreeSet<&String> = self.rows.iter().flat_map(|r| r.summary.keys()).collect();
        keys.into_iter()
            .map(|k| {
                let kinds: BTreeSet<Kind> =
                    self.rows.iter().filter_map(|r| r.summary.get(k).and_then(kind_of)).collect();
                let kind = if kinds.len() == 1 {
                    kinds.into_iter().next().unwrap_or(Kind::Text)
                } else {
                    Kind::Text
                };
                (k.clone(), kind)
            })
            .collect()
    }

    /// Whether the rows come from `[[series]]` (then a `series` column follows `status`).
    fn has_series(&self) -> bool {
        self.rows.iter().any(|r| r.spec.series.is_some())
    }

    /// The header: `point`, `status`, (`series`,) the axis keys, the summary keys, `error`.
    pub fn header(&self) -> Vec<String> {
        let mut h = vec!["point".to_string(), "status".to_string()];
        if self.has_series() {
            h.push("series".into());
        }
        h.extend(self.axis_keys.iter().cloned());
        h.extend(self.summary_columns().into_iter().map(|(k, _)| k));
        h.push("error".into());
        h
    }

    fn text_rows(&self) -> Vec<Vec<String>> {
        let cols = self.summary_columns();
        self.rows
            .iter()
            .map(|r| {
                let mut row = vec![r.spec.name.clone(), r.status.name().to_string()];
                if self.has_series() {
                    row.push(r.spec.series.clone().unwrap_or_default());
                }
                for key in &self.axis_keys {
                    row.push(
                        r.spec
                            .settings
                            .iter()
                            .find(|(k, _)| k == key)
                            .map(|(_, v)| value_text(v))
                            .unwrap_or_default(),
                    );
                }
                for (k, _) in &cols {
                    row.push(r.summary.get(k).map(json_text).unwrap_or_default());
                }
                row.push(r.error.clone().unwrap_or_default());
                row
            })
            .collect()
    }

    /// The table as CSV text (numbers in the shortest form that reads back to the same f64).
    pub fn to_csv(&self) -> Result<String> {
        let mut w = csv::Writer::from_writer(Vec::new());
        let map = |e: csv::Error| CampaignError(format!("writing the points table: {e}"));
        w.write_record(self.header()).map_err(map)?;
        for row in self.text_rows() {
            w.write_record(row).map_err(map)?;
        }
        let bytes = w.into_inner().map_err(|e| CampaignError(format!("writing the points table: {e}")))?;
        String::from_utf8(bytes).map_err(|e| CampaignError(format!("points table: {e}")))
    }

    /// The table as a Parquet file (uncompressed; numbers as float64, flags as boolean, the rest
    /// as UTF-8; a missing value is null). Axis columns are float64 when every value is a number.
    pub fn to_parquet(&self) -> Result<Vec<u8>> {
        let header = self.header();
        let text = self.text_rows();
        let cols = self.summary_columns();
        let n_axis = self.axis_keys.len();
        // Text columns before the axes: point, status (and series).
        let lead = if self.has_series() { 3 } else { 2 };
        let axis_numeric: Vec<bool> =
            self.axis_keys
                .iter()
                .map(|key| {
                    self.rows.iter().all(|r| {
                        r.spec.settings.iter().find(|(k, _)| k == key).is_some_and(|(_, v)| {
                            matches!(v, toml::Value::Float(_) | toml::Value::Integer(_))
                        })
                    })
                })
                .collect();
        let mut fields = Vec::new();
        let mut arrays: Vec<ArrayRef> = Vec::new();
        for (c, name) in header.iter().enumerate() {
            let kind = if c < lead || c == header.len() - 1 {
                Kind::Text
            } else if c < lead + n_axis {
                if axis_numeric[c - lead] { Kind::Number } else { Kind::Text }
            } else {
                cols[c - lead - n_axis].1
            };
            let cells = text.iter().map(|r| r[c].as_str());
            let array: ArrayRef = match kind {
                Kind::Number => Arc::new(Float64Array::from(
                    cells
                        .map(|s| if s.is_empty() { None } else { s.parse::<f64>().ok() })
                        .collect::<Vec<_>>(),
                )),
                Kind::Boolean => Arc::new(BooleanArray::from(
                    cells
                        .map(|s| match s {
                            "true" => Some(true),
                            "false" => Some(false),
                            _ => None,
                        })
                        .collect::<Vec<_>>(),
                )),
                Kind::Text => Arc::new(StringArray::from(
                    cells.map(|s| if s.is_empty() && c >= 2 { None } else { Some(s) }).collect::<Vec<_>>(),
                )),
            };
            let dt = match kind {
                Kind::Number => DataType::Float64,
                Kind::Boolean => DataType::Boolean,
                Kind::Text => DataType::Utf8,
            };
            fields.push(Field::new(name, dt, true));
            arrays.push(array);
        }
        let schema = Arc::new(Schema::new(fields));
        let map = |e: &dyn std::fmt::Display| CampaignError(format!("writing points.parquet: {e}"));
        let batch = RecordBatch::try_new(schema.clone(), arrays).map_err(|e| map(&e))?;
        let mut out = Vec::new();
        let mut w = parquet::arrow::ArrowWriter::try_new(&mut out, schema, None).map_err(|e| map(&e))?;
        w.write(&batch).map_err(|e| map(&e))?;
        w.close().map_err(|e| map(&e))?;
        Ok(out)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::CampaignConfig;

    fn table() -> PointsTable {
        let c = CampaignConfig::from_toml(
            "[campaign]\ncell = \"plane-shear\"\n[[axis]]\nkey = \"control.sigma_z\"\nvalues = [1.0, 2.0, 3.0]\n",
            "t",
        )
        .expect("parse");
        let points = c.points().expect("points");
        let rows = points
            .into_iter()
            .rev()
            .map(|spec| {
                let done = spec.index != 1;
                let summary = if done {
                    serde_json::from_str(&format!(
                        r#"{{"void_ratio": {}, "steady_state_found": true, "unconverged_errors": ["mu", "tau_xz"], "steps": 912}}"#,
                        0.5 + spec.index as f64 / 3.0
                    ))
                    .expect("json")
                } else {
                    serde_json::Map::new()
                };
                PointRow {
                    status: if done { PointStatus::Done } else { PointStatus::Failed },
                    error: (!done).then(|| "stopped, with a comma".to_string()),
                    spec,
                    summary,
                }
            })
            .collect();
        PointsTable::new(vec!["control.sigma_z".into()], rows).expect("table")
    }

    #[test]
    fn csv_rows_are_in_campaign_order_with_every_summary_key() {
        let csv = table().to_csv().expect("csv");
        let lines: Vec<&str> = csv.lines().collect();
        assert_eq!(
            lines[0],
            "point,status,control.sigma_z,steady_state_found,steps,unconverged_errors,void_ratio,error"
        );
        assert_eq!(lines[1], "p0000,done,1,true,912,mu;tau_xz,0.5,");
        assert_eq!(lines[2], "p0001,failed,2,,,,,\"stopped, with a comma\"");
        // 0.5 + 2/3 in its shortest round-trip form.
        assert!(lines[3].ends_with(&format!("{},", 0.5 + 2.0 / 3.0)), "{}", lines[3]);
    }

    #[test]
    fn parquet_reads_back_with_types_and_nulls() {
        use parquet::file::reader::{FileReader, SerializedFileReader};
        let bytes = table().to_parquet().expect("parquet");
        let reader = SerializedFileReader::new(bytes::Bytes::from(bytes)).expect("reader");
        let meta = reader.metadata().file_metadata();
        assert_eq!(meta.num_rows(), 3);
        let schema = meta.schema_descr();
        let names: Vec<&str> = schema.columns().iter().map(|c| c.name()).collect();
        assert_eq!(names[2], "control.sigma_z");
        assert_eq!(schema.column(2).physical_type(), parquet::basic::Type::DOUBLE);
        assert_eq!(schema.column(3).physical_type(), parquet::basic::Type::BOOLEAN);
        assert_eq!(schema.column(6).physical_type(), parquet::basic::Type::DOUBLE);
    }

    #[test]
    fn duplicate_points_are_refused() {
        let t = table();
        let mut rows = t.rows().to_vec();
        rows.push(rows[0].clone());
        let e = PointsTable::new(vec![], rows).expect_err("twice");
        assert!(e.0.contains("p0000 appears twice"), "{e}");
    }
}
