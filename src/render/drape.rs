//! A draped map's textures (group 2 of the terrain pipeline): the cells
//! (RGBA8, nearest when magnified so each cell keeps its crisp square; the
//! mip chain when minified, so cells under a pixel average instead of
//! shimmering) and the survey polygon's signed-distance mask that clips it
//! (R8, bilinear: see [`super::mask`]).

use super::mask::Mask;
use crate::scene::DrapeMap;

/// Cells at 0, their sampler at 1, mask at 2, its sampler at 3; fragment stage.
pub fn layout(device: &wgpu::Device) -> wgpu::BindGroupLayout {
    let [cells, cells_sampler] = super::sampled_texture(0);
    let [mask, mask_sampler] = super::sampled_texture(2);
    device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
        label: Some("drape"),
        entries: &[cells, cells_sampler, mask, mask_sampler],
    })
}

/// What the frame uniform needs to sample the textures: the cells' and the
/// mask's rectangles as (local x of the west edge, y of the north edge,
/// 1 / width, 1 / height); a zero width marks "no map".
pub struct Bound {
    pub group: wgpu::BindGroup,
    pub cells_rect: [f32; 4],
    pub mask_rect: [f32; 4],
}

fn upload(
    device: &wgpu::Device,
    queue: &wgpu::Queue,
    format: wgpu::TextureFormat,
    levels: &[(Vec<u8>, u32, u32)],
) -> wgpu::TextureView {
    let bpp = format.block_copy_size(None).unwrap_or(4);
    let texture = device.create_texture(&wgpu::TextureDescriptor {
        label: Some("drape"),
        size: wgpu::Extent3d {
            width: levels[0].1,
            height: levels[0].2,
            depth_or_array_layers: 1,
        },
        mip_level_count: levels.len() as u32,
        sample_count: 1,
        dimension: wgpu::TextureDimension::D2,
        format,
        usage: wgpu::TextureUsages::TEXTURE_BINDING | wgpu::TextureUsages::COPY_DST,
        view_formats: &[],
    });
    for (mip, (data, w, h)) in levels.iter().enumerate() {
        queue.write_texture(
            wgpu::TexelCopyTextureInfo {
                texture: &texture,
                mip_level: mip as u32,
                origin: wgpu::Origin3d::ZERO,
                aspect: wgpu::TextureAspect::All,
            },
            data,
            wgpu::TexelCopyBufferLayout {
                offset: 0,
                bytes_per_row: Some(bpp * w),
                rows_per_image: Some(*h),
            },
            wgpu::Extent3d {
                width: *w,
                height: *h,
                depth_or_array_layers: 1,
            },
        );
    }
    texture.create_view(&Default::default())
}

/// The next mip level of RGBA cells: each texel the alpha-weighted mean of
/// up to 2×2 below it, so the transparent cells beyond the area do not
/// darken its edge.
fn halve(src: &[u8], w: u32, h: u32) -> (Vec<u8>, u32, u32) {
    let (nw, nh) = ((w / 2).max(1), (h / 2).max(1));
    let mut out = vec![0u8; (nw * nh * 4) as usize];
    for y in 0..nh {
        for x in 0..nw {
            let (mut rgb, mut a) = ([0u32; 3], 0u32);
            for (dx, dy) in [(0, 0), (1, 0), (0, 1), (1, 1)] {
                let (sx, sy) = ((2 * x + dx).min(w - 1), (2 * y + dy).min(h - 1));
                let i = ((sy * w + sx) * 4) as usize;
                let al = src[i + 3] as u32;
                for c in 0..3 {
                    rgb[c] += src[i + c] as u32 * al;
                }
                a += al;
            }
            let o = ((y * nw + x) * 4) as usize;
            for c in 0..3 {
                out[o + c] = (rgb[c] + a / 2).checked_div(a).unwrap_or(0) as u8;
            }
            out[o + 3] = ((a + 2) / 4) as u8;
        }
    }
    (out, nw, nh)
}

/// Binds `map` clipped to `mask` (both optional: a 1×1 transparent map
/// otherwise). A map wider than the device allows keeps every k-th cell.
pub fn bind(
    device: &wgpu::Device,
    queue: &wgpu::Queue,
    layout: &wgpu::BindGroupLayout,
    map: Option<&DrapeMap>,
    mask: Option<&Mask>,
) -> Bound {
    let max = device.limits().max_texture_dimension_2d.max(1) as usize;
    let (cells, cells_rect) = match map {
        Some(m) if m.cols > 0 && m.rows > 0 && m.rgba.len() == m.cols * m.rows * 4 => {
            let k = m.cols.max(m.rows).div_ceil(max).max(1);
            let (w, h) = (m.cols.div_ceil(k), m.rows.div_ceil(k));
            let mut rgba = Vec::with_capacity(w * h * 4);
            for r in 0..h {
                for c in 0..w {
                    let i = ((r * k) * m.cols + c * k) * 4;
                    rgba.extend_from_slice(&m.rgba[i..i + 4]);
                }
            }
            let mut levels = vec![(rgba, w as u32, h as u32)];
            let (mut lw, mut lh) = (w as u32, h as u32);
            while lw > 1 || lh > 1 {
                let next = halve(&levels[levels.len() - 1].0, lw, lh);
                (lw, lh) = (next.1, next.2);
                levels.push(next);
            }
            // The texture spans whole source cells: k of them per texel.
            let size = [
                w as f32 * k as f32 * m.cell_m,
                h as f32 * k as f32 * m.cell_m,
            ];
            (levels, [m.x0, m.y1, 1.0 / size[0], 1.0 / size[1]])
        }
        _ => (vec![(vec![0u8; 4], 1, 1)], [0.0; 4]),
    };
    let (mask_data, mask_rect) = match mask {
        Some(m) => (
            vec![(m.data.clone(), m.width, m.height)],
            [
                m.x0,
                m.y1,
                1.0 / (m.width as f32 * m.texel_m),
                1.0 / (m.height as f32 * m.texel_m),
            ],
        ),
        None => (vec![(vec![0u8], 1, 1)], [0.0; 4]),
    };
    let cells_view = upload(device, queue, wgpu::TextureFormat::Rgba8Unorm, &cells);
    let mask_view = upload(device, queue, wgpu::TextureFormat::R8Unorm, &mask_data);
    let sampler = |mag| {
        device.create_sampler(&wgpu::SamplerDescriptor {
            label: Some("drape"),
            address_mode_u: wgpu::AddressMode::ClampToEdge,
            address_mode_v: wgpu::AddressMode::ClampToEdge,
            mag_filter: mag,
            min_filter: wgpu::FilterMode::Linear,
            mipmap_filter: wgpu::MipmapFilterMode::Linear,
            ..Default::default()
        })
    };
    let (cells_sampler, mask_sampler) = (
        sampler(wgpu::FilterMode::Nearest),
        sampler(wgpu::FilterMode::Linear),
    );
    let group = device.create_bind_group(&wgpu::BindGroupDescriptor {
        label: Some("drape"),
        layout,
        entries: &[
            wgpu::BindGroupEntry {
                binding: 0,
                resource: wgpu::BindingResource::TextureView(&cells_view),
            },
            wgpu::BindGroupEntry {
                binding: 1,
                resource: wgpu::BindingResource::Sampler(&cells_sampler),
            },
            wgpu::BindGroupEntry {
                binding: 2,
                resource: wgpu::BindingResource::TextureView(&mask_view),
            },
            wgpu::BindGroupEntry {
                binding: 3,
                resource: wgpu::BindingResource::Sampler(&mask_sampler),
            },
        ],
    });
    Bound {
        group,
        cells_rect,
        mask_rect,
    }
}
