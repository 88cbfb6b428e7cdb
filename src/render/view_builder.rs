//! One frame's draws, after rerun's `view_builder.rs`: each shown layer
//! queues its draw data ([`ViewBuilder::queue_draw`]) in the scene's draw
//! order, with the instance ranges the view keeps of a thinned layer, and
//! the view runs them in one pass over its target.

use std::ops::Range;

use super::renderer::{DrawData, Renderers};
use super::RenderTarget;

/// The draws of one frame.
pub(crate) struct ViewBuilder<'a> {
    draws: Vec<(&'a DrawData, Option<Vec<Range<u32>>>)>,
}

impl<'a> ViewBuilder<'a> {
    pub fn new() -> Self {
        ViewBuilder { draws: Vec::new() }
    }

    /// Queues `data`: all of it, or only its instances in `ranges`.
    pub fn queue_draw(&mut self, data: &'a DrawData, ranges: Option<Vec<Range<u32>>>) {
        self.draws.push((data, ranges));
    }

    /// Clears `target` to `clear` and runs the queued draws in order, with
    /// `bind_groups` set at groups 0, 1, 2 (the frame, the ground texture and
    /// the draped map).
    pub fn draw(
        &self,
        renderers: &Renderers,
        encoder: &mut wgpu::CommandEncoder,
        target: &RenderTarget,
        clear: [f64; 4],
        bind_groups: [&wgpu::BindGroup; 3],
    ) {
        let c = clear;
        let mut pass = encoder.begin_render_pass(&wgpu::RenderPassDescriptor {
            label: Some("scene"),
            color_attachments: &[Some(wgpu::RenderPassColorAttachment {
                view: &target.color_view,
                depth_slice: None,
                resolve_target: None,
                ops: wgpu::Operations {
                    load: wgpu::LoadOp::Clear(wgpu::Color {
                        r: c[0],
                        g: c[1],
                        b: c[2],
                        a: c[3],
                    }),
                    store: wgpu::StoreOp::Store,
                },
            })],
            depth_stencil_attachment: Some(wgpu::RenderPassDepthStencilAttachment {
                view: &target.depth_view,
                depth_ops: Some(wgpu::Operations {
                    load: wgpu::LoadOp::Clear(1.0),
                    store: wgpu::StoreOp::Store,
                }),
                stencil_ops: None,
            }),
            timestamp_writes: None,
            occlusion_query_set: None,
            multiview_mask: None,
        });
        if self.draws.is_empty() {
            return;
        }
        for (k, g) in bind_groups.into_iter().enumerate() {
            pass.set_bind_group(k as u32, g, &[]);
        }
        for (data, ranges) in &self.draws {
            renderers.draw(&mut pass, data, ranges.as_deref());
        }
    }
}

/// `ranges` picked by `kept` (ascending), consecutive ones merged into one
/// draw call.
pub(crate) fn runs(ranges: &[Range<u32>], kept: &[usize]) -> Vec<Range<u32>> {
    let mut out: Vec<Range<u32>> = Vec::new();
    for &i in kept {
        let r = ranges[i].clone();
        match out.last_mut() {
            Some(last) if last.end == r.start => last.end = r.end,
            _ => out.push(r),
        }
    }
    out
}

/// Items a chunk of the culled layers (the photos' points, the path): each
/// chunk's box is tested against the view, and a chunk wholly outside it is
/// not drawn. On a CPU rasteriser every item passes the vertex stage and its
/// triangles' set-up, on screen or not: a close-up of a 17 822-photo plan
/// drew all of them for the few hundred it shows.
pub(crate) const CHUNK: u32 = 256;

/// `ranges` (ascending, disjoint) cut to the chunks of [`CHUNK`] items that
/// `visible` keeps (chunk k is items k·CHUNK .. (k+1)·CHUNK), runs merged.
pub(crate) fn culled(ranges: &[Range<u32>], visible: &[bool]) -> Vec<Range<u32>> {
    let mut out: Vec<Range<u32>> = Vec::new();
    for r in ranges {
        let mut at = r.start;
        while at < r.end {
            let k = at / CHUNK;
            let end = ((k + 1) * CHUNK).min(r.end);
            if visible.get(k as usize).copied().unwrap_or(true) {
                match out.last_mut() {
                    Some(last) if last.end == at => last.end = end,
                    _ => out.push(at..end),
                }
            }
            at = end;
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn culling_keeps_the_visible_chunks_of_each_range_in_order() {
        let c = CHUNK;
        // Chunks 0 and 2 visible, 1 not, 3 beyond the list (kept).
        let vis = [true, false, true];
        let one = |r: Range<u32>| vec![r];
        assert_eq!(culled(&one(0..4 * c), &vis), vec![0..c, 2 * c..4 * c]);
        // A range inside a hidden chunk goes; pieces of a range keep their bounds.
        assert_eq!(culled(&one(c + 3..c + 9), &vis), Vec::<Range<u32>>::new());
        assert_eq!(
            culled(&[5..c + 1, 2 * c + 7..2 * c + 8], &vis),
            vec![5..c, 2 * c + 7..2 * c + 8]
        );
        assert_eq!(culled(&[], &vis), Vec::<Range<u32>>::new());
        // All visible: the ranges as they were, adjacent ones merged.
        assert_eq!(culled(&[0..10, 10..c + 5], &[true, true]), vec![0..c + 5]);
    }
}
