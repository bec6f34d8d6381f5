//! The order the accuracy check's probes list their texels in on the device (`gpu::probe`).

/// 1/φ = (√5 − 1)/2.
const INVERSE_GOLDEN_RATIO: f64 = 0.618_033_988_749_894_8;

/// The order a probe lists its texels in on the device: slot j holds texel
/// `(j · stride) mod count` of the sample, a stride near count/φ and prime to it, so that any
/// run of consecutive slots takes texels from all over the sample. A sample's texels come face
/// by face, as do the runs of source rows a wide walk is split into, and lavapipe's threads
/// took a dispatch's workgroups in contiguous ranges: in the sample's order one thread's range
/// held the texels whose cones lie in the run's rows and the other's those that return at once.
/// At 512² (city.exr, `--max-error 0.005`) both threads were busy together for 25–31 ms of the
/// probes' 100 or so, 63–73 ms spread, and the probes' submissions took 104 ms against 97 ms
/// (medians of twelve alternating runs): the texel walks are bound by their loads.
#[derive(Clone, Debug, PartialEq)]
pub(super) struct Spread {
    /// Slot j holds texel `order[j]`.
    order: Vec<u32>,
}

impl Spread {
    /// The order of a probe of `count` texels.
    pub(super) fn new(count: usize) -> Self {
        let count = count as u64;
        let mut stride = ((count as f64 * INVERSE_GOLDEN_RATIO).round() as u64).max(1);
        while gcd(stride, count) != 1 {
            stride += 1;
        }
        let order = (0..count).map(|j| (j * stride % count) as u32).collect();
        Self { order }
    }

    /// The sample's `texels` in slot order.
    pub(super) fn spread(&self, texels: &[u32]) -> Vec<u32> {
        self.order.iter().map(|&i| texels[i as usize]).collect()
    }

    /// Per-slot `sums` (`lanes` a slot) back in the sample's order.
    pub(super) fn unspread(&self, sums: &[[f32; 4]], lanes: usize) -> Vec<[f32; 4]> {
        let mut out = vec![[0.0; 4]; sums.len()];
        for (slot, part) in sums.chunks_exact(lanes).enumerate() {
            let at = self.order[slot] as usize * lanes;
            out[at..at + lanes].copy_from_slice(part);
        }
        out
    }
}

fn gcd(a: u64, b: u64) -> u64 {
    if b == 0 {
        a
    } else {
        gcd(b, a % b)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The spread lists every texel once, `unspread` puts each slot's lanes back at its
    /// texel, and any run of consecutive slots takes texels from all over the sample: each
    /// half of the slots holds close to half of each half of the sample.
    #[test]
    fn spread_lists_every_texel_once_and_mixes_the_halves() {
        for count in [0usize, 1, 2, 3, 10, 486, 1008, 4096] {
            let spread = Spread::new(count);
            let texels: Vec<u32> = (0..count as u32).map(|t| 7 * t + 3).collect();
            let mut listed = spread.spread(&texels);
            listed.sort_unstable();
            assert_eq!(listed, texels, "count {count}");
            let lanes = 3;
            let sums: Vec<[f32; 4]> = (0..count * lanes)
                .map(|k| [spread.order[k / lanes] as f32, (k % lanes) as f32, 0.0, 0.0])
                .collect();
            let back = spread.unspread(&sums, lanes);
            for (k, v) in back.iter().enumerate() {
                assert_eq!(*v, [(k / lanes) as f32, (k % lanes) as f32, 0.0, 0.0]);
            }
            if count >= 10 {
                let first_half = &spread.order[..count / 2];
                let low = first_half
                    .iter()
                    .filter(|&&i| (i as usize) < count / 2)
                    .count();
                let share = low as f64 / first_half.len() as f64;
                assert!((share - 0.5).abs() < 0.1, "count {count}: {share}");
            }
        }
    }
}
