//! The 3D view's offscreen targets. While the view moves (orbit, pan, zoom)
//! frames are rendered at [`MOTION_SCALE`] of the view's resolution and shown
//! enlarged, so that a CPU rasteriser keeps up with the mouse on a large
//! survey; once the view has been still for [`SETTLE`] the full-resolution
//! frame is drawn (docs/benchmarks.md, *Issue 14, session 8*). With
//! `TERRACOVER_FRAME_LOG=FILE` each frame's times go to FILE, one line each,
//! for `scripts/bench-viewer`.

use std::io::Write;
use std::time::{Duration, Instant};

use super::blit::Blit;
use crate::render::{RenderError, RenderTarget};

/// The resolution of frames drawn while the view moves, per side.
pub(super) const MOTION_SCALE: f32 = 0.5;

/// How long the view must be still before the full-resolution frame is drawn.
pub(super) const SETTLE: Duration = Duration::from_millis(180);

/// A target and the copy that shows it in the window.
struct Slot {
    target: RenderTarget,
    blit: Blit,
}

/// When the view last moved, and whether the full-resolution frame is
/// behind it: which target a frame draws into, and whether it must render.
#[derive(Debug, Clone, Copy, Default)]
struct Motion {
    last_move: Option<Instant>,
    /// The full target does not show the current view (frames went to the motion one).
    full_stale: bool,
}

impl Motion {
    fn moved(&mut self, now: Instant) {
        self.last_move = Some(now);
    }

    /// Whether the view moved within [`SETTLE`] of `now`.
    fn moving(&self, now: Instant) -> bool {
        self.last_move
            .is_some_and(|t| now.saturating_duration_since(t) < SETTLE)
    }

    /// Whether a frame drawn into the `moving` target (from [`Motion::moving`])
    /// must render: `changed`, the scene or the view changed or the target is
    /// new; or, once the view is still, the full frame is behind it.
    fn render(&mut self, moving: bool, changed: bool) -> bool {
        let render = changed || (!moving && self.full_stale);
        if render {
            // A motion frame leaves the full target behind the view.
            self.full_stale = moving;
        }
        render
    }
}

/// The full-resolution and the motion target, and when the view last moved.
#[derive(Default)]
pub(super) struct ViewTargets {
    full: Option<Slot>,
    motion: Option<Slot>,
    clock: Motion,
    log: Option<FrameLog>,
}

/// What to draw this frame.
pub(super) struct Frame<'a> {
    pub target: &'a RenderTarget,
    /// Paints `target` over the view's rect (an egui paint callback).
    pub blit: Blit,
    /// Render into `target` first (else it already shows the view).
    pub render: bool,
    /// Target pixels per view pixel ([`crate::render::Renderer::pixel_scale`]).
    pub scale: f32,
}

impl ViewTargets {
    /// `surface`: the window's format, named in the frame log.
    pub fn new(surface: wgpu::TextureFormat) -> ViewTargets {
        ViewTargets {
            log: FrameLog::from_env(surface),
            ..ViewTargets::default()
        }
    }

    /// The view moved this frame.
    pub fn moved(&mut self) {
        self.clock.moved(Instant::now());
    }

    /// The target for a view of `size` pixels this frame, made or resized as
    /// needed: the motion one while the view moves. `dirty`: the scene or the
    /// view changed. None when the window's copy pipeline is missing
    /// ([`super::blit::install`] was not called): nothing to show.
    pub fn frame(
        &mut self,
        rs: &egui_wgpu::RenderState,
        size: [u32; 2],
        dirty: bool,
    ) -> Result<Option<Frame<'_>>, RenderError> {
        let moving = self.clock.moving(Instant::now());
        let scale = if moving { MOTION_SCALE } else { 1.0 };
        let want = size.map(|v| ((v as f32 * scale).round() as u32).max(1));
        let slot = if moving {
            &mut self.motion
        } else {
            &mut self.full
        };
        let fresh = slot
            .as_ref()
            .is_none_or(|s| [s.target.width, s.target.height] != want);
        if fresh {
            let target = RenderTarget::new(&rs.device, want[0], want[1])?;
            let Some(blit) = Blit::of(rs, &target.color_view, moving) else {
                return Ok(None);
            };
            *slot = Some(Slot { target, blit });
        }
        // Some since the block above.
        let Some(s) = slot.as_ref() else {
            return Ok(None);
        };
        let render = self.clock.render(moving, dirty || fresh);
        Ok(Some(Frame {
            target: &s.target,
            blit: s.blit.clone(),
            render,
            scale,
        }))
    }

    /// Records a frame: whether and at what size the 3D view was rendered,
    /// and how long its render call took.
    pub fn log(&mut self, size: [u32; 2], rendered: Option<([u32; 2], Duration)>) {
        if let Some(l) = &mut self.log {
            l.frame(size, rendered);
        }
    }
}

/// Per-frame times for the frame-time benchmark: the interval since the
/// previous frame (the whole frame: panels, 3D view, present), the view's
/// size, the 3D target's size (0 × 0: not re-rendered) and the render call's time.
struct FrameLog {
    file: std::io::BufWriter<std::fs::File>,
    last: Option<Instant>,
}

impl FrameLog {
    fn from_env(surface: wgpu::TextureFormat) -> Option<FrameLog> {
        let path = std::env::var_os("TERRACOVER_FRAME_LOG")?;
        match std::fs::File::create(&path) {
            Ok(f) => {
                let mut file = std::io::BufWriter::new(f);
                let _ = writeln!(file, "# surface {surface:?}");
                let _ = writeln!(
                    file,
                    "interval_ms view_w view_h target_w target_h render_ms"
                );
                Some(FrameLog { file, last: None })
            }
            Err(e) => {
                eprintln!(
                    "TERRACOVER_FRAME_LOG: cannot create {}: {e}; frames are not logged",
                    std::path::Path::new(&path).display()
                );
                None
            }
        }
    }

    fn frame(&mut self, size: [u32; 2], rendered: Option<([u32; 2], Duration)>) {
        let now = Instant::now();
        let interval = self.last.map_or(0.0, |t| (now - t).as_secs_f64() * 1e3);
        self.last = Some(now);
        let ([tw, th], ms) = rendered.map_or(([0, 0], 0.0), |(s, d)| (s, d.as_secs_f64() * 1e3));
        let _ = writeln!(
            self.file,
            "{interval:.2} {} {} {tw} {th} {ms:.2}",
            size[0], size[1]
        );
        let _ = self.file.flush();
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_moving_view_renders_at_the_motion_target_then_once_at_full_resolution() {
        let t0 = Instant::now();
        let ms = |n: u64| t0 + Duration::from_millis(n);
        let mut m = Motion::default();
        assert!(!m.moving(t0), "still before any move");
        assert!(!m.render(false, false), "nothing changed, nothing to draw");
        m.moved(t0);
        assert!(m.moving(ms(10)));
        assert!(
            m.render(true, true),
            "the move is drawn, at the motion target"
        );
        // Moves keep it moving; each frame renders the motion target.
        m.moved(ms(100));
        assert!(m.moving(ms(100) + SETTLE - Duration::from_millis(1)));
        // Still for SETTLE: the full target, behind the view, renders once.
        let later = ms(100) + SETTLE;
        assert!(!m.moving(later));
        assert!(m.render(false, false), "the settled full-resolution frame");
        assert!(!m.render(false, false), "and then nothing until a change");
        assert!(
            m.render(false, true),
            "a change while still renders in full"
        );
    }

    #[test]
    fn a_still_view_that_changes_never_leaves_the_full_target_behind() {
        let mut m = Motion::default();
        assert!(m.render(false, true));
        assert!(!m.render(false, false));
    }
}
