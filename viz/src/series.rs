//! Scalar time series sent as columns: rows are buffered per entity and go out as one chunk
//! per [`SeriesBuffer::BATCH`] rows (`RecordingStream::send_columns`), which costs a fraction
//! of one `log` call per row at 1 kHz. The rows, their `tick` and `sim_time`, are the same.

use rerun::{RecordingStream, TimeColumn};
use std::collections::BTreeMap;

#[derive(Default)]
struct Column {
    ticks: Vec<i64>,
    secs: Vec<f64>,
    values: Vec<f64>,
    width: usize,
}

/// Per-entity buffers of scalar rows.
#[derive(Default)]
pub struct SeriesBuffer {
    columns: BTreeMap<String, Column>,
}

impl SeriesBuffer {
    /// Rows per chunk (0.1 s of a 1 kHz stream).
    pub const BATCH: usize = 100;

    /// Append one row of `values` to `entity` at (`tick`, `secs`); sends the entity's chunk
    /// when it is full (or when the row width changes).
    pub fn push(
        &mut self,
        rec: &RecordingStream,
        entity: &str,
        tick: i64,
        secs: f64,
        values: &[f64],
    ) -> anyhow::Result<()> {
        if !self.columns.contains_key(entity) {
            self.columns.insert(entity.to_string(), Column::default());
        }
        let c = self.columns.get_mut(entity).expect("just inserted");
        if c.width != values.len() {
            send(rec, entity, c)?;
            c.width = values.len();
        }
        c.ticks.push(tick);
        c.secs.push(secs);
        c.values.extend_from_slice(values);
        if c.ticks.len() >= Self::BATCH {
            send(rec, entity, c)?;
        }
        Ok(())
    }

    /// Send every buffered row.
    pub fn flush(&mut self, rec: &RecordingStream) -> anyhow::Result<()> {
        for (entity, c) in &mut self.columns {
            send(rec, entity, c)?;
        }
        Ok(())
    }
}

fn send(rec: &RecordingStream, entity: &str, c: &mut Column) -> anyhow::Result<()> {
    let n = c.ticks.len();
    if n == 0 {
        return Ok(());
    }
    let scalars =
        rerun::Scalars::new(c.values.drain(..)).columns(std::iter::repeat_n(c.width, n))?;
    rec.send_columns(
        entity,
        [
            TimeColumn::new_sequence("tick", c.ticks.drain(..)),
            TimeColumn::new_duration_secs("sim_time", c.secs.drain(..)),
        ],
        scalars,
    )?;
    Ok(())
}
