//! The words the flags take, as clap `ValueEnum`s, each mapped to the core
//! value it names. Where the core keeps a list of its values (export formats,
//! camera presets, view presets), the CLI's words are read from that list, so
//! a value added there is accepted here without a second edit.

use clap::builder::PossibleValue;
use clap::ValueEnum;

use terracover::mission::export::Format;
use terracover::mission::{AltFrame, End, Trigger};
use terracover::plan;
use terracover::surface::SurfaceMode;

/// A `ValueEnum` newtype over a core list: `$list` (a `const` array or
/// slice) gives the values in order, `$name` each one's word.
macro_rules! listed_values {
    ($(#[$doc:meta])* $arg:ident($core:ty), $list:expr, $name:expr) => {
        $(#[$doc])*
        #[derive(Debug, Clone, Copy, PartialEq)]
        pub struct $arg(pub $core);

        impl $arg {
            const VARIANTS: [$arg; $list.len()] = {
                let mut out = [$arg($list[0]); $list.len()];
                let mut i = 1;
                while i < out.len() {
                    out[i] = $arg($list[i]);
                    i += 1;
                }
                out
            };
        }

        impl ValueEnum for $arg {
            fn value_variants<'a>() -> &'a [Self] {
                &Self::VARIANTS
            }

            fn to_possible_value(&self) -> Option<PossibleValue> {
                let name: fn($core) -> &'static str = $name;
                Some(PossibleValue::new(name(self.0)))
            }
        }
    };
}

listed_values!(
    /// `--format`: every [`Format::ALL`], by [`Format::name`].
    FormatArg(Format),
    Format::ALL,
    Format::name
);

/// A camera preset's name, as in [`plan::camera::PRESETS`].
type PresetName = &'static str;

listed_values!(
    /// `--camera`: the names of [`plan::camera::PRESETS`].
    CameraArg(PresetName),
    CAMERA_NAMES,
    |n| n
);

/// [`plan::camera::PRESETS`]' names, in order.
const CAMERA_NAMES: [PresetName; plan::camera::PRESETS.len()] = {
    let mut out = [""; plan::camera::PRESETS.len()];
    let mut i = 0;
    while i < out.len() {
        out[i] = plan::camera::PRESETS[i].0;
        i += 1;
    }
    out
};

#[cfg(feature = "gpu")]
listed_values!(
    /// `--view`: every [`ViewPreset::ALL`](terracover::render::ViewPreset::ALL), by its name.
    ViewArg(terracover::render::ViewPreset),
    terracover::render::ViewPreset::ALL,
    terracover::render::ViewPreset::name
);

/// `--frame`: the altitude frame.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum FrameArg {
    Amsl,
    Relative,
}

impl From<FrameArg> for AltFrame {
    fn from(a: FrameArg) -> AltFrame {
        match a {
            FrameArg::Amsl => AltFrame::Amsl,
            FrameArg::Relative => AltFrame::RelativeHome,
        }
    }
}

/// `--trigger`: the photo trigger command.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum TriggerArg {
    Digicam,
    Capture,
}

impl From<TriggerArg> for Trigger {
    fn from(a: TriggerArg) -> Trigger {
        match a {
            TriggerArg::Digicam => Trigger::Digicam,
            TriggerArg::Capture => Trigger::ImageStartCapture,
        }
    }
}

/// `--end`: what the mission does last.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum EndArg {
    Rtl,
    Land,
}

impl From<EndArg> for End {
    fn from(a: EndArg) -> End {
        match a {
            EndArg::Rtl => End::Rtl,
            EndArg::Land => End::Land,
        }
    }
}

/// `--spacing`: how the line spacing is chosen.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum SpacingArg {
    Terrain,
    Paper,
}

/// `--gimbal`: the gimbal's axes.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum GimbalArg {
    PitchRoll,
    PitchOnly,
}

impl From<GimbalArg> for plan::gimbal::GimbalMode {
    fn from(a: GimbalArg) -> plan::gimbal::GimbalMode {
        match a {
            GimbalArg::PitchRoll => plan::gimbal::GimbalMode::PitchRoll,
            GimbalArg::PitchOnly => plan::gimbal::GimbalMode::PitchOnly,
        }
    }
}

/// `--surface-mode`: how the B-spline surface meets the DEM.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum SurfaceModeArg {
    ControlNet,
    Interpolate,
}

impl From<SurfaceModeArg> for SurfaceMode {
    fn from(a: SurfaceModeArg) -> SurfaceMode {
        match a {
            SurfaceModeArg::ControlNet => SurfaceMode::ControlNet,
            SurfaceModeArg::Interpolate => SurfaceMode::Interpolate,
        }
    }
}

/// `--overlay`: the analysis map draped on the terrain.
#[cfg(feature = "gpu")]
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum OverlayArg {
    Overlap,
    Gsd,
}

#[cfg(feature = "gpu")]
impl From<OverlayArg> for terracover::analysis::OverlayKind {
    fn from(a: OverlayArg) -> Self {
        match a {
            OverlayArg::Overlap => Self::Overlap,
            OverlayArg::Gsd => Self::Gsd,
        }
    }
}

/// `--backend`: the graphics API asked of wgpu.
#[cfg(feature = "gpu")]
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum BackendArg {
    Auto,
    Gl,
    Vulkan,
}

#[cfg(feature = "gpu")]
impl From<BackendArg> for terracover::render::BackendChoice {
    fn from(a: BackendArg) -> Self {
        match a {
            BackendArg::Auto => Self::Auto,
            BackendArg::Gl => Self::Gl,
            BackendArg::Vulkan => Self::Vulkan,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use clap::Parser;

    /// Every export format is a `--format` word, and parses back to itself.
    #[test]
    fn every_format_is_accepted_by_the_cli() {
        for f in Format::ALL {
            let args = [
                "terracover",
                "export",
                "--format",
                f.name(),
                "-o",
                "out.file",
            ];
            let cli = super::super::Cli::try_parse_from(args)
                .unwrap_or_else(|e| panic!("--format {}: {e}", f.name()));
            let Some(super::super::Command::Export(cmd)) = cli.command else {
                panic!("not an export: {:?}", cli.command)
            };
            assert_eq!(cmd.format.0, f);
        }
        assert_eq!(FormatArg::value_variants().len(), Format::ALL.len());
    }

    /// Every camera preset is a `--camera` word.
    #[test]
    fn every_camera_preset_is_accepted_by_the_cli() {
        for p in plan::camera::PRESETS {
            let cli = super::super::Cli::try_parse_from(["terracover", "plan", "--camera", p.0])
                .unwrap_or_else(|e| panic!("--camera {}: {e}", p.0));
            let Some(super::super::Command::Plan(cmd)) = cli.command else {
                panic!("not a plan: {:?}", cli.command)
            };
            assert_eq!(cmd.plan.camera.0, p.0);
        }
    }

    fn words<T: ValueEnum>() -> Vec<String> {
        T::value_variants()
            .iter()
            .filter_map(|v| v.to_possible_value())
            .map(|p| p.get_name().to_string())
            .collect()
    }

    /// The words each flag took as a hand-written list before: the CLI's
    /// spellings are its interface.
    #[test]
    fn spellings_are_the_documented_words() {
        assert_eq!(
            words::<FormatArg>(),
            ["waypoints", "plan", "kml", "geojson", "csv"]
        );
        assert_eq!(words::<FrameArg>(), ["amsl", "relative"]);
        assert_eq!(words::<TriggerArg>(), ["digicam", "capture"]);
        assert_eq!(words::<EndArg>(), ["rtl", "land"]);
        assert_eq!(words::<SpacingArg>(), ["terrain", "paper"]);
        assert_eq!(words::<GimbalArg>(), ["pitch-roll", "pitch-only"]);
        assert_eq!(words::<SurfaceModeArg>(), ["control-net", "interpolate"]);
        assert_eq!(
            words::<CameraArg>(),
            ["phantom4pro", "mavic3e", "a6000-16mm"]
        );
        #[cfg(feature = "gpu")]
        {
            assert_eq!(
                words::<ViewArg>(),
                ["iso", "top", "north", "east", "south", "west"]
            );
            assert_eq!(words::<OverlayArg>(), ["overlap", "gsd"]);
            assert_eq!(words::<BackendArg>(), ["auto", "gl", "vulkan"]);
        }
    }
}
