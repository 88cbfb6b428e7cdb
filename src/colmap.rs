//! The planned photos as a COLMAP text model (cameras.txt, images.txt, an
//! empty points3D.txt), so a reconstruction can be compared with the plan or
//! seeded by it. Conventions in docs/colmap.md; the format is COLMAP's
//! (colmap.github.io/format.html, "Text format").
//!
//! Poses are in the plan's CRS as they are (no offset subtracted): f64 holds
//! UTM coordinates to about a nanometre, and COLMAP reads them as doubles.

use std::fmt::Write as _;
use std::path::Path;

use glam::{DMat3, DVec2, DVec3, DVec4};

use crate::plan::camera::Camera;
use crate::plan::gimbal::camera_frame;
use crate::plan::Waypoint;

/// The pinhole of a rendered photo, pixels (COLMAP's PINHOLE model: the
/// image's top-left corner is (0, 0), pixel centres at half-integers).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Pinhole {
    pub width: u32,
    pub height: u32,
    pub fx: f64,
    pub fy: f64,
    pub cx: f64,
    pub cy: f64,
}

/// The widest photo `photos` renders, pixels.
pub const MAX_WIDTH: u32 = 8192;
/// The narrowest.
pub const MIN_WIDTH: u32 = 16;

impl Pinhole {
    /// The pinhole of `camera`'s photo rendered `width` pixels wide: the
    /// height is width / aspect rounded, the vertical field of view is the
    /// camera's exactly and pixels are square (as the renderer draws them), so
    /// fx = fy = (height / 2) / tan(half vertical fov).
    pub fn for_photo(camera: &Camera, width: u32) -> Pinhole {
        let [tx, ty] = camera.half_fov_tan();
        let height = ((width as f64 * ty / tx).round() as u32).max(1);
        let f = 0.5 * height as f64 / ty;
        Pinhole {
            width,
            height,
            fx: f,
            fy: f,
            cx: 0.5 * width as f64,
            cy: 0.5 * height as f64,
        }
    }

    /// Pixel (x right, y down) of camera-frame point `p` (z forward); None behind.
    pub fn project(&self, p: DVec3) -> Option<DVec2> {
        (p.z > 0.0)
            .then(|| DVec2::new(self.fx * p.x / p.z + self.cx, self.fy * p.y / p.z + self.cy))
    }

    /// The camera-frame ray (z = 1) through pixel `px`.
    pub fn ray(&self, px: [f64; 2]) -> DVec3 {
        DVec3::new(
            (px[0] - self.cx) / self.fx,
            (px[1] - self.cy) / self.fy,
            1.0,
        )
    }
}

/// A photo's pose as COLMAP stores it: x_cam = R·x_world + t, with the camera
/// frame x right, y down, z forward (along the optical axis).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Pose {
    /// R: its rows are the image's right, down and the optical axis, in
    /// world coordinates.
    pub rotation: DMat3,
    pub translation: DVec3,
    /// The centre in world coordinates (the air point).
    pub centre: DVec3,
}

impl Pose {
    /// The pose of photo `wp`, from its (heading, pitch, roll) through
    /// [`camera_frame`]: the same frame the renderer and the analysis use.
    pub fn of(wp: &Waypoint) -> Pose {
        let f = camera_frame(wp.heading_deg, wp.gimbal_pitch_deg, wp.gimbal_roll_deg);
        let rotation = DMat3::from_cols(f.right, -f.up, f.axis).transpose();
        let c = DVec3::from(wp.air);
        let translation = -(rotation * c);
        Pose {
            rotation,
            translation,
            centre: c,
        }
    }

    /// World point `p` in the camera frame.
    pub fn to_camera(&self, p: DVec3) -> DVec3 {
        self.rotation * (p - self.centre)
    }

    /// The world direction of camera-frame vector `v`.
    pub fn to_world_dir(&self, v: DVec3) -> DVec3 {
        self.rotation.transpose_mul_vec3(v)
    }

    /// The rotation as a unit quaternion (w, x, y, z), w ≥ 0 (Shepperd's method).
    pub fn quaternion(&self) -> [f64; 4] {
        quaternion(&self.rotation)
    }
}

/// The unit quaternion (w, x, y, z), w ≥ 0, of rotation matrix `r`, in
/// COLMAP's order and sign. Shepperd's method on the entries rather than
/// `DQuat::from_mat3`, whose branches differ: images.txt stays the same to
/// the last digit.
pub fn quaternion(r: &DMat3) -> [f64; 4] {
    // m[i][j]: row i, column j.
    let m = r.transpose().to_cols_array_2d();
    let tr = m[0][0] + m[1][1] + m[2][2];
    let q = if tr > 0.0 {
        let s = (tr + 1.0).sqrt() * 2.0;
        [
            0.25 * s,
            (m[2][1] - m[1][2]) / s,
            (m[0][2] - m[2][0]) / s,
            (m[1][0] - m[0][1]) / s,
        ]
    } else if m[0][0] > m[1][1] && m[0][0] > m[2][2] {
        let s = (1.0 + m[0][0] - m[1][1] - m[2][2]).sqrt() * 2.0;
        [
            (m[2][1] - m[1][2]) / s,
            0.25 * s,
            (m[0][1] + m[1][0]) / s,
            (m[0][2] + m[2][0]) / s,
        ]
    } else if m[1][1] > m[2][2] {
        let s = (1.0 + m[1][1] - m[0][0] - m[2][2]).sqrt() * 2.0;
        [
            (m[0][2] - m[2][0]) / s,
            (m[0][1] + m[1][0]) / s,
            0.25 * s,
            (m[1][2] + m[2][1]) / s,
        ]
    } else {
        let s = (1.0 + m[2][2] - m[0][0] - m[1][1]).sqrt() * 2.0;
        [
            (m[1][0] - m[0][1]) / s,
            (m[0][2] + m[2][0]) / s,
            (m[1][2] + m[2][1]) / s,
            0.25 * s,
        ]
    };
    let q = DVec4::from(q);
    let sign = if q.x < 0.0 { -1.0 } else { 1.0 };
    (sign * q / q.length()).to_array()
}

/// The rotation matrix of unit quaternion (w, x, y, z).
pub fn rotation(q: [f64; 4]) -> DMat3 {
    let [w, x, y, z] = q;
    let rows = [
        [
            1.0 - 2.0 * (y * y + z * z),
            2.0 * (x * y - w * z),
            2.0 * (x * z + w * y),
        ],
        [
            2.0 * (x * y + w * z),
            1.0 - 2.0 * (x * x + z * z),
            2.0 * (y * z - w * x),
        ],
        [
            2.0 * (x * z - w * y),
            2.0 * (y * z + w * x),
            1.0 - 2.0 * (x * x + y * y),
        ],
    ];
    DMat3::from_cols_array_2d(&rows).transpose()
}

/// The file name of photo `index` (the waypoint's index in flight order).
pub fn image_name(index: usize) -> String {
    format!("photo_{index:04}.png")
}

/// cameras.txt: the one PINHOLE camera, id 1.
pub fn cameras_txt(cam: &Pinhole) -> String {
    format!(
        "# Camera list with one line of data per camera:\n\
         #   CAMERA_ID, MODEL, WIDTH, HEIGHT, PARAMS[]\n\
         # Number of cameras: 1\n\
         1 PINHOLE {} {} {:.9} {:.9} {:.9} {:.9}\n",
        cam.width, cam.height, cam.fx, cam.fy, cam.cx, cam.cy
    )
}

/// images.txt: one pose per waypoint (image id = index + 1), each followed by
/// an empty line of 2D points.
pub fn images_txt(waypoints: &[Waypoint]) -> String {
    let mut s = format!(
        "# Image list with two lines of data per image:\n\
         #   IMAGE_ID, QW, QX, QY, QZ, TX, TY, TZ, CAMERA_ID, NAME\n\
         #   POINTS2D[] as (X, Y, POINT3D_ID)\n\
         # Number of images: {}, mean observations per image: 0\n",
        waypoints.len()
    );
    for (i, wp) in waypoints.iter().enumerate() {
        let pose = Pose::of(wp);
        let q = pose.quaternion();
        let t = pose.translation;
        let _ = writeln!(
            s,
            "{} {:.12} {:.12} {:.12} {:.12} {:.6} {:.6} {:.6} 1 {}\n",
            i + 1,
            q[0],
            q[1],
            q[2],
            q[3],
            t[0],
            t[1],
            t[2],
            image_name(wp.index)
        );
    }
    s
}

/// points3D.txt with no points.
pub fn points3d_txt() -> String {
    "# 3D point list with one line of data per point:\n\
     #   POINT3D_ID, X, Y, Z, R, G, B, ERROR, TRACK[] as (IMAGE_ID, POINT2D_IDX)\n\
     # Number of points: 0, mean track length: 0\n"
        .to_string()
}

/// Writes the three files into `dir`, each atomically.
pub fn write_model(dir: &Path, cam: &Pinhole, waypoints: &[Waypoint]) -> std::io::Result<()> {
    crate::atomic::write(&dir.join("cameras.txt"), cameras_txt(cam).as_bytes())?;
    crate::atomic::write(&dir.join("images.txt"), images_txt(waypoints).as_bytes())?;
    crate::atomic::write(&dir.join("points3D.txt"), points3d_txt().as_bytes())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn waypoint(heading: f64, pitch: f64, roll: f64) -> Waypoint {
        Waypoint {
            cell: 0,
            line: 0,
            index: 7,
            footprint: [0.0; 3],
            normal: [0.0, 0.0, 1.0],
            air: [385_000.25, 3_790_000.5, 1200.0],
            course_deg: heading,
            heading_deg: heading,
            gimbal_pitch_deg: pitch,
            gimbal_roll_deg: roll,
            optical_axis: [0.0, 0.0, -1.0],
            lat: None,
            lon: None,
            alt_amsl_m: 1200.0,
            agl_m: 15.0,
        }
    }

    #[test]
    fn quaternion_round_trips_and_rotation_is_proper() {
        for (h, p, r) in [
            (0.0, -90.0, 0.0),
            (37.0, -70.0, 12.0),
            (200.0, -45.0, -30.0),
            (359.0, -10.0, 44.0),
            (90.0, 20.0, 0.0),
        ] {
            let pose = Pose::of(&waypoint(h, p, r));
            let m = pose.rotation;
            let det = m.determinant();
            assert!((det - 1.0).abs() < 1e-12, "det {det} at {h} {p} {r}");
            let back = rotation(pose.quaternion());
            assert!(back.abs_diff_eq(m, 1e-12), "{h} {p} {r}");
        }
    }

    #[test]
    fn nadir_photo_heading_north_has_north_up_and_east_right() {
        let wp = waypoint(0.0, -90.0, 0.0);
        let pose = Pose::of(&wp);
        let cam = Pinhole {
            width: 100,
            height: 80,
            fx: 50.0,
            fy: 50.0,
            cx: 50.0,
            cy: 40.0,
        };
        let below = DVec3::from(wp.air) - 15.0 * DVec3::Z;
        let c = cam.project(pose.to_camera(below)).unwrap();
        assert!(
            (c.x - 50.0).abs() < 1e-9 && (c.y - 40.0).abs() < 1e-9,
            "{c:?}"
        );
        let north = cam.project(pose.to_camera(below + DVec3::Y)).unwrap();
        let east = cam.project(pose.to_camera(below + DVec3::X)).unwrap();
        assert!(north.y < 40.0 - 1.0, "north is up in the image: {north:?}");
        assert!(east.x > 50.0 + 1.0, "east is right: {east:?}");
        // t = −R·C: the centre maps to the camera origin.
        let o = pose.to_camera(wp.air.into());
        assert!(o.abs().max_element() < 1e-9);
    }

    #[test]
    fn pinhole_keeps_the_vertical_field_of_view_and_square_pixels() {
        let cam = Camera::preset(crate::plan::camera::DEFAULT_CAMERA).unwrap();
        let p = Pinhole::for_photo(&cam, 640);
        let [tx, ty] = cam.half_fov_tan();
        assert_eq!(p.height, (640.0 * ty / tx).round() as u32);
        assert!((0.5 * p.height as f64 / p.fy - ty).abs() < 1e-12);
        assert_eq!(p.fx, p.fy);
        let r = p.ray([0.0, 0.0]);
        assert!((r[1] + ty).abs() < 1e-12);
    }

    #[test]
    fn images_txt_has_two_lines_per_image() {
        let wps = [waypoint(10.0, -80.0, 5.0), waypoint(190.0, -80.0, -5.0)];
        let s = images_txt(&wps);
        let body: Vec<&str> = s.lines().filter(|l| !l.starts_with('#')).collect();
        assert_eq!(body.len(), 4, "{s}");
        assert!(body[1].is_empty() && body[3].is_empty());
        let f: Vec<&str> = body[0].split(' ').collect();
        assert_eq!(f.len(), 10);
        assert_eq!(f[9], "photo_0007.png");
        let q: Vec<f64> = f[1..5].iter().map(|v| v.parse().unwrap()).collect();
        let n: f64 = q.iter().map(|v| v * v).sum();
        assert!((n - 1.0).abs() < 1e-9);
    }
}
