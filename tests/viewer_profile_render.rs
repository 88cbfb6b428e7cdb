//! Issue 15, item 3: the viewer's profile panel as headless `render --ui`
//! draws it, its cursor's path point marked in the 3D view (cyan: the ground
//! point, the aircraft point and the tick between them).
#![cfg(feature = "gpu")]

mod render_common;

use std::sync::Arc;

use terracover::analysis::{self, profile};
use terracover::headless::{CameraSpec, Headless, HeadlessOptions};
use terracover::render::{BackendChoice, ViewPreset};
use terracover::scene;
use terracover::ui::profile::HeadlessProfile;

const PICK: [u8; 3] = [0, 230, 255];

#[test]
fn the_profile_cursor_is_marked_at_its_path_point_in_3d() {
    let mut hl = match Headless::new(BackendChoice::Gl, false) {
        Ok(h) => h,
        Err(e) if std::env::var_os("CI").is_none() => {
            eprintln!("skipping: {e}");
            return;
        }
        Err(e) => panic!("{e}"),
    };
    let (plan, terrain) = render_common::bundled().unwrap();
    let mut checked = plan.clone();
    let a = analysis::analyze(&terrain, &mut checked, &Default::default()).unwrap();
    let parts = terracover::mission::parts::export_parts(&terrain, &checked, None).unwrap();
    let prof = Arc::new(profile::profile(
        &terrain,
        &checked,
        &a.report.clearance,
        &parts,
    ));
    let s = scene::build(&plan, &terrain, &Default::default());
    let opts = HeadlessOptions {
        width: 1200,
        height: 800,
        camera: CameraSpec::Preset(ViewPreset::Top),
        ui: true,
        ..HeadlessOptions::default()
    };
    let d = prof.photo(150).unwrap().distance_m + 3.0;
    let mut shot = |cursor_m| {
        let hp = HeadlessProfile {
            profile: prof.clone(),
            datum: "EGM96".into(),
            cursor_m,
        };
        hl.render_with_profile(&plan, &s, &opts, Some(&hp)).unwrap()
    };
    let with = shot(Some(d));
    let without = shot(None);
    let [vx, _, vw, vh] = with.view_px;
    assert!(vh < 800 - 150, "no room was made for the panel: {vh}");
    let img = &with.image;
    let px = |x: u32, y: u32| {
        let i = ((y * img.width + x) * 4) as usize;
        [img.rgba[i], img.rgba[i + 1], img.rgba[i + 2]]
    };
    let count_in = |img: &terracover::headless::Image, x0: u32, y0: u32, x1: u32, y1: u32| {
        let mut n = 0;
        for y in y0..y1 {
            for x in x0..x1 {
                let i = ((y * img.width + x) * 4) as usize;
                n += usize::from(img.rgba[i..i + 3] == PICK);
            }
        }
        n
    };
    // In the 3D view: cyan around the projection of the aircraft point, none
    // without a cursor.
    let m = prof.point_at(d).unwrap();
    let q = with.project_world(&s, m.air).expect("the point is in view");
    let (cx, cy) = (q[0] as u32, q[1] as u32);
    let near = count_in(img, cx - 8, cy - 8, cx + 9, cy + 9);
    assert!(near > 30, "{near} cyan pixels at the marker ({cx}, {cy})");
    let elsewhere = count_in(&without.image, vx, 0, vx + vw, vh);
    assert_eq!(elsewhere, 0, "cyan in the 3D view without a cursor");
    // The panel below the view draws the flight line (its blue) and, with
    // the cursor, the cyan tick.
    let blue = (vh..800)
        .flat_map(|y| (vx..vx + vw).map(move |x| (x, y)))
        .filter(|&(x, y)| px(x, y) == [60, 120, 230])
        .count();
    assert!(blue > 500, "flight line in the panel: {blue}");
    assert!(count_in(img, vx, vh, vx + vw, 800) > count_in(&without.image, vx, vh, vx + vw, 800));
}

/// Issue 14: the window draws the profile's data once into a texture and
/// then shows that image (`ui::profile::DataImage`); the panel shown so must
/// be the panel that draws its data itself.
#[test]
fn the_profile_data_image_shows_what_the_panel_draws_itself() {
    use terracover::render::egui_layer::EguiLayer;
    use terracover::render::target::COLOR_FORMAT;
    use terracover::render::{GpuContext, RenderTarget};
    use terracover::ui::profile::{self as profile_ui, DataImage, Linked};

    let gpu = match GpuContext::new(BackendChoice::Gl, false) {
        Ok(g) => g,
        Err(e) if std::env::var_os("CI").is_none() => {
            eprintln!("skipping: {e}");
            return;
        }
        Err(e) => panic!("{e}"),
    };
    let (dev, queue) = (&gpu.device, &gpu.queue);
    let (plan, terrain) = render_common::bundled().unwrap();
    let mut checked = plan.clone();
    let a = analysis::analyze(&terrain, &mut checked, &Default::default()).unwrap();
    let parts = terracover::mission::parts::export_parts(&terrain, &checked, None).unwrap();
    let prof = profile::profile(&terrain, &checked, &a.report.clearance, &parts);
    let ser = prof.series().thinned(profile::PROFILE_DRAW_POINTS);
    let (w, h) = (1000, 240);
    let mut layer = EguiLayer::new(dev, COLOR_FORMAT);
    let panel = |layer: &mut EguiLayer, data: Option<&DataImage>| {
        let target = RenderTarget::new(dev, w, h).unwrap();
        let mut shown = None;
        layer.draw(dev, queue, &target, 1.0, |ui| {
            shown = Some(profile_ui::show(
                ui,
                &prof,
                &ser,
                "EGM96",
                Linked::default(),
                data,
            ));
        });
        (target.read_rgba(dev, queue).unwrap(), shown.unwrap())
    };
    let (itself, shown) = panel(&mut layer, None);
    // The data alone, drawn at the size of the plot's frame.
    let size = profile_ui::frame_px(shown.frame, 1.0);
    let drawn = RenderTarget::new(dev, size[0], size[1]).unwrap();
    EguiLayer::new(dev, COLOR_FORMAT).draw(dev, queue, &drawn, 1.0, |ui| {
        let pt = egui::vec2(size[0] as f32, size[1] as f32);
        profile_ui::show_data(ui, &prof, &ser, pt)
    });
    let image = DataImage {
        texture: layer.register_native_texture(dev, &drawn.color_view),
        size_px: size,
    };
    let (from_image, shown2) = panel(&mut layer, Some(&image));
    assert_eq!(shown2.frame, shown.frame);
    // An image of another size is not used: the panel draws the data itself.
    let other = DataImage {
        size_px: [size[0] + 1, size[1]],
        ..image
    };
    assert!(!other.fits(shown.frame, 1.0) && image.fits(shown.frame, 1.0));
    let (fallback, _) = panel(&mut layer, Some(&other));
    assert_eq!(fallback, itself, "a stale image is not shown");
    // Within the frame: the same picture but for edge pixels of the lines.
    let f = shown.frame;
    // The flight line's blue, give or take its anti-aliased edge.
    let is_blue = |c: &[u8]| {
        c.iter()
            .zip([60u8, 120, 230])
            .all(|(a, b)| a.abs_diff(b) <= 40)
    };
    let (mut differ, mut blue, mut blue_image, mut n) = (0, 0, 0, 0);
    for y in f.min.y as u32 + 1..f.max.y as u32 - 1 {
        for x in f.min.x as u32 + 1..f.max.x as u32 - 1 {
            let i = ((y * w + x) * 4) as usize;
            let (p, q) = (&itself[i..i + 3], &from_image[i..i + 3]);
            let d = p.iter().zip(q).map(|(a, b)| a.abs_diff(*b)).max().unwrap();
            differ += usize::from(d > 48);
            blue += usize::from(is_blue(p));
            blue_image += usize::from(is_blue(q));
            n += 1;
        }
    }
    assert!(blue > 500, "the flight line drawn: {blue} pixels");
    assert!(
        blue_image.abs_diff(blue) * 50 < blue,
        "the flight line in the image: {blue_image} pixels, drawn {blue}"
    );
    assert!(
        differ * 100 < n,
        "{differ} of {n} pixels of the frame differ between the image and the panel's own"
    );
}
