//! The profile panel's data drawn once into a texture and shown as one image
//! ([`profile_ui::DataImage`]): drawn again only for another profile or
//! another size of the plot, not on the frames of an orbit.

use std::sync::Arc;

use egui_wgpu::RenderState;

use crate::analysis::profile::{Profile, ProfileSeries};
use crate::render::egui_layer::EguiLayer;
use crate::render::target::COLOR_FORMAT;
use crate::render::{RenderError, RenderTarget};
use crate::ui::profile::{self as profile_ui, DataImage};

/// The image of one profile's data, and the target that holds its texture.
struct Drawn {
    of: Arc<Profile>,
    image: DataImage,
    _target: RenderTarget,
}

/// The window's profile data image, kept across frames.
#[derive(Default)]
pub(super) struct ProfileData {
    /// egui with no window, for the data's plot (made on first use).
    layer: Option<EguiLayer>,
    drawn: Option<Drawn>,
}

impl ProfileData {
    /// The image of `of`'s data, when one was drawn (it may be of another
    /// size than the plot now: the panel then draws the data itself).
    pub fn image(&self, of: &Arc<Profile>) -> Option<&DataImage> {
        self.drawn
            .as_ref()
            .filter(|d| Arc::ptr_eq(&d.of, of))
            .map(|d| &d.image)
    }

    /// Draws `of`'s data for the plot `shown` unless the image already fits it.
    pub fn update(
        &mut self,
        rs: &RenderState,
        of: &Arc<Profile>,
        ser: &ProfileSeries,
        shown: &profile_ui::Shown,
        ppp: f32,
    ) -> Result<(), RenderError> {
        if self.image(of).is_some_and(|i| i.fits(shown.frame, ppp)) {
            return Ok(());
        }
        let [w, h] = profile_ui::frame_px(shown.frame, ppp);
        let target = RenderTarget::new(&rs.device, w, h)?;
        let layer = self
            .layer
            .get_or_insert_with(|| EguiLayer::new(&rs.device, COLOR_FORMAT));
        let size = egui::vec2(w as f32, h as f32) / ppp;
        layer.draw(&rs.device, &rs.queue, &target, ppp, |ui| {
            profile_ui::show_data(ui, of, ser, size)
        });
        let mut renderer = rs.renderer.write();
        if let Some(old) = self.drawn.take() {
            renderer.free_texture(&old.image.texture);
        }
        let texture = renderer.register_native_texture(
            &rs.device,
            &target.color_view,
            // Texel for pixel: the image is drawn at the size it was made for.
            wgpu::FilterMode::Nearest,
        );
        self.drawn = Some(Drawn {
            of: of.clone(),
            image: DataImage {
                texture,
                size_px: [w, h],
            },
            _target: target,
        });
        Ok(())
    }
}
