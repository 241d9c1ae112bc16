//! Device set-up, in one place: instance, adapter, device and queue, plus the
//! read-back helper. Everything that runs on the GPU takes a [`GpuContext`].

use std::sync::mpsc;

/// What can go wrong setting up or using the GPU.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum GpuError {
    /// No adapter: neither a GPU nor a software driver was found.
    #[error(
        "no GPU adapter found ({0}). Install a Vulkan driver: on Debian/Ubuntu `apt-get install -y mesa-vulkan-drivers` \
         gives the software rasteriser llvmpipe{hint}",
        hint = gl_hint()
    )]
    NoAdapter(String),
    /// The adapter refused to create a device.
    #[error("GPU adapter {adapter} could not create a device: {source}")]
    Device { adapter: String, source: wgpu::RequestDeviceError },
    /// A validation or out-of-memory error reported by wgpu.
    #[error("GPU error in {context}: {message}")]
    Validation { context: &'static str, message: String },
    /// Mapping a buffer for read-back failed.
    #[error("GPU read-back failed: {0}")]
    Map(String),
    /// The request exceeds what the device allows.
    #[error("{what} of {frames} frame(s) needs {needed} bytes but the GPU allows at most {limit}: {}", too_large_advice(*frames))]
    TooLarge { what: &'static str, frames: usize, needed: u64, limit: u64 },
}

/// What to do about a batch over the device's limit: fewer frames at once
/// where there are several, a smaller image size where there is one.
fn too_large_advice(frames: usize) -> &'static str {
    if frames > 1 { "render fewer frames at once or smaller ones" } else { "render a smaller image" }
}

/// The hint to try OpenGL, only where it was not tried: by default the
/// search covers GL already, so the hint applies when `WGPU_BACKEND` limited
/// it to other backends.
fn gl_hint() -> &'static str {
    match std::env::var("WGPU_BACKEND") {
        Ok(b) if !b.to_ascii_lowercase().contains("gl") => "; or try OpenGL with WGPU_BACKEND=gl",
        _ => "",
    }
}

/// Name and backend of the adapter in use.
#[derive(Debug, Clone, serde::Serialize)]
pub struct AdapterSummary {
    pub name: String,
    pub backend: String,
    pub device_type: String,
    pub driver: String,
}

impl std::fmt::Display for AdapterSummary {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{} ({}, {}, {})", self.name, self.backend, self.device_type, self.driver)
    }
}

/// The one device handle of the program.
pub struct GpuContext {
    pub instance: wgpu::Instance,
    pub adapter: wgpu::Adapter,
    pub device: wgpu::Device,
    pub queue: wgpu::Queue,
    pub info: wgpu::AdapterInfo,
}

impl GpuContext {
    /// Finds an adapter (honouring `WGPU_BACKEND`, `WGPU_ADAPTER_NAME`) and
    /// creates a device with the adapter's own limits, so that large batches fit.
    pub fn new() -> Result<Self, GpuError> {
        pollster::block_on(Self::new_async())
    }

    async fn new_async() -> Result<Self, GpuError> {
        let mut desc = wgpu::InstanceDescriptor::new_without_display_handle_from_env();
        if std::env::var_os("WGPU_BACKEND").is_none() {
            // Vulkan first (real GPUs and lavapipe), GL as a fallback.
            desc.backends = wgpu::Backends::VULKAN | wgpu::Backends::GL | wgpu::Backends::METAL | wgpu::Backends::DX12;
        }
        let instance = wgpu::Instance::new(desc);
        // WGPU_ADAPTER_NAME picks an adapter by name; otherwise prefer a real GPU.
        let adapter = match wgpu::util::initialize_adapter_from_env(&instance, None).await {
            Ok(a) => a,
            Err(_) => instance
                .request_adapter(&wgpu::RequestAdapterOptions {
                    power_preference: wgpu::PowerPreference::HighPerformance,
                    compatible_surface: None,
                    force_fallback_adapter: false,
                    apply_limit_buckets: false,
                })
                .await
                .map_err(|e| GpuError::NoAdapter(e.to_string()))?,
        };
        let info = adapter.get_info();
        let limits = adapter.limits();
        let (device, queue) = adapter
            .request_device(&wgpu::DeviceDescriptor {
                label: Some("omni-keeper"),
                required_features: wgpu::Features::empty(),
                required_limits: limits,
                experimental_features: wgpu::ExperimentalFeatures::disabled(),
                memory_hints: wgpu::MemoryHints::Performance,
                trace: wgpu::Trace::Off,
            })
            .await
            .map_err(|source| GpuError::Device { adapter: info.name.clone(), source })?;
        Ok(Self { instance, adapter, device, queue, info })
    }

    /// The adapter's name, backend, type and driver.
    pub fn summary(&self) -> AdapterSummary {
        AdapterSummary {
            name: self.info.name.clone(),
            backend: format!("{:?}", self.info.backend),
            device_type: format!("{:?}", self.info.device_type),
            driver: format!("{} {}", self.info.driver, self.info.driver_info).trim().to_string(),
        }
    }
}

/// Runs `f` inside a validation + out-of-memory error scope and turns a
/// captured error into [`GpuError::Validation`] instead of wgpu's default panic.
pub fn scoped<T>(device: &wgpu::Device, context: &'static str, f: impl FnOnce() -> T) -> Result<T, GpuError> {
    let oom = device.push_error_scope(wgpu::ErrorFilter::OutOfMemory);
    let val = device.push_error_scope(wgpu::ErrorFilter::Validation);
    let out = f();
    let e1 = pollster::block_on(val.pop());
    let e2 = pollster::block_on(oom.pop());
    match e1.or(e2) {
        Some(e) => Err(GpuError::Validation { context, message: e.to_string() }),
        None => Ok(out),
    }
}

/// Blocks until `buffer` (MAP_READ) is mapped, hands its first `len` bytes to
/// `f` and unmaps it: the crate's one GPU read-back. `f` reads the mapped
/// bytes in place, so the caller decides where they go (no allocation here).
pub fn read_buffer<T>(
    device: &wgpu::Device,
    buffer: &wgpu::Buffer,
    len: u64,
    f: impl FnOnce(&[u8]) -> T,
) -> Result<T, GpuError> {
    let slice = buffer.slice(..len);
    let (tx, rx) = mpsc::channel();
    slice.map_async(wgpu::MapMode::Read, move |r| {
        let _ = tx.send(r);
    });
    device.poll(wgpu::PollType::wait_indefinitely()).map_err(|e| GpuError::Map(e.to_string()))?;
    rx.recv().map_err(|e| GpuError::Map(e.to_string()))?.map_err(|e| GpuError::Map(e.to_string()))?;
    let out = {
        let view = slice.get_mapped_range().map_err(|e| GpuError::Map(e.to_string()))?;
        f(&view)
    };
    buffer.unmap();
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_advice_on_a_batch_over_the_limit_fits_its_size() {
        let e = |frames| GpuError::TooLarge { what: "the frame batch", frames, needed: 9, limit: 8 }.to_string();
        assert!(e(1).ends_with("render a smaller image") && !e(1).contains("--"), "{}", e(1));
        assert!(e(64).contains("of 64 frame(s)") && e(64).ends_with("fewer frames at once or smaller ones"));
    }
}
