//! The device's own time for a level's gather, from timestamp queries where the device has
//! them (`Features::TIMESTAMP_QUERY`; lavapipe does): every submission's compute pass writes
//! its start and end, and the level's time is the sum of those spans, read back once with the
//! level. Wall time per level (the report's `milliseconds`) also holds the host's share: the
//! waits between submissions, encoding, readback.

use crate::Result;

use super::{readback, Gpu};

/// Most passes one timer follows (two queries each, within wgpu's 4096 per query set). A
/// level cut into more submissions reports no device time rather than part of it.
const MAX_PASSES: u32 = 1024;

/// Timestamps of up to `capacity` compute passes.
pub(super) struct PassTimer {
    queries: wgpu::QuerySet,
    capacity: u32,
    /// Passes given timestamp slots so far.
    used: u32,
    /// A pass asked for slots after they ran out: the sum would be partial.
    overflowed: bool,
}

impl PassTimer {
    /// A timer for at most `passes` compute passes (capped at [`MAX_PASSES`]), where `gpu`'s
    /// device has timestamp queries.
    pub(super) fn new(gpu: &Gpu, passes: u32, label: &str) -> Option<PassTimer> {
        if !gpu.timestamps() {
            return None;
        }
        let capacity = passes.clamp(1, MAX_PASSES);
        let queries = gpu.device.create_query_set(&wgpu::QuerySetDescriptor {
            label: Some(label),
            ty: wgpu::QueryType::Timestamp,
            count: 2 * capacity,
        });
        Some(PassTimer {
            queries,
            capacity,
            used: 0,
            overflowed: false,
        })
    }

    /// The timestamp writes of the next pass; `None` once the slots are spent.
    pub(super) fn next_pass(&mut self) -> Option<wgpu::ComputePassTimestampWrites<'_>> {
        if self.used == self.capacity {
            self.overflowed = true;
            return None;
        }
        let k = self.used;
        self.used += 1;
        Some(wgpu::ComputePassTimestampWrites {
            query_set: &self.queries,
            beginning_of_pass_write_index: Some(2 * k),
            end_of_pass_write_index: Some(2 * k + 1),
        })
    }

    /// The passes' summed device time, milliseconds, once they have been submitted; `None`
    /// where some pass went untimed.
    pub(super) fn read(&self, gpu: &Gpu) -> Result<Option<f64>> {
        if self.overflowed || self.used == 0 {
            return Ok(None);
        }
        let queries = 2 * self.used;
        let size = 8 * queries as u64;
        let resolve = gpu.device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("cubefilter.timestamps"),
            size,
            usage: wgpu::BufferUsages::QUERY_RESOLVE | wgpu::BufferUsages::COPY_SRC,
            mapped_at_creation: false,
        });
        let mut encoder = gpu
            .device
            .create_command_encoder(&wgpu::CommandEncoderDescriptor {
                label: Some("cubefilter.timestamps"),
            });
        encoder.resolve_query_set(&self.queries, 0..queries, &resolve, 0);
        gpu.queue.submit([encoder.finish()]);
        let mut ticks = vec![0u64; queries as usize];
        readback::read_into(
            &gpu.device,
            &gpu.queue,
            &resolve,
            bytemuck::cast_slice_mut(&mut ticks),
        )?;
        Ok(Some(span_milliseconds(
            &ticks,
            gpu.queue.get_timestamp_period() as f64,
        )))
    }
}

/// The summed spans of (start, end) tick pairs, at `period_ns` nanoseconds a tick. A pair
/// whose end is before its start (a counter that wrapped or was reset) counts as zero.
fn span_milliseconds(ticks: &[u64], period_ns: f64) -> f64 {
    let ticks: u64 = ticks
        .chunks_exact(2)
        .map(|p| p[1].saturating_sub(p[0]))
        .sum();
    ticks as f64 * period_ns * 1e-6
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn spans_add_up_and_a_reversed_pair_counts_nothing() {
        // 10 and 30 ticks at 2 ns, and a pair that went backwards.
        let ms = span_milliseconds(&[100, 110, 200, 230, 500, 400], 2.0);
        assert!((ms - 80e-6).abs() < 1e-12, "{ms}");
    }
}
