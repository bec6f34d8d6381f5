//! wgpu's pipeline cache kept on disk between runs, where the adapter has one (Vulkan): a file
//! under the user's cache directory per adapter and driver, read when [`super::Gpu::new`]
//! opens a device and written after pipelines are built. A file that is missing, truncated,
//! corrupt or from another driver is ignored (the pipelines are compiled afresh) and replaced.
//!
//! `CUBEFILTER_PIPELINE_CACHE` chooses: unset, `$XDG_CACHE_HOME/cubefilter` (else
//! `~/.cache/cubefilter`); `off` (or `0`), no cache; anything else, that directory.

use std::path::{Path, PathBuf};
use std::sync::Mutex;

/// The environment variable that moves or turns off the cache.
pub const ENV: &str = "CUBEFILTER_PIPELINE_CACHE";

/// Our own header before wgpu's data: wgpu checks its header but not the bytes after it,
/// which then go to the driver, so a checksum of the whole payload guards against a file
/// damaged on disk.
const MAGIC: &[u8; 8] = b"CFPLC001";
const HEADER: usize = 24;

/// The directory the cache lives in, or `None` where it is turned off or there is no home.
pub fn directory() -> Option<PathBuf> {
    match std::env::var_os(ENV) {
        Some(v) if v == "off" || v == "0" => None,
        Some(v) if !v.is_empty() => Some(PathBuf::from(v)),
        _ => {
            let base = std::env::var_os("XDG_CACHE_HOME")
                .filter(|v| !v.is_empty())
                .map(PathBuf::from)
                .or_else(|| std::env::var_os("HOME").map(|h| PathBuf::from(h).join(".cache")))?;
            Some(base.join("cubefilter"))
        }
    }
}

/// The cache file of `info`'s adapter in `dir`: wgpu's key (backend, vendor, device) and a
/// hash of the driver, its version and wgpu's, so that another driver never reads it.
pub fn file_for(dir: &Path, info: &wgpu::AdapterInfo) -> Option<PathBuf> {
    let key = wgpu::util::pipeline_cache_key(info)?;
    let driver = format!(
        "{}|{}|{}|wgpu 30.0.2|cubefilter {}",
        info.name,
        info.driver,
        info.driver_info,
        env!("CARGO_PKG_VERSION")
    );
    Some(dir.join(format!("{key}_{:016x}.bin", fnv1a(driver.as_bytes()))))
}

/// FNV-1a, 64 bits: a checksum that stays the same across builds and platforms.
fn fnv1a(bytes: &[u8]) -> u64 {
    bytes.iter().fold(0xcbf2_9ce4_8422_2325, |h, &b| {
        (h ^ b as u64).wrapping_mul(0x0000_0100_0000_01b3)
    })
}

/// wgpu's data from a cache file, or `None` if it is missing or fails our checks.
pub fn read(path: &Path) -> Option<Vec<u8>> {
    let bytes = std::fs::read(path).ok()?;
    unwrap_payload(&bytes).map(<[u8]>::to_vec)
}

fn unwrap_payload(bytes: &[u8]) -> Option<&[u8]> {
    if bytes.len() < HEADER || &bytes[..8] != MAGIC {
        return None;
    }
    let len = u64::from_le_bytes(bytes[8..16].try_into().ok()?);
    let sum = u64::from_le_bytes(bytes[16..24].try_into().ok()?);
    let payload = &bytes[HEADER..];
    (payload.len() as u64 == len && fnv1a(payload) == sum).then_some(payload)
}

/// Writes `data` to `path` through a temporary file and a rename, so that a reader (another
/// cubefilter at the same time) sees the old file or the new, never half of one. Failures are
/// ignored: the cache only saves time.
pub fn write(path: &Path, data: &[u8]) {
    let Some(dir) = path.parent() else { return };
    if std::fs::create_dir_all(dir).is_err() {
        return;
    }
    let mut bytes = Vec::with_capacity(HEADER + data.len());
    bytes.extend_from_slice(MAGIC);
    bytes.extend_from_slice(&(data.len() as u64).to_le_bytes());
    bytes.extend_from_slice(&fnv1a(data).to_le_bytes());
    bytes.extend_from_slice(data);
    let tmp = path.with_extension(format!("tmp{}", std::process::id()));
    if std::fs::write(&tmp, &bytes).is_ok() && std::fs::rename(&tmp, path).is_err() {
        let _ = std::fs::remove_file(&tmp);
    }
}

/// The pipeline cache of each device that has one. Every pass builds its pipelines through
/// `PassLayout::pipeline`, which looks its device's cache up here; keeping the cache beside
/// the device this way leaves the passes' constructors as they are.
static CACHES: Mutex<Vec<(wgpu::Device, wgpu::PipelineCache)>> = Mutex::new(Vec::new());

/// Makes `cache` the one `device`'s pipelines are built with.
pub(crate) fn register(device: &wgpu::Device, cache: wgpu::PipelineCache) {
    if let Ok(mut caches) = CACHES.lock() {
        caches.retain(|(d, _)| d != device);
        caches.push((device.clone(), cache));
    }
}

/// Forgets `device`'s cache (when its [`super::Gpu`] goes away).
pub(crate) fn unregister(device: &wgpu::Device) {
    if let Ok(mut caches) = CACHES.lock() {
        caches.retain(|(d, _)| d != device);
    }
}

/// `device`'s cache, if it has one.
pub(crate) fn of(device: &wgpu::Device) -> Option<wgpu::PipelineCache> {
    let caches = CACHES.lock().ok()?;
    caches
        .iter()
        .find(|(d, _)| d == device)
        .map(|(_, c)| c.clone())
}

/// A device's cache and the file it is kept in.
pub(crate) struct DiskCache {
    pub cache: wgpu::PipelineCache,
    pub path: PathBuf,
    /// The checksum of the data last read or written, so that an unchanged cache is not
    /// written again.
    pub saved: Mutex<Option<u64>>,
}

impl DiskCache {
    /// The cache of `device` from the file for `info` in `dir`: its data where the file passes
    /// our checks and wgpu's, else empty. `None` where the device has no pipeline caches.
    pub fn open(device: &wgpu::Device, info: &wgpu::AdapterInfo, dir: &Path) -> Option<DiskCache> {
        if !device.features().contains(wgpu::Features::PIPELINE_CACHE) {
            return None;
        }
        let path = file_for(dir, info)?;
        let data = read(&path);
        let create = |data: Option<&[u8]>| {
            let scope = device.push_error_scope(wgpu::ErrorFilter::Validation);
            // SAFETY: `data` is what `get_data` returned for this adapter and driver (the file
            // name is keyed by both, and our checksum says its bytes are the ones written);
            // wgpu checks its own header again and falls back to an empty cache on a mismatch.
            let cache = unsafe {
                device.create_pipeline_cache(&wgpu::PipelineCacheDescriptor {
                    label: Some("cubefilter.pipeline_cache"),
                    data,
                    fallback: true,
                })
            };
            pollster::block_on(scope.pop()).is_none().then_some(cache)
        };
        let cache = match create(data.as_deref()) {
            Some(cache) => cache,
            // Data wgpu refuses even with fallback (another device's): start empty.
            None => create(None)?,
        };
        Some(DiskCache {
            cache,
            path,
            saved: Mutex::new(data.as_deref().map(fnv1a)),
        })
    }

    /// Writes the cache's data to its file if it changed since it was read or last written.
    pub fn save(&self) {
        let Some(data) = self.cache.get_data() else {
            return;
        };
        let sum = fnv1a(&data);
        let Ok(mut saved) = self.saved.lock() else {
            return;
        };
        if *saved != Some(sum) {
            write(&self.path, &data);
            *saved = Some(sum);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn damaged_files_are_refused() {
        let dir = std::env::temp_dir().join(format!("cubefilter-plc-{}", std::process::id()));
        let path = dir.join("cache.bin");
        write(&path, b"wgpu data");
        assert_eq!(read(&path).as_deref(), Some(&b"wgpu data"[..]));
        let good = std::fs::read(&path).unwrap();
        let mut flipped = good.clone();
        *flipped.last_mut().unwrap() ^= 1;
        for bad in [
            &good[..good.len() - 1],
            &flipped[..],
            &good[..10],
            b"garbage",
        ] {
            std::fs::write(&path, bad).unwrap();
            assert_eq!(read(&path), None);
        }
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
