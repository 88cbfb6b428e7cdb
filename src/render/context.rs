//! Instance, adapter and device selection. Headless needs no display: wgpu's
//! GL backend runs on EGL's surfaceless platform (Mesa llvmpipe) and Vulkan on
//! lavapipe, and a real GPU is taken when there is one.

use super::RenderError;

/// Which graphics API to ask wgpu for.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum BackendChoice {
    /// Whatever works, a real GPU first.
    #[default]
    Auto,
    /// OpenGL (ES) on EGL; Mesa llvmpipe without a GPU. The snapshot goldens'.
    Gl,
    /// Vulkan; Mesa lavapipe without a GPU.
    Vulkan,
}

impl BackendChoice {
    pub fn parse(s: &str) -> Option<BackendChoice> {
        match s {
            "auto" => Some(BackendChoice::Auto),
            "gl" => Some(BackendChoice::Gl),
            "vulkan" => Some(BackendChoice::Vulkan),
            _ => None,
        }
    }

    fn backends(self) -> wgpu::Backends {
        match self {
            BackendChoice::Auto => wgpu::Backends::all(),
            BackendChoice::Gl => wgpu::Backends::GL,
            BackendChoice::Vulkan => wgpu::Backends::VULKAN,
        }
    }

    /// The Debian packages that provide a software adapter for this choice.
    pub fn packages(self) -> &'static str {
        match self {
            BackendChoice::Gl => "libegl1 libegl-mesa0 libgl1-mesa-dri",
            BackendChoice::Vulkan => "mesa-vulkan-drivers libvulkan1",
            BackendChoice::Auto => {
                "libegl1 libegl-mesa0 libgl1-mesa-dri (GL) or mesa-vulkan-drivers libvulkan1 (Vulkan)"
            }
        }
    }
}

/// A device ready to render, with what was chosen.
#[derive(Debug, Clone)]
pub struct GpuContext {
    pub instance: wgpu::Instance,
    pub adapter: wgpu::Adapter,
    pub device: wgpu::Device,
    pub queue: wgpu::Queue,
    pub info: wgpu::AdapterInfo,
}

impl GpuContext {
    /// Opens a device. `prefer_cpu` picks a software rasteriser over a GPU
    /// when both exist (for snapshot tests, whose goldens come from one).
    pub fn new(choice: BackendChoice, prefer_cpu: bool) -> Result<GpuContext, RenderError> {
        pollster::block_on(Self::new_async(choice, prefer_cpu))
    }

    async fn new_async(choice: BackendChoice, prefer_cpu: bool) -> Result<GpuContext, RenderError> {
        let mut desc = wgpu::InstanceDescriptor::new_without_display_handle();
        desc.backends = choice.backends();
        let instance = wgpu::Instance::new(desc);
        let mut adapters = instance.enumerate_adapters(choice.backends()).await;
        let rank = |a: &wgpu::Adapter| {
            let info = a.get_info();
            let kind = match info.device_type {
                wgpu::DeviceType::DiscreteGpu => 0,
                wgpu::DeviceType::IntegratedGpu => 1,
                wgpu::DeviceType::VirtualGpu => 2,
                wgpu::DeviceType::Cpu => 3,
                wgpu::DeviceType::Other => 4,
            };
            let kind = if prefer_cpu && info.device_type == wgpu::DeviceType::Cpu {
                -1
            } else {
                kind
            };
            // Equal kinds: Vulkan before GL (it is the complete WebGPU implementation).
            let api = if info.backend == wgpu::Backend::Vulkan {
                0
            } else {
                1
            };
            (kind, api)
        };
        adapters.sort_by_key(rank);
        let Some(adapter) = adapters.into_iter().next() else {
            return Err(RenderError::NoAdapter {
                backends: format!("{choice:?}").to_lowercase(),
                packages: choice.packages(),
            });
        };
        let info = adapter.get_info();
        let (device, queue) = adapter
            .request_device(&wgpu::DeviceDescriptor {
                label: Some("terracover"),
                required_features: wgpu::Features::empty(),
                required_limits: wgpu::Limits::downlevel_webgl2_defaults()
                    .using_resolution(adapter.limits()),
                memory_hints: wgpu::MemoryHints::Performance,
                ..Default::default()
            })
            .await
            .map_err(|e| RenderError::Device {
                adapter: info.name.clone(),
                msg: e.to_string(),
            })?;
        Ok(GpuContext {
            instance,
            adapter,
            device,
            queue,
            info,
        })
    }

    /// One line naming the adapter, its backend and kind.
    pub fn describe(&self) -> String {
        describe(&self.info)
    }
}

/// "llvmpipe (LLVM 15.0.6, 256 bits) — Gl, Cpu, driver …"
pub fn describe(info: &wgpu::AdapterInfo) -> String {
    let mut s = format!(
        "{} ({:?} backend, {:?})",
        info.name, info.backend, info.device_type
    );
    if !info.driver.is_empty() || !info.driver_info.is_empty() {
        s.push_str(&format!(", driver {} {}", info.driver, info.driver_info));
    }
    s.trim_end().to_string()
}
